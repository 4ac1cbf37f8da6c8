//! The Allan analysis of `fogcal allan`: one gyro record, simulated or recorded, to its table
//! rows (deviation, interval, EDF, fitted terms) and the fitted noise of each axis.
//!
//! **Simulated** (`fogcal allan CONFIG`): the sweep's own record, the gyro triad resting in the
//! first table orientation, seed 0, the autonomous-phase stream of the chosen grid point, the
//! configured noise model ([`crate::model::noise`]), at `imu.rate_hz`, for `duration_s` seconds.
//! The table does not rotate, and the systematic error `C_d + N_d omega_k` (a constant, known
//! exactly) is subtracted from each sample, so the record is the noise alone; quantization still
//! acts on the full output (Earth rate and systematic error included), as in the sweep. The rows
//! carry the theory of each configured model beside the measurement and the fit. The samples can
//! be handed to a sink as they are made (`fogcal allan CONFIG --record FILE`).
//!
//! **Recorded** (`fogcal allan --input FILE`): two passes over the file, the first to check the
//! sampling and measure the deterministic part ([`super::record`]), the second to stream the
//! noise into the estimators; no theory.
//!
//! Either way the record streams once through [`super::stream`] (bounded memory), the averaging
//! times are log-spaced, [`TAUS_PER_DECADE`] per decade, up to half the longest segment, and each
//! axis is fitted by [`super::fit`]. Pure numerics: the caller writes the rows and the figure.

use crate::config::Config;
use crate::model::imu::GyroRecord;
use crate::model::streams::{Phase, StreamKey};
use crate::store::gyro_record::{RecordError, RecordReader, Unit};
use crate::store::tables::AllanRow;

use super::TauSpacing;
use super::confidence::{NoiseType, ONE_SIGMA, interval};
use super::fit::{AxisFit, Curve, FitError, fit_axis};
use super::record::{RecordCheckError, Sampling, Survey, stream_noise, survey};
use super::stream::{Accumulator, AvarSum, ClusterPlan, plan};
use super::theory::{NoiseTerms, Term};

/// Log-spaced averaging times, this many per decade.
pub const TAUS_PER_DECADE: u32 = 10;
/// Largest simulated record, samples (the table counts clusters in 32 bits).
pub const MAX_SIMULATED_SAMPLES: f64 = u32::MAX as f64;
/// Samples simulated (and handed to the estimators and the sink) at a time.
const SIM_BLOCK: usize = 1 << 16;

/// Why an Allan analysis cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum AllanError {
    /// `--point` outside the grid.
    #[error("--point {0}: the noise grid has {1} points (0..={max})", max = .1 - 1)]
    Point(usize, usize),
    /// `--duration-s` outside the range.
    #[error(
        "--duration-s {0}: {1:.3e} samples at {2} Hz; give a duration of 5 to {max:.3e} samples",
        max = MAX_SIMULATED_SAMPLES
    )]
    Duration(f64, f64, f64),
    /// The record is unreadable or badly sampled.
    #[error(transparent)]
    Record(#[from] RecordCheckError),
    /// The record sink failed (`--record`).
    #[error(transparent)]
    Sink(#[from] RecordError),
    /// An axis cannot be fitted (a constant record).
    #[error("axis {axis}: {source}; is the record constant?")]
    Fit {
        /// x, y or z.
        axis: &'static str,
        /// Why.
        source: FitError,
    },
}

/// Where the record came from.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// A file.
    Recorded {
        /// The file.
        path: String,
        /// Its unit.
        unit: Unit,
        /// The first pass's findings.
        survey: Survey,
    },
    /// The sweep's simulated record.
    Simulated {
        /// The sweep's name.
        sweep: String,
        /// The grid point.
        point: usize,
        /// Its sample rate, Hz.
        rate_hz: f64,
        /// The record's length, s.
        duration_s: f64,
    },
}

/// The analysis of one record.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Where the record came from.
    pub origin: Origin,
    /// Sample interval, s.
    pub dt_s: f64,
    /// Samples per axis.
    pub samples: u64,
    /// Samples per segment.
    pub segments: Vec<usize>,
    /// The mean rate per axis (after the known systematic error, for a simulated record), rad/s.
    pub mean_rad_s: [f64; 3],
    /// The linear trend removed per axis, rad/s^2 (recorded with `detrend`).
    pub slope_rad_s2: Option<[f64; 3]>,
    /// The averaging times.
    pub plans: Vec<ClusterPlan>,
    /// The fit of each axis.
    pub fits: Vec<AxisFit>,
    /// The configured noise of each axis (simulated).
    pub configured: Option<[NoiseTerms; 3]>,
    /// The table.
    pub rows: Vec<AllanRow>,
}

