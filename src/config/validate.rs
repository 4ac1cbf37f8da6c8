//! Validation of the sweep file's sections, each into its internal form: the pieces of a
//! [`crate::model::spec::ExperimentSpec`]. Every error names the key, the value and the reason;
//! the sections are checked in the order of the file (name, site, truth, table, imu and run,
//! identification), so that the first error reported is the first in the file.

use super::error::{ConfigError, err, finite, positive};
use super::raw::{
    PerAxis, RawAccelerometer, RawIdentification, RawImu, RawMisalignment, RawOrientation,
    RawOrientations, RawRun, RawSite, RawTable, RawTruth, STANDARD_SET,
};
use crate::model::accelerometer::{
    self, AccelerometerErrors, AccelerometerTruth, STANDARD_GRAVITY_M_S2,
};
use crate::model::alignment::Alignment;
use crate::model::calibration::{self, Solver};
use crate::model::coefficients::{GyroErrors, Misalignment};
use crate::model::names::Named;
use crate::model::site::Site;
use crate::model::spec::{Feedback, Method};
use crate::model::turntable::{self, Orientation};
use crate::model::units::{arcsec_to_rad, deg_per_h_to_rad_per_s, deg_to_rad};

/// Largest accepted gyro sample rate, Hz.
pub const MAX_RATE_HZ: f64 = 1e5;
/// Largest accepted polynomial degree.
pub const MAX_DEGREE: usize = 40;
/// Largest accepted number of feedback iterations.
pub const MAX_ITERATIONS: u32 = 50;
/// Largest accepted number of samples in one interval (1e9 steps is hours of one core).
pub const MAX_SAMPLES: f64 = 1e9;

/// The sweep's name, which names the folder `results/<name>/`: nothing that could leave it.
pub(crate) fn name(name: &str) -> Result<(), ConfigError> {
    let valid = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        && name.starts_with(|c: char| c.is_ascii_alphanumeric());
    if valid {
        Ok(())
    } else {
        Err(err(
            "name",
            format!("{name:?}"),
            "must be 1 to 64 characters of A-Z, a-z, 0-9, '_', '-', '.', starting with a letter or digit (it names the folder results/<name>/)",
        ))
    }
}

/// `[site]`; `yaw_reset` decides whether the poles are allowed.
pub(crate) fn site(s: &RawSite, yaw_reset: bool) -> Result<Site, ConfigError> {
    let lat = finite("site.latitude_deg", s.latitude_deg)?;
    if !(-90.0..=90.0).contains(&lat) {
        return Err(err(
            "site.latitude_deg",
            lat,
            "must be within [-90, 90] deg",
        ));
    }
    let site = Site {
        latitude_rad: deg_to_rad(lat),
        earth_rate_rad_s: deg_per_h_to_rad_per_s(positive(
            "site.earth_rate_deg_per_h",
            s.earth_rate_deg_per_h,
        )?),
        gravity_m_s2: positive("site.gravity_m_s2", s.gravity_m_s2)?,
        earth_radius_m: positive("site.earth_radius_m", s.earth_radius_m)?,
    };
    if lat.abs() > 90.0 - 1e-6 && !yaw_reset {
        return Err(err(
            "site.latitude_deg",
            lat,
            "the full model (run.yaw_reset = false) divides by cos(latitude); use a latitude inside (-90, 90)",
        ));
    }
    Ok(site)
}

/// `[truth]`: the gyro error coefficients of eq. (1).
pub(crate) fn truth(t: &RawTruth) -> Result<GyroErrors, ConfigError> {
    for (i, &k) in t.scale_factor.iter().enumerate() {
        if finite("truth.scale_factor", k)?.abs() >= 0.5 {
            return Err(err(
                &format!("truth.scale_factor[{i}]"),
                k,
                "scale-factor errors must be below 0.5 in magnitude",
            ));
        }
    }
    for &b in &t.bias_deg_per_h {
        finite("truth.bias_deg_per_h", b)?;
    }
    let misalignment_rad =
        misalignment("truth.misalignment_deg", &t.misalignment_deg, |key, v| {
            if finite(key, v)?.abs() > 5.0 {
                return Err(err(
                    key,
                    v,
                    "misalignment angles must be small (at most 5 deg)",
                ));
            }
            Ok(deg_to_rad(v))
        })?;
    Ok(GyroErrors {
        scale_factor: t.scale_factor,
        bias_rad_s: t.bias_deg_per_h.map(deg_per_h_to_rad_per_s),
        misalignment_rad,
    })
}

