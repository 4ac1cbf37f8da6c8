//! The backward (adjoint) pass of the paper method's chain ([`super`]'s module doc) in vector
//! lanes: `V::N` orientations of one experiment stepped together, one per lane, every pass at
//! once, from the last sample to the first.
//!
//! # The adjoint step
//! `Lambda_(i-1) = Phi_i^T Lambda_i + O^T G_(i-1)` and `d d^n / d dn(i) = (Gamma_i^T
//! Lambda_i)^T`, with `Lambda` (rows the state `(dphi, dv_n, dv_e, dr_n, dr_e)`, columns the
//! navigation axes of the identified drift), `Phi`, `Gamma` the step's Jacobians (the module
//! doc of [`super`]) and `G` the output weights ([`super::OutputWeights`]). `Phi` and `Gamma`
//! are sparse in blocks: with `a_pp = T R_nav`, `a_pv = -h T J_l(a) D_w`
//! (`D_w = d w_en / d(v_n, v_e)`), `b_p = h T R_pre J_r(b)`, `H0`, `H1` the tilt maps of
//! `E e_up` before and after the step (2 x 3), `c = g h / 2` and `V` the Coriolis and transport
//! terms,
//!
//! ```text
//! Phi = [ a_pp                 a_pv                      0 ]    Gamma = [ b_p         ]
//!       [ k_p                  k_v                       0 ]            [ k_d         ]
//!       [ k_p h/2              (I + k_v) h/2             I ]            [ k_d h/2     ]
//! k_p = c (H0 + H1 a_pp),      k_v = I + c H1 a_pv + h V,  k_d = c H1 b_p.
//! ```
//!
//! The positions do not enter the identification (the error model has no position columns,
//! so `G` is zero on them): their rows `L_r` of `Lambda` stay zero and are not carried. Every
//! product with `Lambda = (L_p; L_v)` then goes through `S = L_v` and `P = L_p + c H1^T S`:
//!
//! ```text
//! L_p' = a_pp^T P + c H0^T S,   L_v' = a_pv^T P + S + h V^T S,   Gamma^T Lambda = b_p^T P.
//! ```
//!
//! `R_pre = R_nav E_old R_body` (the attitude before the reset is the product of the three
//! turns), `R_body` is the same on every step, and `R_nav^T J_l(a) = J_r(a)` (to the same second
//! order in the per-step angle as `J_l` and `J_r` themselves). With the yaw reset's
//! `T = Pr E_new R_pre^T`, all of it follows from `Z = E_new^T Pr^T P`:
//! `a_pp^T P = W = E_old R_body Z`, `a_pv^T P = -h D_w^T J_r(a)^T W`, `b_p^T P = h J_r(b)^T Z`;
//! without the reset (`T = I`), from `W = R_nav^T P`: `a_pp^T P = W`, `a_pv^T P = -h D_w^T
//! J_l(a)^T P`, `b_p^T P = h J_r(b)^T Z` with `Z = R_body^T E_old^T W`. So `Phi`, `Gamma`
//! and `O` are never formed (the dense ones are the tests' reference), and with the reset
//! neither is `R_pre` nor `R_nav`. `O^T G` is `J^T G_eps` on the attitude rows (`J = J_l(eps)^-1`
//! of the attitude error `eps`) and the output weights themselves on the velocities.
//!
//! The weight of the noise is `M(i) = (I + N^) C_t^T (y + U) C_t (I + N^)^-1` with
//! `y = (b_p^T P)^T = h Z^T J_r(b)` and `U` the up drift from the gyros: `M(i) =
//! B_C (Z^T J_G) + B U G_n`, `J_G = h J_r(b) C_t (I + N^)^-1` and `B_C` the columns of
//! `B = (I + N^) C_t^T` on the drift axes, constant per pass.
//!
//! **Drift axes.** With the yaw reset `F` identifies the north and east drifts only: the Up
//! column of `Lambda` is zero on every step, and the kernel carries `C = 2` columns (north,
//! east); without it, `C = 3` (north, up, east).
//!
//! **Rounding.** The turns are applied as `X + (R - I) X`, never rounded to doubles near 1
//! ([`rotation_minus_identity`]): what the adjoint meets on every step must not carry the same
//! rounding error on every step.
//!
//! # The trajectory
//! The backward pass needs the noiseless trajectory of each pass from its end to its start. It
//! is not stored: the forward pass keeps the navigators of every [`SEGMENT`]-th step
//! (checkpoints), and each segment is stepped again from its checkpoint just before the
//! backward pass crosses it (the same bits: the navigator is deterministic). A second forward
//! run, for `O(N / SEGMENT + SEGMENT)` memory per lane and pass instead of `O(N)`, and a
//! segment that stays in the cache.
//!
//! # Lanes
//! Every operation is the same in every lane and at every width ([`crate::model::lanes`]). The
//! series that hold for small angles (the quaternion of the navigation-axes turn, the rotation
//! vector and `J_l^-1` of the attitude error) fall back where some lane leaves their range to
//! the computation lane by lane, which takes the series where its own lane is in range: a
//! lane's weights do not depend on its neighbours, nor on the width (tested).

