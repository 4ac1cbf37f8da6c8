//! The accelerometer triad with errors (issue 16): the error model, its records, and the
//! multi-position calibration of its twelve coefficients.
//!
//! # Error model
//! In body axes x, y, z, with the same structure and signs as the gyros' eq. (1)
//! ([`crate::model::coefficients`]):
//!
//! ```text
//! f      = f_k + d_f,    d_f = b_a + N_a f_k + m_a
//! N_a = [[ dk_x,  v_xy, -v_xz],
//!        [-v_yx,  dk_y,  v_yz],
//!        [ v_zx, -v_zy,  dk_z]]
//! ```
//!
//! `f_k = C_n^b (0, g, 0)` is the specific force of the resting body (gravity reaction, up),
//! `b_a` the biases (m/s^2 internally, micro-g in the configuration with `g0 = 9.80665 m/s^2`),
//! `dk_i` the scale-factor errors (dimensionless internally, ppm in the configuration), `v_ij` the
//! misalignment angles (rad internally, arcsec in the configuration) and `m_a` white noise:
//! every sample is the mean specific force over one sample interval `dt`, with per-sample
//! standard deviation `sigma_i = N_i / sqrt(dt)` for the velocity random walk `N_i` (m/s/sqrt(s);
//! IEEE Std 1293 quotes it in m/s/sqrt(h) = 60 m/s/sqrt(s), or as the noise density in
//! micro-g/sqrt(Hz), numerically the same as m/s^2/sqrt(Hz) times 1e6/g0 = m/s/sqrt(s)).
//!
//! # Streams
//! The accelerometer noise of an orientation run draws from the streams of the phases
//! [`Phase::AccelerometerAlignment`](crate::model::streams::Phase::AccelerometerAlignment) and [`Phase::AccelerometerAutonomous`](crate::model::streams::Phase::AccelerometerAutonomous) of the run's key
//! ([`crate::model::streams`]): the gyro draws are those of a configuration without
//! accelerometer errors, draw for draw.
//!
//! # Calibration (the multi-position method, and the paper's method extended)
//! Over the orientations `k`, the unit up vector in body axes `u(k) = f_k(k) / g` is the
//! calibration signal: `d_f(k) / g = N_a u(k) + b_a / g`, one 4-unknown linear system per axis
//! (its row of `N_a` and its bias) with one equation per orientation ([`calibrate`]). In each of
//! the paper's three groups of four orientations the up vector lies at 45 deg to two body axes,
//! with all four sign combinations, and along neither of them in the other two groups: each
//! axis's 12 x 4 design has rank 4 at every latitude (gravity does not depend on it), so **all
//! twelve accelerometer coefficients are identifiable** from the 12 orientations, individually
//! (unlike the gyros' scalar method, which sees only the symmetric part of `N_d`). A set of
//! orientations whose up vectors leave a direction unexcited is refused with the unknowns that
//! cannot be identified ([`check_identifiable`]).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rand_distr::{Distribution, StandardNormal};

use crate::model::coefficients::{Misalignment, Quantity};
use crate::model::rng::Xoshiro256pp;
use crate::model::site::Site;
use crate::model::streams::StreamKey;
use crate::model::turntable::Orientation;

/// Standard gravity, m/s^2: the `g` of micro-g in the configuration.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// The twelve accelerometer coefficients, internal units (m/s^2, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelerometerErrors {
    /// dk_x, dk_y, dk_z (dimensionless).
    pub scale_factor: [f64; 3],
    /// b_x, b_y, b_z (m/s^2).
    pub bias_m_s2: [f64; 3],
    /// The six misalignment angles (rad), signs as in eq. (1).
    pub misalignment_rad: Misalignment,
}

impl AccelerometerErrors {
    /// An ideal triad (the estimate before the first pass).
    pub fn zero() -> Self {
        Self {
            scale_factor: [0.0; 3],
            bias_m_s2: [0.0; 3],
            misalignment_rad: Misalignment::default(),
        }
    }

    /// `N_a`, with the signs of eq. (1).
    pub fn n_matrix(&self) -> Matrix3<f64> {
        self.misalignment_rad.n_matrix(self.scale_factor)
    }

    /// `b_a`, m/s^2.
    pub fn bias(&self) -> Vector3<f64> {
        Vector3::from(self.bias_m_s2)
    }

    /// The inverse of [`Self::n_matrix`] and [`Self::bias`].
    pub fn from_matrix(n: &Matrix3<f64>, bias_m_s2: &Vector3<f64>) -> Self {
        let (scale_factor, misalignment_rad) = Misalignment::from_n_matrix(n);
        Self {
            scale_factor,
            bias_m_s2: [bias_m_s2.x, bias_m_s2.y, bias_m_s2.z],
            misalignment_rad,
        }
    }