/// The six angles of `m` (the keys `<key>.xy` ...), each checked and converted by `angle(key,
/// value)` in the order of the file's table (xy, yx, zx, xz, yz, zy), so that the first bad
/// angle is the one reported: the gyros' and the accelerometers' alike.
fn misalignment(
    key: &str,
    m: &RawMisalignment,
    angle: impl Fn(&str, f64) -> Result<f64, ConfigError>,
) -> Result<Misalignment, ConfigError> {
    let one = |name: &str, v: f64| angle(&format!("{key}.{name}"), v);
    Ok(Misalignment {
        xy: one("xy", m.xy)?,
        yx: one("yx", m.yx)?,
        zx: one("zx", m.zx)?,
        xz: one("xz", m.xz)?,
        yz: one("yz", m.yz)?,
        zy: one("zy", m.zy)?,
    })
}

/// Largest accepted accelerometer bias, micro-g (beyond it the error is no calibration error).
pub const MAX_ACCELEROMETER_BIAS_UG: f64 = 1e5;
/// Largest accepted accelerometer scale-factor error, ppm.
pub const MAX_ACCELEROMETER_SCALE_PPM: f64 = 1e5;
/// Largest accepted accelerometer misalignment, arcsec (1 deg).
pub const MAX_ACCELEROMETER_MISALIGNMENT_ARCSEC: f64 = 3600.0;

/// `[truth.accelerometer]` (issue 16), converted once to SI: micro-g to m/s^2 with
/// `g0 = 9.80665 m/s^2`, ppm to 1e-6, arcsec to rad, velocity random walk to m/s/sqrt(s)
/// (`m/s/sqrt(h) / 60`; `micro-g/sqrt(Hz) * 1e-6 g0`). Absent: `None` (ideal accelerometers).
/// The orientations must identify all twelve coefficients.
pub(crate) fn accelerometer(
    t: &RawTruth,
    orientations: &[Orientation],
) -> Result<Option<AccelerometerTruth>, ConfigError> {
    let Some(a) = &t.accelerometer else {
        return Ok(None);
    };
    let errors = accelerometer_errors(a)?;
    let vrw_m_s_sqrt_s = velocity_random_walk(a)?;
    accelerometer::check_identifiable(orientations)
        .map_err(|e| err("table.orientations", "the configured set", e.to_string()))?;
    Ok(Some(AccelerometerTruth {
        errors,
        vrw_m_s_sqrt_s,
    }))
}

/// `x` at `key`, finite and at most `max` (in `unit`) in magnitude.
fn bounded(key: &str, x: f64, max: f64, unit: &str) -> Result<f64, ConfigError> {
    if finite(key, x)?.abs() > max {
        return Err(err(
            key,
            x,
            format!("must be at most {max} {unit} in magnitude"),
        ));
    }
    Ok(x)
}

/// The twelve coefficients of `[truth.accelerometer]`, in the file's order (the biases and
/// scale factors axis by axis, then the angles), in SI.
fn accelerometer_errors(a: &RawAccelerometer) -> Result<AccelerometerErrors, ConfigError> {
    const KEY: &str = "truth.accelerometer";
    let mut bias_m_s2 = [0.0; 3];
    let mut scale_factor = [0.0; 3];
    for i in 0..3 {
        let b = bounded(
            &format!("{KEY}.bias_ug[{i}]"),
            a.bias_ug[i],
            MAX_ACCELEROMETER_BIAS_UG,
            "micro-g",
        )?;
        bias_m_s2[i] = b * 1e-6 * STANDARD_GRAVITY_M_S2;
        let k = bounded(
            &format!("{KEY}.scale_factor_ppm[{i}]"),
            a.scale_factor_ppm[i],
            MAX_ACCELEROMETER_SCALE_PPM,
            "ppm",
        )?;
        scale_factor[i] = k * 1e-6;
    }
    let misalignment_rad = misalignment(
        &format!("{KEY}.misalignment_arcsec"),
        &a.misalignment_arcsec,
        |key, v| {
            bounded(key, v, MAX_ACCELEROMETER_MISALIGNMENT_ARCSEC, "arcsec").map(arcsec_to_rad)
        },
    )?;
    Ok(AccelerometerErrors {
        scale_factor,
        bias_m_s2,
        misalignment_rad,
    })
}