use nalgebra::{Matrix3, Vector3};

use super::{AlignmentWeights, LinearChain};
use crate::model::alignment::{self, Alignment};
use crate::model::coefficients::GyroErrors;
use crate::model::lanes::{Kernel, Lanes, MAX_LANES, each3};
use crate::model::navigator::lanes::{Quat, quat_from_rotation_vector};
use crate::model::navigator::{Compensation, DeltaQuat, NavLanes, NavState, SingularCompensation};
use crate::model::prediction::covariance::{CovarianceBasis, LaneSums};
use crate::model::prediction::matrix::{self, M3, Mat};
use crate::model::site::{EAST, NORTH, UP};

/// Steps between two checkpoints of the trajectory.
const SEGMENT: usize = 256;

/// What the backward pass of one orientation and pass needs besides the chain.
#[derive(Debug, Clone)]
pub(super) struct PassSetup {
    /// Body noise -> residual drift in navigation axes, `C_t (I + N^)^-1`.
    pub gain: Matrix3<f64>,
    /// Navigation drift -> total body drift, `(I + N^) C_t^T`.
    pub back: Matrix3<f64>,
    /// The residual drift of the noiseless record, navigation axes.
    pub dn0: Vector3<f64>,
    /// The initial attitude error (rotation vector, navigation axes).
    pub eps0: Vector3<f64>,
    /// `R_body - I` for `R_body = R(q(b))`, `b = h (u + dn0)`: the body turn, the same on
    /// every step.
    d_body: Matrix3<f64>,
    /// `J_G = h J_r(b) C_t (I + N^)^-1`.
    j_g: Matrix3<f64>,
    /// `B U G_n`: the weight of the up drift from the gyros (yaw reset), else zero.
    up: Matrix3<f64>,
}

impl PassSetup {
    /// Orientation `k` (0-based) of a pass that compensates with `used`.
    pub(super) fn new(
        chain: &LinearChain,
        k: usize,
        used: &GyroErrors,
    ) -> Result<Self, SingularCompensation> {
        let o = &chain.orientations[k];
        let omega_k = o.earth_rate_body(&chain.site);
        let comp = Compensation::new(used, &omega_k)?;
        let c_t = o.c_b_n;
        let dn0 = c_t * comp.residual(&chain.truth.systematic_error(&omega_k));
        let eps0 = match chain.alignment {
            Alignment::Sensors => alignment::coarse_alignment_error(&chain.site, &dn0),
            Alignment::Reference => Vector3::zeros(),
        };
        let h = chain.nav.dt;
        let b = (chain.nav.u + dn0) * h;
        let kb = b.cross_matrix();
        let j_r = Matrix3::identity() - kb * 0.5 + kb * kb / 6.0;
        let q_body = DeltaQuat::from_rotation_vector(&b);
        let d_body = rotation_minus_identity::<f64>(&Quat {
            s: q_body.s,
            v: q_body.v.into(),
        });
        let gain = c_t * comp.inverse();
        let back = (Matrix3::identity() + used.n_matrix()) * c_t.transpose();
        let mut up_from_gyros = Matrix3::zeros();
        if chain.nav.yaw_reset {
            up_from_gyros[(UP, UP)] = 1.0 / chain.steps as f64;
        }
        Ok(Self {
            gain,
            back,
            dn0,
            eps0,
            d_body: matrix::lane(&d_body, 0),
            j_g: j_r * h * gain,
            up: back * up_from_gyros * gain,
        })
    }

    /// With sensor alignment, the weight of each alignment sample, from the attitude row Up
    /// of the adjoint once every sample is stepped (`d F / d phi_up` at `i = 0`).
    pub(super) fn alignment(
        &self,
        chain: &LinearChain,
        d_nav_d_alpha: &Vector3<f64>,
    ) -> AlignmentWeights {
        if chain.alignment != Alignment::Sensors {
            return None;
        }
        // alpha = atan2(d_e, U_n + d_n) of the mean residual drift over the alignment; the
        // initial attitude perturbation is a rotation about Up by alpha.
        let (dn, de) = (chain.site.u_north() + self.dn0[NORTH], self.dn0[EAST]);
        let r2 = dn * dn + de * de;
        let mut grad = Vector3::zeros();
        grad[NORTH] = -de / r2;
        grad[EAST] = dn / r2;
        let m =
            self.back * d_nav_d_alpha * grad.transpose() * self.gain / chain.alignment_steps as f64;
        Some((m, chain.alignment_steps))
    }
}

