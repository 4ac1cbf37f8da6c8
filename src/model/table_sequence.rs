//! Table sequences (issue 17): one continuous run in which the table turns the IMU through
//! fixed-axis rotations separated by dwells, as in systematic (Kalman-filter) calibration,
//! instead of the paper's twelve separate static runs ([`crate::model::turntable`]).
//!
//! # Conventions
//! Navigation axes north, up, east ([`crate::model::site`]); `C_b^n(t)` turns body axes into
//! navigation axes; every rotation is active and right-handed (as in the turntable module). The
//! table stands on the Earth, so the attitude changes only by the table's turns:
//! * a turn about a **body** axis `a` (unit, body axes) by the angle `theta(t)` gives
//!   `C(t) = C_0 R(a, theta(t))`;
//! * a turn about a **table** axis `a^n` (fixed in navigation axes, as the outer axis of a
//!   table) gives `C(t) = R(a^n, theta(t)) C_0 = C_0 R(C_0^T a^n, theta(t))`.
//!
//! Either way the turn is a rotation about an axis fixed in body axes, `a_b`, so turns about the
//! same axis commute and an attitude update with the exact angle increment is exact.
//! The body's rate relative to navigation axes is `omega_nb^b = theta'(t) a_b`; the gyros see
//! `omega_ib^b = omega_nb^b + C_n^b(t) u` (Earth rate `u` of the site) and the accelerometers
//! `f^b = C_n^b(t) (0, g, 0)` (no lever arm: the sensors sit on the table's axes).
//!
//! # Turn profiles
//! A turn of angle `A` at the rate `w` lasts `T = |A| / w`:
//! * [`TurnProfile::Constant`]: `theta(t) = A t / T`, the rate jumps to `w` and back;
//! * [`TurnProfile::Smooth`]: `theta(t) = A (t/T - sin(2 pi t/T) / (2 pi))`, the rate
//!   `(2 A / T) sin^2(pi t/T)` starts and ends at zero with zero acceleration, peaks at `2 w`;
//!   the mean rate is `w` as for the constant profile, so both last the same time.
//!
//! # The 19-position sequence
//! [`TableSequence::nineteen_position`] is the scheme of Xie Bo (*Multiposition calibration
//! method of laser gyro SINS*, 2011) as PSINS's systematic-calibration demo runs it: 18 turns of
//! 90 deg about body axes, `+y` three times, `-y` three times, `+z`, `+x` three times, `-x` three
//! times, `+z` twice, `-z` three times, with a dwell before, between and after the turns. From
//! [`TableSequence::NINETEEN_POSITION_START`] (body `x` up) the up vector visits all six signed
//! body axes, so every accelerometer and gyro axis is turned against gravity and the Earth rate.

use nalgebra::{Matrix3, Unit, Vector3};

use crate::model::names::Named;
use crate::model::site::Site;
use crate::model::turntable::Orientation;

/// The frame in which a turn's axis is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisFrame {
    /// Body axes: the axis turns with the IMU between turns (an inner table axis).
    Body,
    /// Table axes, fixed in navigation axes (north, up, east): the table's outer axis.
    Table,
}

/// How the rate of a turn rises and falls (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TurnProfile {
    /// Constant rate from start to end.
    Constant,
    /// Rate `2 w sin^2(pi t / T)`: zero rate and acceleration at both ends, mean rate `w`.
    Smooth,
}

/// One step of a table sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SequenceStep {
    /// A rotation by `angle_rad` (signed: right-handed about `axis`) at the mean rate
    /// `rate_rad_s` (> 0).
    Turn {
        /// The axis, in `frame` axes; any nonzero length (it is normalised).
        axis: Vector3<f64>,
        /// The frame of `axis`.
        frame: AxisFrame,
        /// The angle, rad.
        angle_rad: f64,
        /// The mean rate, rad/s.
        rate_rad_s: f64,
        /// The rate profile.
        profile: TurnProfile,
    },
    /// The table holds still for `duration_s` seconds.
    Dwell {
        /// Duration, s (>= 0).
        duration_s: f64,
    },
}

/// A continuous table sequence: a start orientation and its steps.
#[derive(Debug, Clone, PartialEq)]
pub struct TableSequence {
    /// The orientation at `t = 0`.
    pub start: Orientation,
    /// The steps, in order.
    pub steps: Vec<SequenceStep>,
}

