//! The inertial measurement unit (module IIB of fig. 1): gyro outputs by eq. (1), ideal
//! accelerometers.
//!
//! Body axes x, y, z. Every gyro sample is the mean rate over one sample interval `dt = 1/rate_hz`:
//! `omega = omega_k + d_omega`, `d_omega = C_d + N_d omega_k + sigma z` with `z` three independent
//! standard normals (Ziggurat, `rand_distr::StandardNormal`) from the record's Xoshiro256++
//! stream ([`crate::streams`]). `sigma` is the per-sample standard deviation, rad/s (the paper's
//! "SKO"); the equivalent angle random walk is `sigma sqrt(dt)` ([`crate::units::sigma_to_arw`]).
//!
//! The table is still, so `omega_k` is constant: a record yields only the error part `d_omega` of
//! each sample, and consumers add the known `omega_k` where they need the full output. This keeps
//! the small errors free of the round-off of the large rate. Draws are consumed x, y, z per sample,
//! in sample order.

use nalgebra::Vector3;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::coefficients::GyroErrors;
use crate::site::Site;
use crate::streams::StreamKey;
use crate::table::Orientation;

/// The ideal accelerometer output of a resting body: `f^b = C_n^b (0, g, 0)`, m/s^2.
pub fn accelerometer(orientation: &Orientation, site: &Site) -> Vector3<f64> {
    orientation.c_n_b() * site.specific_force_nav()
}

/// A stream of gyro errors `d_omega` for one orientation and one record.
#[derive(Debug, Clone)]
pub struct GyroRecord {
    systematic: Vector3<f64>,
    sigma_rad_s: f64,
    rng: Xoshiro256PlusPlus,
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
        }
    }

    /// `C_d + N_d omega_k`: the error without noise, rad/s, body axes.
    pub fn systematic(&self) -> Vector3<f64> {
        self.systematic
    }

    /// The per-sample noise standard deviation, rad/s.
    pub fn sigma_rad_s(&self) -> f64 {
        self.sigma_rad_s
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
        if self.sigma_rad_s == 0.0 {
            return self.systematic;
        }
        self.systematic + self.next_normals() * self.sigma_rad_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coefficients::Misalignment;
    use crate::streams::Phase;
    use crate::table::standard_orientations;

    fn site() -> Site {
        crate::site::test_site(58.0)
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