    /// The error without noise for the true specific force `f_k` (body axes): `b_a + N_a f_k`.
    pub fn systematic_error(&self, f_k: &Vector3<f64>) -> Vector3<f64> {
        self.bias() + self.n_matrix() * f_k
    }

    /// The value of one accelerometer quantity ([`Quantity::ACCELEROMETER`]), internal units.
    ///
    /// # Panics
    /// On a gyro quantity.
    pub fn value(&self, q: Quantity) -> f64 {
        let i = Quantity::ACCELEROMETER
            .iter()
            .position(|&x| x == q)
            .unwrap_or_else(|| panic!("{q} is not an accelerometer quantity"));
        self.values()[i]
    }

    /// The twelve values in [`COEFFICIENT_NAMES`] order, internal units.
    pub fn values(&self) -> [f64; 12] {
        let (b, k, v) = (self.bias_m_s2, self.scale_factor, &self.misalignment_rad);
        [
            b[0], b[1], b[2], k[0], k[1], k[2], v.xy, v.yx, v.xz, v.zx, v.yz, v.zy,
        ]
    }
}

/// The names of the twelve coefficients, as the tables spell them, in [`AccelerometerErrors::values`] order.
pub const COEFFICIENT_NAMES: [&str; 12] = [
    "acc_b_x", "acc_b_y", "acc_b_z", "acc_k_x", "acc_k_y", "acc_k_z", "acc_v_xy", "acc_v_yx",
    "acc_v_xz", "acc_v_zx", "acc_v_yz", "acc_v_zy",
];

/// The accelerometer truth of an experiment: the coefficients and the white noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelerometerTruth {
    /// The twelve coefficients.
    pub errors: AccelerometerErrors,
    /// Velocity random walk per axis, m/s/sqrt(s) (zero: no noise).
    pub vrw_m_s_sqrt_s: [f64; 3],
}

impl AccelerometerTruth {
    /// The per-sample standard deviation of the white specific-force noise at sample interval
    /// `dt`, m/s^2 per axis: `N / sqrt(dt)` (the velocity increment over `dt` has variance
    /// `sigma^2 dt^2 = N^2 dt`).
    pub fn sigma_m_s2(&self, dt: f64) -> [f64; 3] {
        self.vrw_m_s_sqrt_s.map(|n| n / dt.sqrt())
    }
}

/// The true specific force of a resting body in `orientation`, body axes, m/s^2.
pub fn specific_force_body(orientation: &Orientation, site: &Site) -> Vector3<f64> {
    orientation.c_n_b() * site.specific_force_nav()
}

/// A stream of accelerometer errors `d_f` for one orientation and one record (only the error
/// part: the known `f_k` is added by consumers that need the full output, as for the gyros).
#[derive(Debug, Clone)]
pub struct AccelerometerRecord {
    systematic: Vector3<f64>,
    sigma_m_s2: [f64; 3],
    rng: Xoshiro256pp,
}

impl AccelerometerRecord {
    /// The record of the triad `truth` resting in `orientation`, sampled every `dt` s, with its
    /// noise drawn from the stream of `key` (an accelerometer phase).
    pub fn new(
        truth: &AccelerometerTruth,
        orientation: &Orientation,
        site: &Site,
        dt: f64,
        key: StreamKey,
    ) -> Self {
        Self {
            systematic: truth
                .errors
                .systematic_error(&specific_force_body(orientation, site)),
            sigma_m_s2: truth.sigma_m_s2(dt),
            rng: key.rng(),
        }
    }

    /// `b_a + N_a f_k`, m/s^2, body axes.
    pub fn systematic(&self) -> Vector3<f64> {
        self.systematic
    }

    /// The per-sample noise standard deviations, m/s^2.
    pub fn sigma_m_s2(&self) -> [f64; 3] {
        self.sigma_m_s2
    }

    /// Whether the record has noise (else every sample is [`Self::systematic`] and no draws are
    /// made).
    pub fn is_noisy(&self) -> bool {
        self.sigma_m_s2 != [0.0; 3]
    }

    /// The noise's generator where the draws so far have left it (for the lane kernels).
    pub(crate) fn generator(&self) -> &Xoshiro256pp {
        &self.rng
    }

    /// Sets the generator to where lane draws have left it.
    pub(crate) fn set_generator(&mut self, g: Xoshiro256pp) {
        self.rng = g;
    }

    /// The standard normals of the next sample, x, y, z.
    #[inline(always)]
    pub fn next_normals(&mut self) -> Vector3<f64> {
        Vector3::new(
            StandardNormal.sample(&mut self.rng),
            StandardNormal.sample(&mut self.rng),
            StandardNormal.sample(&mut self.rng),
        )
    }

