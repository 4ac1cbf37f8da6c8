//! The inertial measurement unit (module IIB of fig. 1): gyro outputs by eq. (1), ideal
//! accelerometers.
//!
//! Body axes x, y, z. Every gyro sample is the mean rate over one sample interval `dt = 1/rate_hz`:
//! `omega = omega_k + d_omega`, `d_omega = C_d + N_d omega_k + sigma z` with `z` three independent
//! standard normals (Ziggurat, `rand_distr::StandardNormal`) from the record's Xoshiro256++
//! stream ([`crate::model::streams`]). `sigma` is the per-sample standard deviation, rad/s (the paper's
//! "SKO"); the equivalent angle random walk is `sigma sqrt(dt)` ([`crate::model::units::sigma_to_arw`]).
//!
//! The table is still, so `omega_k` is constant: a record yields only the error part `d_omega` of
//! each sample, and consumers add the known `omega_k` where they need the full output. This keeps
//! the small errors free of the round-off of the large rate. Draws are consumed x, y, z per sample,
//! in sample order.

use nalgebra::{Matrix3, Vector3};
use rand_distr::{Distribution, StandardNormal};

use crate::model::coefficients::GyroErrors;
use crate::model::noise::{GaussMarkovProcess, NoiseModel, Quantizer, RandomWalk};
use crate::model::rng::Xoshiro256pp;
use crate::model::site::Site;
use crate::model::streams::{Process, StreamKey};
use crate::model::turntable::Orientation;

/// The ideal accelerometer output of a resting body: `f^b = C_n^b (0, g, 0)`, m/s^2.
pub fn accelerometer(orientation: &Orientation, site: &Site) -> Vector3<f64> {
    orientation.c_n_b() * site.specific_force_nav()
}

/// A stream of gyro errors `d_omega` for one orientation and one record.
#[derive(Debug, Clone)]
pub struct GyroRecord {
    systematic: Vector3<f64>,
    sigma_rad_s: f64,
    rng: Xoshiro256pp,
    /// The processes besides independent white noise; `None` for the paper's model.
    colored: Option<Box<Colored>>,
}

/// The noise processes of a record beyond independent white noise.
#[derive(Debug, Clone)]
struct Colored {
    /// The true rate `omega_k`, body axes (quantization acts on the full output).
    omega_k: Vector3<f64>,
    white_cholesky: Option<Matrix3<f64>>,
    bias_instability: Option<GaussMarkovProcess<Xoshiro256pp>>,
    rate_random_walk: Option<RandomWalk<Xoshiro256pp>>,
    quantizer: Option<Quantizer>,
}

/// The noise of one sample beyond the systematic error:
/// `d_omega = systematic + sigma * white + other`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseSample {
    /// The white noise's unit normals, correlated across axes where configured.
    pub white: Vector3<f64>,
    /// Bias instability + rate random walk + quantization error, rad/s.
    pub other: Vector3<f64>,
}

impl GyroRecord {
    /// The record of the gyro triad with errors `truth` resting in `orientation`, with white noise
    /// of std `sigma_rad_s` per sample drawn from the stream of `key`.
    pub fn new(
        truth: &GyroErrors,
        orientation: &Orientation,
        site: &Site,
        sigma_rad_s: f64,
        key: StreamKey,
    ) -> Self {
        Self {
            systematic: truth.systematic_error(&orientation.earth_rate_body(site)),
            sigma_rad_s,
            rng: key.rng(),
            colored: None,
        }
    }

    /// The record of [`Self::new`] with the noise processes of `model` added, at sample
    /// interval `dt` (s). With the white model it is the record of [`Self::new`].
    pub fn with_model(
        truth: &GyroErrors,
        orientation: &Orientation,
        site: &Site,
        sigma_rad_s: f64,
        model: &NoiseModel,
        dt: f64,
        key: StreamKey,
    ) -> Self {
        let mut rec = Self::new(truth, orientation, site, sigma_rad_s, key);
        if !model.is_white() {
            rec.colored = Some(Box::new(Colored {
                omega_k: orientation.earth_rate_body(site),
                white_cholesky: model.white_cholesky,
                bias_instability: model.bias_instability.as_ref().map(|p| {
                    GaussMarkovProcess::new(p, dt, key.process_rng(Process::BiasInstability))
                }),
                rate_random_walk: model
                    .rate_random_walk
                    .as_ref()
                    .map(|k| RandomWalk::new(k, dt, key.process_rng(Process::RateRandomWalk))),
                quantizer: model
                    .quantization_rad
                    .as_ref()
                    .map(|q| Quantizer::new(q, dt, &mut key.process_rng(Process::Quantization))),
            }));
        }
        rec
    }

    /// Whether the record is white noise only (independent axes): then
    /// [`Self::next_normals`] gives all of its noise.
    pub fn is_white(&self) -> bool {
        self.colored.is_none()
    }

    /// The noise of the next sample, in parts (for records that are not white; for white ones
    /// `other` is zero and `white` the draws of [`Self::next_normals`]).
    #[inline(always)]
    pub fn next_noise(&mut self) -> NoiseSample {
        let output = match self.colored.as_deref() {
            Some(c) => c.omega_k + self.systematic,
            None => Vector3::zeros(),
        };
        self.next_noise_of(&output)
    }

