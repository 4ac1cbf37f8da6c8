//! The simulation of a batch of orientation runs: the autonomous interval of `V::N` orientations
//! navigated together, one per vector lane ([`crate::model::lanes`]), written once for every
//! width.
//!
//! Per IMU step and lane: the residual drift `d^n = dn0 + G z` from the record's standard normals
//! `z` (drawn in lanes, [`crate::model::rng::normals`]), one navigator step
//! ([`crate::model::navigator::NavLanes`]), the output errors `X` (reduced or full by `C`), and
//! their contributions to the means of the fitted polynomial and of its derivative (through the
//! fit's per-sample weights); every `stride`-th sample of `X` is kept, lanes side by side, for the
//! fit-residual diagnostic, which is then computed in lanes as well
//! ([`crate::model::polyfit::ChebyshevFit::residual_rms_lanes`]). Records with noise beyond white (or none at all) take their drifts lane by lane on
//! the scalar path ([`Drift::drift`]), everything else stays in lanes.
//!
//! Every operation is the one of the scalar formulation (nalgebra's `dn0 + G * z` is
//! `dn0_i + ((G_i0 z_0 + G_i1 z_1) + G_i2 z_2)`, `mean += x * w` element by element), lane by
//! lane, so every width gives the bits of a single run (tested against that formulation, written
//! out in the tests).

use nalgebra::{Matrix3, Vector3};

use super::{Experiment, Prepared, Simulated};
#[cfg(test)]
use crate::model::accelerometer::AccelerometerRecord;
use crate::model::imu::GyroRecord;
use crate::model::lanes::{Kernel, Lanes, MAX_LANES, each3};
use crate::model::navigator::{NavLanes, NavState};
use crate::model::output_errors;
use crate::model::rng::normals::NormalLanes;

/// One batch: `runs.len()` orientation runs (the kernel's number of lanes) and a buffer for the
/// kept samples (reused across batches).
pub(super) struct Batch<'a, const C: usize> {
    pub exp: &'a Experiment,
    pub runs: &'a mut [Prepared],
    pub kept: &'a mut Vec<f64>,
}

impl<const C: usize> Kernel for Batch<'_, C> {
    type Output = Vec<Simulated<C>>;

    #[inline(always)]
    fn run<V: Lanes>(self) -> Vec<Simulated<C>> {
        simulate::<V, C>(self)
    }
}

/// Which samples the fit diagnostic keeps: every `stride`-th, up to the last multiple.
pub(super) struct Keep {
    i: usize,
    countdown: usize,
    stride: usize,
    last: usize,
}

impl Keep {
    pub(super) fn new(steps: usize, stride: usize) -> Self {
        Self {
            i: 0,
            countdown: 0,
            stride,
            last: steps / stride * stride,
        }
    }

    #[inline(always)]
    pub(super) fn next(&mut self) -> bool {
        // A countdown rather than `i % stride`: no integer division per sample.
        let keep = self.countdown == 0 && self.i <= self.last;
        if self.countdown == 0 {
            self.countdown = self.stride;
        }
        self.countdown -= 1;
        self.i += 1;
        keep
    }
}

/// The residual drift of one run, sample by sample, and the sums its mean error needs.
///
/// The IMU's affine map is folded into the compensation: with `d_omega = C + N omega_k + sigma z`,
/// the residual drift in navigation axes is `d^n = C_t r(C + N omega_k) + sigma C_t (I + N^)^-1 z`,
/// the same numbers as compensating each sample, at a third of the cost.
///
/// A record with noise beyond white ([`GyroRecord::is_white`] false) adds its other processes
/// through `C_t (I + N^)^-1` (`colored_gain`); the white-only path is left exactly as it is.
pub(super) struct Drift {
    sigma: f64,
    systematic: Vector3<f64>,
    dn0: Vector3<f64>,
    gain: Matrix3<f64>,
    z_sum: Vector3<f64>,
    colored: bool,
    colored_gain: Matrix3<f64>,
    other_sum: Vector3<f64>,
}

