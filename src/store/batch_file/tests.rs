//! Tests of the batch file: round trips of every field, and damage of every kind detected
//! without a panic.

use super::*;

/// A small deterministic generator of bits (the tests must not depend on the crate's RNG).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }
    /// Any finite float, from its bits (subnormals, -0.0 and huge values included).
    fn float(&mut self) -> f64 {
        loop {
            let x = f64::from_bits(self.next());
            if x.is_finite() {
                return x;
            }
        }
    }
    fn maybe(&mut self) -> Option<f64> {
        (!self.next().is_multiple_of(3)).then(|| self.float())
    }
    fn pick<T: Copy>(&mut self, values: &[(&'static str, T)]) -> T {
        values[(self.next() % values.len() as u64) as usize].1
    }
}

fn unit(sigma_index: u32, seed: u32) -> UnitNoise {
    UnitNoise {
        sigma_index,
        sigma_rad_s: 1e-7,
        seed,
    }
}

/// The rows of a unit, every field varied; `axes` on every row.
fn rows(
    u: &UnitNoise,
    axes: &[(String, AxisValue)],
    rng: &mut Lcg,
) -> (Vec<RunRow>, Vec<EstimateRow>) {
    let (sigma, arw) = (rng.float(), rng.float());
    let runs = (0..1 + rng.next() % 30)
        .map(|k| RunRow {
            sigma_index: u.sigma_index,
            sigma_rad_s: sigma,
            arw_rad_sqrt_s: arw,
            seed: u.seed,
            pass: (rng.next() % 4) as u32,
            orientation: k as u32 + 1,
            method: rng.pick(Method::NAMES),
            drift_n_rad_s: rng.float(),
            drift_up_rad_s: rng.float(),
            drift_e_rad_s: rng.float(),
            s_d: rng.float(),
            fit_rms_dv_e_m_s: rng.maybe(),
            fit_rms_att_n_rad: rng.maybe(),
            fit_rms_dv_n_m_s: rng.maybe(),
            fit_rms_att_e_rad: rng.maybe(),
            fit_rms_dr_n_m: rng.maybe(),
            fit_rms_dr_e_m: rng.maybe(),
            fit_rms_att_up_rad: rng.maybe(),
            axes: axes.to_vec(),
        })
        .collect();
    let estimates = (0..1 + rng.next() % 60)
        .map(|_| EstimateRow {
            sigma_index: u.sigma_index,
            sigma_rad_s: sigma,
            arw_rad_sqrt_s: arw,
            seed: u.seed,
            pass: (rng.next() % 4) as u32,
            method: rng.pick(Method::NAMES),
            solver: rng.pick(Solver::NAMES),
            quantity: rng.pick(Quantity::NAMES),
            truth: rng.float(),
            estimate: rng.float(),
            abs_error: rng.float(),
            rel_error: rng.maybe(),
            filter_std: rng.maybe(),
            axes: axes.to_vec(),
        })
        .collect();
    (runs, estimates)
}

fn axes() -> Vec<(String, AxisValue)> {
    vec![
        ("axis_rate_hz".into(), AxisValue::Number(-0.0)),
        ("axis_yaw_reset".into(), AxisValue::Bool(true)),
        ("axis_sensors".into(), AxisValue::Text("gyros + ü".into())),
        ("axis_full".into(), AxisValue::Bool(false)),
    ]
}

type Units = Vec<(UnitNoise, Vec<RunRow>, Vec<EstimateRow>)>;

/// Units (grid points 0..3, seeds 0..4), those of grid point 1 with axes, encoded.
fn sample() -> (Units, Vec<u8>) {
    let mut rng = Lcg(7);
    let mut units = Vec::new();
    for si in 0..3 {
        for seed in 0..4 {
            let u = unit(si, seed);
            let a = if si == 1 { axes() } else { Vec::new() };
            let (r, e) = rows(&u, &a, &mut rng);
            units.push((u, r, e));
        }
    }
    let records: Vec<UnitRecord> = units
        .iter()
        .map(|(u, r, e)| UnitRecord::new(u, r, e).unwrap())
        .collect();
    (units, encode(3, &records))
}

fn path() -> PathBuf {
    PathBuf::from("checkpoints/b-000003.batch")
}

/// Bits, not values: -0.0 and 0.0 differ, as they would in the tables.
fn same_bits<T: std::fmt::Debug>(a: &T, b: &T) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

#[test]
fn every_field_of_every_row_reads_back_with_its_bits() {
    let (units, bytes) = sample();
    let file = BatchFile::from_bytes(&path(), bytes).unwrap();
    assert_eq!(file.number(), 3);
    let ids: Vec<UnitId> = file.units().collect();
    assert_eq!(
        ids,
        units
            .iter()
            .map(|(u, _, _)| (u.sigma_index, u.seed))
            .collect::<Vec<_>>()
    );
    for (i, (_, runs, estimates)) in units.iter().enumerate() {
        let (r, e) = file.unit(i).unwrap();
        assert_eq!(&r, runs);
        assert_eq!(&e, estimates);
        assert!(same_bits(&r, runs) && same_bits(&e, estimates));
        assert_eq!(&file.unit_runs(i).unwrap(), runs);
        assert_eq!(&file.unit_estimates(i).unwrap(), estimates);
    }
}

#[test]
fn a_unit_without_rows_of_one_table_reads_back() {
    let u = unit(2, 9);
    let (_, estimates) = rows(&u, &axes(), &mut Lcg(3));
    let bytes = encode(0, &[UnitRecord::new(&u, &[], &estimates).unwrap()]);
    let file = BatchFile::from_bytes(&path(), bytes).unwrap();
    assert_eq!(file.unit(0).unwrap(), (Vec::new(), estimates));
}

#[test]
fn rows_of_another_unit_or_grid_point_are_refused() {
    let u = unit(1, 2);
    let (mut runs, estimates) = rows(&u, &[], &mut Lcg(5));
    let err = UnitRecord::new(&unit(1, 3), &runs, &estimates).unwrap_err();
    assert!(err.to_string().contains("grid point 1, seed 2"), "{err}");
    runs[0].sigma_rad_s *= 2.0;
    let err = UnitRecord::new(&u, &runs, &estimates).unwrap_err();
    assert!(err.to_string().contains("differ"), "{err}");
}

#[test]
fn every_flipped_bit_and_every_truncation_is_an_error_not_a_panic() {
    let (_, bytes) = sample();
    // A sample of bits over the whole file (every byte would take a while in a debug build).
    for at in (0..bytes.len()).step_by(7).chain([bytes.len() - 1]) {
        let mut damaged = bytes.clone();
        damaged[at] ^= 1 << (at % 8);
        let err = BatchFile::from_bytes(&path(), damaged).unwrap_err();
        assert!(err.to_string().contains("b-000003.batch"), "{err}");
    }
    for len in (0..bytes.len()).step_by(13) {
        assert!(BatchFile::from_bytes(&path(), bytes[..len].to_vec()).is_err());
    }
}

/// `bytes` with the hash made right again: damage that only fogcal's own bugs could make.
fn rehashed(mut bytes: Vec<u8>) -> Vec<u8> {
    let hashed = bytes.len() - MAGIC.len() - 32;
    let hash = blake3::hash(&bytes[..hashed]);
    bytes[hashed..hashed + 32].copy_from_slice(hash.as_bytes());
    bytes
}

#[test]
fn a_well_hashed_record_that_does_not_decode_is_an_error_for_its_unit_only() {
    let (units, bytes) = sample();
    let file = BatchFile::from_bytes(&path(), bytes.clone()).unwrap();
    // An unknown method code in the first runs row of unit 5.
    let record = file.units[5].1.clone();
    let mut r = Reader::new(&bytes[record.clone()]);
    let _ = file.header(&mut r);
    let method_at = record.start + r.at + 8 + 8;
    let mut damaged = bytes.clone();
    damaged[method_at] = 200;
    let file = BatchFile::from_bytes(&path(), rehashed(damaged)).unwrap();
    let err = file.unit(5).unwrap_err().to_string();
    assert!(
        err.contains("grid point 1, seed 1") && err.contains("does not decode"),
        "{err}"
    );
    assert!(file.unit_runs(5).is_err());
    assert_eq!(file.unit(4).unwrap().0, units[4].1);
    // Every byte of a record changed to every value decodes to rows or to an error.
    let file = BatchFile::from_bytes(&path(), bytes.clone()).unwrap();
    let record = file.units[1].1.clone();
    for at in record.step_by(3) {
        for v in [0u8, 1, 7, 128, 255] {
            let mut damaged = bytes.clone();
            damaged[at] = v;
            let file = BatchFile::from_bytes(&path(), rehashed(damaged)).unwrap();
            let _ = file.unit(1);
            let _ = file.unit_estimates(1);
        }
    }
}

#[test]
fn a_well_hashed_file_with_any_header_or_directory_byte_changed_reads_or_fails_without_a_panic() {
    let (_, bytes) = sample();
    let file = BatchFile::from_bytes(&path(), bytes.clone()).unwrap();
    let header = 0..file.units[0].1.start;
    let directory = file.units[11].1.end..bytes.len() - MAGIC.len() - 32;
    for at in header.chain(directory) {
        for v in [0u8, 1, 20, 128, 255] {
            let mut damaged = bytes.clone();
            damaged[at] = v;
            if let Ok(file) = BatchFile::from_bytes(&path(), rehashed(damaged)) {
                for i in 0..file.units().len() {
                    let _ = file.unit(i);
                    let _ = file.row_counts(i);
                }
            }
        }
    }
}

#[test]
fn a_spelling_this_version_does_not_know_is_named() {
    let (_, bytes) = sample();
    let at = bytes
        .windows(5)
        .position(|w| w == b"paper")
        .expect("the methods' spellings");
    let mut damaged = bytes;
    damaged[at..at + 5].copy_from_slice(b"pappy");
    let err = BatchFile::from_bytes(&path(), rehashed(damaged)).unwrap_err();
    assert!(err.to_string().contains("method `pappy`"), "{err}");
}

#[test]
fn units_out_of_plan_order_and_other_formats_are_refused() {
    let mut rng = Lcg(11);
    let records: Vec<UnitRecord> = [(0, 2), (0, 1)]
        .iter()
        .map(|&(si, seed)| {
            let u = unit(si, seed);
            let (r, e) = rows(&u, &[], &mut rng);
            UnitRecord::new(&u, &r, &e).unwrap()
        })
        .collect();
    let err = BatchFile::from_bytes(&path(), encode(1, &records)).unwrap_err();
    assert!(err.to_string().contains("not in plan order"), "{err}");
    let (_, mut bytes) = sample();
    bytes[7] = 2;
    let err = BatchFile::from_bytes(&path(), bytes).unwrap_err();
    assert!(err.to_string().contains("format 2"), "{err}");
    let err = BatchFile::from_bytes(&path(), b"PAR1 not a batch".to_vec()).unwrap_err();
    assert!(err.to_string().contains("not a fogcal checkpoint"), "{err}");
}
