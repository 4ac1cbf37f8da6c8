//! `[table] scheme = "sequence"`: the table sequence and the Kalman filter of systematic
//! calibration (issue 17), validated into a [`SequenceSpec`].
//!
//! The file speaks degrees and deg/s; the sequence is built in radians once here. A named
//! sequence (`sequence = "nineteen-position"`) takes its turn rate, profile and dwell from
//! `table.turn_rate_deg_s`, `table.turn_profile` and `table.dwell_s`; explicit steps
//! (`[[table.sequence]]`) carry their own. A step's key in messages is
//! `table.sequence[i].field` (from 0, as the file's array).

use super::error::{ConfigError, err, finite, positive};
use super::raw::{NINETEEN_POSITION, RawKalman, RawSequence, RawSequenceStep, RawTable};
use super::validate::{orientation, samples, samples_or};
use crate::model::accelerometer::STANDARD_GRAVITY_M_S2;
use crate::model::spec::{FilterPriors, FilterSpec, Scheme, SequenceSpec};
use crate::model::table_sequence::{
    AxisFrame, SequenceStep, TableMotion, TableSequence, TurnProfile,
};
use crate::model::turntable::Orientation;
use crate::model::units::{arcsec_to_rad, deg_per_h_to_rad_per_s, deg_to_rad};
use nalgebra::Vector3;

/// The sequence of a grid point: `None` for the static scheme (a sequence the file gives is
/// then checked but not used, so that an axis over `table.scheme` can switch it on).
pub(crate) fn sequence(
    table: &RawTable,
    kalman: Option<&RawKalman>,
    rate_hz: f64,
) -> Result<Option<SequenceSpec>, ConfigError> {
    let seq = match &table.sequence {
        Some(raw) => Some(table_sequence(table, raw)?),
        None if table.scheme() == Scheme::Sequence => {
            return Err(err(
                "table.sequence",
                "absent",
                "scheme = \"sequence\" needs a sequence: `sequence = \"nineteen-position\"` or [[table.sequence]] steps",
            ));
        }
        None => None,
    };
    let Some(sequence) = seq else {
        return Ok(None);
    };
    let filter = filter(kalman.cloned().unwrap_or_default(), rate_hz)?;
    samples_or(
        "table.sequence",
        sequence.duration_s(),
        rate_hz,
        ": adjust a dwell",
    )?;
    if table.scheme() == Scheme::Static {
        return Ok(None);
    }
    Ok(Some(SequenceSpec { sequence, filter }))
}

fn filter(k: RawKalman, rate_hz: f64) -> Result<FilterSpec, ConfigError> {
    let key = "kalman.measurement_interval_s";
    let t = positive(key, k.measurement_interval_s)?;
    if samples(key, t, rate_hz)? == 0 {
        return Err(err(
            key,
            t,
            format!("must be at least one sample at imu.rate_hz = {rate_hz}"),
        ));
    }
    Ok(FilterSpec {
        measurement_interval_s: t,
        priors: priors(&k)?,
    })
}

/// The filter's priors: each key given replaces [`FilterPriors::default`]'s value, converted
/// from the file's unit once.
fn priors(k: &RawKalman) -> Result<FilterPriors, ConfigError> {
    let d = FilterPriors::default();
    let std = |key: &str, x: Option<f64>, to_internal: fn(f64) -> f64, default: f64| match x {
        Some(v) => positive(&format!("kalman.{key}"), v).map(to_internal),
        None => Ok(default),
    };
    Ok(FilterPriors {
        attitude_rad: std(
            "prior_attitude_arcsec",
            k.prior_attitude_arcsec,
            arcsec_to_rad,
            d.attitude_rad,
        )?,
        velocity_m_s: std(
            "prior_velocity_m_s",
            k.prior_velocity_m_s,
            |v| v,
            d.velocity_m_s,
        )?,
        gyro_bias_rad_s: std(
            "prior_gyro_bias_deg_h",
            k.prior_gyro_bias_deg_h,
            deg_per_h_to_rad_per_s,
            d.gyro_bias_rad_s,
        )?,
        gyro_n: std(
            "prior_gyro_matrix_ppm",
            k.prior_gyro_matrix_ppm,
            |ppm| ppm * 1e-6,
            d.gyro_n,
        )?,
        accelerometer_bias_m_s2: std(
            "prior_accelerometer_bias_ug",
            k.prior_accelerometer_bias_ug,
            |ug| ug * 1e-6 * STANDARD_GRAVITY_M_S2,
            d.accelerometer_bias_m_s2,
        )?,
        accelerometer_n: std(
            "prior_accelerometer_matrix_ppm",
            k.prior_accelerometer_matrix_ppm,
            |ppm| ppm * 1e-6,
            d.accelerometer_n,
        )?,
        zupt_m_s: std("zupt_std_m_s", k.zupt_std_m_s, |v| v, d.zupt_m_s)?,
    })
}