/// Where the backward pass hands the weights `M_p(i)` of every pass `p` of sample `i`, for
/// `i = N, N-1, ..., 1` in turn.
pub(super) trait Sink<V: Lanes> {
    /// The weights of one sample, one per pass.
    fn push(&mut self, m: &[M3<V>]);
}

impl<V: Lanes> Sink<V> for LaneSums<V> {
    #[inline(always)]
    fn push(&mut self, m: &[M3<V>]) {
        LaneSums::push(self, m);
    }
}

/// One orientation's weights of one pass, stored (one lane), from the last sample to the first.
pub(super) struct Collect(pub Vec<Matrix3<f64>>);

impl Sink<f64> for Collect {
    fn push(&mut self, m: &[M3<f64>]) {
        self.0.push(matrix::lane(&m[0], 0));
    }
}

/// What one lane (orientation) of [`SumsKernel`] gives.
pub(super) struct LaneOutput {
    /// The covariance sums of every pair of passes.
    pub pairs: Vec<CovarianceBasis>,
    /// Per pass, `sum_i M(i)`.
    pub totals: Vec<Matrix3<f64>>,
    /// Per pass, the alignment weights.
    pub alignment: Vec<AlignmentWeights>,
}

/// The backward pass of `V::N` orientations into their covariance sums.
pub(super) struct SumsKernel<'a> {
    pub chain: &'a LinearChain,
    /// `[pass][lane]`, `V::N` lanes.
    pub setups: &'a [Vec<PassSetup>],
    pub taus: &'a [(usize, f64)],
}

impl Kernel for SumsKernel<'_> {
    type Output = Vec<LaneOutput>;

    #[inline(always)]
    fn run<V: Lanes>(self) -> Vec<LaneOutput> {
        let mut sums = LaneSums::<V>::new(self.setups.len(), self.chain.nav.dt, self.taus);
        let ups = backward::<V, _>(self.chain, self.setups, &mut sums);
        let (pairs, totals) = sums.finish();
        let mut out = Vec::with_capacity(V::N);
        for (l, (pairs, totals)) in pairs.into_iter().zip(totals).enumerate() {
            let alignment = self
                .setups
                .iter()
                .zip(&ups)
                .map(|(s, up)| s[l].alignment(self.chain, &up[l]))
                .collect();
            out.push(LaneOutput {
                pairs,
                totals,
                alignment,
            });
        }
        out
    }
}

/// The backward pass of every pass (`setups[p]`, one set-up per lane) of `V::N` orientations:
/// hands each sample's weights to `sink`, and returns per pass and lane the adjoint's attitude
/// row Up at the start (what the alignment weights need).
#[inline(always)]
pub(super) fn backward<V: Lanes, S: Sink<V>>(
    chain: &LinearChain,
    setups: &[Vec<PassSetup>],
    sink: &mut S,
) -> Vec<Vec<Vector3<f64>>> {
    if chain.nav.yaw_reset {
        backward_in::<V, S, 2>(chain, setups, sink)
    } else {
        backward_in::<V, S, 3>(chain, setups, sink)
    }
}

/// [`backward`] with `C` drift axes (module doc).
#[inline(always)]
fn backward_in<V: Lanes, S: Sink<V>, const C: usize>(
    chain: &LinearChain,
    setups: &[Vec<PassSetup>],
    sink: &mut S,
) -> Vec<Vec<Vector3<f64>>> {
    let c = Constants::<V, C>::new(chain);
    let n = chain.steps;
    let mut passes = Vec::with_capacity(setups.len());
    for s in setups {
        passes.push(PassLanes::<V, C>::new(chain, &c, s));
    }
    // The forward pass, every pass's navigator stepped in turn: they are independent, and each
    // step is a chain of dependent operations, so that the passes overlap in the core.
    let mut navs = Vec::with_capacity(passes.len());
    for (pass, s) in passes.iter().zip(setups) {
        navs.push((
            NavLanes::<V>::new(&chain.nav, |l| NavState::at_rest(s[l].eps0)),
            pass.dn0,
        ));
    }
    for i in 0..n {
        for ((nav, dn0), pass) in navs.iter_mut().zip(passes.iter_mut()) {
            if i % SEGMENT == 0 {
                pass.checkpoints.push(*nav);
            }
            nav.step(&chain.nav, *dn0);
        }
    }
    let mut m = vec![matrix::zeros::<V, 3, 3>(); passes.len()];
    let segments = n.div_ceil(SEGMENT);
    for seg in (0..segments).rev() {
        let start = seg * SEGMENT;
        let len = SEGMENT.min(n - start);
        // The states of the segment from its checkpoint, the passes in turn as above.
        for ((nav, _), pass) in navs.iter_mut().zip(passes.iter()) {
            *nav = pass.checkpoints[seg];
        }
        for j in 0..=len {
            for ((nav, dn0), pass) in navs.iter_mut().zip(passes.iter_mut()) {
                if j > 0 {
                    nav.step(&chain.nav, *dn0);
                }
                pass.segment[j] = Snapshot::of(nav);
            }
        }
        if seg + 1 == segments {
            for pass in passes.iter_mut() {
                pass.start(chain, &c, len);
            }
        }
        for j in (1..=len).rev() {
            for (mp, pass) in m.iter_mut().zip(passes.iter_mut()) {
                *mp = pass.step(chain, &c, start + j, j);
            }
            sink.push(&m);
        }
    }
    passes
        .iter()
        .map(|p| {
            (0..V::N)
                .map(|l| {
                    let mut up = Vector3::zeros();
                    for (x, &axis) in c.axes.iter().enumerate() {
                        up[axis] = p.lambda.attitude[UP][x].lane(l);
                    }
                    up
                })
                .collect()
        })
        .collect()
}