/// A sequence that cannot run, naming the step (counted from 1) and its field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SequenceError {
    /// A step's field is out of range.
    #[error("table sequence step {step}: `{field}` = {value}: {reason}")]
    Step {
        /// The step, counted from 1.
        step: usize,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// The start orientation is not a rotation.
    #[error("table sequence: the start orientation is not a rotation matrix (orthonormal, det +1)")]
    Start,
    /// The sequence has no steps.
    #[error("table sequence: no steps")]
    Empty,
}

impl Named for AxisFrame {
    const WHAT: &'static str = "turn axis frame";
    const NAMES: &'static [(&'static str, Self)] = &[("body", Self::Body), ("table", Self::Table)];
}

impl Named for TurnProfile {
    const WHAT: &'static str = "turn profile";
    const NAMES: &'static [(&'static str, Self)] =
        &[("smooth", Self::Smooth), ("constant", Self::Constant)];
}

impl TableSequence {
    /// The sequence's duration, s: its dwells plus `|angle| / rate` per turn (both profiles
    /// last that long).
    pub fn duration_s(&self) -> f64 {
        self.steps
            .iter()
            .map(|s| match *s {
                SequenceStep::Dwell { duration_s } => duration_s,
                SequenceStep::Turn {
                    angle_rad,
                    rate_rad_s,
                    ..
                } => angle_rad.abs() / rate_rad_s,
            })
            .sum()
    }

    /// The start of [`Self::nineteen_position`]: body `x` up, `y` north, `z` west.
    pub const NINETEEN_POSITION_START: [[f64; 3]; 3] =
        [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]];

    /// The body axes of the 18 turns of the 19-position sequence, each by +90 deg.
    pub const NINETEEN_POSITION_AXES: [[f64; 3]; 18] = [
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [0.0, 0.0, -1.0],
        [0.0, 0.0, -1.0],
    ];

    /// The 19-position sequence (module doc) from `start`: a dwell of `dwell_s`, then each of
    /// the 18 turns of 90 deg at `rate_rad_s` followed by a dwell of `dwell_s`.
    pub fn nineteen_position(
        start: Orientation,
        rate_rad_s: f64,
        dwell_s: f64,
        profile: TurnProfile,
    ) -> Self {
        let mut steps = vec![SequenceStep::Dwell {
            duration_s: dwell_s,
        }];
        for axis in Self::NINETEEN_POSITION_AXES {
            steps.push(SequenceStep::Turn {
                axis: Vector3::from(axis),
                frame: AxisFrame::Body,
                angle_rad: std::f64::consts::FRAC_PI_2,
                rate_rad_s,
                profile,
            });
            steps.push(SequenceStep::Dwell {
                duration_s: dwell_s,
            });
        }
        Self { start, steps }
    }

    /// The start orientation of [`Self::nineteen_position`] as an [`Orientation`].
    pub fn nineteen_position_start() -> Orientation {
        let [x, y, z] = Self::NINETEEN_POSITION_START;
        Orientation {
            c_b_n: Matrix3::from_columns(&[Vector3::from(x), Vector3::from(y), Vector3::from(z)]),
        }
    }
}

/// One piece of a sequence's motion: a dwell (no axis) or a turn about a body axis.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    /// Start time, s.
    t0: f64,
    /// Duration, s.
    duration: f64,
    /// Attitude at the start.
    c_start: Matrix3<f64>,
    /// Attitude at the end (exactly `c_start R(axis, angle)` for a turn).
    c_end: Matrix3<f64>,
    /// The turn, if any.
    turn: Option<Turn>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Turn {
    axis_body: Unit<Vector3<f64>>,
    angle: f64,
    profile: TurnProfile,
}

impl Turn {
    /// The angle turned `tau` s into a turn of duration `t`.
    fn angle_at(&self, tau: f64, t: f64) -> f64 {
        let x = (tau / t).clamp(0.0, 1.0);
        match self.profile {
            TurnProfile::Constant => self.angle * x,
            TurnProfile::Smooth => {
                let two_pi = std::f64::consts::TAU;
                self.angle * (x - (two_pi * x).sin() / two_pi)
            }
        }
    }

    /// The rate `theta'(tau)`, rad/s.
    fn rate_at(&self, tau: f64, t: f64) -> f64 {
        if !(0.0..=t).contains(&tau) {
            return 0.0;
        }
        match self.profile {
            TurnProfile::Constant => self.angle / t,
            TurnProfile::Smooth => {
                let s = (std::f64::consts::PI * tau / t).sin();
                2.0 * self.angle / t * s * s
            }
        }
    }
}

