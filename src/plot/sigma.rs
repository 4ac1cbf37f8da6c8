//! The figures against the gyro noise sigma, for one combination of the extra sweep axes (the
//! only one of a sigma sweep): one [`GroupFigure`] per group of quantities and one
//! [`RatioFigure`] per method other than the paper's (see [`super::data`] for what they show).

use std::collections::BTreeSet;

use super::data::{AxisKey, Curve, FigureSet, GroupFigure, Panel, Point, RatioFigure};
use super::groups::quantity_groups;
use super::predicted::{self, Predictions};
use super::spread::Spread;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::counted;
use crate::model::spec::Method;
use crate::store::tables::{AXIS_PREFIX, SummaryRow};

/// What the figures of one axis combination share.
struct Combo<'a> {
    axes: &'a AxisKey,
    /// The summary rows of the combination (of the chosen pass and solver).
    rows: &'a [&'a SummaryRow],
    spread: &'a Spread,
    /// The summary's prediction columns (issue 15), empty for a run without them.
    predictions: &'a Predictions,
    /// Appended to every file stem: the axis values, when the sweep has several combinations.
    suffix: String,
}

/// The figures of the combination `axes` (`rows` are its summary rows of `pass` and `solver`);
/// `several`: the sweep has more than one combination, so the file names carry the axis values.
pub(super) fn figure_set(
    axes: &AxisKey,
    rows: &[&SummaryRow],
    several: bool,
    (pass, solver): (u32, Solver),
    spread: &Spread,
    predictions: &Predictions,
) -> FigureSet {
    let seeds = rows.iter().map(|r| r.n_total).max().unwrap_or(0);
    let axes_text: Vec<String> = axes
        .iter()
        .map(|(k, v)| format!("{}={v}", k.trim_start_matches(AXIS_PREFIX)))
        .collect();
    let mut context = format!(
        "pass {pass}, solver {solver}, {}",
        counted(u64::from(seeds), "seed")
    );
    for a in &axes_text {
        context.push_str(", ");
        context.push_str(a);
    }
    let combo = Combo {
        axes,
        rows,
        spread,
        predictions,
        suffix: if several {
            format!("_{}", file_name_safe(&axes_text.join("_")))
        } else {
            String::new()
        },
    };
    let methods: BTreeSet<Method> = rows.iter().map(|r| r.method).collect();
    let quantities: BTreeSet<Quantity> = rows.iter().map(|r| r.quantity).collect();
    let groups = quantity_groups(quantities.iter().copied())
        .into_iter()
        .map(|(stem, title, members)| combo.group_figure(stem, title, &members, &methods))
        .collect();
    FigureSet {
        context,
        groups,
        ratios: combo.ratio_figures(&methods, &quantities),
        grids: Vec::new(),
        grid_ratios: Vec::new(),
        against: Vec::new(),
    }
}