/// The chain's constants in lanes, for `C` drift axes.
struct Constants<V, const C: usize> {
    /// The drift axes (module doc).
    axes: [usize; C],
    u: [V; 3],
    h: V,
    /// `1 / radius`, `tan(lat) / radius`.
    k: V,
    tk: V,
    /// `g h / 2`.
    half_g_h: V,
    two_u_up: V,
    yaw_reset: bool,
    /// The output weights' constant blocks on the drift axes ([`super::OutputWeights`]).
    direct: Mat<V, 3, C>,
    eps: Mat<V, 3, C>,
    velocity: Mat<V, 2, C>,
}

impl<V: Lanes, const C: usize> Constants<V, C> {
    #[inline(always)]
    fn new(chain: &LinearChain) -> Self {
        let p = &chain.nav;
        assert_eq!(
            p.yaw_reset,
            C == 2,
            "two drift axes with the yaw reset, three without"
        );
        let axes: [usize; C] = if C == 2 {
            std::array::from_fn(|x| [NORTH, EAST][x])
        } else {
            std::array::from_fn(|x| x)
        };
        let k = 1.0 / p.radius;
        let w = &chain.outputs;
        let on_axes = |m: &[[f64; 3]]| -> Vec<[V; C]> {
            m.iter()
                .map(|row| std::array::from_fn(|x| V::splat(row[axes[x]])))
                .collect()
        };
        let rows3 = |m: &Matrix3<f64>| -> Mat<V, 3, C> {
            let r = on_axes(&[0, 1, 2].map(|r| [0, 1, 2].map(|c| m[(r, c)])));
            [r[0], r[1], r[2]]
        };
        let v = on_axes(&[0, 1].map(|r| [0, 1, 2].map(|c| w.velocity[(r, c)])));
        Self {
            axes,
            u: [0, 1, 2].map(|i| V::splat(p.u[i])),
            h: V::splat(p.dt),
            k: V::splat(k),
            tk: V::splat(p.tan_lat * k),
            half_g_h: V::splat(0.5 * p.gravity * p.dt),
            two_u_up: V::splat(2.0 * p.u[UP]),
            yaw_reset: p.yaw_reset,
            direct: rows3(&w.direct),
            eps: rows3(&w.eps),
            velocity: [v[0], v[1]],
        }
    }
}

/// A state of the trajectory: what the backward step reads of it.
#[derive(Debug, Clone, Copy)]
struct Snapshot<V> {
    q: Quat<V>,
    v_n: V,
    v_e: V,
}

impl<V: Lanes> Snapshot<V> {
    #[inline(always)]
    fn of(nav: &NavLanes<V>) -> Self {
        let [v_n, v_e, _, _] = nav.velocities_and_positions();
        Self {
            q: nav.attitudes(),
            v_n,
            v_e,
        }
    }
}

/// The adjoint state `Lambda` by its blocks of rows (the positions' are zero, module doc), on
/// the `C` drift axes.
#[derive(Debug, Clone, Copy)]
struct Adjoint<V, const C: usize> {
    /// Rows `dphi` (north, up, east).
    attitude: Mat<V, 3, C>,
    /// Rows `(dv_n, dv_e)`.
    velocity: Mat<V, 2, C>,
}

impl<V: Lanes, const C: usize> Adjoint<V, C> {
    /// `Lambda += O^T G_i` for the attitude `q` of sample `i`.
    #[inline(always)]
    fn observe(&mut self, chain: &LinearChain, c: &Constants<V, C>, q: &Quat<V>, i: usize) {
        let wv = V::splat(chain.value_weights[i]);
        let wd = V::splat(chain.derivative_weights[i]);
        let g_eps = matrix::sub(&matrix::scale(&c.direct, wd), &matrix::scale(&c.eps, wv));
        let j_g = left_jacobian_inverse_transposed_times(q, &g_eps);
        self.attitude = matrix::add(&self.attitude, &j_g);
        self.velocity = matrix::sub(&self.velocity, &matrix::scale(&c.velocity, wv));
    }
}