impl Analysis {
    /// The averaging time of plan `i`, s.
    pub fn tau(&self, i: usize) -> f64 {
        self.plans[i].m as f64 * self.dt_s
    }
}

/// The analysis of a recorded record.
pub fn analyse_recorded(
    reader: &RecordReader,
    sampling: &Sampling,
) -> Result<Analysis, AllanError> {
    let s = survey(reader, sampling)?;
    let segments: Vec<usize> = s.segments.iter().map(|g| g.samples as usize).collect();
    let longest = segments.iter().copied().max().unwrap_or(0);
    let plans = plan(longest, TauSpacing::PerDecade(TAUS_PER_DECADE));
    let mut axes: [Accumulator; 3] = std::array::from_fn(|_| Accumulator::new(&plans));
    stream_noise(reader, &s, &mut axes)?;
    let sums = axes.map(Accumulator::finish);
    let origin = Origin::Recorded {
        path: reader.path().display().to_string(),
        unit: reader.layout().unit,
        survey: s.clone(),
    };
    conclude(
        origin,
        Measured {
            dt_s: s.dt_s,
            samples: s.samples,
            segments,
            mean_rad_s: s.mean_rad_s,
            slope_rad_s2: s.slope_rad_s2,
            plans,
            sums,
        },
        None,
    )
}

/// The configured noise of axis `i` of a grid point as Allan variance terms.
fn configured_terms(cfg: &Config, point: usize) -> [NoiseTerms; 3] {
    let p = &cfg.points[point];
    let model = &p.spec.noise_model;
    std::array::from_fn(|i| NoiseTerms {
        quantization_rad: model.quantization_rad.map_or(0.0, |q| q[i]),
        arw_rad_sqrt_s: p.level.arw_rad_sqrt_s,
        gm_sigma_rad_s: model.bias_instability.map_or(0.0, |g| g.sigma_rad_s[i]),
        gm_tau_s: model.bias_instability.map_or(1.0, |g| g.tau_s[i]),
        rrw_rad_s_sqrt_s: model.rate_random_walk.map_or(0.0, |k| k[i]),
        rate_ramp_rad_s2: 0.0,
    })
}

/// A sink for the simulated samples: time stamps (s) and the three axes (rad/s).
pub type Tee<'a> = &'a mut dyn FnMut(&[f64], [&[f64]; 3]) -> Result<(), RecordError>;

/// The analysis of the simulated record of grid point `point`, `duration_s` long; `tee` gets
/// every sample as it is made.
pub fn analyse_simulated(
    cfg: &Config,
    point: usize,
    duration_s: f64,
    mut tee: Option<Tee>,
) -> Result<Analysis, AllanError> {
    let p = cfg
        .points
        .get(point)
        .ok_or(AllanError::Point(point, cfg.points.len()))?;
    let (level, spec) = (p.level, &p.spec);
    let samples = duration_s * spec.rate_hz;
    if !(samples.is_finite() && (5.0..=MAX_SIMULATED_SAMPLES).contains(&samples)) {
        return Err(AllanError::Duration(duration_s, samples, spec.rate_hz));
    }
    let n = samples.floor() as usize;
    let key = StreamKey {
        master_seed: spec.master_seed,
        seed: 0,
        orientation: 1,
        phase: Phase::Autonomous,
        sigma_index: (!spec.common_random_numbers).then_some(point as u32),
    };
    let dt = spec.dt();
    let mut rec = GyroRecord::with_model(
        &spec.truth,
        &spec.orientations[0],
        &spec.site,
        level.sigma_rad_s,
        &spec.noise_model,
        dt,
        key,
    );
    let systematic = rec.systematic();
    let plans = plan(n, TauSpacing::PerDecade(TAUS_PER_DECADE));
    let mut axes: [Accumulator; 3] = std::array::from_fn(|_| Accumulator::new(&plans));
    let mut y: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(SIM_BLOCK));
    let mut t = Vec::with_capacity(SIM_BLOCK);
    let mut sum = [0.0; 3];
    for start in (0..n).step_by(SIM_BLOCK) {
        let len = SIM_BLOCK.min(n - start);
        t.clear();
        y.iter_mut().for_each(Vec::clear);
        for k in start..start + len {
            let e = rec.next_error() - systematic;
            t.push(k as f64 * dt);
            for a in 0..3 {
                y[a].push(e[a]);
            }
        }
        if let Some(tee) = tee.as_mut() {
            tee(&t, [&y[0], &y[1], &y[2]])?;
        }
        for a in 0..3 {
            sum[a] += y[a].iter().sum::<f64>();
        }
        let [ax, ay, az] = &mut axes;
        rayon::join(
            || ax.push(&y[0]),
            || rayon::join(|| ay.push(&y[1]), || az.push(&y[2])),
        );
    }
    let origin = Origin::Simulated {
        sweep: cfg.name.clone(),
        point,
        rate_hz: spec.rate_hz,
        duration_s,
    };
    let measured = Measured {
        dt_s: dt,
        samples: n as u64,
        segments: vec![n],
        mean_rad_s: sum.map(|s| s / n as f64),
        slope_rad_s2: None,
        plans,
        sums: axes.map(Accumulator::finish),
    };
    conclude(origin, measured, Some(configured_terms(cfg, point)))
}