/// `text` with every character other than ASCII letters, digits, `.` and `-` replaced by `_`.
pub(super) fn file_name_safe(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The note of a quantity left out because it has no relative error.
pub(super) fn truth_zero_note(q: Quantity) -> String {
    format!("{q}: truth 0, no relative error (its absolute error is in the tables)")
}

impl Combo<'_> {
    /// The figure of one group: one panel per method, one line per member with a relative
    /// error.
    fn group_figure(
        &self,
        stem: &str,
        title: &str,
        members: &[Quantity],
        methods: &BTreeSet<Method>,
    ) -> GroupFigure {
        let mut notes = Vec::new();
        let mut panels = Vec::new();
        // Points of the lines with a prediction, and those of them with a significant mean error.
        let (mut predicted_points, mut biased) = (0, 0);
        for &method in methods {
            let mut curves = Vec::new();
            for &q in members {
                let (curve, undefined) = self.curve(method, q);
                if undefined && !notes.contains(&truth_zero_note(q)) {
                    notes.push(truth_zero_note(q));
                }
                if !curve.points.is_empty() {
                    let shown = self.shown(method, q);
                    let with_prediction = shown.filter(|r| {
                        self.predictions
                            .of(r)
                            .is_some_and(|c| c.rel_error_std_predicted.is_some())
                    });
                    for r in with_prediction {
                        predicted_points += 1;
                        biased += usize::from(predicted::biased(r));
                    }
                    curves.push(curve);
                }
            }
            panels.push(Panel { method, curves });
        }
        if self.rows.iter().any(|r| r.sigma_rad_s <= 0.0) {
            notes.push("sigma = 0 is not shown (log axis)".into());
        }
        GroupFigure {
            stem: format!("{stem}{}", self.suffix),
            title: format!("{title}: relative error against gyro noise"),
            panels,
            notes,
            prediction: if predicted_points > 0 {
                predicted::caption(predicted_points, biased)
            } else {
                Vec::new()
            },
        }
    }

    /// The summary rows of the points of one line: `method`, `q`, with a relative error and
    /// sigma > 0.
    fn shown(&self, method: Method, q: Quantity) -> impl Iterator<Item = &SummaryRow> {
        self.rows.iter().copied().filter(move |r| {
            r.method == method
                && r.quantity == q
                && r.rel_error_rms.is_some()
                && r.sigma_rad_s > 0.0
        })
    }

    /// One line, by increasing sigma (sigma = 0 left out: log axis), with its predicted and bound
    /// lines where the summary has them, and whether some noise level has no relative error
    /// (truth 0).
    fn curve(&self, method: Method, q: Quantity) -> (Curve, bool) {
        let mut cells: Vec<&&SummaryRow> = self
            .rows
            .iter()
            .filter(|r| r.method == method && r.quantity == q)
            .collect();
        cells.sort_by(|a, b| a.sigma_rad_s.total_cmp(&b.sigma_rad_s));
        let mut points = Vec::new();
        let (mut predicted, mut bound) = (Vec::new(), Vec::new());
        let mut undefined = false;
        for r in cells {
            let Some(rms) = r.rel_error_rms else {
                undefined = true;
                continue;
            };
            if r.sigma_rad_s <= 0.0 {
                continue;
            }
            let (p05, p95) = self.spread.band(self.axes, r.sigma_index, method, q, rms);
            points.push(Point {
                sigma_rad_s: r.sigma_rad_s,
                rms_pct: 100.0 * rms,
                p05_pct: 100.0 * p05,
                p95_pct: 100.0 * p95,
            });
            let columns = self.predictions.of(r);
            if let Some(std) = columns.and_then(|c| c.rel_error_std_predicted) {
                predicted.push((r.sigma_rad_s, 100.0 * std));
            }
            if let Some(b) = columns.and_then(|c| c.rel_error_std_bound) {
                bound.push((r.sigma_rad_s, 100.0 * b));
            }
        }
        let curve = Curve {
            quantity: q,
            points,
            predicted,
            bound,
        };
        (curve, undefined)
    }

    /// The method figures: each method after the first (the paper's) against the first.
    fn ratio_figures(
        &self,
        methods: &BTreeSet<Method>,
        quantities: &BTreeSet<Quantity>,
    ) -> Vec<RatioFigure> {
        let mut methods = methods.iter().copied();
        let Some(reference) = methods.next() else {
            return Vec::new();
        };
        methods
            .map(|other| RatioFigure {
                stem: format!("fig5_methods_{other}_vs_{reference}{}", self.suffix),
                title: format!(
                    "Method comparison: rms error of the {other} method / {reference} method"
                ),
                reference,
                other,
                curves: quantities
                    .iter()
                    .map(|&q| (q, self.ratios(reference, other, q)))
                    .filter(|(_, pts)| !pts.is_empty())
                    .collect(),
            })
            .collect()
    }

    /// `(sigma, rms error of other / rms error of reference)` of one quantity, by increasing
    /// sigma, where both are defined and the reference's is positive (and sigma > 0).
    fn ratios(&self, reference: Method, other: Method, q: Quantity) -> Vec<(f64, f64)> {
        let mut pts = Vec::new();
        for r in self
            .rows
            .iter()
            .filter(|r| r.method == reference && r.quantity == q)
        {
            let o = self
                .rows
                .iter()
                .find(|x| x.method == other && x.quantity == q && x.sigma_index == r.sigma_index);
            if let (Some(a), Some(b)) = (r.abs_error_rms, o.and_then(|o| o.abs_error_rms))
                && a > 0.0
                && r.sigma_rad_s > 0.0
            {
                pts.push((r.sigma_rad_s, b / a));
            }
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_keep_letters_digits_dots_and_dashes() {
        assert_eq!(file_name_safe("rate_hz=50_bi=-0.1"), "rate_hz_50_bi_-0.1");
    }
}