/// The true motion of a validated [`TableSequence`]: attitude, rates and specific force at any
/// time, and the sensors' exact increments over a sample interval.
#[derive(Debug, Clone, PartialEq)]
pub struct TableMotion {
    segments: Vec<Segment>,
    positions: Vec<Position>,
}

/// A static position of a sequence: a dwell, its time span and its orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Position {
    /// Start of the dwell, s.
    pub t0: f64,
    /// End of the dwell, s.
    pub t1: f64,
    /// The orientation held.
    pub orientation: Orientation,
}

fn is_rotation(c: &Matrix3<f64>) -> bool {
    (c * c.transpose() - Matrix3::identity()).abs().max() < 1e-9
        && (c.determinant() - 1.0).abs() < 1e-9
}

fn check(
    step: usize,
    field: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), SequenceError> {
    if ok {
        Ok(())
    } else {
        Err(SequenceError::Step {
            step,
            field,
            value,
            reason,
        })
    }
}

impl TableMotion {
    /// The motion of `seq`, or why it cannot run.
    pub fn new(seq: &TableSequence) -> Result<Self, SequenceError> {
        if seq.steps.is_empty() {
            return Err(SequenceError::Empty);
        }
        if !is_rotation(&seq.start.c_b_n) {
            return Err(SequenceError::Start);
        }
        let mut segments = Vec::with_capacity(seq.steps.len());
        let mut positions = Vec::new();
        let (mut t, mut c) = (0.0, seq.start.c_b_n);
        for (i, step) in seq.steps.iter().enumerate() {
            let n = i + 1;
            let segment = match *step {
                SequenceStep::Dwell { duration_s } => {
                    check(
                        n,
                        "duration_s",
                        duration_s,
                        duration_s.is_finite() && duration_s >= 0.0,
                        "must be a finite number of seconds >= 0",
                    )?;
                    positions.push(Position {
                        t0: t,
                        t1: t + duration_s,
                        orientation: Orientation { c_b_n: c },
                    });
                    Segment {
                        t0: t,
                        duration: duration_s,
                        c_start: c,
                        c_end: c,
                        turn: None,
                    }
                }
                SequenceStep::Turn {
                    axis,
                    frame,
                    angle_rad,
                    rate_rad_s,
                    profile,
                } => {
                    let norm = axis.norm();
                    check(
                        n,
                        "axis",
                        norm,
                        norm.is_finite() && norm > 0.0,
                        "the axis must be a finite, nonzero vector",
                    )?;
                    check(
                        n,
                        "angle_rad",
                        angle_rad,
                        angle_rad.is_finite() && angle_rad != 0.0,
                        "must be finite and nonzero",
                    )?;
                    check(
                        n,
                        "rate_rad_s",
                        rate_rad_s,
                        rate_rad_s.is_finite() && rate_rad_s > 0.0,
                        "must be finite and > 0",
                    )?;
                    let axis_body = match frame {
                        AxisFrame::Body => Unit::new_normalize(axis),
                        AxisFrame::Table => Unit::new_normalize(c.transpose() * axis),
                    };
                    let duration = angle_rad.abs() / rate_rad_s;
                    let c_end = c * rotation_about(&axis_body, angle_rad);
                    Segment {
                        t0: t,
                        duration,
                        c_start: c,
                        c_end,
                        turn: Some(Turn {
                            axis_body,
                            angle: angle_rad,
                            profile,
                        }),
                    }
                }
            };
            t += segment.duration;
            c = segment.c_end;
            segments.push(segment);
        }
        Ok(Self {
            segments,
            positions,
        })
    }