impl Drift {
    pub(super) fn new(run: &Prepared) -> Self {
        let sigma = run.rec.sigma_rad_s();
        let systematic = run.rec.systematic();
        Self {
            sigma,
            systematic,
            dn0: run.c_t * run.paper_comp.residual(&systematic),
            gain: run.c_t * run.paper_comp.inverse() * sigma,
            z_sum: Vector3::zeros(),
            colored: !run.rec.is_white(),
            colored_gain: run.c_t * run.paper_comp.inverse(),
            other_sum: Vector3::zeros(),
        }
    }

    /// White noise only, and some: the drift is `dn0 + G z`, and the lanes can draw `z`.
    fn is_white_noise(&self) -> bool {
        !self.colored && self.sigma != 0.0
    }

    /// The residual drift of the next sample, navigation axes.
    #[inline(always)]
    pub(super) fn drift(&mut self, rec: &mut GyroRecord) -> Vector3<f64> {
        if self.colored {
            return self.colored_drift(rec);
        }
        if self.sigma == 0.0 {
            return self.dn0;
        }
        let z = rec.next_normals();
        self.z_sum += z;
        self.dn0 + self.gain * z
    }

    /// [`Self::drift`] of a record with noise beyond white.
    #[inline(always)]
    fn colored_drift(&mut self, rec: &mut GyroRecord) -> Vector3<f64> {
        let n = rec.next_noise();
        self.z_sum += n.white;
        self.other_sum += n.other;
        self.dn0 + self.gain * n.white + self.colored_gain * n.other
    }

    /// The mean raw gyro error over `steps` samples, body axes, rad/s.
    pub(super) fn mean_error(&self, steps: usize) -> Vector3<f64> {
        let mut mean_error = self.systematic + self.z_sum * (self.sigma / steps as f64);
        if self.colored {
            mean_error += self.other_sum / steps as f64;
        }
        mean_error
    }
}

/// The residual accelerometer error of one run in navigation axes, sample by sample (issue 16),
/// folded like [`Drift`]: `d_a^n = C_t r(b + N f_k) + C_t (I + N^)^-1 diag(sigma) z` for the
/// accelerometer record's standard normals `z`.
pub(super) struct ForceError {
    sigma: [f64; 3],
    systematic: Vector3<f64>,
    da0: Vector3<f64>,
    gain: Matrix3<f64>,
    z_sum: Vector3<f64>,
}

impl ForceError {
    /// For a run with accelerometer errors.
    pub(super) fn new(run: &Prepared) -> Option<Self> {
        let acc = run.acc.as_ref()?;
        let sigma = acc.rec.sigma_m_s2();
        let systematic = acc.rec.systematic();
        Some(Self {
            sigma,
            systematic,
            da0: run.c_t * acc.paper_comp.residual(&systematic),
            gain: run.c_t * acc.paper_comp.inverse() * Matrix3::from_diagonal(&sigma.into()),
            z_sum: Vector3::zeros(),
        })
    }

    /// The residual error of the next sample, navigation axes, m/s^2 (the plain formulation
    /// the lanes reproduce, for the tests).
    #[cfg(test)]
    pub(super) fn next(&mut self, rec: &mut AccelerometerRecord) -> Vector3<f64> {
        if !rec.is_noisy() {
            return self.da0;
        }
        let z = rec.next_normals();
        self.z_sum += z;
        self.da0 + self.gain * z
    }

    /// The mean raw accelerometer error over `steps` samples, body axes, m/s^2.
    pub(super) fn mean_error(&self, steps: usize) -> Vector3<f64> {
        self.systematic + self.z_sum.component_mul(&Vector3::from(self.sigma)) / steps as f64
    }
}

/// The accelerometer errors of a batch in lanes: `da0 + G z`, `z` drawn in lanes from each
/// run's accelerometer stream (no draws without noise).
struct ForceLanes<V: Lanes> {
    da0: [V; 3],
    gain: [[V; 3]; 3],
    normals: Option<NormalLanes<V>>,
    z_sum: [V; 3],
}