/// One pass of `V::N` orientations: its set-up in lanes, the trajectory's checkpoints and
/// current segment, and the adjoint.
struct PassLanes<V: Lanes, const C: usize> {
    /// `B_C`, `J_G`, `B U G_n` (module doc).
    back: Mat<V, 3, C>,
    j_g: M3<V>,
    up: M3<V>,
    d_body: M3<V>,
    dn0: [V; 3],
    /// The navigators at steps `0, SEGMENT, 2 SEGMENT, ...`.
    checkpoints: Vec<NavLanes<V>>,
    /// The states of the current segment, from its checkpoint on.
    segment: Vec<Snapshot<V>>,
    /// `E - I` of the state after the next step to take (`states[i]` before step `i`): each
    /// step's `E` before is the next step's after.
    d_after: M3<V>,
    lambda: Adjoint<V, C>,
}

impl<V: Lanes, const C: usize> PassLanes<V, C> {
    /// The set-up of every lane (the checkpoints to come).
    #[inline(always)]
    fn new(chain: &LinearChain, c: &Constants<V, C>, s: &[PassSetup]) -> Self {
        let packed = |f: fn(&PassSetup) -> Matrix3<f64>| {
            let m: Vec<Matrix3<f64>> = s.iter().map(f).collect();
            matrix::pack::<V>(&m)
        };
        let dn0 = [0, 1, 2].map(|i| V::from_fn(|l| s[l].dn0[i]));
        let start = Snapshot {
            q: Quat {
                s: V::splat(0.0),
                v: [V::splat(0.0); 3],
            },
            v_n: V::splat(0.0),
            v_e: V::splat(0.0),
        };
        Self {
            back: matrix::columns(&packed(|s| s.back), &c.axes),
            j_g: packed(|s| s.j_g),
            up: packed(|s| s.up),
            d_body: packed(|s| s.d_body),
            dn0,
            checkpoints: Vec::with_capacity(chain.steps.div_ceil(SEGMENT)),
            segment: vec![start; SEGMENT + 1],
            d_after: matrix::zeros(),
            lambda: Adjoint {
                attitude: matrix::zeros(),
                velocity: matrix::zeros(),
            },
        }
    }

    /// `Lambda_N = O^T G_N` from the last state (`segment[len]` of the last segment).
    #[inline(always)]
    fn start(&mut self, chain: &LinearChain, c: &Constants<V, C>, len: usize) {
        let last = self.segment[len].q;
        self.lambda.observe(chain, c, &last, chain.steps);
        self.d_after = rotation_minus_identity(&last);
    }

    /// `M(i)` of sample `i` (called for `i = N, N-1, ..., 1` in turn; the states before and
    /// after the step are `segment[j - 1]`, `segment[j]`); steps the adjoint to `i - 1` (see
    /// the module doc for the blocks).
    #[inline(always)]
    fn step(&mut self, chain: &LinearChain, c: &Constants<V, C>, i: usize, j: usize) -> M3<V> {
        let (old, new) = (self.segment[j - 1], self.segment[j]);
        let w_en = [old.v_e * c.k, old.v_e * c.tk, -old.v_n * c.k];
        let a = each3!(|x| -(c.u[x] + w_en[x]) * c.h);
        let (d_before, d_after) = (rotation_minus_identity(&old.q), self.d_after);
        let s = self.lambda.velocity;
        let p = matrix::add(
            &self.lambda.attitude,
            &matrix::scale(&tilt_transpose_times(&d_after, &s), c.half_g_h),
        );
        // W = a_pp^T P, Z = R_pre^T T^T P, and the Jacobian (J_r(a) or J_l(a)) and matrix
        // (W or P) of a_pv^T P.
        let (w, z, half, base) = if c.yaw_reset {
            // Pr^T P: the reset's projection is the identity but for its Up row, which holds
            // the quaternion's v_up at zero (dphi_up = (dphi_n v_e - dphi_e v_n) / w).
            let inv_w = V::splat(1.0) / (V::splat(1.0) + new.q.s);
            let (pn, pe) = (new.q.v[EAST] * inv_w, new.q.v[NORTH] * inv_w);
            let mut pr = p;
            for x in 0..C {
                pr[NORTH][x] = p[NORTH][x] + p[UP][x] * pn;
                pr[UP][x] = V::splat(0.0);
                pr[EAST][x] = p[EAST][x] - p[UP][x] * pe;
            }
            let z = near_identity_tr_mul(&d_after, &pr);
            let w = near_identity_mul(&d_before, &near_identity_mul(&self.d_body, &z));
            (w, z, V::splat(-0.5), w)
        } else {
            let q_nav = match quat_from_rotation_vector(a) {
                Some(q) => q,
                None => turn_lane_by_lane(a),
            };
            let w = near_identity_tr_mul(&rotation_minus_identity(&q_nav), &p);
            let z = near_identity_tr_mul(&self.d_body, &near_identity_tr_mul(&d_before, &w));
            (w, z, V::splat(0.5), p)
        };
        // a_pv^T P = -h D_w^T J^T base, with J D_w by its two columns (d / d v_n, d / d v_e)
        // and J = I +- [a x] / 2 + [a x]^2 / 6, [a x]^2 = a a^T - |a|^2 I.
        let a2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        let ka = cross_matrix(&a);
        let sixth = V::splat(1.0 / 6.0);
        let mut jac = matrix::zeros::<V, 3, 3>();
        for r in 0..3 {
            for col in 0..3 {
                let square = if r == col {
                    a[r] * a[col] - a2
                } else {
                    a[r] * a[col]
                };
                let identity = V::splat(if r == col { 1.0 } else { 0.0 });
                jac[r][col] = identity + ka[r][col] * half + square * sixth;
            }
        }
        let d_vn = each3!(|x| jac[x][EAST] * -c.k);
        let d_ve = each3!(|x| jac[x][NORTH] * c.k + jac[x][UP] * c.tk);
        let minus_h = -c.h;
        let pv = [
            matrix::row_times(&d_vn, &base),
            matrix::row_times(&d_ve, &base),
        ];
        // V^T S, V = [[0, -(w_up + v_e tk)], [w_up, v_n tk]].
        let w_up = c.two_u_up + old.v_e * c.tk;
        let (vs_n, vs_e) = (-(w_up + old.v_e * c.tk), old.v_n * c.tk);
        let mut velocity = matrix::zeros::<V, 2, C>();
        for x in 0..C {
            let v_s = [s[1][x] * w_up, s[0][x] * vs_n + s[1][x] * vs_e];
            for r in 0..2 {
                velocity[r][x] = pv[r][x] * minus_h + s[r][x] + v_s[r] * c.h;
            }
        }
        let attitude = matrix::add(
            &w,
            &matrix::scale(&tilt_transpose_times(&d_before, &s), c.half_g_h),
        );
        self.lambda = Adjoint { attitude, velocity };
        self.lambda.observe(chain, c, &old.q, i - 1);
        self.d_after = d_before;
        // M(i) = B_C (Z^T J_G) + B U G_n.
        let zj: Mat<V, C, 3> = matrix::tr_mul(&z, &self.j_g);
        matrix::add(&matrix::mul(&self.back, &zj), &self.up)
    }
}

