//! The hot path of [`super::step`], written once over [`Lanes`]: for one lane (`f64`) and for
//! 2, 4, 8 or 16 orientation runs stepped together in vector registers ([`crate::model::lanes`]).
//!
//! The step is a chain of dependent operations, so stepping independent navigators in the lanes
//! of one register divides its cost by nearly the number of lanes. Every formula here is the
//! small-angle branch of the step (series that are exact to double precision in their range);
//! [`step_series`] and [`rotation_vector_series`] return `None` when any lane leaves that range,
//! and the caller then takes the scalar path with its exact branches for each lane. Lane
//! arithmetic is IEEE, element by element, in the same order for `f64` and every width (the
//! conventions of [`crate::model::lanes`]), so the vector paths give the bits of the scalar one:
//! results do not depend on how orientations are batched.

use crate::model::lanes::{Lanes, MAX_LANES, each3};

/// A unit quaternion `(1 + s, v)` by its small parts (see [`super::DeltaQuat`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Quat<T> {
    pub s: T,
    pub v: [T; 3],
}

/// The navigator's state (see [`super::NavState`]), with `tilt = tilt_of_up(q)` kept beside
/// `q`: each step needs it for the attitude before and after, and the one after is the next
/// step's before (computing it once per step takes a twentieth of the step's multiplications
/// away).
#[derive(Debug, Clone, Copy)]
pub(crate) struct State<T> {
    pub q: Quat<T>,
    pub tilt: [T; 2],
    pub v_n: T,
    pub v_e: T,
    pub r_n: T,
    pub r_e: T,
}

/// The largest squared half-angle for the series of [`quat_from_rotation_vector`].
pub(crate) const TURN_SERIES_T2: f64 = 1e-6;
/// The largest `|s|` and `tan^2(alpha/2)` for the series of the yaw reset.
pub(crate) const RESET_SERIES_S: f64 = 1e-6;
pub(crate) const RESET_SERIES_T2: f64 = 1e-8;

