//! The cells of a run: its estimates grouped by (noise level, extra axes, pass, method, solver,
//! quantity), each with its truth and its per-seed estimates and errors.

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
/// Cells are ordered as the tables are: by grid index, axis values, pass, then the spellings of
/// method, solver and quantity (so `D_xy` before `dk_x`), which is the order of every list of
/// the report.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize)]
pub struct CellKey {
    /// Index of the noise level in the grid.
    pub sigma_index: u32,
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

impl Ord for CellKey {
    fn cmp(&self, o: &Self) -> Ordering {
        (self.sigma_index, &self.axes, self.pass)
            .cmp(&(o.sigma_index, &o.axes, o.pass))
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
    /// The cell as the text report names it: `sigma[0] axis_x=1 pass 2 paper closed-form dk_x`.
    pub(super) fn label(&self) -> String {
        let mut s = format!("sigma[{}]", self.sigma_index);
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
    pub sigma_rad_s: f64,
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
            sigma_index: r.sigma_index,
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
            sigma_rad_s: r.sigma_rad_s,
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