impl<V: Lanes> ForceLanes<V> {
    fn new(forces: &[ForceError], runs: &[Prepared]) -> Self {
        let noisy = runs
            .iter()
            .all(|r| r.acc.as_ref().is_some_and(|a| a.rec.is_noisy()));
        Self {
            da0: std::array::from_fn(|i| V::from_fn(|l| forces[l].da0[i])),
            gain: std::array::from_fn(|r| {
                std::array::from_fn(|c| V::from_fn(|l| forces[l].gain[(r, c)]))
            }),
            normals: noisy.then(|| {
                NormalLanes::<V>::new(|l| runs[l].acc.as_ref().expect("checked").rec.generator())
            }),
            z_sum: [V::splat(0.0); 3],
        }
    }

    #[inline(always)]
    fn next(&mut self) -> [V; 3] {
        let Some(normals) = &mut self.normals else {
            return self.da0;
        };
        let z = normals.next3();
        let (g, d) = (&self.gain, &self.da0);
        self.z_sum = each3!(|k| self.z_sum[k] + z[k]);
        each3!(|r| d[r] + (g[r][0] * z[0] + g[r][1] * z[1] + g[r][2] * z[2]))
    }

    /// Leave each run's record where its own draws would, and its sums in `forces`.
    fn finish(&self, forces: &mut [ForceError], runs: &mut [Prepared]) {
        let Some(normals) = &self.normals else {
            return;
        };
        let z_sum = self.z_sum.map(|s| s.to_array());
        for (l, (run, force)) in runs.iter_mut().zip(forces).enumerate() {
            let acc = run.acc.as_mut().expect("checked");
            acc.rec.set_generator(normals.generator(l));
            force.z_sum = Vector3::from_fn(|i, _| z_sum[i].as_ref()[l]);
        }
    }
}

/// The means of `X` and of its derivative in lanes, and the kept samples: channel `j` of lane `l`
/// of kept sample `k` at `kept[(k * C + j) * V::N + l]`.
struct Accumulator<'a, V: Lanes, const C: usize> {
    value_weights: &'a [f64],
    derivative_weights: &'a [f64],
    mean_x: [V; C],
    mean_dx: [V; C],
    keep: Keep,
    kept: &'a mut Vec<f64>,
}

impl<V: Lanes, const C: usize> Accumulator<'_, V, C> {
    /// Sample `i` of every lane.
    #[inline(always)]
    fn record(&mut self, i: usize, nav: &NavLanes<V>) {
        let eps = nav.rotation_vectors();
        let [v_n, v_e, r_n, r_e] = nav.velocities_and_positions();
        let y: [V; C] = output_errors::from_parts(eps, v_n, v_e, r_n, r_e);
        let (a, d) = (
            V::splat(self.value_weights[i]),
            V::splat(self.derivative_weights[i]),
        );
        for ((mx, mdx), &y) in self.mean_x.iter_mut().zip(&mut self.mean_dx).zip(&y) {
            *mx = *mx + y * a;
            *mdx = *mdx + y * d;
        }
        if self.keep.next() {
            let at = self.kept.len();
            self.kept.resize(at + C * V::N, 0.0);
            for (j, y) in y.iter().enumerate() {
                y.store(&mut self.kept[at + j * V::N..]);
            }
        }
    }
}

