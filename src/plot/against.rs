//! Figure data against one sweep axis (`fogcal plot --x AXIS`, issue 14; no drawing here).
//!
//! For a numeric axis, each figure shows one group of quantities (the groups of `groups`: scale
//! factors, biases, misalignment differences, the vector solver's angles), one panel per
//! quantity, and in each panel **one line per method and solver**: the rms over seeds of the
//! relative error in % (the summary's `rel_error_rms`) against the axis values, with its band,
//! the 5-95 % quantiles over seeds of |relative error| (from the estimates, as in the figures
//! against sigma, see [`super::data`]). The value axis is logarithmic; the x axis is logarithmic
//! when every value is positive and they span at least [`LOG_DECADES`] decades, else linear. A
//! quantity whose truth is 0 (D_yz) has no relative error: it is left out with a note.
//!
//! **The other axes** (and the noise level) are not fixed by a flag: each combination of their
//! values gets its own figures, the values in the file names (`fig3_biases_vs_dwell_s_truth_sf0_1e-5`,
//! `_sigma<k>` for the k-th noise level, ascending, when there are several) and in the subtitle.
//! A Bool or Text axis (`run.alignment`, an orientation set) has no line to draw: it is an error
//! that names the axis and its values; the figures across the grid show such axes.
//!
//! Lines are in the model's order (paper method first, then traditional; solvers by name).

use std::collections::{BTreeMap, BTreeSet};

use super::data::{AxisKey, FigureSet, axis_key};
use super::error::FigureDataError;
use super::groups::quantity_groups;
use super::sigma::{file_name_safe, truth_zero_note};
use super::spread::Spread;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::counted;
use crate::model::spec::Method;
use crate::store::tables::{AXIS_PREFIX, AxisColumn, EstimateRow, SummaryRow};

/// An x axis is logarithmic when its positive values span at least this many decades.
pub const LOG_DECADES: f64 = 1.5;

/// One axis value of one line: rms, p05 and p95 of |relative error| over seeds, in %.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisPoint {
    /// The axis value.
    pub x: f64,
    /// rms over seeds of the relative error, %.
    pub rms_pct: f64,
    /// 5 % quantile over seeds of |relative error|, %.
    pub p05_pct: f64,
    /// 95 % quantile over seeds of |relative error|, %.
    pub p95_pct: f64,
}

/// One method and solver's line in a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisLine {
    /// The method.
    pub method: Method,
    /// The solver.
    pub solver: Solver,
    /// Its values, by increasing axis value.
    pub points: Vec<AxisPoint>,
}

/// One quantity's panel.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisPanel {
    /// The quantity.
    pub quantity: Quantity,
    /// One line per method and solver that estimates it.
    pub lines: Vec<AxisLine>,
}

/// A figure of one group of quantities against an axis.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisFigure {
    /// File name without extension, e.g. `fig2_scale_factors_vs_dwell_s`.
    pub stem: String,
    /// The figure's title.
    pub title: String,
    /// The axis's name (the x axis's label).
    pub axis: String,
    /// A logarithmic x axis (else linear).
    pub log_x: bool,
    /// One panel per quantity of the group that has a relative error.
    pub panels: Vec<AxisPanel>,
    /// Notes printed under the title (left-out quantities).
    pub notes: Vec<String>,
}

/// Whether the axis values `xs` are drawn on a log axis: all positive, spanning at least
/// [`LOG_DECADES`] decades.
pub fn log_axis(xs: impl Iterator<Item = f64>) -> bool {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in xs {
        if x <= 0.0 {
            return false;
        }
        lo = lo.min(x);
        hi = hi.max(x);
    }
    lo <= hi && (hi / lo).log10() >= LOG_DECADES - 1e-9
}

/// The axis a run's document draws its figures against: the first (in the sweep file's order)
/// whose values are all numbers, with 3 or more distinct values.
pub fn document_axis(axes: &[AxisColumn]) -> Option<String> {
    axes.iter()
        .find(|a| {
            let numeric = a
                .values
                .iter()
                .all(|v| v.parse::<f64>().is_ok_and(f64::is_finite));
            let distinct: BTreeSet<&str> = a.values.iter().map(String::as_str).collect();
            numeric && distinct.len() >= 3
        })
        .map(|a| a.name.trim_start_matches(AXIS_PREFIX).to_string())
}