/// The velocity random walk of `[truth.accelerometer]`, m/s/sqrt(s) per axis: from at most one
/// of its two keys (none: no noise), each value finite and not negative.
fn velocity_random_walk(a: &RawAccelerometer) -> Result<[f64; 3], ConfigError> {
    const M_S_SQRT_H: &str = "truth.accelerometer.vrw_m_s_sqrt_h";
    const UG_SQRT_HZ: &str = "truth.accelerometer.vrw_ug_sqrt_hz";
    match (&a.vrw_m_s_sqrt_h, &a.vrw_ug_sqrt_hz) {
        (Some(_), Some(_)) => Err(err(
            UG_SQRT_HZ,
            "given",
            format!("give only one of {M_S_SQRT_H} and {UG_SQRT_HZ}"),
        )),
        (Some(v), None) => per_axis_noise(M_S_SQRT_H, v, 1.0 / 60.0),
        (None, Some(v)) => per_axis_noise(UG_SQRT_HZ, v, 1e-6 * STANDARD_GRAVITY_M_S2),
        (None, None) => Ok([0.0; 3]),
    }
}

/// A noise level per axis at `key` (one value for all, or `key[i]` per axis), each finite and
/// not negative, times `to_si`.
fn per_axis_noise(key: &str, v: &PerAxis, to_si: f64) -> Result<[f64; 3], ConfigError> {
    let values = v.values();
    for (i, &x) in values.iter().enumerate() {
        let k = match v {
            PerAxis::All(_) => key.to_string(),
            PerAxis::Each(_) => format!("{key}[{i}]"),
        };
        if finite(&k, x)? < 0.0 {
            return Err(err(&k, x, "must not be negative"));
        }
    }
    Ok(values.map(|x| x * to_si))
}

