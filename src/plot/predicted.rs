//! The prediction of issue 15 in the figures against sigma: the summary's prediction columns
//! by cell, and what the figures say about them.
//!
//! The prediction (`rel_error_std_predicted`) is the first-order **standard deviation** of the
//! estimate about its mean, and the bound (`rel_error_std_bound`) the Cramér-Rao bound on that
//! standard deviation. The figures' solid line is the Monte Carlo **rms** error over seeds, whose
//! expectation is sqrt(mean error^2 + std^2): the two agree where the mean error (a bias: the
//! noiseless error of the pass, e.g. the second order of pass 0) is small beside the spread.
//! So the dashed and dotted lines are drawn as they are, std and bound, and the figure says, from
//! the summary, at how many of its points the mean error is significant (more than
//! [`SIGNIFICANT_SEM`] standard errors from 0), where the rms line lies above the std lines by
//! the bias.

use std::collections::BTreeMap;

use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::spec::Method;
use crate::store::tables::{PredictionColumns, SummaryRow};

/// The key of a summary cell: (grid point, pass, method, solver, quantity).
type CellKey = (u32, u32, Method, Solver, Quantity);

/// A mean error more than this many standard errors from 0 counts as a bias in the figures'
/// note (3: by chance in 0.27 % of the cells of Gaussian errors).
pub const SIGNIFICANT_SEM: f64 = 3.0;

/// The prediction columns of a summary, by cell; empty for a summary without them (written
/// before issue 15).
#[derive(Debug, Clone, Default)]
pub struct Predictions {
    cells: BTreeMap<CellKey, PredictionColumns>,
}

impl Predictions {
    /// The prediction columns read from a summary (`None`: it has none).
    pub fn new(columns: Option<Vec<PredictionColumns>>) -> Self {
        let cells = columns
            .into_iter()
            .flatten()
            .map(|c| ((c.sigma_index, c.pass, c.method, c.solver, c.quantity), c))
            .collect();
        Self { cells }
    }

    /// Whether no cell has a prediction.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The prediction columns of the summary row `r`'s cell.
    pub fn of(&self, r: &SummaryRow) -> Option<&PredictionColumns> {
        self.cells
            .get(&(r.sigma_index, r.pass, r.method, r.solver, r.quantity))
    }
}

/// Whether the mean relative error of `r` is significant: more than [`SIGNIFICANT_SEM`]
/// standard errors from 0.
pub(crate) fn biased(r: &SummaryRow) -> bool {
    match (r.rel_error_mean, r.rel_error_sem) {
        (Some(mean), Some(sem)) => mean.abs() > SIGNIFICANT_SEM * sem,
        _ => false,
    }
}

/// The lines of a group figure that say what the dashed and dotted lines are, and at how many
/// of its `points` points (`biased` of them with a significant mean error) the rms and the std
/// differ by a bias.
pub(crate) fn caption(points: usize, biased: usize) -> Vec<String> {
    let bias = if biased == 0 {
        format!(
            "the mean error is within {SIGNIFICANT_SEM} standard errors of 0 at all {points} points: line and dashed line estimate the same spread."
        )
    } else {
        format!(
            "the mean error is more than {SIGNIFICANT_SEM} standard errors from 0 at {biased} of {points} points: there the line lies above the dashed one by the bias."
        )
    };
    vec![
        "Dashed: predicted std of the error (first order in the noise); dotted: its Cramér-Rao bound. Both are spreads about the mean error.".into(),
        format!("The line is the rms, sqrt(mean^2 + std^2); {bias}"),
    ]
}