    /// The total duration, s.
    pub fn duration_s(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.t0 + s.duration)
    }

    /// The static positions (the dwells), in order.
    pub fn positions(&self) -> &[Position] {
        &self.positions
    }

    /// The orientation after each turn, in order (the start not included).
    pub fn after_each_turn(&self) -> Vec<Orientation> {
        self.segments
            .iter()
            .filter(|s| s.turn.is_some())
            .map(|s| Orientation { c_b_n: s.c_end })
            .collect()
    }

    /// The segment that holds `t` (the last one for `t` past the end, the first before 0).
    fn segment(&self, t: f64) -> &Segment {
        let i = self.segments.partition_point(|s| s.t0 + s.duration <= t);
        &self.segments[i.min(self.segments.len() - 1)]
    }

    /// The true attitude `C_b^n(t)`.
    pub fn attitude(&self, t: f64) -> Matrix3<f64> {
        let s = self.segment(t);
        match &s.turn {
            None => s.c_start,
            Some(_) if t >= s.t0 + s.duration => s.c_end,
            Some(turn) => {
                s.c_start * rotation_about(&turn.axis_body, turn.angle_at(t - s.t0, s.duration))
            }
        }
    }

    /// The body's rate relative to navigation axes, `omega_nb^b(t)`, rad/s.
    pub fn table_rate_body(&self, t: f64) -> Vector3<f64> {
        let s = self.segment(t);
        match &s.turn {
            None => Vector3::zeros(),
            Some(turn) => turn.axis_body.into_inner() * turn.rate_at(t - s.t0, s.duration),
        }
    }

    /// The true angular rate that the gyros see, `omega_ib^b(t)`, rad/s.
    pub fn angular_rate_body(&self, t: f64, site: &Site) -> Vector3<f64> {
        self.table_rate_body(t) + self.attitude(t).transpose() * site.earth_rate_nav()
    }

    /// The true specific force that the accelerometers see, `f^b(t)`, m/s^2.
    pub fn specific_force_body(&self, t: f64, site: &Site) -> Vector3<f64> {
        self.attitude(t).transpose() * Vector3::new(0.0, site.gravity_m_s2, 0.0)
    }

    /// The integral of `omega_ib^b` over `[t0, t1]` (rad): the table's part exactly, by the
    /// angles; the Earth-rate part by Gauss-Legendre quadrature on each segment piece, whose
    /// error is far below round-off for sample intervals (the integrand is a trigonometric
    /// function of time with frequency at most the peak turn rate).
    pub fn angle_increment(&self, t0: f64, t1: f64, site: &Site) -> Vector3<f64> {
        let u = site.earth_rate_nav();
        let mut sum = Vector3::zeros();
        self.for_each_piece(t0, t1, |s, a, b| {
            if let Some(turn) = &s.turn {
                let d = turn.angle_at(b - s.t0, s.duration) - turn.angle_at(a - s.t0, s.duration);
                sum += turn.axis_body.into_inner() * d;
            }
            sum += gauss_legendre(a, b, |t| self.attitude(t).transpose() * u);
        });
        sum
    }

    /// The integral of `f^b` over `[t0, t1]` (m/s), by the same quadrature.
    pub fn velocity_increment(&self, t0: f64, t1: f64, site: &Site) -> Vector3<f64> {
        let g = Vector3::new(0.0, site.gravity_m_s2, 0.0);
        let mut sum = Vector3::zeros();
        self.for_each_piece(t0, t1, |_, a, b| {
            sum += gauss_legendre(a, b, |t| self.attitude(t).transpose() * g);
        });
        sum
    }

    /// Calls `f(segment, a, b)` for each piece `[a, b]` of `[t0, t1]` inside one segment, so
    /// that the quadrature never straddles a kink of the rate.
    fn for_each_piece(&self, t0: f64, t1: f64, mut f: impl FnMut(&Segment, f64, f64)) {
        let mut a = t0;
        while a < t1 {
            let s = self.segment(a);
            let end = s.t0 + s.duration;
            let b = if end > a { end.min(t1) } else { t1 };
            f(s, a, b);
            a = b;
        }
    }
}

/// The active rotation by `angle` about the unit `axis` (Rodrigues).
fn rotation_about(axis: &Unit<Vector3<f64>>, angle: f64) -> Matrix3<f64> {
    nalgebra::Rotation3::from_axis_angle(axis, angle).into_inner()
}