    /// The next sample's error `d_f`, m/s^2, body axes (no draws without noise).
    #[inline(always)]
    pub fn next_error(&mut self) -> Vector3<f64> {
        if !self.is_noisy() {
            return self.systematic;
        }
        let z = self.next_normals();
        self.systematic + Vector3::from(self.sigma_m_s2).component_mul(&z)
    }
}

/// The orientations cannot identify every accelerometer coefficient.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the orientations cannot identify the accelerometer coefficients {}: their up vectors (body axes) do not excite them; add orientations that tilt the missing axes against gravity (the 12 standard orientations identify all twelve)",
    missing.join(", ")
)]
pub struct Unidentifiable {
    /// The coefficients in the null space of the design, as the tables name them.
    pub missing: Vec<String>,
}

/// Relative singular-value threshold of the rank check.
const RANK_TOLERANCE: f64 = 1e-9;

/// The unknowns of axis `axis`'s system, in design-column order (its row of `N_a`, its bias).
fn unknowns(axis: usize) -> [&'static str; 4] {
    const ROWS: [[&str; 4]; 3] = [
        ["acc_k_x", "acc_v_xy", "acc_v_xz", "acc_b_x"],
        ["acc_v_yx", "acc_k_y", "acc_v_yz", "acc_b_y"],
        ["acc_v_zx", "acc_v_zy", "acc_k_z", "acc_b_z"],
    ];
    ROWS[axis]
}

/// The design shared by the three axes: rows `(u_x, u_y, u_z, 1)`, `u(k)` the unit up vector in
/// body axes of orientation `k`.
fn design(orientations: &[Orientation]) -> DMatrix<f64> {
    DMatrix::from_fn(orientations.len(), 4, |k, j| {
        if j < 3 {
            orientations[k].c_b_n[(1, j)]
        } else {
            1.0
        }
    })
}

/// Check that the orientations identify all twelve coefficients (the design has rank 4).
pub fn check_identifiable(orientations: &[Orientation]) -> Result<(), Unidentifiable> {
    let d = design(orientations);
    let mut missing = Vec::new();
    if d.nrows() < 4 {
        missing.extend((0..3).flat_map(|a| unknowns(a).map(str::to_string)));
        return Err(Unidentifiable { missing });
    }
    let svd = d.svd(false, true);
    let smax = svd.singular_values.max();
    let v_t = svd.v_t.as_ref().expect("SVD computed with V");
    for (i, &s) in svd.singular_values.iter().enumerate() {
        if s.is_nan() || s <= RANK_TOLERANCE * smax {
            for axis in 0..3 {
                for (j, name) in unknowns(axis).iter().enumerate() {
                    if v_t[(i, j)].abs() > 0.1 && !missing.iter().any(|m| m == name) {
                        missing.push(name.to_string());
                    }
                }
            }
        }
    }
    if missing.is_empty() {
        Ok(())
    } else {
        Err(Unidentifiable { missing })
    }
}

/// The twelve coefficients from the total accelerometer errors `d_f(k)` (body axes, m/s^2) of
/// the orientations, by least squares (Householder QR) on `d_f(k)/g = N_a u(k) + b_a/g`.
pub fn calibrate(
    site: &Site,
    orientations: &[Orientation],
    errors: &[Vector3<f64>],
) -> Result<AccelerometerErrors, Unidentifiable> {
    check_identifiable(orientations)?;
    assert_eq!(
        errors.len(),
        orientations.len(),
        "one error per orientation"
    );
    let d = design(orientations);
    let g = site.gravity_m_s2;
    let mut n = Matrix3::zeros();
    let mut bias = Vector3::zeros();
    for axis in 0..3 {
        let y = DVector::from_iterator(errors.len(), errors.iter().map(|e| e[axis] / g));
        let x = crate::model::polyfit::least_squares_qr(&d, &y).expect("rank 4 was checked");
        for j in 0..3 {
            n[(axis, j)] = x[j];
        }
        bias[axis] = x[3] * g;
    }
    Ok(AccelerometerErrors::from_matrix(&n, &bias))
}