fn table_sequence(table: &RawTable, raw: &RawSequence) -> Result<TableSequence, ConfigError> {
    let start = |default: Orientation| match &table.start {
        Some(o) => orientation("table.start", o),
        None => Ok(default),
    };
    let seq = match raw {
        RawSequence::Named(name) if name == NINETEEN_POSITION => {
            let rate = positive(
                "table.turn_rate_deg_s",
                table.turn_rate_deg_s.ok_or_else(|| {
                    err(
                        "table.turn_rate_deg_s",
                        "absent",
                        "the named sequence needs its turn rate (PSINS's demo: 9 deg/s)",
                    )
                })?,
            )?;
            let dwell = table.dwell_s.ok_or_else(|| {
                err(
                    "table.dwell_s",
                    "absent",
                    "the named sequence needs its dwell time (PSINS's demo: 20 s)",
                )
            })?;
            if finite("table.dwell_s", dwell)? < 0.0 {
                return Err(err("table.dwell_s", dwell, "must not be negative"));
            }
            TableSequence::nineteen_position(
                start(TableSequence::nineteen_position_start())?,
                deg_to_rad(rate),
                dwell,
                table.turn_profile.unwrap_or(TurnProfile::Smooth),
            )
        }
        RawSequence::Named(name) => {
            return Err(err(
                "table.sequence",
                format!("{name:?}"),
                format!(
                    "names no sequence: give \"{NINETEEN_POSITION}\" or [[table.sequence]] steps"
                ),
            ));
        }
        RawSequence::Steps(steps) => {
            for key in ["turn_rate_deg_s", "turn_profile", "dwell_s"] {
                let given = match key {
                    "turn_rate_deg_s" => table.turn_rate_deg_s.is_some(),
                    "turn_profile" => table.turn_profile.is_some(),
                    _ => table.dwell_s.is_some(),
                };
                if given {
                    return Err(err(
                        &format!("table.{key}"),
                        "given",
                        "sets the named sequence only; [[table.sequence]] steps carry their own",
                    ));
                }
            }
            let steps = steps
                .iter()
                .enumerate()
                .map(|(i, s)| step(i, s))
                .collect::<Result<Vec<_>, _>>()?;
            TableSequence {
                start: start(Orientation {
                    c_b_n: nalgebra::Matrix3::identity(),
                })?,
                steps,
            }
        }
    };
    // The model's own checks (ranges, the start's orthonormality) name the step from 1.
    TableMotion::new(&seq).map_err(|e| err("table.sequence", "the sequence", e.to_string()))?;
    Ok(seq)
}

/// A signed body or table axis by name: `"+x"`, `"-z"`, `"x"`.
fn named_axis(name: &str) -> Option<Vector3<f64>> {
    let (sign, axis) = match name.as_bytes() {
        [b'+', a] | [a] => (1.0, *a),
        [b'-', a] => (-1.0, *a),
        _ => return None,
    };
    let i = match axis {
        b'x' => 0,
        b'y' => 1,
        b'z' => 2,
        _ => return None,
    };
    let mut v = Vector3::zeros();
    v[i] = sign;
    Some(v)
}

fn step(i: usize, s: &RawSequenceStep) -> Result<SequenceStep, ConfigError> {
    let key = |field: &str| format!("table.sequence[{i}].{field}");
    if let Some(d) = s.dwell_s {
        let turn_keys = [
            ("turn", s.turn.is_some()),
            ("axis", s.axis.is_some()),
            ("frame", s.frame.is_some()),
            ("angle_deg", s.angle_deg.is_some()),
            ("rate_deg_s", s.rate_deg_s.is_some()),
            ("profile", s.profile.is_some()),
        ];
        if let Some((k, _)) = turn_keys.iter().find(|(_, given)| *given) {
            return Err(err(
                &key(k),
                "given",
                "a step is a dwell (dwell_s alone) or a turn (turn or axis, angle_deg, rate_deg_s); split it in two",
            ));
        }
        if finite(&key("dwell_s"), d)? < 0.0 {
            return Err(err(&key("dwell_s"), d, "must not be negative"));
        }
        return Ok(SequenceStep::Dwell { duration_s: d });
    }
    let axis = match (&s.turn, s.axis) {
        (Some(_), Some(_)) => {
            return Err(err(
                &key("axis"),
                "given",
                "give `turn` or `axis`, not both",
            ));
        }
        (Some(name), None) => named_axis(name).ok_or_else(|| {
            err(
                &key("turn"),
                format!("{name:?}"),
                "must be a signed axis: \"+x\", \"-x\", \"+y\", \"-y\", \"+z\" or \"-z\"",
            )
        })?,
        (None, Some(a)) => {
            let v = Vector3::from(a);
            if !v.iter().all(|x| x.is_finite()) || v.norm() == 0.0 {
                return Err(err(
                    &key("axis"),
                    format!("{a:?}"),
                    "must be a finite nonzero vector",
                ));
            }
            v
        }
        (None, None) => {
            return Err(err(
                &key("dwell_s"),
                "absent",
                "a step needs `dwell_s` (a dwell) or `turn`/`axis` with angle_deg and rate_deg_s (a turn)",
            ));
        }
    };
    let angle = s
        .angle_deg
        .ok_or_else(|| err(&key("angle_deg"), "absent", "a turn needs its angle"))?;
    let angle = finite(&key("angle_deg"), angle)?;
    if angle == 0.0 {
        return Err(err(&key("angle_deg"), angle, "must not be zero"));
    }
    let rate = s
        .rate_deg_s
        .ok_or_else(|| err(&key("rate_deg_s"), "absent", "a turn needs its rate"))?;
    Ok(SequenceStep::Turn {
        axis,
        frame: s.frame.unwrap_or(AxisFrame::Body),
        angle_rad: deg_to_rad(angle),
        rate_rad_s: deg_to_rad(positive(&key("rate_deg_s"), rate)?),
        profile: s.profile.unwrap_or(TurnProfile::Smooth),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_axes_are_signed_unit_vectors() {
        assert_eq!(named_axis("+y"), Some(Vector3::new(0.0, 1.0, 0.0)));
        assert_eq!(named_axis("-z"), Some(Vector3::new(0.0, 0.0, -1.0)));
        assert_eq!(named_axis("x"), Some(Vector3::new(1.0, 0.0, 0.0)));
        for bad in ["", "+", "y+", "+w", "--x", "+xy"] {
            assert_eq!(named_axis(bad), None, "{bad:?}");
        }
    }
}