/// `[table]`: the standard set, a named set of `[table.sets]`, or an explicit list of distinct
/// orientations. Every named set is checked, used or not.
pub(crate) fn orientations(table: &RawTable) -> Result<Vec<Orientation>, ConfigError> {
    let mut sets = Vec::with_capacity(table.sets.len());
    for (name, list) in &table.sets {
        let key = format!("table.sets.{name}");
        if name == STANDARD_SET {
            return Err(err(
                &key,
                "given",
                "\"standard\" names the paper's set; give this set another name",
            ));
        }
        sets.push((name, orientation_list(&key, list)?));
    }
    match &table.orientations {
        RawOrientations::List(list) => orientation_list("table.orientations", list),
        RawOrientations::Named(name) if name == STANDARD_SET => {
            Ok(turntable::standard_orientations())
        }
        RawOrientations::Named(name) => match sets.into_iter().find(|(n, _)| *n == name) {
            Some((_, set)) => Ok(set),
            None => {
                let mut known: Vec<&str> = vec![STANDARD_SET];
                known.extend(table.sets.keys().map(String::as_str));
                let hint = known
                    .iter()
                    .map(|k| (strsim::levenshtein(name, k), *k))
                    .min()
                    .filter(|(d, _)| *d <= 2.max(name.len() / 4))
                    .map(|(_, k)| format!("; did you mean {k:?}?"))
                    .unwrap_or_default();
                Err(err(
                    "table.orientations",
                    format!("{name:?}"),
                    format!(
                        "names no orientation set: give one of {} (sets are defined under [table.sets]){hint}",
                        known
                            .iter()
                            .map(|k| format!("{k:?}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ))
            }
        },
    }
}

/// An explicit list of distinct orientations under `key`.
/// One orientation of `key` (its rotations applied in order).
pub(crate) fn orientation(key: &str, o: &RawOrientation) -> Result<Orientation, ConfigError> {
    let mut seq = Vec::new();
    for (j, r) in o.rotations.iter().enumerate() {
        let key = format!("{key}.rotations[{j}].angle_deg");
        seq.push((r.axis, deg_to_rad(finite(&key, r.angle_deg)?)));
    }
    Ok(Orientation::from_rotations(&seq))
}

fn orientation_list(key: &str, list: &[RawOrientation]) -> Result<Vec<Orientation>, ConfigError> {
    let mut out = Vec::with_capacity(list.len());
    for (i, o) in list.iter().enumerate() {
        out.push(orientation(&format!("{key}[{i}]"), o)?);
    }
    for i in 0..out.len() {
        for j in 0..i {
            if (out[i].c_b_n - out[j].c_b_n).abs().max() < 1e-9 {
                return Err(err(
                    &format!("{key}[{i}]"),
                    format!("the same as {key}[{j}]"),
                    "orientations must be distinct",
                ));
            }
        }
    }
    Ok(out)
}

/// The sample rate and the intervals of `[imu]` and `[run]`, in samples.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Timing {
    pub rate_hz: f64,
    pub alignment: Alignment,
    pub alignment_samples: usize,
    pub autonomous_s: f64,
    pub autonomous_samples: usize,
}

/// `imu.rate_hz`: positive, at most [`MAX_RATE_HZ`].
pub(crate) fn rate(imu: &RawImu) -> Result<f64, ConfigError> {
    let rate_hz = positive("imu.rate_hz", imu.rate_hz)?;
    if rate_hz > MAX_RATE_HZ {
        return Err(err(
            "imu.rate_hz",
            rate_hz,
            format!("must be at most {MAX_RATE_HZ} Hz"),
        ));
    }
    Ok(rate_hz)
}

/// `[run]` of a table sequence: the computer starts from the table's attitude (the table's
/// orientation is known, as the paper assumes), so `alignment = "sensors"` is refused; the
/// autonomous interval is the static scheme's and not used.
pub(crate) fn sequence_timing(imu: &RawImu, r: &RawRun) -> Result<Timing, ConfigError> {
    let rate_hz = rate(imu)?;
    if r.alignment != Alignment::Reference {
        return Err(err(
            "run.alignment",
            format!("{:?}", r.alignment.spelling()),
            "a table sequence starts from the table's attitude: use \"reference\"",
        ));
    }
    Ok(Timing {
        rate_hz,
        alignment: Alignment::Reference,
        alignment_samples: 0,
        autonomous_s: r.autonomous_s,
        autonomous_samples: 0,
    })
}

/// `[identification]` of a table sequence: the methods, the iterations; the solver and the
/// polynomial fit belong to the static scheme (the traditional method on the dwell averages
/// evaluates the least-squares and vector solvers, and feeds back the vector estimate).
pub(crate) fn sequence_identification(
    id: &RawIdentification,
) -> Result<Identification, ConfigError> {
    methods(&id.methods)?;
    iterations(id.iterations)?;
    solver_is_not_the_filter(id.solver)?;
    Ok(Identification {
        solver: id.solver,
        polynomial_degree: id.polynomial_degree,
        iterations: id.iterations,
        feedback: Feedback::Vector,
    })
}

fn iterations(n: u32) -> Result<(), ConfigError> {
    if n > MAX_ITERATIONS {
        return Err(err(
            "identification.iterations",
            n,
            format!("must be at most {MAX_ITERATIONS}"),
        ));
    }
    Ok(())
}

fn solver_is_not_the_filter(s: Solver) -> Result<(), ConfigError> {
    if s == Solver::Filter {
        return Err(err(
            "identification.solver",
            "\"filter\"",
            "the filter is method \"kalman\"'s own; the solver setting chooses among \"closed-form\", \"least-squares\" and \"vector\" for the other methods",
        ));
    }
    Ok(())
}

/// `[imu]` and `[run]`: each interval a whole number of samples at the rate.
pub(crate) fn timing(imu: &RawImu, r: &RawRun) -> Result<Timing, ConfigError> {
    let rate_hz = rate(imu)?;
    let autonomous_s = positive("run.autonomous_s", r.autonomous_s)?;
    let autonomous_samples = samples("run.autonomous_s", autonomous_s, rate_hz)?;
    let alignment_s = finite("run.alignment_s", r.alignment_s)?;
    if alignment_s < 0.0 {
        return Err(err("run.alignment_s", alignment_s, "must not be negative"));
    }
    let alignment_samples = samples("run.alignment_s", alignment_s, rate_hz)?;
    if r.alignment == Alignment::Sensors && alignment_samples == 0 {
        return Err(err(
            "run.alignment_s",
            alignment_s,
            "alignment = \"sensors\" needs a positive alignment time",
        ));
    }
    Ok(Timing {
        rate_hz,
        alignment: r.alignment,
        alignment_samples,
        autonomous_s,
        autonomous_samples,
    })
}

/// The samples of an interval of `seconds` at `rate_hz`: a whole number, not too many.
pub(crate) fn samples(key: &str, seconds: f64, rate_hz: f64) -> Result<usize, ConfigError> {
    samples_or(key, seconds, rate_hz, "")
}

/// [`samples`], with `advice` (what to change) after the reason where the count is not whole.
pub(crate) fn samples_or(
    key: &str,
    seconds: f64,
    rate_hz: f64,
    advice: &str,
) -> Result<usize, ConfigError> {
    let n = seconds * rate_hz;
    if n > MAX_SAMPLES {
        return Err(err(
            key,
            seconds,
            format!("{n:.3e} samples at {rate_hz} Hz is more than {MAX_SAMPLES:e}"),
        ));
    }
    let rounded = n.round();
    if (n - rounded).abs() > 1e-6 * n.max(1.0) {
        return Err(err(
            key,
            seconds,
            format!(
                "must be a whole number of samples at imu.rate_hz = {rate_hz} (it is {n} samples){advice}"
            ),
        ));
    }
    Ok(rounded as usize)
}

/// The validated `[identification]` section.
#[derive(Debug, Clone)]
pub(crate) struct Identification {
    pub solver: Solver,
    pub polynomial_degree: usize,
    pub iterations: u32,
    pub feedback: Feedback,
}

/// `[identification]`, against the samples of the autonomous interval, the site and the
/// orientations (a solver must work there, and the feedback needs the vector solver).
pub(crate) fn identification(
    id: &RawIdentification,
    autonomous_samples: usize,
    site: &Site,
    orientations: &[Orientation],
) -> Result<Identification, ConfigError> {
    methods(&id.methods)?;
    let degree = id.polynomial_degree;
    if degree == 0 || degree > MAX_DEGREE {
        return Err(err(
            "identification.polynomial_degree",
            degree,
            format!("must be from 1 to {MAX_DEGREE}"),
        ));
    }
    if degree + 1 > autonomous_samples + 1 {
        return Err(err(
            "identification.polynomial_degree",
            degree,
            format!(
                "a degree-{degree} fit needs at least {} samples, the autonomous interval has {}",
                degree + 1,
                autonomous_samples + 1
            ),
        ));
    }
    iterations(id.iterations)?;
    solver_is_not_the_filter(id.solver)?;
    calibration::check_solver(id.solver, site, orientations)
        .map_err(|e| err("identification.solver", id.solver, e.to_string()))?;
    calibration::check_solver(Solver::Vector, site, orientations).map_err(|e| {
        err(
            "table.orientations",
            "the configured set",
            format!("the feedback needs the vector solver: {e}"),
        )
    })?;
    Ok(Identification {
        solver: id.solver,
        polynomial_degree: degree,
        iterations: id.iterations,
        feedback: id.feedback,
    })
}

/// `identification.methods`: at least one, none twice (absent: the scheme's).
fn methods(methods: &Option<Vec<Method>>) -> Result<(), ConfigError> {
    let Some(methods) = methods else {
        return Ok(());
    };
    if methods.is_empty() {
        return Err(err(
            "identification.methods",
            "[]",
            "name at least one of \"paper\", \"traditional\", \"kalman\"",
        ));
    }
    let mut sorted = methods.to_vec();
    sorted.sort();
    sorted.dedup();
    if sorted.len() != methods.len() {
        return Err(err(
            "identification.methods",
            format!("{methods:?}"),
            "lists a method twice",
        ));
    }
    Ok(())
}