/// Navigate the autonomous interval of the batch's runs, one per lane.
#[inline(always)]
fn simulate<V: Lanes, const C: usize>(batch: Batch<'_, C>) -> Vec<Simulated<C>> {
    let Batch { exp, runs, kept } = batch;
    assert_eq!(runs.len(), V::N, "one run per lane");
    let mut drifts: Vec<Drift> = runs.iter().map(Drift::new).collect();
    let white = drifts.iter().all(Drift::is_white_noise);
    let dn0: [V; 3] = std::array::from_fn(|i| V::from_fn(|l| drifts[l].dn0[i]));
    let gain: [[V; 3]; 3] =
        std::array::from_fn(|r| std::array::from_fn(|c| V::from_fn(|l| drifts[l].gain[(r, c)])));
    let mut normals = NormalLanes::<V>::new(|l| runs[l].rec.generator());
    let mut z_sum = [V::splat(0.0); 3];
    let mut nav = NavLanes::<V>::new(&exp.nav, |l| NavState::at_rest(runs[l].eps0));
    kept.clear();
    kept.reserve((exp.steps / exp.stride + 1) * C * V::N);
    let mut acc = Accumulator {
        value_weights: exp.fit.sample_value_weights(),
        derivative_weights: exp.fit.sample_derivative_weights(),
        mean_x: [V::splat(0.0); C],
        mean_dx: [V::splat(0.0); C],
        keep: Keep::new(exp.steps, exp.stride),
        kept,
    };
    let mut forces: Option<Vec<ForceError>> = runs.iter().map(ForceError::new).collect();
    let mut force_lanes = forces.as_deref().map(|f| ForceLanes::<V>::new(f, runs));
    acc.record(0, &nav);
    // The drifts of a block of steps are drawn before the block is navigated: the draws (and
    // the ziggurat's rare rejections, which the branch predictor cannot foresee) then run in a
    // loop of their own, off the navigator's, with the same draws in the same order.
    let mut block = [[V::splat(0.0); 3]; DRIFT_BLOCK];
    let mut first = 1;
    while first <= exp.steps {
        let n = DRIFT_BLOCK.min(exp.steps + 1 - first);
        for dn in &mut block[..n] {
            *dn = if white {
                let z = normals.next3();
                z_sum = each3!(|k| z_sum[k] + z[k]);
                each3!(|r| dn0[r] + (gain[r][0] * z[0] + gain[r][1] * z[1] + gain[r][2] * z[2]))
            } else {
                scalar_drifts::<V>(&mut drifts, runs)
            };
        }
        for (i, &dn) in (first..).zip(&block[..n]) {
            match &mut force_lanes {
                None => nav.step(&exp.nav, dn),
                Some(f) => nav.step_with_force(&exp.nav, dn, f.next()),
            }
            acc.record(i, &nav);
        }
        first += n;
    }
    if let (Some(f), Some(forces)) = (&force_lanes, &mut forces) {
        f.finish(forces, runs);
    }
    if white {
        let z_sum = z_sum.map(|s| s.to_array());
        for (l, (run, drift)) in runs.iter_mut().zip(&mut drifts).enumerate() {
            run.rec.set_generator(normals.generator(l));
            drift.z_sum = Vector3::from_fn(|i, _| z_sum[i].as_ref()[l]);
        }
    }
    let (mean_x, mean_dx) = (acc.mean_x.map(V::to_array), acc.mean_dx.map(V::to_array));
    let rms = exp.diagnostic_fit.residual_rms_lanes::<V, C>(acc.kept);
    drifts
        .iter()
        .zip(rms)
        .enumerate()
        .map(|(l, (d, rms))| Simulated {
            mean_error: d.mean_error(exp.steps),
            mean_force_error: forces.as_ref().map(|f| f[l].mean_error(exp.steps)),
            mean_x: std::array::from_fn(|j| mean_x[j].as_ref()[l]).into(),
            mean_dx: std::array::from_fn(|j| mean_dx[j].as_ref()[l]).into(),
            fit_residual_rms: rms,
        })
        .collect()
}

/// Steps whose drifts are drawn ahead of their navigation (a few kB of lanes, in L1).
const DRIFT_BLOCK: usize = 64;

