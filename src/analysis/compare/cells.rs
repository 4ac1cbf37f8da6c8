//! The cells of a run: its estimates grouped by (noise level, extra axes, pass, method, solver,
//! quantity), each with its truth and its per-seed estimates and errors. A grid point is keyed
//! by its values (sigma and every axis value), never by its index in the grid, so that two runs
//! whose grids differ pair only the points they share.

use std::cmp::Ordering;
use std::collections::BTreeMap;
use std::fmt::Write;

use serde::Serialize;

use crate::config::named;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::spec::Method;
use crate::store::tables::{AxisColumn, EstimateRow, by_spelling};

/// The identity of a cell.
///
/// Cells are ordered by sigma, axis values, pass, then the spellings of method, solver and
/// quantity (so `D_xy` before `dk_x`), which is the order of every list of the report. Two
/// sigmas are the same noise level when they are the same double.
#[derive(Debug, Clone, Serialize)]
pub struct CellKey {
    /// The white-noise level of the grid point, rad/s.
    pub sigma_rad_s: f64,
    /// `(column, value)` of every `axis_*` column, in column-name order.
    pub axes: Vec<(String, String)>,
    /// Feedback pass.
    pub pass: u32,
    /// Identification method.
    #[serde(with = "named")]
    pub method: Method,
    /// Solver.
    #[serde(with = "named")]
    pub solver: Solver,
    /// Estimated quantity.
    #[serde(with = "named")]
    pub quantity: Quantity,
}

impl PartialEq for CellKey {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}

impl Eq for CellKey {}

impl Ord for CellKey {
    fn cmp(&self, o: &Self) -> Ordering {
        self.sigma_rad_s
            .total_cmp(&o.sigma_rad_s)
            .then_with(|| (&self.axes, self.pass).cmp(&(&o.axes, o.pass)))
            .then_with(|| by_spelling(self.method, o.method))
            .then_with(|| by_spelling(self.solver, o.solver))
            .then_with(|| by_spelling(self.quantity, o.quantity))
    }
}