/// `[x x]`.
#[inline(always)]
fn cross_matrix<V: Lanes>(x: &[V; 3]) -> M3<V> {
    let zero = V::splat(0.0);
    [
        [zero, -x[2], x[1]],
        [x[2], zero, -x[0]],
        [-x[1], x[0], zero],
    ]
}

/// `R(q) - I = 2 w [v x] + 2 [v x]^2`, written out (`[v x]^2 = v v^T - |v|^2 I`).
///
/// The rotations of a step are within 1e-3 of the identity (the per-step turns within 1e-6),
/// and the adjoint passes through them on every step: they are applied as `X + (R - I) X`
/// ([`near_identity_mul`]), not rounded to doubles near 1 first. Rounded, the diagonal of a turn
/// that hardly changes from step to step (the body turn's is `1 - 2.4e-13` at 100 Hz) is off by
/// the same fraction of an ulp on every step, and that adds up over the run (up to `N` ulps,
/// 6e-12 at 60 000 samples).
#[inline(always)]
fn rotation_minus_identity<V: Lanes>(q: &Quat<V>) -> M3<V> {
    let two = V::splat(2.0);
    let w2 = two * (V::splat(1.0) + q.s);
    let [x, y, z] = q.v;
    let (xx, yy, zz) = (two * x * x, two * y * y, two * z * z);
    let (xy, xz, yz) = (two * x * y, two * x * z, two * y * z);
    [
        [-(yy + zz), xy - w2 * z, xz + w2 * y],
        [xy + w2 * z, -(xx + zz), yz - w2 * x],
        [xz - w2 * y, yz + w2 * x, -(xx + yy)],
    ]
}

/// `(I + d) x`.
#[inline(always)]
fn near_identity_mul<V: Lanes, const C: usize>(d: &M3<V>, x: &Mat<V, 3, C>) -> Mat<V, 3, C> {
    matrix::add(x, &matrix::mul(d, x))
}

/// `(I + d)^T x`.
#[inline(always)]
fn near_identity_tr_mul<V: Lanes, const C: usize>(d: &M3<V>, x: &Mat<V, 3, C>) -> Mat<V, 3, C> {
    matrix::add(x, &matrix::tr_mul(d, x))
}