/// Five-point Gauss-Legendre quadrature of `f` over `[a, b]`.
fn gauss_legendre(a: f64, b: f64, f: impl Fn(f64) -> Vector3<f64>) -> Vector3<f64> {
    const X: [f64; 5] = [
        0.0,
        -0.538_469_310_105_683,
        0.538_469_310_105_683,
        -0.906_179_845_938_664,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
        0.236_926_885_056_189,
    ];
    let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
    X.iter().zip(W).fold(Vector3::zeros(), |acc, (&x, w)| {
        acc + f(m + h * x) * (w * h)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::units::deg_to_rad;

    fn site() -> Site {
        crate::model::site::test_site(34.0)
    }

    fn nineteen(profile: TurnProfile) -> TableMotion {
        let seq = TableSequence::nineteen_position(
            TableSequence::nineteen_position_start(),
            deg_to_rad(9.0),
            20.0,
            profile,
        );
        TableMotion::new(&seq).unwrap()
    }

    /// The 90-deg turn about a signed basis vector as an exact signed permutation.
    fn quarter_turn(axis: [f64; 3]) -> Matrix3<f64> {
        let a = Vector3::from(axis);
        let k = a.cross_matrix();
        // R = I + sin(90) K + (1 - cos(90)) K^2 with sin = 1, cos = 0 exactly.
        Matrix3::identity() + k + k * k
    }

    #[test]
    fn after_each_turn_the_attitude_is_the_closed_form() {
        for profile in [TurnProfile::Constant, TurnProfile::Smooth] {
            let m = nineteen(profile);
            let mut c = TableSequence::nineteen_position_start().c_b_n;
            let after = m.after_each_turn();
            assert_eq!(after.len(), 18);
            for (k, axis) in TableSequence::NINETEEN_POSITION_AXES.iter().enumerate() {
                c *= quarter_turn(*axis);
                assert!((after[k].c_b_n - c).abs().max() < 1e-15, "turn {}", k + 1);
                // And the attitude read at the following dwell's middle.
                let p = m.positions()[k + 1];
                assert!((m.attitude(0.5 * (p.t0 + p.t1)) - c).abs().max() < 1e-15);
            }
        }
    }

    #[test]
    fn the_up_vector_visits_all_six_signed_body_axes() {
        let m = nineteen(TurnProfile::Constant);
        let mut seen = std::collections::BTreeSet::new();
        for p in m.positions() {
            let up = p.orientation.c_n_b() * Vector3::new(0.0, 1.0, 0.0);
            let i = up.iamax();
            assert!((up[i].abs() - 1.0).abs() < 1e-15);
            seen.insert((i, up[i] > 0.0));
        }
        assert_eq!(m.positions().len(), 19);
        assert_eq!(seen.len(), 6, "{seen:?}");
    }

    #[test]
    fn durations_add_up() {
        let m = nineteen(TurnProfile::Smooth);
        // 19 dwells of 20 s and 18 turns of 90 deg at 9 deg/s (10 s each).
        assert!((m.duration_s() - (19.0 * 20.0 + 18.0 * 10.0)).abs() < 1e-9);
    }

    #[test]
    fn the_rate_is_the_derivative_of_the_attitude() {
        // omega_nb^b = vee(C^T dC/dt), by central differences inside turns and dwells.
        for profile in [TurnProfile::Constant, TurnProfile::Smooth] {
            let m = nineteen(profile);
            for t in [5.0, 23.0, 26.5, 29.9, 52.0, 57.0, 400.0] {
                let h = 1e-5;
                let dc = (m.attitude(t + h) - m.attitude(t - h)) / (2.0 * h);
                let w = m.attitude(t).transpose() * dc;
                let vee = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                let rate = m.table_rate_body(t);
                assert!(
                    (vee - rate).norm() < 1e-8,
                    "{profile:?} t={t}: {vee} vs {rate}"
                );
            }
        }
    }

    #[test]
    fn smooth_turns_start_and_end_at_rest_and_peak_at_twice_the_mean_rate() {
        let m = nineteen(TurnProfile::Smooth);
        let (t0, t1) = (20.0, 30.0);
        assert!(m.table_rate_body(t0 + 1e-9).norm() < 1e-9);
        assert!(m.table_rate_body(t1 - 1e-9).norm() < 1e-9);
        let peak = m.table_rate_body(0.5 * (t0 + t1)).norm();
        assert!((peak - 2.0 * deg_to_rad(9.0)).abs() < 1e-15);
    }

    #[test]
    fn the_angle_increment_matches_the_closed_form_of_a_constant_rate_turn() {
        // Over a constant-rate turn about body a, int R(a, w t)^T v dt with v = C_0^T u is
        // v sin(th)/w + (v x a)(1 - cos th)/w + a (a.v)(t - sin(th)/w), th = w t.
        let st = site();
        let m = nineteen(TurnProfile::Constant);
        let w = deg_to_rad(9.0);
        let c0 = m.positions()[0].orientation.c_b_n;
        let a = Vector3::new(0.0, 1.0, 0.0);
        let v = c0.transpose() * st.earth_rate_nav();
        for (t0, t1) in [(20.0, 20.01), (20.0, 25.0), (21.3, 21.31), (20.0, 30.0)] {
            let (th0, th1) = (w * (t0 - 20.0), w * (t1 - 20.0));
            let integral = |th: f64| {
                v * (th.sin() / w)
                    + v.cross(&a) * ((1.0 - th.cos()) / w)
                    + a * a.dot(&v) * (th / w - th.sin() / w)
            };
            let earth = integral(th1) - integral(th0);
            let expected = a * (th1 - th0) + earth;
            let got = m.angle_increment(t0, t1, &st);
            assert!(
                (got - expected).norm() < 1e-15 + 1e-13 * expected.norm(),
                "[{t0}, {t1}]: {got} vs {expected}"
            );
        }
    }

    #[test]
    fn increments_across_segment_boundaries_add_up() {
        let st = site();
        let m = nineteen(TurnProfile::Smooth);
        let whole = m.angle_increment(19.5, 30.5, &st);
        let parts = m.angle_increment(19.5, 20.0, &st)
            + m.angle_increment(20.0, 30.0, &st)
            + m.angle_increment(30.0, 30.5, &st);
        assert!((whole - parts).norm() < 1e-15);
        // During a dwell the velocity increment is gravity in body axes times the interval.
        let dv = m.velocity_increment(1.0, 1.01, &st);
        let f = m.specific_force_body(1.0, &st) * 0.01;
        assert!((dv - f).norm() < 1e-15);
    }

    #[test]
    fn a_table_axis_turn_equals_the_body_axis_turn_it_names() {
        let start = TableSequence::nineteen_position_start();
        let turn = |axis, frame| TableSequence {
            start,
            steps: vec![SequenceStep::Turn {
                axis,
                frame,
                angle_rad: 1.0,
                rate_rad_s: 0.1,
                profile: TurnProfile::Smooth,
            }],
        };
        let up = Vector3::new(0.0, 1.0, 0.0);
        let table = TableMotion::new(&turn(up, AxisFrame::Table)).unwrap();
        let body = TableMotion::new(&turn(start.c_n_b() * up, AxisFrame::Body)).unwrap();
        for t in [0.0, 3.0, 7.5, 10.0] {
            assert!((table.attitude(t) - body.attitude(t)).abs().max() < 1e-15);
            // About the table's up axis: C(t) = R_up(theta) C_0.
            let closed = rotation_about(
                &Unit::new_normalize(up),
                table.segment(t).turn.unwrap().angle_at(t, 10.0),
            ) * start.c_b_n;
            assert!((table.attitude(t) - closed).abs().max() < 1e-15);
        }
    }

    #[test]
    fn bad_steps_are_named() {
        let start = TableSequence::nineteen_position_start();
        let with = |step| {
            TableMotion::new(&TableSequence {
                start,
                steps: vec![SequenceStep::Dwell { duration_s: 1.0 }, step],
            })
            .unwrap_err()
        };
        let turn = |axis: [f64; 3], angle_rad, rate_rad_s| SequenceStep::Turn {
            axis: axis.into(),
            frame: AxisFrame::Body,
            angle_rad,
            rate_rad_s,
            profile: TurnProfile::Constant,
        };
        let e = with(turn([0.0; 3], 1.0, 1.0));
        assert!(
            matches!(
                e,
                SequenceError::Step {
                    step: 2,
                    field: "axis",
                    ..
                }
            ),
            "{e}"
        );
        let e = with(turn([1.0, 0.0, 0.0], 1.0, 0.0));
        assert!(
            matches!(
                e,
                SequenceError::Step {
                    step: 2,
                    field: "rate_rad_s",
                    ..
                }
            ),
            "{e}"
        );
        let e = with(turn([1.0, 0.0, 0.0], f64::NAN, 1.0));
        assert!(
            matches!(
                e,
                SequenceError::Step {
                    step: 2,
                    field: "angle_rad",
                    ..
                }
            ),
            "{e}"
        );
        let e = with(SequenceStep::Dwell { duration_s: -1.0 });
        assert_eq!(
            e.to_string(),
            "table sequence step 2: `duration_s` = -1: must be a finite number of seconds >= 0"
        );
        let bad_start = Orientation {
            c_b_n: Matrix3::identity() * 2.0,
        };
        assert_eq!(
            TableMotion::new(&TableSequence {
                start: bad_start,
                steps: vec![]
            }),
            Err(SequenceError::Empty)
        );
        assert_eq!(
            TableMotion::new(&TableSequence {
                start: bad_start,
                steps: vec![SequenceStep::Dwell { duration_s: 1.0 }]
            })
            .unwrap_err(),
            SequenceError::Start
        );
    }
}
