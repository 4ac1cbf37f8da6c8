//! The plan of a sweep: its units in a fixed order, and the experiment of each grid point.
//!
//! A *unit* is one (grid point, seed) pair ([`UnitNoise`]); its numbers are a pure function of
//! its key and of the configuration, so the plan fixes the results whatever the scheduling.
//!
//! A unit's *cost* is its IMU steps ([`costs`]): grid points of a longer duration or a higher
//! rate cost more. Shards balance it (`crate::store::shard`), and the scheduler is handed the
//! units longest first ([`longest_first`]) so that no long unit starts last while the other
//! cores idle; the order changes no number.

use crate::config::Config;
use crate::model::chain::Chain;
use crate::model::experiment::{RunError, UnitNoise};
use crate::model::polyfit::Fits;

/// The units of a sweep, in a fixed order: grid point (`sigma_index`) major, then seed.
pub fn units(cfg: &Config) -> Vec<UnitNoise> {
    cfg.points
        .iter()
        .enumerate()
        .flat_map(|(i, point)| {
            (0..cfg.seeds).map(move |seed| UnitNoise {
                sigma_index: i as u32,
                sigma_rad_s: point.level.sigma_rad_s,
                seed,
            })
        })
        .collect()
}

/// The cost of each of `units`, in its order: its IMU steps (every pass of every orientation).
pub fn costs(cfg: &Config, units: &[UnitNoise]) -> Vec<u64> {
    units
        .iter()
        .map(|u| cfg.spec(u.sigma_index as usize).steps_per_unit())
        .collect()
}

/// `units` in the order to start them: the costliest first, units of equal cost in the given
/// order (a stable sort, so the order is a function of the configuration only).
pub fn longest_first(cfg: &Config, mut units: Vec<UnitNoise>) -> Vec<UnitNoise> {
    units.sort_by_cached_key(|u| {
        std::cmp::Reverse(cfg.spec(u.sigma_index as usize).steps_per_unit())
    });
    units
}

/// The experiment of every grid point, indexed as the units' `sigma_index`; the points of one
/// timing share their polynomial fits.
pub fn experiments(cfg: &Config) -> Result<Vec<Chain>, RunError> {
    experiments_with_fits(cfg, &mut Fits::default())
}

/// [`experiments`], their fits taken from `fits` and those set up added to it (for the
/// prediction plan of the same sweep, [`crate::analysis::predict::summary_predictions_with`]).
pub fn experiments_with_fits(cfg: &Config, fits: &mut Fits) -> Result<Vec<Chain>, RunError> {
    cfg.points
        .iter()
        .map(|p| Chain::with_fits(&p.spec, fits))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 14: the costliest units start first; equal costs keep the planned order.
    #[test]
    fn longest_units_come_first_and_ties_keep_the_plan_order() {
        let text = crate::config::PAPER_TOML.replace(
            "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 9 }",
            "sigma_rad_s = [1e-8]",
        ) + "[[axis]]\nname = \"t\"\nkeys = [\"run.autonomous_s\"]\nvalues = [60, 600, 120]\n";
        let text = text.replace("seeds = 32", "seeds = 2");
        let cfg = Config::from_toml(&text, "t").unwrap();
        let planned = units(&cfg);
        let c = costs(&cfg, &planned);
        assert_eq!(c.len(), 6);
        assert_eq!(c[2], 10 * c[0], "600 s costs ten times 60 s");
        let order: Vec<(u32, u32)> = longest_first(&cfg, planned)
            .iter()
            .map(|u| (u.sigma_index, u.seed))
            .collect();
        assert_eq!(order, [(1, 0), (1, 1), (2, 0), (2, 1), (0, 0), (0, 1)]);
    }
}
