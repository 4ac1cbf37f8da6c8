//! The report's section on the prediction of issue 15, computed from the summary's prediction
//! columns (nothing here is written by hand):
//!
//! - the **efficiency table**: per quantity (a row) and method and solver (a column), the
//!   Cramér-Rao bound on the std divided by the Monte Carlo std of the absolute error
//!   (`abs_error_std_bound / abs_error_std`; 1 = the method reaches the bound, below 1 it is
//!   less efficient), over the grid points of the last pass: the median and the range;
//! - the same for the Monte Carlo std divided by the predicted std (1 = the first-order
//!   prediction holds);
//! - where the Monte Carlo departs from the first-order prediction: the cells of every pass
//!   whose ratio s / sigma (Monte Carlo std s over `n` seeds, predicted std sigma) lies outside
//!   the chi-square interval at 99.9 %, `(n - 1) s^2 / sigma^2 ~ chi^2(n - 1)` for Gaussian
//!   errors, against the count expected by chance (0.1 % of the cells), and the grid points
//!   where they are (e.g. the nonlinearity of the largest noise levels).
//!
//! The absolute errors are used so that a quantity whose truth is 0 has its ratios too; where
//! the truth is not 0 they equal the ratios of the relative errors.

use std::collections::{BTreeMap, BTreeSet};

use statrs::distribution::{Binomial, DiscreteCDF};

use super::Block;
use crate::analysis::allan::confidence::chi2_quantile;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::spec::Method;
use crate::plot::predicted::Predictions;
use crate::store::tables::SummaryRow;

/// The confidence of the interval of each cell's Monte Carlo std.
pub const CONFIDENCE: f64 = 0.999;

/// The count of cells outside the interval that chance explains is the smallest `k` with
/// `P(X > k) < CHANCE_TAIL`, `X` binomial (cells, 1 - [`CONFIDENCE`]), as if the cells were
/// independent.
const CHANCE_TAIL: f64 = 1e-4;

/// At most this many grid points are named in the departure sentence.
const NAMED_POINTS: usize = 8;

/// The section's blocks (its heading is the caller's).
pub(super) fn blocks(rows: &[SummaryRow], predictions: &Predictions) -> Vec<Block> {
    if predictions.is_empty() {
        return vec![Block::Paragraph(
            "This run's summary has no prediction columns (it was written before issue 15): \
             no efficiency table. `fogcal predict CONFIG` computes the prediction of its \
             configuration, and a new run records it."
                .into(),
        )];
    }
    let Some(pass) = rows.iter().map(|r| r.pass).max() else {
        return vec![Block::Paragraph("The summary table is empty.".into())];
    };
    let last: Vec<&SummaryRow> = rows.iter().filter(|r| r.pass == pass).collect();
    let bound = |r: &SummaryRow| {
        let c = predictions.of(r)?;
        Some(c.abs_error_std_bound? / r.abs_error_std.filter(|&s| s > 0.0)?)
    };
    let predicted = |r: &SummaryRow| {
        let c = predictions.of(r)?;
        Some(r.abs_error_std? / c.abs_error_std_predicted.filter(|&p| p > 0.0)?)
    };
    let points = last
        .iter()
        .map(|r| r.sigma_index)
        .collect::<BTreeSet<_>>()
        .len();
    vec![
        Block::Paragraph(format!(
            "Efficiency: the Cramér-Rao bound on the std of each estimate divided by its Monte Carlo std (of the absolute error), \
             pass {pass} (the last), the median over the {} and below it the range. \
             1 means the method reaches the bound; below 1 it is less efficient (its std is 1 / ratio times the bound).",
            grid_points(points)
        )),
        ratio_table(&last, bound),
        Block::Paragraph(format!(
            "Monte Carlo std / predicted std (first order in the noise), pass {pass}, the median over the {} and the range: \
             1 means the Monte Carlo agrees with the prediction.",
            grid_points(points)
        )),
        ratio_table(&last, predicted),
        Block::Paragraph(departures(rows, predictions)),
    ]
}

/// `the N grid points` (`the grid point` for one).
fn grid_points(n: usize) -> String {
    if n == 1 {
        "grid point (one noise level)".into()
    } else {
        format!("{n} grid points")
    }
}

/// A row per quantity, a column per (method, solver); each cell the median of `ratio` over the
/// grid points, then its range (or `-` where no grid point has it).
fn ratio_table(rows: &[&SummaryRow], ratio: impl Fn(&SummaryRow) -> Option<f64>) -> Block {
    let mut cells: BTreeMap<(Quantity, Method, Solver), Vec<f64>> = BTreeMap::new();
    for r in rows {
        if let Some(v) = ratio(r) {
            cells
                .entry((r.quantity, r.method, r.solver))
                .or_default()
                .push(v);
        }
    }
    let columns: BTreeSet<(Solver, Method)> = cells
        .keys()
        .map(|&(_, m, s)| (s, m))
        .collect::<BTreeSet<_>>();
    let quantities: BTreeSet<Quantity> = cells.keys().map(|k| k.0).collect();
    let mut header = vec!["quantity".to_string()];
    header.extend(columns.iter().map(|(s, m)| format!("{m}\n{s}")));
    let body = quantities
        .iter()
        .map(|&q| {
            let mut row = vec![q.name().to_string()];
            row.extend(columns.iter().map(|&(s, m)| {
                cells
                    .get_mut(&(q, m, s))
                    .map_or("-".into(), |v| median_range(v))
            }));
            row
        })
        .collect();
    Block::Table(header, body)
}