/// `H^T S` for the tilt map `H` of `E = I + d` (the horizontal rows of `d((E - I) e_up) =
/// dphi x (E e_up)`, 2 x 3) and a 2 x C `S`, without forming `H`: with `c = E e_up`,
/// `H = [[0, c_e, -c_up], [c_up, -c_n, 0]]` (rows north, east), `c_up = 1 + d_up,up`.
#[inline(always)]
fn tilt_transpose_times<V: Lanes, const C: usize>(d: &M3<V>, s: &Mat<V, 2, C>) -> Mat<V, 3, C> {
    let col = matrix::column(d, UP);
    let mut out = matrix::zeros::<V, 3, C>();
    for x in 0..C {
        out[NORTH][x] = s[1][x] + s[1][x] * col[UP];
        out[UP][x] = s[0][x] * col[EAST] - s[1][x] * col[NORTH];
        out[EAST][x] = -(s[0][x] + s[0][x] * col[UP]);
    }
    out
}

/// The largest `tan^2(theta / 4)` of an attitude error (`theta` its angle) for the series of
/// [`eps_and_coefficient`]: `theta` below 0.1 rad (the sensor alignment's heading error without
/// yaw reset, 0.04 rad, included).
const ATTITUDE_SERIES_R2: f64 = 2.5e-3;

/// The rotation vector `eps` of `q` and the coefficient `k(|eps|)` of
/// `J_l(eps)^-1 = I - [eps x] / 2 + k [eps x]^2`, by their series; `None` outside their range.
///
/// `eps = 2 atan(x) / x v / w` with `x = |v| / w` (the rotation vector of `(w, v)`, `w > 0`):
/// `atan(x) / x` to `x^12`, the first omitted term `x^14 / 15 < 4e-20` here; `k(t) = 1/t^2 -
/// (1 + cos t) / (2 t sin t) = 1/12 + t^2/720 + t^4/30240 + t^6/1209600 + t^8/47900160`, the
/// first omitted term `691 t^10 / 1307674368000 < 6e-20` for `t < 0.1`. Exact to double
/// precision, where the closed form of `k` loses about `eps^-2` ulps to cancellation.
#[inline(always)]
fn eps_and_coefficient<V: Lanes>(q: &Quat<V>) -> Option<([V; 3], V)> {
    if !q.s.all_abs_below(0.5) {
        return None;
    }
    let one = V::splat(1.0);
    let inv_w = one / (one + q.s);
    let v = &q.v;
    let r2 = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * inv_w * inv_w;
    if !r2.all_below(ATTITUDE_SERIES_R2) {
        return None;
    }
    // No closure for the constants: lane arithmetic stays in the kernel (crate::model::lanes).
    let atan = one
        - r2 * (V::splat(1.0 / 3.0)
            - r2 * (V::splat(1.0 / 5.0)
                - r2 * (V::splat(1.0 / 7.0)
                    - r2 * (V::splat(1.0 / 9.0)
                        - r2 * (V::splat(1.0 / 11.0) - r2 * V::splat(1.0 / 13.0))))));
    let factor = (inv_w + inv_w) * atan;
    let eps = [v[0] * factor, v[1] * factor, v[2] * factor];
    let t2 = eps[0] * eps[0] + eps[1] * eps[1] + eps[2] * eps[2];
    let k = V::splat(1.0 / 12.0)
        + t2 * (V::splat(1.0 / 720.0)
            + t2 * (V::splat(1.0 / 30240.0)
                + t2 * (V::splat(1.0 / 1209600.0) + t2 * V::splat(1.0 / 47900160.0))));
    Some((eps, k))
}

/// `J^T G` for `J = J_l(eps)^-1` of the attitude error `q`, without forming `J`:
/// `J^T = I + [eps x] / 2 + k [eps x]^2` and `[eps x]^2 g = eps (eps . g) - |eps|^2 g`, so
/// `J^T g = g + (eps x g / 2 + k (eps . g) eps - k |eps|^2 g)` column by column (the small
/// terms apart from `g`, as [`rotation_minus_identity`] explains).
#[inline(always)]
fn left_jacobian_inverse_transposed_times<V: Lanes, const C: usize>(
    q: &Quat<V>,
    g: &Mat<V, 3, C>,
) -> Mat<V, 3, C> {
    let (e, k) = match eps_and_coefficient(q) {
        Some(x) => x,
        None => eps_and_coefficient_lane_by_lane(q),
    };
    let t2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    let (kt2, half) = (k * t2, V::splat(0.5));
    let mut out = matrix::zeros::<V, 3, C>();
    for x in 0..C {
        let g = matrix::column(g, x);
        let dot = (e[0] * g[0] + e[1] * g[1] + e[2] * g[2]) * k;
        let cross = [
            e[1] * g[2] - e[2] * g[1],
            e[2] * g[0] - e[0] * g[2],
            e[0] * g[1] - e[1] * g[0],
        ];
        for (r, row) in out.iter_mut().enumerate() {
            row[x] = g[r] + ((cross[r] * half + e[r] * dot) - g[r] * kt2);
        }
    }
    out
}

