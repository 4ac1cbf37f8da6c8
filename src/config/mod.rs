//! Configuration: the sweep file (TOML), parsed strictly, then validated and converted once to
//! internal units, as a grid of model specifications.
//!
//! Two layers, as in ripgrep's flags: [`RawConfig`] ([`raw`]) is exactly what the file says
//! (serde, unknown keys rejected, defaults filled in) and is what the manifest records as the
//! resolved configuration; [`Config`] is the validated form: one
//! [`ExperimentSpec`] per grid point ([`GridPoint`]), in radians, rad/s and sample counts, which
//! is all the numerical code sees. Every validation error names the key, the value and the
//! reason ([`ConfigError`]). The keys and their units are documented in `docs/configuration.md`.

pub mod axes;
pub mod error;
pub mod named;
mod noise;
pub mod raw;
mod sequence;
mod validate;

use std::path::Path;

pub use axes::Axis;
pub use error::ConfigError;
pub use raw::*;
pub use validate::{MAX_DEGREE, MAX_ITERATIONS, MAX_RATE_HZ, MAX_SAMPLES};

use crate::model::names::Named;
use crate::model::spec::{ExperimentSpec, Method, Scheme};

/// The paper's experiment, embedded: what `fogcal verify` uses without a file.
pub const PAPER_TOML: &str = include_str!("../../sweeps/paper.toml");
/// The default sweep, embedded: what `fogcal run` (and `cargo run --release`) uses without a file.
pub const DEFAULT_TOML: &str = include_str!("../../sweeps/default.toml");

/// One point of the noise grid, in both units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseLevel {
    /// Per-sample standard deviation of the white gyro noise, rad/s.
    pub sigma_rad_s: f64,
    /// The same as angle random walk, rad/sqrt(s).
    pub arw_rad_sqrt_s: f64,
}

/// One grid point of a sweep: its white-noise level, the values of the axes, and the
/// experiment they make.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPoint {
    /// The white noise of the point's units.
    pub level: NoiseLevel,
    /// The value of each axis of [`Config::axes`] in the tables (empty without axes).
    pub axis_values: Vec<AxisValue>,
    /// Everything else the experiment needs.
    pub spec: ExperimentSpec,
}

/// The validated configuration: a grid of experiments.
#[derive(Debug, Clone)]
pub struct Config {
    /// The file as written (defaults filled in).
    pub raw: RawConfig,
    /// The sweep's name (`results/<name>/`).
    pub name: String,
    /// The grid points: sigma levels (slowest) x the combinations of [`Self::axes`] (first axis
    /// slowest); `sigma_index` in the tables and units indexes this list.
    pub points: Vec<GridPoint>,
    /// The sweep axes beyond sigma (none: the grid is the sigma grid).
    pub axes: Vec<Axis>,
    /// Seeds per grid point.
    pub seeds: u32,
    /// The master seed of every random stream.
    pub master_seed: u64,
}

impl RawConfig {
    /// Parse TOML text strictly (no validation of values); `origin` names the source in messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.to_string(),
            message: error::with_suggestion(e.to_string()),
        })
    }

    /// Read and parse a file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
            path: path.to_path_buf(),
            source: e,
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }
}

impl Config {
    /// Parse and validate TOML text; `origin` names the source in messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        Self::validate(RawConfig::from_toml(text, origin)?)
    }

    /// Read, parse and validate a file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Self::validate(RawConfig::from_file(path)?)
    }

    /// The embedded paper experiment.
    pub fn paper() -> Self {
        Self::from_toml(PAPER_TOML, "sweeps/paper.toml (embedded)")
            .expect("embedded paper.toml is valid")
    }

    /// Validate a raw configuration and convert it to internal units, point by point: the file
    /// of each combination of the axes' steps is validated as a file of its own.
    pub fn validate(raw: RawConfig) -> Result<Self, ConfigError> {
        validate::name(&raw.name)?;
        let axes = axes::validate_axes(&raw)?;
        let combos = axes::axis_combinations(&axes);
        let mut experiments = Vec::with_capacity(combos.len());
        for (i, combo) in combos.iter().enumerate() {
            let at = |e| axes::at_point(e, i, &axes, combo);
            let point_raw = axes::raw_at(&raw, &axes, combo)?;
            experiments.push(experiment(&point_raw).map_err(at)?);
        }
        let levels = experiments.first().map_or(0, |(levels, _)| levels.len());
        let mut points = Vec::with_capacity(levels * combos.len());
        for level in 0..levels {
            for (combo, (point_levels, spec)) in combos.iter().zip(&experiments) {
                points.push(GridPoint {
                    level: point_levels[level],
                    axis_values: axes
                        .iter()
                        .zip(combo)
                        .map(|(a, &s)| a.value(s).clone())
                        .collect(),
                    spec: spec.clone(),
                });
            }
        }
        Ok(Self {
            name: raw.name.clone(),
            points,
            axes,
            seeds: raw.noise.seeds,
            master_seed: raw.noise.master_seed,
            raw,
        })
    }

    /// The experiment of grid point `point`.
    pub fn spec(&self, point: usize) -> &ExperimentSpec {
        &self.points[point].spec
    }

    /// The white-noise levels of the grid points, in grid order.
    pub fn levels(&self) -> impl Iterator<Item = NoiseLevel> + '_ {
        self.points.iter().map(|p| p.level)
    }

    /// The `axis_<name>` columns and values of grid point `point` (empty without axes).
    pub fn axis_columns(&self, point: usize) -> Vec<(String, AxisValue)> {
        self.axes
            .iter()
            .zip(&self.points[point].axis_values)
            .map(|(a, v)| (a.column(), v.clone()))
            .collect()
    }
}