/// The drifts of the next sample lane by lane on the scalar path ([`Drift::drift`]).
#[inline(always)]
fn scalar_drifts<V: Lanes>(drifts: &mut [Drift], runs: &mut [Prepared]) -> [V; 3] {
    let mut d = [Vector3::zeros(); MAX_LANES];
    for ((d, drift), run) in d.iter_mut().zip(drifts.iter_mut()).zip(runs.iter_mut()) {
        *d = drift.drift(&mut run.rec);
    }
    std::array::from_fn(|i| V::from_fn(|l| d[l][i]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::experiment::tests::colored;
    use crate::model::experiment::{Estimates, UnitNoise};
    use crate::model::lanes::{dispatch, dispatch_portable};
    use crate::model::navigator;
    use crate::model::noise::NoiseModel;
    use crate::model::spec::{ExperimentSpec, test_spec};
    use crate::model::streams::Phase;
    use nalgebra::SVector;

    /// The simulation of one run written out plainly on nalgebra types: the formulation the
    /// kernel must reproduce bit for bit (it is what the sweep ran before the kernel was
    /// written over lanes, and what the committed baseline tables hold).
    fn reference<const C: usize>(exp: &Experiment, run: &mut Prepared) -> Simulated<C> {
        let mut drift = Drift::new(run);
        let mut force = ForceError::new(run);
        let mut x = NavState::at_rest(run.eps0);
        let mut keep = Keep::new(exp.steps, exp.stride);
        let (mut mean_x, mut mean_dx) = (SVector::<f64, C>::zeros(), SVector::<f64, C>::zeros());
        let mut kept = Vec::new();
        let extract = |x: &NavState| -> [f64; C] {
            let full = output_errors::output_errors(x);
            std::array::from_fn(|j| full[j])
        };
        for i in 0..=exp.steps {
            if i > 0 {
                let dn = drift.drift(&mut run.rec);
                match (&mut force, &mut run.acc) {
                    (Some(f), Some(acc)) => {
                        let da = f.next(&mut acc.rec);
                        navigator::step_with_force(&exp.nav, &mut x, &dn, &da);
                    }
                    _ => navigator::step(&exp.nav, &mut x, &dn),
                }
            }
            let y = extract(&x);
            let yv = SVector::<f64, C>::from(y);
            mean_x += yv * exp.fit.sample_value_weights()[i];
            mean_dx += yv * exp.fit.sample_derivative_weights()[i];
            if keep.next() {
                kept.push(y);
            }
        }
        Simulated {
            mean_error: drift.mean_error(exp.steps),
            mean_force_error: force.map(|f| f.mean_error(exp.steps)),
            mean_x,
            mean_dx,
            fit_residual_rms: exp.diagnostic_fit.fit(&kept).residual_rms,
        }
    }

    /// Run `r` of the checks: orientation `r mod K` of the unit of seed `seed + r div K`, for an
    /// experiment of `K` orientations (sixteen runs span two units).
    fn prepare_run(exp: &Experiment, r: usize, noise: &UnitNoise, used: &Estimates) -> Prepared {
        let k = exp.orientation_count();
        let noise = UnitNoise {
            seed: noise.seed + (r / k) as u32,
            ..*noise
        };
        exp.prepare(r % k, 0, &noise, used).unwrap()
    }

    /// Simulates runs `0..16` ([`prepare_run`]) in batches of `lanes` (`portable`: on the
    /// portable lanes) and returns what each leaves, as bits.
    fn batches<const C: usize>(
        exp: &Experiment,
        noise: &UnitNoise,
        used: &Estimates,
        lanes: usize,
        portable: bool,
    ) -> Vec<Vec<u64>> {
        let mut out = Vec::new();
        let mut kept = Vec::new();
        for first in (0..MAX_LANES).step_by(lanes) {
            let mut runs: Vec<Prepared> = (first..first + lanes)
                .map(|r| prepare_run(exp, r, noise, used))
                .collect();
            let batch = Batch::<C> {
                exp,
                runs: &mut runs,
                kept: &mut kept,
            };
            let sims = if portable {
                dispatch_portable(lanes, batch)
            } else {
                dispatch(lanes, batch)
            };
            out.extend(sims.iter().map(bits));
        }
        out
    }

    fn bits<const C: usize>(sim: &Simulated<C>) -> Vec<u64> {
        sim.mean_error
            .iter()
            .chain(sim.mean_force_error.iter().flatten())
            .chain(&sim.mean_x)
            .chain(&sim.mean_dx)
            .chain(&sim.fit_residual_rms)
            .map(|x| x.to_bits())
            .collect()
    }

    fn check<const C: usize>(spec: &ExperimentSpec, sigma: f64, what: &str) {
        let exp = Experiment::new(spec).unwrap();
        let noise = UnitNoise {
            sigma_index: 0,
            sigma_rad_s: sigma,
            seed: 3,
        };
        let used = Estimates::initial();
        let expected: Vec<_> = (0..MAX_LANES)
            .map(|r| {
                bits(&reference::<C>(
                    &exp,
                    &mut prepare_run(&exp, r, &noise, &used),
                ))
            })
            .collect();
        for lanes in [1, 2, 4, 8, 16] {
            assert!(
                expected == batches::<C>(&exp, &noise, &used, lanes, false),
                "{what}: {lanes} lanes"
            );
            assert!(
                expected == batches::<C>(&exp, &noise, &used, lanes, true),
                "{what}: {lanes} portable lanes"
            );
        }
    }

    #[test]
    fn every_width_gives_the_bits_of_the_plain_formulation() {
        let mut spec = test_spec(60.0);
        check::<{ output_errors::REDUCED }>(&spec, 1e-7, "yaw reset");
        check::<{ output_errors::REDUCED }>(&spec, 0.0, "no noise");
        spec.yaw_reset = false;
        check::<{ output_errors::FULL }>(&spec, 1e-6, "without yaw reset");
        spec.yaw_reset = true;
        spec.noise_model = colored();
        spec.master_seed = 4;
        check::<{ output_errors::REDUCED }>(&spec, 1e-7, "colored noise");
        // Accelerometer errors (issue 16): with and without their noise, both models.
        spec.noise_model = NoiseModel::white();
        spec.accelerometer = Some(crate::model::accelerometer::test_truth(0.0));
        check::<{ output_errors::REDUCED }>(&spec, 1e-7, "accelerometer errors");
        spec.accelerometer = Some(crate::model::accelerometer::test_truth(0.02 / 60.0));
        check::<{ output_errors::REDUCED }>(&spec, 1e-7, "accelerometer noise");
        check::<{ output_errors::REDUCED }>(&spec, 0.0, "accelerometer noise alone");
        spec.yaw_reset = false;
        check::<{ output_errors::FULL }>(&spec, 1e-7, "accelerometers, full model");
        spec.yaw_reset = true;
        spec.noise_model = colored();
        check::<{ output_errors::REDUCED }>(&spec, 1e-7, "accelerometers, colored gyros");
    }

    #[test]
    fn lanes_leave_each_record_where_its_own_draws_would() {
        let exp = Experiment::new(&test_spec(60.0)).unwrap();
        let noise = UnitNoise {
            sigma_index: 0,
            sigma_rad_s: 1e-7,
            seed: 1,
        };
        let used = Estimates::initial();
        let mut runs: Vec<Prepared> = (0..4)
            .map(|k| exp.prepare(k, 0, &noise, &used).unwrap())
            .collect();
        let mut kept = Vec::new();
        dispatch(
            4,
            Batch::<{ output_errors::REDUCED }> {
                exp: &exp,
                runs: &mut runs,
                kept: &mut kept,
            },
        );
        for (k, run) in runs.iter_mut().enumerate() {
            let mut alone = exp.record(&exp.setups[k], &noise, k as u32 + 1, Phase::Autonomous);
            for _ in 0..exp.steps {
                alone.next_normals();
            }
            assert_eq!(
                run.rec.next_normals(),
                alone.next_normals(),
                "orientation {k}"
            );
        }
    }
}