/// The column of the axis `axis` (its name, or its column name `axis_<name>`), or an error that
/// lists the run's axes.
fn column(axes: &[AxisColumn], axis: &str) -> Result<usize, FigureDataError> {
    let wanted = axis.strip_prefix(AXIS_PREFIX).unwrap_or(axis);
    axes.iter()
        .position(|a| a.name.strip_prefix(AXIS_PREFIX) == Some(wanted))
        .ok_or_else(|| FigureDataError::UnknownAxis {
            axis: axis.to_string(),
            available: if axes.is_empty() {
                "it has no axes beyond the noise level: --x needs a sweep with [[axis]]".into()
            } else {
                let names: Vec<&str> = axes
                    .iter()
                    .map(|a| a.name.trim_start_matches(AXIS_PREFIX))
                    .collect();
                format!("its axes: {}", names.join(", "))
            },
        })
}

/// The numeric value of each of `rows` of the axis column `col`, or an error naming the axis
/// and its values.
fn numeric(col: &AxisColumn, rows: &[usize]) -> Result<Vec<f64>, FigureDataError> {
    let parsed: Option<Vec<f64>> = rows
        .iter()
        .map(|&i| col.values[i].parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect();
    parsed.ok_or_else(|| {
        let distinct: BTreeSet<&str> = rows.iter().map(|&i| col.values[i].as_str()).collect();
        FigureDataError::NotNumericAxis {
            axis: col.name.trim_start_matches(AXIS_PREFIX).to_string(),
            values: distinct.into_iter().collect::<Vec<_>>().join(", "),
        }
    })
}

/// What tells the figures of one axis apart: the noise level (its bits: positive, so in order)
/// and the other axes' values, in column order.
type Rest = (u64, Vec<(String, String)>);

/// The figures against the axis `axis`, of `pass` and the `solvers` (every solver of the tables
/// unless one was asked for): one set per combination of the noise level and the other axes.
pub(super) fn build(
    summary: &[SummaryRow],
    summary_axes: &[AxisColumn],
    estimates: &[EstimateRow],
    estimates_axes: &[AxisColumn],
    pass: u32,
    solvers: &[Solver],
    axis: &str,
) -> Result<Vec<FigureSet>, FigureDataError> {
    let xi = column(summary_axes, axis)?;
    let selected: Vec<usize> = (0..summary.len())
        .filter(|&i| summary[i].pass == pass && solvers.contains(&summary[i].solver))
        .collect();
    let xs = numeric(&summary_axes[xi], &selected)?;
    let name = summary_axes[xi]
        .name
        .trim_start_matches(AXIS_PREFIX)
        .to_string();
    let log_x = log_axis(xs.iter().copied());
    let spreads: BTreeMap<Solver, Spread> = solvers
        .iter()
        .map(|&s| (s, Spread::of(estimates, estimates_axes, pass, s)))
        .collect();
    let mut rests: BTreeMap<Rest, Vec<(usize, f64)>> = BTreeMap::new();
    for (&i, &x) in selected.iter().zip(&xs) {
        let others = summary_axes
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != xi)
            .map(|(_, a)| {
                (
                    a.name.trim_start_matches(AXIS_PREFIX).to_string(),
                    a.values[i].clone(),
                )
            })
            .collect();
        rests
            .entry((summary[i].sigma_rad_s.to_bits(), others))
            .or_default()
            .push((i, x));
    }
    let levels: Vec<u64> = rests
        .keys()
        .map(|(s, _)| *s)
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    let other_combos: BTreeSet<&Vec<(String, String)>> = rests.keys().map(|(_, o)| o).collect();
    let several_others = other_combos.len() > 1;
    let figures = Figures {
        summary,
        summary_axes,
        spreads: &spreads,
        axis: &name,
        log_x,
    };
    Ok(rests
        .iter()
        .map(|((sigma, others), rows)| {
            let mut suffix = String::new();
            if several_others {
                let text: Vec<String> = others.iter().map(|(n, v)| format!("{n}={v}")).collect();
                suffix = format!("_{}", file_name_safe(&text.join("_")));
            }
            if levels.len() > 1 {
                let k = levels.iter().position(|l| l == sigma).unwrap_or(0);
                suffix.push_str(&format!("_sigma{k}"));
            }
            figures.set(f64::from_bits(*sigma), others, rows, pass, &suffix)
        })
        .collect())
}

/// What every figure against the axis shares.
struct Figures<'a> {
    summary: &'a [SummaryRow],
    summary_axes: &'a [AxisColumn],
    spreads: &'a BTreeMap<Solver, Spread>,
    axis: &'a str,
    log_x: bool,
}