/// The white-noise levels and the experiment of one file (of one grid point).
fn experiment(raw: &RawConfig) -> Result<(Vec<NoiseLevel>, ExperimentSpec), ConfigError> {
    let mut spec = base_spec(raw)?;
    let levels = noise::levels(&raw.noise, spec.rate_hz)?;
    if raw.noise.seeds == 0 {
        return Err(error::err("noise.seeds", 0, "must be at least 1"));
    }
    spec.noise_model = noise::noise_model(&raw.noise)?;
    Ok((levels, spec))
}

/// Everything but the noise grid: the experiment every grid point starts from (white noise).
fn base_spec(raw: &RawConfig) -> Result<ExperimentSpec, ConfigError> {
    let site = validate::site(&raw.site, raw.run.yaw_reset)?;
    let truth = validate::truth(&raw.truth)?;
    let orientations = validate::orientations(&raw.table)?;
    let rate_hz = validate::rate(&raw.imu)?;
    let sequence = sequence::sequence(&raw.table, raw.kalman.as_ref(), rate_hz)?;
    let scheme = raw.table.scheme();
    let methods = scheme_methods(raw, scheme)?;
    let (timing, id) = match scheme {
        Scheme::Static => {
            let timing = validate::timing(&raw.imu, &raw.run)?;
            let id = validate::identification(
                &raw.identification,
                timing.autonomous_samples,
                &site,
                &orientations,
            )?;
            (timing, id)
        }
        Scheme::Sequence => (
            validate::sequence_timing(&raw.imu, &raw.run)?,
            validate::sequence_identification(&raw.identification)?,
        ),
    };
    let accelerometer = validate::accelerometer(
        &raw.truth,
        match &sequence {
            // The traditional method's accelerometer fit runs over the dwell positions.
            Some(s) => s.positions(),
            None => orientations.clone(),
        }
        .as_slice(),
    )?;
    Ok(ExperimentSpec {
        site,
        truth,
        accelerometer,
        orientations,
        sequence,
        rate_hz: timing.rate_hz,
        alignment: timing.alignment,
        alignment_samples: timing.alignment_samples,
        autonomous_s: timing.autonomous_s,
        autonomous_samples: timing.autonomous_samples,
        yaw_reset: raw.run.yaw_reset,
        methods,
        solver: id.solver,
        polynomial_degree: id.polynomial_degree,
        iterations: id.iterations,
        feedback: id.feedback,
        noise_model: crate::model::noise::NoiseModel::white(),
        master_seed: raw.noise.master_seed,
        common_random_numbers: raw.noise.common_random_numbers,
    })
}

/// The configured methods that run on `scheme`. A method of the other scheme is an error,
/// unless an axis sweeps `table.scheme` (then each grid point keeps the methods of its scheme).
fn scheme_methods(raw: &RawConfig, scheme: Scheme) -> Result<Vec<Method>, ConfigError> {
    let Some(listed) = &raw.identification.methods else {
        return Ok(scheme.methods().to_vec());
    };
    let swept = raw
        .axis
        .iter()
        .any(|a| a.keys.iter().any(|k| k == "table.scheme"));
    let mut kept = Vec::with_capacity(listed.len());
    for &m in listed {
        if scheme.methods().contains(&m) {
            kept.push(m);
        } else if !swept {
            return Err(error::err(
                "identification.methods",
                format!("{:?}", m.spelling()),
                format!(
                    "does not run on the {} scheme (table.scheme = {:?}: {})",
                    scheme.spelling(),
                    scheme.spelling(),
                    spelled(scheme.methods())
                ),
            ));
        }
    }
    if kept.is_empty() && !listed.is_empty() {
        return Err(error::err(
            "identification.methods",
            spelled(listed),
            format!(
                "none runs on the {} scheme of this grid point ({})",
                scheme.spelling(),
                spelled(scheme.methods())
            ),
        ));
    }
    Ok(kept)
}

fn spelled(methods: &[Method]) -> String {
    methods
        .iter()
        .map(|m| format!("{:?}", m.spelling()))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests;