/// What the pass measured.
struct Measured {
    dt_s: f64,
    samples: u64,
    segments: Vec<usize>,
    mean_rad_s: [f64; 3],
    slope_rad_s2: Option<[f64; 3]>,
    plans: Vec<ClusterPlan>,
    sums: [Vec<AvarSum>; 3],
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// Fits every axis and builds the rows.
fn conclude(
    origin: Origin,
    m: Measured,
    configured: Option<[NoiseTerms; 3]>,
) -> Result<Analysis, AllanError> {
    let avar: [Vec<f64>; 3] =
        std::array::from_fn(|a| m.sums[a].iter().map(AvarSum::avar).collect());
    let ramp = m.slope_rad_s2.is_none();
    let mut fits = Vec::with_capacity(3);
    for (a, axis) in AXES.iter().enumerate() {
        let curve = Curve {
            dt: m.dt_s,
            plans: &m.plans,
            segments: &m.segments,
            avar: &avar[a],
        };
        fits.push(fit_axis(&curve, ramp).map_err(|source| AllanError::Fit { axis, source })?);
    }
    let rows = rows(&m, &avar, &fits, configured.as_ref());
    Ok(Analysis {
        origin,
        dt_s: m.dt_s,
        samples: m.samples,
        segments: m.segments,
        mean_rad_s: m.mean_rad_s,
        slope_rad_s2: m.slope_rad_s2,
        plans: m.plans,
        fits,
        configured,
        rows,
    })
}

/// The table's name of a noise type.
pub fn noise_name(n: NoiseType) -> &'static str {
    match n {
        NoiseType::WhitePm => "white_pm",
        NoiseType::WhiteFm => "white_fm",
        NoiseType::FlickerFm => "flicker_fm",
        NoiseType::RandomWalkFm => "random_walk_fm",
    }
}

/// The theory columns' order of the configured terms.
const THEORY_TERMS: [Term; 4] = [
    Term::White,
    Term::BiasInstability,
    Term::RateRandomWalk,
    Term::Quantization,
];

fn rows(
    m: &Measured,
    avar: &[Vec<f64>; 3],
    fits: &[AxisFit],
    configured: Option<&[NoiseTerms; 3]>,
) -> Vec<AllanRow> {
    let mut out = Vec::with_capacity(m.plans.len());
    for (j, p) in m.plans.iter().enumerate() {
        let tau = p.m as f64 * m.dt_s;
        let adev: [f64; 3] = std::array::from_fn(|a| avar[a][j].sqrt());
        let bounds: [(f64, f64); 3] =
            std::array::from_fn(|a| interval(adev[a], fits[a].edf[j], ONE_SIGMA));
        let mut fit = [[0.0; 3]; 6];
        for a in 0..3 {
            for (k, &term) in Term::ALL.iter().enumerate() {
                fit[k][a] = fits[a].model.term_avar(term, tau).sqrt();
            }
            fit[5][a] = fits[a].model.avar(tau).sqrt();
        }
        let theory = configured.map(|c| {
            let mut th = [[0.0; 3]; 5];
            for a in 0..3 {
                for (k, &term) in THEORY_TERMS.iter().enumerate() {
                    th[k][a] = c[a].term_avar(term, tau).sqrt();
                }
                th[4][a] = c[a].avar(tau).sqrt();
            }
            th
        });
        let clusters: usize = m.segments.iter().map(|&n| n / p.m).sum();
        out.push(AllanRow {
            tau_s: tau,
            m: p.m as u32,
            stride: p.stride as u32,
            clusters: clusters as u32,
            adev_rad_s: adev,
            adev_lo_rad_s: bounds.map(|b| b.0),
            adev_hi_rad_s: bounds.map(|b| b.1),
            edf: std::array::from_fn(|a| fits[a].edf[j]),
            noise: std::array::from_fn(|a| noise_name(fits[a].noise[j]).to_string()),
            fit_rad_s: fit,
            theory_rad_s: theory,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn theory_terms_match_the_table_order() {
        let names: Vec<&str> = THEORY_TERMS.iter().map(|t| t.name()).collect();
        assert_eq!(names, crate::store::tables::ALLAN_MODELS[..4]);
        let fit: Vec<&str> = Term::ALL.iter().map(|t| t.name()).collect();
        assert_eq!(fit, crate::store::tables::ALLAN_FIT_TERMS[..5]);
    }
}