/// [`eps_and_coefficient`] lane by lane: the series where the lane is in their range, else the
/// closed forms (`eps` by [`DeltaQuat::rotation_vector`]).
#[cold]
#[inline(never)]
fn eps_and_coefficient_lane_by_lane<V: Lanes>(q: &Quat<V>) -> ([V; 3], V) {
    let mut eps = [[0.0; 3]; MAX_LANES];
    let mut k = [0.0; MAX_LANES];
    for l in 0..V::N {
        let lane = Quat {
            s: q.s.lane(l),
            v: q.v.map(|x| x.lane(l)),
        };
        (eps[l], k[l]) = eps_and_coefficient::<f64>(&lane).unwrap_or_else(|| {
            let e = DeltaQuat {
                s: lane.s,
                v: Vector3::from(lane.v),
            }
            .rotation_vector();
            let t2 = e.norm_squared();
            let t = t2.sqrt();
            (e.into(), 1.0 / t2 - (1.0 + t.cos()) / (2.0 * t * t.sin()))
        });
    }
    (
        [0, 1, 2].map(|i| V::from_fn(|l| eps[l][i])),
        V::from_fn(|l| k[l]),
    )
}

/// `q(theta)` lane by lane ([`DeltaQuat::from_rotation_vector`], which takes the series where
/// the lane is in range).
#[cold]
#[inline(never)]
fn turn_lane_by_lane<V: Lanes>(theta: [V; 3]) -> Quat<V> {
    let mut q = [DeltaQuat {
        s: 0.0,
        v: Vector3::zeros(),
    }; MAX_LANES];
    for (l, q) in q.iter_mut().enumerate().take(V::N) {
        *q = DeltaQuat::from_rotation_vector(&Vector3::from_fn(|i, _| theta[i].lane(l)));
    }
    Quat {
        s: V::from_fn(|l| q[l].s),
        v: [0, 1, 2].map(|i| V::from_fn(|l| q[l].v[i])),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::lanes::portable::Portable;

    fn quat(eps: [f64; 3]) -> Quat<f64> {
        let q = DeltaQuat::from_rotation_vector(&Vector3::from(eps));
        Quat {
            s: q.s,
            v: q.v.into(),
        }
    }

    /// `J_l(eps)^-1` transposed, as the kernel applies it.
    fn jacobian<V: Lanes>(q: &Quat<V>) -> M3<V> {
        left_jacobian_inverse_transposed_times(q, &matrix::splat(&Matrix3::identity()))
    }

    /// `J_l(eps)^-1` in closed form, transposed.
    fn closed_form(eps: [f64; 3]) -> Matrix3<f64> {
        let e = Vector3::from(eps);
        let k = e.cross_matrix();
        let t = e.norm();
        let coef = 1.0 / (t * t) - (1.0 + t.cos()) / (2.0 * t * t.sin());
        (Matrix3::identity() - k * 0.5 + k * k * coef).transpose()
    }

    #[test]
    fn the_series_of_the_attitude_error_are_its_closed_forms() {
        // Where the closed form of k has lost little to cancellation (angles of 0.01 to 0.1
        // rad), and past the series' range, where the lanes take the closed form.
        for eps in [
            [1e-2, -3e-3, 4e-3],
            [0.03, 0.01, -0.04],
            [0.05, -0.07, 0.02],
            [0.3, -0.2, 0.5],
        ] {
            let got = matrix::lane(&jacobian(&quat(eps)), 0);
            let d = (got - closed_form(eps)).abs().max();
            assert!(d < 1e-13, "{eps:?}: {d:e}");
        }
    }

    #[test]
    fn a_lane_out_of_the_series_range_leaves_the_others_their_series() {
        let eps = [
            [1e-3, 2e-4, -5e-4],
            [0.3, -0.2, 0.5],
            [2e-6, 1e-6, 0.0],
            [0.05, 0.0, 0.01],
        ];
        let lanes: Quat<Portable<4>> = Quat {
            s: Portable::from_fn(|l| quat(eps[l]).s),
            v: [0, 1, 2].map(|i| Portable::from_fn(|l| quat(eps[l]).v[i])),
        };
        let j = jacobian(&lanes);
        for (l, e) in eps.iter().enumerate() {
            let one = jacobian(&quat(*e));
            assert_eq!(matrix::lane(&j, l), matrix::lane(&one, 0), "lane {l}");
        }
        let theta = [
            [1e-6, 2e-6, -1e-6],
            [0.1, 0.2, -0.3],
            [0.0; 3],
            [3e-4, 0.0, 1e-4],
        ];
        let turned = turn_lane_by_lane([0, 1, 2].map(|i| Portable::<4>::from_fn(|l| theta[l][i])));
        for (l, t) in theta.iter().enumerate() {
            let q = DeltaQuat::from_rotation_vector(&Vector3::from(*t));
            assert_eq!(turned.s.lane(l), q.s);
            assert_eq!(
                [0, 1, 2].map(|i| turned.v[i].lane(l)),
                <[f64; 3]>::from(q.v)
            );
        }
    }
}