    /// [`Self::next_noise`] for a sample whose output without noise (true mean rate plus
    /// systematic error, rad/s) is `output`: what the quantizer rounds together with the noise.
    /// A table sequence ([`crate::model::sequence_experiment`]) calls it with the changing rate of
    /// each sample; the resting record passes its constant `omega_k + C_d + N_d omega_k`, so both
    /// draw and round alike.
    #[inline(always)]
    pub(crate) fn next_noise_of(&mut self, output: &Vector3<f64>) -> NoiseSample {
        let z = self.next_normals();
        let Some(c) = self.colored.as_deref_mut() else {
            return NoiseSample {
                white: z,
                other: Vector3::zeros(),
            };
        };
        let white = match &c.white_cholesky {
            Some(l) => l * z,
            None => z,
        };
        let mut other = Vector3::zeros();
        if let Some(b) = &mut c.bias_instability {
            other += b.sample();
        }
        if let Some(r) = &mut c.rate_random_walk {
            other += r.sample();
        }
        if let Some(q) = &mut c.quantizer {
            let rate = output + white * self.sigma_rad_s + other;
            other += q.error(&rate);
        }
        NoiseSample { white, other }
    }

    /// `C_d + N_d omega_k`: the error without noise, rad/s, body axes.
    pub fn systematic(&self) -> Vector3<f64> {
        self.systematic
    }

    /// The per-sample noise standard deviation, rad/s.
    pub fn sigma_rad_s(&self) -> f64 {
        self.sigma_rad_s
    }

    /// The white noise's generator, where the draws so far have left it (for the lane kernels,
    /// which draw the normals of several records at once, [`crate::model::rng::normals`]).
    pub(crate) fn generator(&self) -> &Xoshiro256pp {
        &self.rng
    }

    /// Sets the white noise's generator to where lane draws have left it.
    pub(crate) fn set_generator(&mut self, g: Xoshiro256pp) {
        self.rng = g;
    }

    /// The standard normals `z` of the next sample (the same draws as [`Self::next_error`] would
    /// use: `d_omega = systematic + sigma z`); for consumers that fold the affine map into theirs.
    #[inline(always)]
    pub fn next_normals(&mut self) -> Vector3<f64> {
        Vector3::new(
            StandardNormal.sample(&mut self.rng),
            StandardNormal.sample(&mut self.rng),
            StandardNormal.sample(&mut self.rng),
        )
    }

    /// The next sample's error `d_omega`, rad/s, body axes.
    #[inline(always)]
    pub fn next_error(&mut self) -> Vector3<f64> {
        if self.colored.is_some() {
            let n = self.next_noise();
            return self.systematic + n.white * self.sigma_rad_s + n.other;
        }
        if self.sigma_rad_s == 0.0 {
            return self.systematic;
        }
        self.systematic + self.next_normals() * self.sigma_rad_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::coefficients::Misalignment;
    use crate::model::streams::Phase;
    use crate::model::turntable::standard_orientations;

    fn site() -> Site {
        crate::model::site::test_site(58.0)
    }

    fn truth() -> GyroErrors {
        GyroErrors {
            scale_factor: [0.01, 0.02, 0.03],
            bias_rad_s: [1e-7, -2e-7, 3e-7],
            misalignment_rad: Misalignment {
                xy: 1e-4,
                ..Default::default()
            },
        }
    }

    fn key(seed: u32) -> StreamKey {
        StreamKey {
            master_seed: 9,
            seed,
            orientation: 1,
            phase: Phase::Autonomous,
            sigma_index: None,
        }
    }

    #[test]
    fn noiseless_record_is_eq_1() {
        let o = standard_orientations()[4];
        let s = site();
        let mut rec = GyroRecord::new(&truth(), &o, &s, 0.0, key(0));
        let wk = o.earth_rate_body(&s);
        let expected = truth().bias() + truth().n_matrix() * wk;
        assert_eq!(rec.next_error(), expected);
    }

    #[test]
    fn accelerometers_measure_gravity_up() {
        let s = site();
        for o in standard_orientations() {
            let f = accelerometer(&o, &s);
            assert!((o.c_b_n * f - Vector3::new(0.0, s.gravity_m_s2, 0.0)).norm() < 1e-14);
        }
    }

    #[test]
    fn noise_has_the_configured_moments() {
        // Mean within 5 standard errors, variance within 5 % over 3 x 200 000 draws.
        let o = standard_orientations()[0];
        let s = site();
        let sigma = 1e-7;
        let mut rec = GyroRecord::new(&truth(), &o, &s, sigma, key(1));
        let sys = truth().systematic_error(&o.earth_rate_body(&s));
        let n = 200_000;
        let mut sum = Vector3::zeros();
        let mut sq = Vector3::zeros();
        for _ in 0..n {
            let e = (rec.next_error() - sys) / sigma;
            sum += e;
            sq += e.component_mul(&e);
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean.component_mul(&mean);
        for i in 0..3 {
            assert!(mean[i].abs() < 5.0 / (n as f64).sqrt(), "mean {mean}");
            assert!((var[i] - 1.0).abs() < 0.05, "var {var}");
        }
    }

    #[test]
    fn records_are_reproducible_and_distinct() {
        let o = standard_orientations()[0];
        let s = site();
        let draw = |seed| {
            let mut r = GyroRecord::new(&truth(), &o, &s, 1e-7, key(seed));
            (0..100).map(|_| r.next_error()).collect::<Vec<_>>()
        };
        assert_eq!(draw(1), draw(1));
        assert_ne!(draw(1), draw(2));
    }
}