impl PartialOrd for CellKey {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl CellKey {
    /// The cell as the text report names it: `sigma=1e-7 axis_x=1 pass 2 paper closed-form dk_x`.
    pub(super) fn label(&self) -> String {
        let mut s = format!("sigma={:e}", self.sigma_rad_s);
        for (k, v) in &self.axes {
            let _ = write!(s, " {k}={v}");
        }
        let _ = write!(
            s,
            " pass {} {} {} {}",
            self.pass, self.method, self.solver, self.quantity
        );
        s
    }
}

/// One side's data of a cell.
#[derive(Debug, Clone, Default)]
pub(super) struct Side {
    pub truth: f64,
    /// Truths disagree between seeds (a broken table).
    pub truth_varies: bool,
    /// seed -> (estimate, abs_error)
    pub seeds: BTreeMap<u32, (f64, f64)>,
}

impl Side {
    /// The per-seed errors `abs_error`, in seed order.
    pub fn errors(&self) -> Vec<f64> {
        self.seeds.values().map(|v| v.1).collect()
    }
}

/// Why a cell cannot be compared (the text is the report's `reason`).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub(super) enum Incomparable {
    /// The cell is in one run only (`"baseline"` or `"candidate"`).
    #[error("only in the {0}")]
    OnlyIn(&'static str),
    /// The truth differs between the seeds of one run.
    #[error("the truth differs between seeds of one run (a damaged table)")]
    TruthVaries,
    /// The runs have different truths.
    #[error("different truth: baseline {baseline:e}, candidate {candidate:e}")]
    DifferentTruth {
        /// The baseline's truth.
        baseline: f64,
        /// The candidate's truth.
        candidate: f64,
    },
    /// A run has fewer than two seeds.
    #[error("too few seeds for a test: baseline {baseline}, candidate {candidate} (need 2 each)")]
    TooFewSeeds {
        /// The baseline's seeds.
        baseline: usize,
        /// The candidate's seeds.
        candidate: usize,
    },
}

/// Groups the estimates of a run into cells; `axes` are the table's `axis_*` columns.
pub(super) fn group(rows: &[EstimateRow], axes: &[AxisColumn]) -> BTreeMap<CellKey, Side> {
    let mut cells: BTreeMap<CellKey, Side> = BTreeMap::new();
    let mut axes: Vec<&AxisColumn> = axes.iter().collect();
    axes.sort_by(|a, b| a.name.cmp(&b.name));
    for (i, r) in rows.iter().enumerate() {
        let key = CellKey {
            sigma_rad_s: r.sigma_rad_s,
            axes: axes
                .iter()
                .map(|a| (a.name.clone(), a.values[i].clone()))
                .collect(),
            pass: r.pass,
            method: r.method,
            solver: r.solver,
            quantity: r.quantity,
        };
        let side = cells.entry(key).or_insert_with(|| Side {
            truth: r.truth,
            ..Side::default()
        });
        side.truth_varies |= side.truth != r.truth;
        side.seeds.insert(r.seed, (r.estimate, r.abs_error));
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(seed: u32, quantity: Quantity, truth: f64, estimate: f64) -> EstimateRow {
        EstimateRow {
            sigma_index: 0,
            sigma_rad_s: 1e-7,
            arw_rad_sqrt_s: 1e-8,
            seed,
            pass: 0,
            method: Method::Paper,
            solver: Solver::ClosedForm,
            quantity,
            truth,
            estimate,
            abs_error: estimate - truth,
            rel_error: (truth != 0.0).then(|| (estimate - truth) / truth),
            filter_std: None,
            axes: Vec::new(),
        }
    }

    #[test]
    fn cells_key_on_every_axis_column() {
        let rows = vec![
            row(0, Quantity::DkX, 1.0, 1.1),
            row(0, Quantity::DkX, 1.0, 1.2),
        ];
        let axes = vec![
            AxisColumn {
                name: "axis_rate_hz".into(),
                values: vec!["50".into(), "100".into()],
            },
            AxisColumn {
                name: "axis_alignment".into(),
                values: vec!["reference".into(), "reference".into()],
            },
        ];
        let cells = group(&rows, &axes);
        assert_eq!(cells.len(), 2, "the two rate values are two cells");
        let key = cells.keys().next().unwrap();
        // Sorted by column name.
        assert_eq!(key.axes[0].0, "axis_alignment");
        assert_eq!(key.axes[1].0, "axis_rate_hz");
    }

    #[test]
    fn grid_points_are_keyed_by_sigma_never_by_index() {
        let mut a = row(0, Quantity::DkX, 1.0, 1.1);
        a.sigma_index = 3;
        let mut b = row(1, Quantity::DkX, 1.0, 1.2);
        b.sigma_index = 0;
        // The same noise level at two grid indices is one cell ...
        assert_eq!(group(&[a.clone(), b.clone()], &[]).len(), 1);
        // ... and two levels at the same index are two.
        b.sigma_index = 3;
        b.sigma_rad_s = 2e-7;
        let cells = group(&[a, b], &[]);
        let sigmas: Vec<f64> = cells.keys().map(|k| k.sigma_rad_s).collect();
        assert_eq!(sigmas, [1e-7, 2e-7]);
    }

    #[test]
    fn a_varying_truth_within_a_run_is_detected() {
        let rows = vec![
            row(0, Quantity::DkX, 1.0, 1.1),
            row(1, Quantity::DkX, 2.0, 1.2),
        ];
        let cells = group(&rows, &[]);
        assert!(cells.values().next().unwrap().truth_varies);
    }

    #[test]
    fn cells_sort_by_the_spellings_as_the_tables_do() {
        let rows = vec![
            row(0, Quantity::DkX, 1.0, 1.1),
            row(0, Quantity::WnX, 1.0, 1.1),
            row(0, Quantity::DXy, 1.0, 1.1),
        ];
        let order: Vec<&str> = group(&rows, &[])
            .keys()
            .map(|k| k.quantity.name())
            .collect();
        assert_eq!(order, ["D_xy", "dk_x", "w_nx"]);
    }
}