impl AccelerometerTruth {
    /// A navigation-grade triad (issue 16: 10-50 micro-g, 10-50 ppm, 10 arcsec): biases 50, -30,
    /// 20 micro-g, scale factors 30, -20, 50 ppm, misalignments xy 10, yx -8, zx 6, xz -10, yz
    /// 12, zy -5 arcsec (those of `sweeps/accelerometers.toml`), with velocity random walk
    /// `vrw_m_s_sqrt_s` (m/s/sqrt(s)) on every axis. `fogcal verify` checks its noiseless
    /// recovery when the configuration has no `[truth.accelerometer]`.
    pub fn navigation_grade(vrw_m_s_sqrt_s: f64) -> Self {
        use crate::model::units::arcsec_to_rad;
        let ug = STANDARD_GRAVITY_M_S2 * 1e-6;
        AccelerometerTruth {
            errors: AccelerometerErrors {
                scale_factor: [30e-6, -20e-6, 50e-6],
                bias_m_s2: [50.0 * ug, -30.0 * ug, 20.0 * ug],
                misalignment_rad: Misalignment {
                    xy: arcsec_to_rad(10.0),
                    yx: arcsec_to_rad(-8.0),
                    zx: arcsec_to_rad(6.0),
                    xz: arcsec_to_rad(-10.0),
                    yz: arcsec_to_rad(12.0),
                    zy: arcsec_to_rad(-5.0),
                },
            },
            vrw_m_s_sqrt_s: [vrw_m_s_sqrt_s; 3],
        }
    }
}

/// The navigation-grade truth, for tests.
#[cfg(test)]
pub(crate) fn test_truth(vrw_m_s_sqrt_s: f64) -> AccelerometerTruth {
    AccelerometerTruth::navigation_grade(vrw_m_s_sqrt_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::streams::Phase;
    use crate::model::turntable::{NavAxis, standard_orientations};

    #[test]
    fn matrix_round_trip_and_signs() {
        let e = test_truth(0.0).errors;
        assert_eq!(
            AccelerometerErrors::from_matrix(&e.n_matrix(), &e.bias()),
            e
        );
        let n = e.n_matrix();
        assert_eq!(n[(0, 2)], -e.misalignment_rad.xz);
        assert_eq!(n[(2, 1)], -e.misalignment_rad.zy);
    }

    #[test]
    fn the_standard_set_identifies_all_twelve_exactly() {
        let site = crate::model::site::test_site(58.0);
        let set = standard_orientations();
        let truth = test_truth(0.0).errors;
        let errors: Vec<_> = set
            .iter()
            .map(|o| truth.systematic_error(&specific_force_body(o, &site)))
            .collect();
        let est = calibrate(&site, &set, &errors).unwrap();
        for (i, (x, y)) in est.values().iter().zip(truth.values()).enumerate() {
            assert!(
                (x - y).abs() <= 1e-10 * y.abs(),
                "{}: {x:e} vs {y:e}",
                COEFFICIENT_NAMES[i]
            );
        }
    }

    #[test]
    fn a_set_without_tilt_of_z_cannot_identify_its_coefficients() {
        // Only the first group (x, y in the meridian plane): z is never along gravity.
        let set = standard_orientations()[..4].to_vec();
        let err = check_identifiable(&set).unwrap_err();
        for name in ["acc_k_z", "acc_v_xz"] {
            assert!(err.missing.iter().any(|m| m == name), "{err}");
        }
        assert!(err.to_string().contains("add orientations"));
        // A level table turned about Up only: no scale factor but z's is separable from the bias.
        let level: Vec<_> = [0.0, 90.0, 180.0, 270.0]
            .map(|a: f64| Orientation::from_rotations(&[(NavAxis::Up, a.to_radians())]))
            .to_vec();
        assert!(check_identifiable(&level).is_err());
        assert!(check_identifiable(&set[..2]).is_err());
    }

    #[test]
    fn records_have_the_configured_noise_and_their_own_stream() {
        let site = crate::model::site::test_site(58.0);
        let o = standard_orientations()[3];
        let truth = test_truth(0.05 / 60.0);
        let key = StreamKey {
            master_seed: 3,
            seed: 1,
            orientation: 4,
            phase: Phase::AccelerometerAutonomous,
            sigma_index: None,
        };
        let dt = 0.01;
        let mut rec = AccelerometerRecord::new(&truth, &o, &site, dt, key);
        let sigma = truth.sigma_m_s2(dt)[0];
        assert!((sigma - 0.05 / 60.0 / 0.1).abs() < 1e-18);
        let n = 100_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let e = (rec.next_error() - rec.systematic()).y / sigma;
            sum += e;
            sq += e * e;
        }
        let mean = sum / n as f64;
        assert!(mean.abs() < 5.0 / (n as f64).sqrt(), "{mean}");
        assert!((sq / n as f64 - 1.0).abs() < 0.05);
        // Not the gyro stream of the same orientation.
        let gyro = StreamKey {
            phase: Phase::Autonomous,
            ..key
        };
        assert_ne!(key.digest(), gyro.digest());
    }
}