#[inline(always)]
fn dot<T: Lanes>(a: &[T; 3], b: &[T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `cos(t) - 1` and `sin(t)/t` of the half-angle, by series; `None` outside their range.
#[inline(always)]
pub(crate) fn quat_from_rotation_vector<T: Lanes>(theta: [T; 3]) -> Option<Quat<T>> {
    let h = T::splat(0.5);
    let half = [theta[0] * h, theta[1] * h, theta[2] * h];
    let t2 = dot(&half, &half);
    if !t2.all_below(TURN_SERIES_T2) {
        return None;
    }
    let s = -(T::splat(0.5) * t2)
        * (T::splat(1.0) - t2 * T::splat(1.0 / 12.0) * (T::splat(1.0) - t2 * T::splat(1.0 / 30.0)));
    let k = T::splat(1.0) - t2 * T::splat(1.0 / 6.0) * (T::splat(1.0) - t2 * T::splat(1.0 / 20.0));
    Some(Quat {
        s,
        v: [half[0] * k, half[1] * k, half[2] * k],
    })
}

/// `a * b` on the small parts.
#[inline(always)]
pub(crate) fn quat_mul<T: Lanes>(a: &Quat<T>, b: &Quat<T>) -> Quat<T> {
    let (x, y) = (&a.v, &b.v);
    let cross = [
        x[1] * y[2] - x[2] * y[1],
        x[2] * y[0] - x[0] * y[2],
        x[0] * y[1] - x[1] * y[0],
    ];
    Quat {
        s: a.s + b.s + a.s * b.s - dot(x, y),
        v: each3!(|i| x[i] + y[i] + y[i] * a.s + x[i] * b.s + cross[i]),
    }
}

/// Horizontal (north, east) components of `(R(q) - I) e_up`.
#[inline(always)]
pub(crate) fn tilt_of_up<T: Lanes>(q: &Quat<T>) -> [T; 2] {
    let w = T::splat(1.0) + q.s;
    let [vn, vu, ve] = q.v;
    let (n, e) = (vu * vn - w * ve, w * vn + vu * ve);
    // 2 x as x + x: the same bits (both exact), on an adder instead of a multiplier.
    [n + n, e + e]
}

/// The yaw reset by its series (see [`super::DeltaQuat`]); `false` outside its range.
#[inline(always)]
pub(crate) fn reset_yaw_series<T: Lanes>(q: &mut Quat<T>) -> bool {
    if !q.s.all_abs_below(RESET_SERIES_S) {
        return false;
    }
    // 1/(1 + s) to first order: the relative error s^2 < 1e-12 of an angle that is itself one
    // step's azimuth growth (~1e-9 rad) is far below round-off of the state.
    let t = -q.v[1] * (T::splat(1.0) - q.s);
    let t2 = t * t;
    if !t2.all_below(RESET_SERIES_T2) {
        return false;
    }
    // cos(alpha/2) - 1 = 1/sqrt(1 + t^2) - 1, by its series (exact to double precision here).
    let sr = -(T::splat(0.5) * t2) * (T::splat(1.0) - T::splat(0.75) * t2);
    let ca = T::splat(1.0) + sr;
    apply_reset(q, t * ca, sr);
    true
}

/// `q <- q_up(alpha) q` for `sin(alpha/2) = sa`, `cos(alpha/2) - 1 = sr`.
#[inline(always)]
pub(crate) fn apply_reset<T: Lanes>(q: &mut Quat<T>, sa: T, sr: T) {
    let [vn, vu, ve] = q.v;
    q.s = sr + q.s + sr * q.s - sa * vu;
    q.v = [
        vn + sr * vn + sa * ve,
        T::splat(0.0),
        ve + sr * ve - sa * vn,
    ];
}

/// The largest `|v|^2` and `|s|` for the series of [`rotation_vector_series`].
pub(crate) const ROTATION_SERIES_N2: f64 = 1e-6;
pub(crate) const ROTATION_SERIES_S: f64 = 1e-4;

/// The rotation vector of `q` by its series (see [`super::DeltaQuat::rotation_vector`]); `None`
/// outside their range.
#[inline(always)]
pub(crate) fn rotation_vector_series<T: Lanes>(q: &Quat<T>) -> Option<[T; 3]> {
    let v = &q.v;
    let n2 = dot(v, v);
    if !n2.all_below(ROTATION_SERIES_N2) || !q.s.all_abs_below(ROTATION_SERIES_S) {
        return None;
    }
    // 2 atan2(|v|, w) / |v| = (2/w) atan(x)/x with x = |v|/w, and 1/w = 1/(1 + s), both by their
    // series (exact to double precision here: the first omitted terms are r2^3 and s^5).
    let one = T::splat(1.0);
    let s = q.s;
    let inv_w = one - s * (one - s * (one - s * (one - s)));
    let r2 = n2 * inv_w * inv_w;
    // 2 inv_w as inv_w + inv_w: the same bits (both exact), on an adder.
    let factor = (inv_w + inv_w) * (one - r2 * (T::splat(1.0 / 3.0) - r2 / T::splat(5.0)));
    Some([v[0] * factor, v[1] * factor, v[2] * factor])
}

/// The navigator's constants, splat to the lane type.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Constants<T> {
    pub u: [T; 3],
    pub h: T,
    pub half_h: T,
    pub half_g: T,
    pub inv_radius: T,
    pub tan_lat: T,
    pub two_u_up: T,
    pub yaw_reset: bool,
}

impl<T: Lanes> Constants<T> {
    /// Zeros, until [`Self::new`] can read the finished parameters.
    pub fn placeholder() -> Self {
        let z = T::splat(0.0);
        Self {
            u: [z; 3],
            h: z,
            half_h: z,
            half_g: z,
            inv_radius: z,
            tan_lat: z,
            two_u_up: z,
            yaw_reset: false,
        }
    }

    pub fn new(p: &super::NavParams) -> Self {
        Self {
            u: [T::splat(p.u.x), T::splat(p.u.y), T::splat(p.u.z)],
            h: T::splat(p.dt),
            half_h: T::splat(0.5 * p.dt),
            half_g: T::splat(0.5 * p.gravity),
            inv_radius: T::splat(1.0 / p.radius),
            tan_lat: T::splat(p.tan_lat),
            two_u_up: T::splat(2.0 * p.u.y),
            yaw_reset: p.yaw_reset,
        }
    }
}

/// One step by the small-angle formulas; `None` (state untouched) when a lane leaves their range.
#[inline(always)]
pub(crate) fn step_series<T: Lanes>(
    c: &Constants<T>,
    x: &mut State<T>,
    dn: [T; 3],
    da: Option<[T; 3]>,
) -> Option<()> {
    let k = c.inv_radius;
    let w_en = [x.v_e * k, x.v_e * c.tan_lat * k, -x.v_n * k];
    let nav = quat_from_rotation_vector(each3!(|i| -(c.u[i] + w_en[i]) * c.h))?;
    let body = quat_from_rotation_vector(each3!(|i| (c.u[i] + dn[i]) * c.h))?;
    let old = x.q;
    // The body turn does not depend on the state: multiplying it first takes it off the
    // step-to-step dependency chain (the nav turn waits for the velocity).
    let mut q = quat_mul(&nav, &quat_mul(&old, &body));
    if c.yaw_reset && !reset_yaw_series(&mut q) {
        return None;
    }
    finish_step(c, x, q, w_en[1], da);
    Some(())
}

/// The velocity and position update once the new attitude `q` is known; `da` is the residual
/// accelerometer error in navigation axes (compensated output minus the true specific force,
/// `C_true (f_c - f_k)`, m/s^2), `None` for ideal accelerometers (then the arithmetic is exactly
/// that of a computer without accelerometer errors).
#[inline(always)]
pub(crate) fn finish_step<T: Lanes>(
    c: &Constants<T>,
    x: &mut State<T>,
    q: Quat<T>,
    w_en_up: T,
    da: Option<[T; 3]>,
) {
    // Specific force (E - I) f^n = g (E - I) e_up, horizontal components, averaged over the step.
    let [fn0, fe0] = x.tilt;
    let [fn1, fe1] = tilt_of_up(&q);
    let mut f_n = c.half_g * (fn0 + fn1);
    let mut f_e = c.half_g * (fe0 + fe1);
    if let Some(d) = da {
        // C_c f_c + g^n = (E - I) f^n + E d^n: the error of the computed specific force, with
        // E averaged over the step like the gravity term.
        let [a_n, a_e] = rotation_minus_identity_horizontal(&x.q, &d);
        let [b_n, b_e] = rotation_minus_identity_horizontal(&q, &d);
        let half = T::splat(0.5);
        f_n = f_n + (d[0] + half * (a_n + b_n));
        f_e = f_e + (d[2] + half * (a_e + b_e));
    }
    x.q = q;
    x.tilt = [fn1, fe1];
    // (2u + w_en) x V with V = (v_n, 0, v_e): horizontally only its Up component acts.
    let w_up = c.two_u_up + w_en_up;
    let v_n = x.v_n + c.h * (f_n - w_up * x.v_e);
    let v_e = x.v_e + c.h * (f_e + w_up * x.v_n);
    x.r_n = x.r_n + c.half_h * (x.v_n + v_n);
    x.r_e = x.r_e + c.half_h * (x.v_e + v_e);
    x.v_n = v_n;
    x.v_e = v_e;
}

/// Horizontal (north, east) components of `(R(q) - I) d = 2 w (v x d) + 2 v x (v x d)`.
#[inline(always)]
pub(crate) fn rotation_minus_identity_horizontal<T: Lanes>(q: &Quat<T>, d: &[T; 3]) -> [T; 2] {
    let cross = |a: &[T; 3], b: &[T; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let w = T::splat(1.0) + q.s;
    let c1 = cross(&q.v, d);
    let c2 = cross(&q.v, &c1);
    let two = T::splat(2.0);
    [two * (w * c1[0] + c2[0]), two * (w * c1[2] + c2[2])]
}

/// `V::N` scalar states as one state in lanes, lane `l` from `state(l)`.
#[inline(always)]
pub(crate) fn pack<V: Lanes>(mut state: impl FnMut(usize) -> State<f64>) -> State<V> {
    let x: [State<f64>; MAX_LANES] = std::array::from_fn(|l| {
        if l < V::N {
            state(l)
        } else {
            State {
                q: Quat {
                    s: 0.0,
                    v: [0.0; 3],
                },
                tilt: [0.0; 2],
                v_n: 0.0,
                v_e: 0.0,
                r_n: 0.0,
                r_e: 0.0,
            }
        }
    });
    State {
        q: Quat {
            s: V::from_fn(|l| x[l].q.s),
            v: std::array::from_fn(|i| V::from_fn(|l| x[l].q.v[i])),
        },
        tilt: std::array::from_fn(|i| V::from_fn(|l| x[l].tilt[i])),
        v_n: V::from_fn(|l| x[l].v_n),
        v_e: V::from_fn(|l| x[l].v_e),
        r_n: V::from_fn(|l| x[l].r_n),
        r_e: V::from_fn(|l| x[l].r_e),
    }
}

/// Lane `l` of a state in lanes.
#[inline(always)]
pub(crate) fn unpack<V: Lanes>(x: &State<V>, l: usize) -> State<f64> {
    State {
        q: Quat {
            s: x.q.s.lane(l),
            v: std::array::from_fn(|i| x.q.v[i].lane(l)),
        },
        tilt: std::array::from_fn(|i| x.tilt[i].lane(l)),
        v_n: x.v_n.lane(l),
        v_e: x.v_e.lane(l),
        r_n: x.r_n.lane(l),
        r_e: x.r_e.lane(l),
    }
}