/// `median\nmin-max` of `v` (not empty), three significant digits.
fn median_range(v: &mut [f64]) -> String {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    if n == 1 {
        format!("{median:.3}")
    } else {
        format!("{median:.3}\n{:.3}-{:.3}", v[0], v[n - 1])
    }
}

/// One cell of the chi-square check.
struct Checked<'a> {
    row: &'a SummaryRow,
    /// Monte Carlo std / predicted std.
    ratio: f64,
    outside: bool,
}

/// The cells of every pass with a Monte Carlo std over at least two seeds and a positive
/// predicted std, checked against the chi-square interval at [`CONFIDENCE`].
fn checked<'a>(rows: &'a [SummaryRow], predictions: &Predictions) -> Vec<Checked<'a>> {
    rows.iter()
        .filter_map(|r| {
            let pred = predictions
                .of(r)?
                .abs_error_std_predicted
                .filter(|&p| p > 0.0)?;
            let mc = r.abs_error_std?;
            if r.n_total < 2 {
                return None;
            }
            let dof = f64::from(r.n_total - 1);
            let ratio = mc / pred;
            let statistic = dof * ratio * ratio;
            let lo = chi2_quantile((1.0 - CONFIDENCE) / 2.0, dof);
            let hi = chi2_quantile((1.0 + CONFIDENCE) / 2.0, dof);
            Some(Checked {
                row: r,
                ratio,
                outside: !(lo..=hi).contains(&statistic),
            })
        })
        .collect()
}

/// The name of a grid point in the departure sentence: its sigma and axis values.
fn point_name(r: &SummaryRow) -> String {
    let mut s = format!("sigma {:.2e} rad/s", r.sigma_rad_s);
    for (k, v) in &r.axes {
        s.push_str(&format!(
            ", {} {v}",
            k.trim_start_matches(crate::store::tables::AXIS_PREFIX)
        ));
    }
    s
}

/// The sentences that say where the Monte Carlo departs from the first-order prediction.
fn departures(rows: &[SummaryRow], predictions: &Predictions) -> String {
    let cells = checked(rows, predictions);
    if cells.is_empty() {
        return "No cell has both a Monte Carlo std (two seeds or more) and a prediction: \
                the Monte Carlo is not compared with the prediction."
            .into();
    }
    let tested = cells.len();
    let outside: Vec<&Checked> = cells.iter().filter(|c| c.outside).collect();
    let p = 1.0 - CONFIDENCE;
    let expected = p * tested as f64;
    let allowed = Binomial::new(p, tested as u64)
        .map(|b| (0..=tested as u64).find(|&k| b.sf(k) < CHANCE_TAIL))
        .ok()
        .flatten()
        .unwrap_or(tested as u64);
    let (lo, hi) = cells.iter().fold((&cells[0], &cells[0]), |(lo, hi), c| {
        (
            if c.ratio < lo.ratio { c } else { lo },
            if c.ratio > hi.ratio { c } else { hi },
        )
    });
    let cell_name = |c: &Checked| {
        format!(
            "{}, pass {}, {} method, {} solver, {}",
            point_name(c.row),
            c.row.pass,
            c.row.method,
            c.row.solver,
            c.row.quantity.name()
        )
    };
    let mut text = format!(
        "Monte Carlo against the first-order prediction, every pass: {} of {tested} cells have a Monte Carlo std outside the {} % chi-square interval of the prediction ({expected:.1} expected by chance; ",
        outside.len(),
        100.0 * CONFIDENCE
    );
    if outside.len() as u64 <= allowed {
        text.push_str(&format!(
            "up to {allowed} are explained by chance, as if the cells were independent): the Monte Carlo agrees with the prediction."
        ));
    } else {
        text.push_str(&format!(
            "chance explains up to {allowed}, as if the cells were independent): the Monte Carlo departs from the first-order prediction."
        ));
    }
    text.push_str(&format!(
        " The ratio Monte Carlo std / predicted std ranges from {:.3} ({}) to {:.3} ({}).",
        lo.ratio,
        cell_name(lo),
        hi.ratio,
        cell_name(hi)
    ));
    if !outside.is_empty() {
        // The grid points of the cells outside, in grid order, with their count and the ratio
        // farthest from 1 (in log) there.
        let mut by_point: BTreeMap<u32, Vec<&Checked>> = BTreeMap::new();
        for c in &outside {
            by_point.entry(c.row.sigma_index).or_default().push(c);
        }
        let named: Vec<String> = by_point
            .values()
            .take(NAMED_POINTS)
            .map(|cs| {
                let far = cs
                    .iter()
                    .max_by(|a, b| a.ratio.ln().abs().total_cmp(&b.ratio.ln().abs()))
                    .expect("a grid point with a cell outside");
                format!(
                    "{}: {} (farthest {:.3}, pass {} {} {} {})",
                    point_name(far.row),
                    cs.len(),
                    far.ratio,
                    far.row.pass,
                    far.row.method,
                    far.row.solver,
                    far.row.quantity.name()
                )
            })
            .collect();
        text.push_str(&format!(
            " The cells outside, by grid point: {}",
            named.join("; ")
        ));
        if by_point.len() > NAMED_POINTS {
            text.push_str(&format!(
                "; and {} more grid points",
                by_point.len() - NAMED_POINTS
            ));
        }
        text.push('.');
    }
    text
}
