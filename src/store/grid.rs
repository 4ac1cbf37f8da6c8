//! The grid of a sweep and the cost of each of its points, as `sweep.json` and `manifest.json`
//! record it (issue 14): which experiment each grid point is (its noise level and its axes'
//! values) and what one of its units costs.
//!
//! The cost is counted as the time estimate and the scheduler count it
//! (`crate::engine::plan::costs`): the IMU steps of one unit, every pass of every orientation
//! (`passes x orientations x (autonomous samples + alignment samples with "sensors")`), which is
//! what a unit's run time is proportional to. A point's `imu_steps` is that times the seeds.
//!
//! Points are listed in grid order (`sigma_index`: noise levels slowest, then the axes, the first
//! axis slowest); each point's `axis_values` are in the order of `axes` (the sweep file's), in the
//! values' own types (a number, a boolean, a string), as in the tables' `axis_<name>` columns.

use serde::{Deserialize, Serialize};

use crate::config::{AxisValue, Config};

/// One grid point and its cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointCost {
    /// Its index, the tables' `sigma_index`.
    pub point: u32,
    /// Its white-noise level, rad/s per sample.
    pub sigma_rad_s: f64,
    /// The value of each axis of [`GridListing::axes`], in that order (empty without axes).
    pub axis_values: Vec<AxisValue>,
    /// IMU steps of one unit (one seed) of this point.
    pub imu_steps_per_unit: u64,
    /// Orientation runs (tasks) of one unit.
    pub tasks_per_unit: u64,
    /// IMU steps of all its seeds.
    pub imu_steps: u64,
}

/// The grid of a sweep: its shape, its total cost and every point's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridListing {
    /// The axes beyond sigma, by name (the columns `axis_<name>`), in the file's order.
    pub axes: Vec<String>,
    /// White-noise levels.
    pub noise_levels: usize,
    /// Combinations of the axes' values (1 without axes).
    pub axis_combinations: usize,
    /// Seeds per grid point.
    pub seeds: u32,
    /// Units: points x seeds.
    pub units: u64,
    /// IMU steps of the whole sweep: the sum of the points' `imu_steps`.
    pub imu_steps: u64,
    /// Every grid point, in grid order.
    pub points: Vec<PointCost>,
}

impl GridListing {
    /// The grid of `cfg`.
    pub fn of(cfg: &Config) -> Self {
        let seeds = u64::from(cfg.seeds);
        let points: Vec<PointCost> = cfg
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let per_unit = p.spec.steps_per_unit();
                PointCost {
                    point: i as u32,
                    sigma_rad_s: p.level.sigma_rad_s,
                    axis_values: p.axis_values.clone(),
                    imu_steps_per_unit: per_unit,
                    tasks_per_unit: p.spec.tasks_per_unit(),
                    imu_steps: per_unit * seeds,
                }
            })
            .collect();
        let axis_combinations: usize = cfg.axes.iter().map(|a| a.steps.len()).product();
        Self {
            axes: cfg.axes.iter().map(|a| a.name.clone()).collect(),
            noise_levels: points.len() / axis_combinations.max(1),
            axis_combinations,
            seeds: cfg.seeds,
            units: points.len() as u64 * seeds,
            imu_steps: points.iter().map(|p| p.imu_steps).sum(),
            points,
        }
    }

    /// The points of the first noise level: one per combination of the axes' values (the cost
    /// of a point does not depend on its noise level).
    pub fn combinations(&self) -> &[PointCost] {
        &self.points[..self.axis_combinations.min(self.points.len())]
    }

    /// `name = value, ...` of a point's axes (empty without axes).
    pub fn describe(&self, point: &PointCost) -> String {
        self.axes
            .iter()
            .zip(&point.axis_values)
            .map(|(n, v)| format!("{n} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2 noise levels x (alignment 2 x duration 2), 3 seeds: the costs from the durations
    /// and the alignment, counted independently of `steps_per_unit`.
    #[test]
    fn the_listing_gives_every_point_its_values_and_its_cost() {
        let text = include_str!("../../sweeps/smoke.toml")
            .replace(
                "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 3 }",
                "sigma_rad_s = [1e-8, 1e-7]",
            )
            .replace("seeds = 4", "seeds = 3")
            .replace(
                "autonomous_s = 120.0",
                "alignment_s = 20.0\nautonomous_s = 120.0",
            )
            + "[[axis]]\nname = \"alignment\"\nkeys = [\"run.alignment\"]\nvalues = [\"reference\", \"sensors\"]\n\
               [[axis]]\nname = \"t_s\"\nkeys = [\"run.autonomous_s\"]\nvalues = [120, 600]\n";
        let cfg = Config::from_toml(&text, "t").unwrap();
        let g = GridListing::of(&cfg);
        assert_eq!(g.axes, ["alignment", "t_s"]);
        assert_eq!((g.noise_levels, g.axis_combinations, g.seeds), (2, 4, 3));
        assert_eq!(g.points.len(), 8);
        assert_eq!(g.units, 24);
        // smoke: 50 Hz, 12 orientations, iterations = 2 (3 passes).
        let rate = cfg.raw.imu.rate_hz;
        let passes = u64::from(cfg.raw.identification.iterations) + 1;
        let k = 12 * passes;
        let mut total = 0;
        for p in &g.points {
            let combo = p.point as usize % 4;
            let (sensors, t) = (combo / 2 == 1, [120.0, 600.0][combo % 2]);
            assert_eq!(
                p.axis_values,
                [
                    AxisValue::Text(["reference", "sensors"][combo / 2].into()),
                    AxisValue::Number(t)
                ]
            );
            let samples = (t * rate) as u64 + if sensors { (20.0 * rate) as u64 } else { 0 };
            assert_eq!(p.imu_steps_per_unit, k * samples, "{p:?}");
            total += 3 * k * samples;
            assert_eq!(p.tasks_per_unit, k);
            assert_eq!(p.imu_steps, 3 * p.imu_steps_per_unit);
            assert_eq!(p.sigma_rad_s, [1e-8, 1e-7][p.point as usize / 4]);
        }
        assert_eq!(g.imu_steps, total);
        assert_eq!(g.combinations().len(), 4);
        assert_eq!(
            g.describe(&g.points[3]),
            "alignment = \"sensors\", t_s = 600"
        );
        // JSON: the values in their own types, and back.
        let json = serde_json::to_value(&g).unwrap();
        assert_eq!(
            json["points"][3]["axis_values"],
            serde_json::json!(["sensors", 600.0])
        );
        assert_eq!(serde_json::from_value::<GridListing>(json).unwrap(), g);
    }

    #[test]
    fn a_sweep_without_axes_lists_its_noise_levels() {
        let cfg = Config::paper();
        let g = GridListing::of(&cfg);
        assert!(g.axes.is_empty());
        assert_eq!(g.axis_combinations, 1);
        assert_eq!(g.noise_levels, cfg.points.len());
        assert_eq!(g.combinations().len(), 1);
        assert!(g.points.iter().all(|p| p.axis_values.is_empty()));
        assert_eq!(g.describe(&g.points[0]), "");
    }
}