impl Figures<'_> {
    /// The figures of one noise level and combination of the other axes: `rows` are its summary
    /// rows (index, axis value).
    fn set(
        &self,
        sigma_rad_s: f64,
        others: &[(String, String)],
        rows: &[(usize, f64)],
        pass: u32,
        suffix: &str,
    ) -> FigureSet {
        let seeds = rows
            .iter()
            .map(|&(i, _)| self.summary[i].n_total)
            .max()
            .unwrap_or(0);
        let mut context = format!(
            "pass {pass}, {}, gyro noise sigma {sigma_rad_s:.2e} rad/s",
            counted(u64::from(seeds), "seed")
        );
        for (n, v) in others {
            context.push_str(&format!(", {n}={v}"));
        }
        let quantities: BTreeSet<Quantity> = rows
            .iter()
            .map(|&(i, _)| self.summary[i].quantity)
            .collect();
        let against = quantity_groups(quantities.iter().copied())
            .into_iter()
            .map(|(stem, title, members)| {
                let mut panels = Vec::new();
                let mut notes = Vec::new();
                for q in members {
                    match self.panel(rows, q) {
                        Some(panel) => panels.push(panel),
                        None => notes.push(truth_zero_note(q)),
                    }
                }
                AxisFigure {
                    stem: format!("{stem}_vs_{}{suffix}", self.axis),
                    title: format!("{title}: relative error against {}", self.axis),
                    axis: self.axis.to_string(),
                    log_x: self.log_x,
                    panels,
                    notes,
                }
            })
            .collect();
        FigureSet {
            context,
            against,
            ..FigureSet::default()
        }
    }

    /// The panel of `q`: a line per method and solver, or `None` when `q` has no relative
    /// error (truth 0).
    fn panel(&self, rows: &[(usize, f64)], q: Quantity) -> Option<AxisPanel> {
        let mut lines: BTreeMap<(Method, Solver), Vec<AxisPoint>> = BTreeMap::new();
        for &(i, x) in rows {
            let r = &self.summary[i];
            let Some(rms) = r.rel_error_rms.filter(|_| r.quantity == q) else {
                continue;
            };
            let key: AxisKey = axis_key(self.summary_axes, i);
            let (p05, p95) = self.spreads[&r.solver].band(&key, r.sigma_index, r.method, q, rms);
            lines
                .entry((r.method, r.solver))
                .or_default()
                .push(AxisPoint {
                    x,
                    rms_pct: 100.0 * rms,
                    p05_pct: 100.0 * p05,
                    p95_pct: 100.0 * p95,
                });
        }
        if lines.is_empty() {
            return None;
        }
        Some(AxisPanel {
            quantity: q,
            lines: lines
                .into_iter()
                .map(|((method, solver), mut points)| {
                    points.sort_by(|a, b| a.x.total_cmp(&b.x));
                    AxisLine {
                        method,
                        solver,
                        points,
                    }
                })
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_axis_needs_positive_values_over_a_decade_and_a_half() {
        assert!(log_axis([60.0, 180.0, 600.0, 1800.0, 3600.0].into_iter()));
        assert!(log_axis([10.0, 316.3].into_iter()));
        assert!(!log_axis([10.0, 300.0].into_iter()), "1.48 decades");
        assert!(!log_axis([4.0, 8.0, 20.0].into_iter()));
        assert!(!log_axis([0.0, 15.0, 75.0].into_iter()), "0 on the axis");
        assert!(!log_axis([-100.0, -1.0].into_iter()));
        assert!(!log_axis(std::iter::empty()));
    }

    #[test]
    fn the_document_draws_against_the_first_numeric_axis_of_three_values() {
        let col = |name: &str, values: &[&str]| AxisColumn {
            name: format!("axis_{name}"),
            values: values.iter().map(|v| v.to_string()).collect(),
        };
        let axes = [
            col("alignment", &["reference", "sensors", "reference", "x"]),
            col("truth", &["0.02", "1e-5", "0.02", "1e-5"]),
            col("dwell_s", &["60", "60", "600", "3600"]),
            col("rate_hz", &["10", "30", "100", "300"]),
        ];
        assert_eq!(document_axis(&axes).as_deref(), Some("dwell_s"));
        assert_eq!(document_axis(&axes[..2]), None);
        assert_eq!(document_axis(&[]), None);
    }
}
