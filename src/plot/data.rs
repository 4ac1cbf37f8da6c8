//! What the figures show, computed from a run's tables (no drawing here): the figure data
//! types, and [`build`], which chooses the pass and solver and assembles every figure.
//!
//! Figures 2-4 of the paper: for each group of coefficients (scale factors `dk_*`, biases
//! `w_n*`, misalignment differences `D_*`; the vector solver's angles `v_*` get a fourth, see
//! `groups`), the relative error in % against the gyro noise sigma, on log-log axes,
//! one line per coefficient, one panel per method. A relative error is signed and can be zero,
//! which a log axis cannot show, so the figures show its **magnitude**: the line is the rms over
//! seeds (the summary's `rel_error_rms`, which is what "the error at this noise level" means
//! when the mean error is small), the shaded band the 5 % to 95 % quantiles over seeds of
//! |relative error| (from the `estimates` table, see `spread`: the summary's signed
//! p05/p95 straddle 0). A quantity whose truth is 0 (the paper's D_yz) has no relative error and
//! is left out, with a note on the figure.
//!
//! The method figure divides, per quantity and noise level, the rms error of each other method
//! by that of the paper method (`abs_error_rms`, so D_yz is included): above 1 the paper method
//! is the more accurate. Both are built per combination of the extra sweep axes in
//! `sigma`.
//!
//! A sweep with extra axes also gets, per noise level, the figures across its grid (built in
//! `grid`: one row per grid point, the methods side by side); with a single noise level
//! the per-grid-point figures against sigma are left out (one dot per coefficient).
//!
//! With `--x AXIS` ([`Selection::x`]), the figures are those against that axis instead (built in
//! `against`, which states what they show).
//!
//! Order: the model's (the paper method first, the quantities in the paper's order, solvers by
//! name), which is the order of the enums.

use std::collections::{BTreeMap, BTreeSet};

use super::against::AxisFigure;
use super::error::FigureDataError;
use super::predicted::Predictions;
use super::spread::Spread;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::Named;
use crate::model::spec::Method;
use crate::store::tables::{AxisColumn, EstimateRow, SummaryRow};

/// One noise level of one line: rms, p05 and p95 of |relative error|, all in %.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// The gyro noise, rad/s per sample.
    pub sigma_rad_s: f64,
    /// rms over seeds of the relative error, %.
    pub rms_pct: f64,
    /// 5 % quantile over seeds of |relative error|, %.
    pub p05_pct: f64,
    /// 95 % quantile over seeds of |relative error|, %.
    pub p95_pct: f64,
}

/// One coefficient's line.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// The coefficient.
    pub quantity: Quantity,
    /// Its values, by increasing noise.
    pub points: Vec<Point>,
    /// The predicted std of the relative error (issue 15, see `predicted`), `(sigma, %)` by
    /// increasing noise, at the points whose summary row has it (none for a run without the
    /// prediction columns).
    pub predicted: Vec<(f64, f64)>,
    /// The Cramér-Rao bound on that std, `(sigma, %)`, where the summary has it.
    pub bound: Vec<(f64, f64)>,
}

/// One method's panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The method.
    pub method: Method,
    /// One line per coefficient of the group that has a relative error.
    pub curves: Vec<Curve>,
}

/// A figure of one group of coefficients (the paper's figures 2-4).
#[derive(Debug, Clone, PartialEq)]
pub struct GroupFigure {
    /// File name without extension, e.g. `fig2_scale_factors`.
    pub stem: String,
    /// The figure's title.
    pub title: String,
    /// One panel per method, the paper method first.
    pub panels: Vec<Panel>,
    /// Notes printed under the title (left-out quantities, sigma = 0).
    pub notes: Vec<String>,
    /// The lines under the notes that say what the predicted and bound lines are (empty when
    /// no line of the figure has them).
    pub prediction: Vec<String>,
}

/// The ratio of the rms errors of `other` to `reference`, per quantity, against sigma.
#[derive(Debug, Clone, PartialEq)]
pub struct RatioFigure {
    /// File name without extension, e.g. `fig5_methods_traditional_vs_paper`.
    pub stem: String,
    /// The figure's title.
    pub title: String,
    /// The method of the denominator (the paper method).
    pub reference: Method,
    /// The method of the numerator.
    pub other: Method,
    /// (quantity, [(sigma, ratio)])
    pub curves: Vec<(Quantity, Vec<(f64, f64)>)>,
}

/// One method's value of one quantity at one grid point: rms, p05 and p95 of |relative error|
/// over seeds, in % (the same definitions as [`Point`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridValue {
    /// Index into [`GridFigure::points`].
    pub point: usize,
    /// Index into [`GridFigure::quantities`].
    pub quantity: usize,
    /// Index into [`GridFigure::methods`].
    pub method: usize,
    /// rms over seeds of the relative error, %.
    pub rms_pct: f64,
    /// 5 % quantile over seeds of |relative error|, %.
    pub p05_pct: f64,
    /// 95 % quantile over seeds of |relative error|, %.
    pub p95_pct: f64,
}

/// A figure of one group of coefficients at one noise level of a sweep with extra axes: one
/// row per grid point (labelled by its axis values), one panel per quantity, the methods side
/// by side in each row.
#[derive(Debug, Clone, PartialEq)]
pub struct GridFigure {
    /// File name without extension, e.g. `fig2_scale_factors_grid_sigma0`.
    pub stem: String,
    /// The figure's title.
    pub title: String,
    /// Row labels, in grid order, e.g. `bi 0.01, rrw 0, quantization 0.1, white 0.8`.
    pub points: Vec<String>,
    /// One panel per quantity of the group that has a relative error.
    pub quantities: Vec<Quantity>,
    /// Paper first.
    pub methods: Vec<Method>,
    /// The values shown.
    pub values: Vec<GridValue>,
    /// Notes printed under the title (left-out quantities, the axes' short names).
    pub notes: Vec<String>,
}

/// The ratio of the rms errors of `other` to `reference` per grid point and quantity (the
/// method figure of a sweep with extra axes), at one noise level; one panel per group.
#[derive(Debug, Clone, PartialEq)]
pub struct GridRatioFigure {
    /// File name without extension, e.g. `fig5_methods_traditional_vs_paper_grid`.
    pub stem: String,
    /// The figure's title.
    pub title: String,
    /// The method of the denominator (the paper method).
    pub reference: Method,
    /// The method of the numerator.
    pub other: Method,
    /// Row labels, in grid order.
    pub points: Vec<String>,
    /// (group title, [(quantity, [(point index, ratio)])])
    pub panels: Vec<(String, Vec<RatioRow>)>,
}

/// One quantity of a [`GridRatioFigure`] panel: (quantity, [(point index, ratio)]).
pub type RatioRow = (Quantity, Vec<(usize, f64)>);

/// Every figure of one combination of the extra sweep axes (the only one for a sigma sweep),
/// or, for a sweep with extra axes, the figures across its grid at one noise level, or the
/// figures against one axis (`--x`) at one combination of the others.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FigureSet {
    /// `pass P, solver S, N seeds` and the axis values (or the noise level): the subtitle of
    /// every figure.
    pub context: String,
    /// The figures against sigma, one per group of quantities.
    pub groups: Vec<GroupFigure>,
    /// The method figures against sigma.
    pub ratios: Vec<RatioFigure>,
    /// The figures across the grid, one per group of quantities.
    pub grids: Vec<GridFigure>,
    /// The method figures across the grid.
    pub grid_ratios: Vec<GridRatioFigure>,
    /// The figures against one axis (`--x`), one per group of quantities.
    pub against: Vec<AxisFigure>,
}

/// Which pass and solver to draw (default: the last pass, the configured solver).
#[derive(Debug, Clone, Default)]
pub struct Selection {
    /// The feedback pass; `None`: the last one.
    pub pass: Option<u32>,
    /// The solver's spelling, as the user gave it; `None`: the configured one (with `x`: every
    /// solver).
    pub solver: Option<String>,
    /// The axis to draw the figures against (`--x`), by name; `None`: the figures against sigma
    /// and across the grid.
    pub x: Option<String>,
}

/// The values of a row's sweep axes, `(column, value)` sorted by column name: the key of an
/// axis combination.
pub(crate) type AxisKey = Vec<(String, String)>;

/// The axis combination of row `row` of a table whose `axis_*` columns are `axes`.
pub(crate) fn axis_key(axes: &[AxisColumn], row: usize) -> AxisKey {
    let mut k: AxisKey = axes
        .iter()
        .map(|a| (a.name.clone(), a.values[row].clone()))
        .collect();
    k.sort();
    k
}

/// The pass and solver to draw: the selection's, checked against the summary, or the last pass
/// and `default_solver` when the summary has it, else its first solver.
fn choose(
    summary: &[SummaryRow],
    selection: &Selection,
    default_solver: Option<&str>,
) -> Result<(u32, Solver), FigureDataError> {
    let last = summary
        .iter()
        .map(|r| r.pass)
        .max()
        .ok_or(FigureDataError::EmptySummary)?;
    let pass = selection.pass.unwrap_or(last);
    if !summary.iter().any(|r| r.pass == pass) {
        return Err(FigureDataError::NoPass { pass, last });
    }
    let solvers: BTreeSet<Solver> = summary.iter().map(|r| r.solver).collect();
    let present = |name: &str| Solver::from_name(name).filter(|s| solvers.contains(s));
    let solver = match (&selection.solver, default_solver.and_then(present)) {
        (Some(s), _) => present(s).ok_or_else(|| FigureDataError::NoSolver {
            solver: s.clone(),
            available: solvers
                .iter()
                .map(|s| s.name())
                .collect::<Vec<_>>()
                .join(", "),
        })?,
        (None, Some(d)) => d,
        (None, None) => *solvers.iter().next().expect("a non-empty summary"),
    };
    Ok((pass, solver))
}

/// Builds the figures, without the predicted lines (see [`build_with_predictions`]).
pub fn build(
    summary: &[SummaryRow],
    summary_axes: &[AxisColumn],
    estimates: &[EstimateRow],
    estimates_axes: &[AxisColumn],
    selection: &Selection,
    default_solver: Option<&str>,
) -> Result<Vec<FigureSet>, FigureDataError> {
    build_with_predictions(
        summary,
        summary_axes,
        estimates,
        estimates_axes,
        &Predictions::default(),
        selection,
        default_solver,
    )
}

/// Builds the figures. `summary_axes`/`estimates_axes` are the tables' `axis_*` columns;
/// `predictions` the summary's prediction columns, drawn in the figures against sigma (empty:
/// no predicted lines). The solver defaults to `default_solver` when it is in the tables, else
/// to the first one. Errors say what the tables lack.
pub fn build_with_predictions(
    summary: &[SummaryRow],
    summary_axes: &[AxisColumn],
    estimates: &[EstimateRow],
    estimates_axes: &[AxisColumn],
    predictions: &Predictions,
    selection: &Selection,
    default_solver: Option<&str>,
) -> Result<Vec<FigureSet>, FigureDataError> {
    let (pass, solver) = choose(summary, selection, default_solver)?;
    if let Some(axis) = &selection.x {
        // One line per method and solver: every solver of the tables, unless one was asked for.
        let solvers: Vec<Solver> = match selection.solver {
            Some(_) => vec![solver],
            None => summary
                .iter()
                .map(|r| r.solver)
                .collect::<BTreeSet<_>>()
                .into_iter()
                .collect(),
        };
        return super::against::build(
            summary,
            summary_axes,
            estimates,
            estimates_axes,
            pass,
            &solvers,
            axis,
        );
    }
    let spread = Spread::of(estimates, estimates_axes, pass, solver);
    // Rows of the selection, per axis combination.
    let mut combos: BTreeMap<AxisKey, Vec<&SummaryRow>> = BTreeMap::new();
    for (i, r) in summary.iter().enumerate() {
        if r.pass == pass && solver.shows(r.solver) {
            combos.entry(axis_key(summary_axes, i)).or_default().push(r);
        }
    }
    let several = combos.len() > 1;
    let mut sets: Vec<FigureSet> = combos
        .iter()
        .map(|(axes, rows)| {
            let sel = (pass, solver);
            super::sigma::figure_set(axes, rows, several, sel, &spread, predictions)
        })
        .collect();
    if several {
        // Against sigma, a single noise level is one dot per coefficient: leave those out.
        let levels: BTreeSet<u64> = combos
            .values()
            .flatten()
            .filter(|r| r.sigma_rad_s > 0.0)
            .map(|r| r.sigma_rad_s.to_bits())
            .collect();
        if levels.len() < 2 {
            sets.clear();
        }
        sets.extend(super::grid::build(
            summary,
            summary_axes,
            &spread,
            pass,
            solver,
        ));
    }
    Ok(sets)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary_row(
        sigma_index: u32,
        method: Method,
        quantity: Quantity,
        rms: Option<f64>,
    ) -> SummaryRow {
        SummaryRow {
            sigma_index,
            sigma_rad_s: 1e-8 * 10f64.powi(sigma_index as i32),
            arw_rad_sqrt_s: 1e-9,
            pass: 1,
            method,
            solver: Solver::ClosedForm,
            quantity,
            truth: if rms.is_some() { 1.0 } else { 0.0 },
            n: 4,
            n_total: 4,
            rel_error_mean: rms,
            rel_error_std: rms,
            rel_error_sem: rms,
            rel_error_rms: rms,
            rel_error_min: rms,
            rel_error_p05: rms,
            rel_error_median: rms,
            rel_error_p95: rms,
            rel_error_max: rms,
            abs_error_mean: Some(1.0),
            abs_error_std: Some(1.0),
            abs_error_sem: Some(1.0),
            abs_error_rms: Some(if method == Method::Paper { 2.0 } else { 3.0 }),
            abs_error_min: Some(1.0),
            abs_error_p05: Some(1.0),
            abs_error_median: Some(1.0),
            abs_error_p95: Some(1.0),
            abs_error_max: Some(1.0),
            filter_std_mean: None,
            axes: Vec::new(),
        }
    }

    #[test]
    fn figures_group_quantities_split_methods_and_axis_values() {
        let mut rows = Vec::new();
        for axis in 0..2 {
            for s in 0..3 {
                for m in [Method::Traditional, Method::Paper] {
                    for q in [Quantity::DkX, Quantity::WnX, Quantity::DXy, Quantity::DYz] {
                        let rms = (q != Quantity::DYz).then_some(1e-3 * (1 + s + axis) as f64);
                        rows.push(summary_row(s, m, q, rms));
                    }
                }
            }
        }
        let n = rows.len();
        let axes = vec![AxisColumn {
            name: "axis_rate_hz".into(),
            values: (0..n)
                .map(|i| if i < n / 2 { "50" } else { "100" }.into())
                .collect(),
        }];
        let sets = build(
            &rows,
            &axes,
            &[],
            &[],
            &Selection::default(),
            Some("closed-form"),
        )
        .unwrap();
        // One set per axis value against sigma, then one across the grid per noise level.
        assert_eq!(sets.len(), 2 + 3);
        assert!(sets[..2].iter().all(|s| s.grids.is_empty()));
        assert!(
            sets[2..]
                .iter()
                .all(|s| s.groups.is_empty() && s.grids.len() == 3)
        );
        // BTreeMap order of the text values: "100" < "50".
        assert!(
            sets[0].context.contains("rate_hz=100"),
            "{}",
            sets[0].context
        );
        let stems: Vec<&str> = sets[1].groups.iter().map(|g| g.stem.as_str()).collect();
        assert_eq!(
            stems,
            [
                "fig2_scale_factors_rate_hz_50",
                "fig3_biases_rate_hz_50",
                "fig4_misalignment_differences_rate_hz_50"
            ]
        );
        let fig4 = &sets[1].groups[2];
        // Paper first; D_yz (truth 0) left out with a note.
        assert_eq!(fig4.panels[0].method, Method::Paper);
        assert_eq!(fig4.panels[0].curves.len(), 1);
        assert!(fig4.notes[0].starts_with("D_yz: truth 0"));
        let p = fig4.panels[0].curves[0].points[2];
        assert_eq!(p.sigma_rad_s, 1e-6);
        assert!((p.rms_pct - 100.0 * 3e-3).abs() < 1e-12, "{p:?}");
        // Without estimates the band collapses onto the rms line.
        assert_eq!(p.p05_pct, p.rms_pct);
        // The method figure: traditional / paper = 3 / 2 for every quantity, D_yz included.
        let ratio = &sets[1].ratios[0];
        assert_eq!(
            (ratio.reference, ratio.other),
            (Method::Paper, Method::Traditional)
        );
        assert_eq!(ratio.curves.len(), 4);
        assert!(
            ratio
                .curves
                .iter()
                .all(|(_, pts)| pts.iter().all(|&(_, r)| r == 1.5))
        );
    }

    #[test]
    fn an_axis_grid_at_one_noise_level_gets_grid_figures_and_none_against_sigma() {
        // Two axes (bi: 3 values, corr: 2) x one sigma; units numbered over the grid, as a run
        // numbers them; rms depends on the grid point and the method.
        let mut rows = Vec::new();
        let (mut bi, mut corr) = (Vec::new(), Vec::new());
        let mut estimates = Vec::new();
        let (mut ebi, mut ecorr) = (Vec::new(), Vec::new());
        for (b, bv) in ["0.0", "0.003", "0.01"].iter().enumerate() {
            for (c, cv) in ["0.0", "0.8"].iter().enumerate() {
                let unit = (2 * b + c) as u32;
                for m in [Method::Traditional, Method::Paper] {
                    for q in [Quantity::DkX, Quantity::WnX, Quantity::DXy, Quantity::DYz] {
                        let rms = (q != Quantity::DYz).then_some(1e-3 * (1 + unit) as f64);
                        let mut r = summary_row(unit, m, q, rms);
                        r.sigma_rad_s = 5.8e-6;
                        rows.push(r);
                        bi.push(bv.to_string());
                        corr.push(cv.to_string());
                        // Seeds' errors 1..=5 times 1e-3 (sign alternating): p05/p95 of |e|.
                        for k in 1..=5 {
                            let e = 1e-3 * k as f64 * if k % 2 == 0 { -1.0 } else { 1.0 };
                            estimates.push(EstimateRow {
                                sigma_index: unit,
                                sigma_rad_s: 5.8e-6,
                                arw_rad_sqrt_s: 1e-9,
                                seed: k,
                                pass: 1,
                                method: m,
                                solver: Solver::ClosedForm,
                                quantity: q,
                                truth: 1.0,
                                estimate: 1.0 + e,
                                abs_error: e,
                                rel_error: (q != Quantity::DYz).then_some(e),
                                filter_std: None,
                                axes: Vec::new(),
                            });
                            ebi.push(bv.to_string());
                            ecorr.push(cv.to_string());
                        }
                    }
                }
            }
        }
        let col = |name: &str, values: Vec<String>| AxisColumn {
            name: name.into(),
            values,
        };
        let axes = vec![
            col("axis_bi_deg_per_h", bi),
            col("axis_white_correlation", corr),
        ];
        let eaxes = vec![
            col("axis_bi_deg_per_h", ebi),
            col("axis_white_correlation", ecorr),
        ];
        let sets = build(
            &rows,
            &axes,
            &estimates,
            &eaxes,
            &Selection::default(),
            None,
        )
        .unwrap();
        assert_eq!(sets.len(), 1, "one set for the one noise level: {sets:#?}");
        let set = &sets[0];
        assert!(
            set.groups.is_empty() && set.ratios.is_empty(),
            "nothing against sigma"
        );
        assert!(set.context.contains("5.80e-6 rad/s"), "{}", set.context);
        let stems: Vec<&str> = set.grids.iter().map(|g| g.stem.as_str()).collect();
        assert_eq!(
            stems,
            [
                "fig2_scale_factors_grid",
                "fig3_biases_grid",
                "fig4_misalignment_differences_grid"
            ]
        );
        let fig4 = &set.grids[2];
        assert_eq!(fig4.methods, [Method::Paper, Method::Traditional]);
        // Grid order: axes in column order, values numerically; short readable labels.
        assert_eq!(
            fig4.points,
            [
                "bi 0, white 0",
                "bi 0, white 0.8",
                "bi 0.003, white 0",
                "bi 0.003, white 0.8",
                "bi 0.01, white 0",
                "bi 0.01, white 0.8"
            ]
        );
        assert!(
            fig4.notes
                .iter()
                .any(|n| n == "Rows: bi = bi_deg_per_h, white = white_correlation")
        );
        // D_yz has no relative error: left out with a note, as in the figures against sigma.
        assert_eq!(fig4.quantities, [Quantity::DXy]);
        assert!(fig4.notes[0].starts_with("D_yz: truth 0"));
        assert_eq!(fig4.values.len(), 6 * 2);
        // The value is the summary's rms of its own cell; the band the quantiles of |error|.
        for v in &fig4.values {
            let unit = v.point as f64;
            assert!(
                (v.rms_pct - 100.0 * 1e-3 * (1.0 + unit)).abs() < 1e-12,
                "{v:?}"
            );
            // numpy.quantile([1, 2, 3, 4, 5], [0.05, 0.95]) = [1.2, 4.8]
            assert!((v.p05_pct - 0.12).abs() < 1e-12, "{v:?}");
            assert!((v.p95_pct - 0.48).abs() < 1e-12, "{v:?}");
        }
        // The ratio figure: one panel per group, D_yz included (absolute errors), 3 / 2.
        let ratio = &set.grid_ratios[0];
        assert_eq!(ratio.stem, "fig5_methods_traditional_vs_paper_grid");
        assert_eq!(ratio.panels.len(), 3);
        let (title, curves) = &ratio.panels[2];
        assert!(title.starts_with("Misalignment differences"));
        assert_eq!(curves.len(), 2, "D_xy and D_yz");
        assert!(
            curves
                .iter()
                .all(|(_, p)| p.len() == 6 && p.iter().all(|&(_, r)| r == 1.5))
        );
    }

    #[test]
    fn an_axis_grid_at_two_noise_levels_keeps_the_figures_against_sigma() {
        let mut rows = Vec::new();
        let mut values = Vec::new();
        for (a, av) in ["50", "100"].iter().enumerate() {
            for s in 0..2 {
                for m in [Method::Traditional, Method::Paper] {
                    rows.push(summary_row(
                        (2 * a + s) as u32,
                        m,
                        Quantity::DkX,
                        Some(1e-3),
                    ));
                    rows.last_mut().unwrap().sigma_rad_s = [1e-7, 1e-6][s];
                    values.push(av.to_string());
                }
            }
        }
        let axes = vec![AxisColumn {
            name: "axis_rate_hz".into(),
            values,
        }];
        let sets = build(&rows, &axes, &[], &[], &Selection::default(), None).unwrap();
        // Two sets against sigma (one per rate), then one grid set per noise level.
        assert_eq!(sets.len(), 4);
        assert_eq!(sets[0].groups[0].stem, "fig2_scale_factors_rate_hz_100");
        assert_eq!(sets[2].grids[0].stem, "fig2_scale_factors_grid_sigma0");
        assert_eq!(sets[3].grids[0].stem, "fig2_scale_factors_grid_sigma1");
        // Numeric order: 50 before 100.
        assert_eq!(sets[2].grids[0].points, ["rate 50", "rate 100"]);
    }

    /// Issue 14: `--x` over a 3-value numeric axis x a 2-value text axis, two solvers: one
    /// set per text value, a panel per quantity, a line per method and solver whose points are
    /// the summary's rms of their own cells, bands from the estimates, a linear axis for values
    /// spanning under 1.5 decades.
    #[test]
    fn figures_against_an_axis_have_a_line_per_method_and_solver() {
        let (mut rows, mut degree, mut kind) = (Vec::new(), Vec::new(), Vec::new());
        let (mut estimates, mut edegree, mut ekind) = (Vec::new(), Vec::new(), Vec::new());
        for (k, kv) in ["a", "b"].iter().enumerate() {
            for (d, dv) in ["12", "4", "8"].iter().enumerate() {
                let unit = (3 * k + d) as u32;
                for m in [Method::Traditional, Method::Paper] {
                    for solver in [Solver::Vector, Solver::ClosedForm] {
                        for q in [Quantity::DkX, Quantity::DYz] {
                            // A distinct rms per cell: unit, method, solver.
                            let rms = 1e-3
                                * (1.0 + unit as f64)
                                * if m == Method::Paper { 1.0 } else { 2.0 }
                                * if solver == Solver::Vector { 1.0 } else { 3.0 };
                            let mut r =
                                summary_row(unit, m, q, (q == Quantity::DkX).then_some(rms));
                            r.solver = solver;
                            r.sigma_rad_s = 1e-7;
                            rows.push(r);
                            degree.push(dv.to_string());
                            kind.push(kv.to_string());
                            for seed in 1..=5u32 {
                                let e = 1e-3 * f64::from(seed) * (1.0 + unit as f64);
                                estimates.push(EstimateRow {
                                    sigma_index: unit,
                                    sigma_rad_s: 1e-7,
                                    arw_rad_sqrt_s: 1e-9,
                                    seed,
                                    pass: 1,
                                    method: m,
                                    solver,
                                    quantity: q,
                                    truth: 1.0,
                                    estimate: 1.0 - e,
                                    abs_error: -e,
                                    rel_error: (q == Quantity::DkX).then_some(-e),
                                    filter_std: None,
                                    axes: Vec::new(),
                                });
                                edegree.push(dv.to_string());
                                ekind.push(kv.to_string());
                            }
                        }
                    }
                }
            }
        }
        let col = |name: &str, values: Vec<String>| AxisColumn {
            name: name.into(),
            values,
        };
        let axes = vec![col("axis_kind", kind), col("axis_degree", degree)];
        let eaxes = vec![col("axis_kind", ekind), col("axis_degree", edegree)];
        let x = |axis: &str| Selection {
            x: Some(axis.into()),
            ..Selection::default()
        };
        let sets = build(&rows, &axes, &estimates, &eaxes, &x("degree"), None).unwrap();
        assert_eq!(sets.len(), 2, "one set per value of the other axis");
        assert!(
            sets.iter()
                .all(|s| s.groups.is_empty() && s.grids.is_empty())
        );
        assert!(sets[1].context.contains("kind=b"), "{}", sets[1].context);
        let stems: Vec<&str> = sets.iter().map(|s| s.against[0].stem.as_str()).collect();
        assert_eq!(
            stems,
            [
                "fig2_scale_factors_vs_degree_kind_a",
                "fig2_scale_factors_vs_degree_kind_b"
            ]
        );
        let fig2 = &sets[1].against[0];
        assert!(!fig2.log_x, "4 to 12 is linear");
        assert_eq!(fig2.axis, "degree");
        assert_eq!(fig2.panels.len(), 1);
        let lines = &fig2.panels[0].lines;
        let keys: Vec<(Method, Solver)> = lines.iter().map(|l| (l.method, l.solver)).collect();
        assert_eq!(
            keys,
            [
                (Method::Paper, Solver::ClosedForm),
                (Method::Paper, Solver::Vector),
                (Method::Traditional, Solver::ClosedForm),
                (Method::Traditional, Solver::Vector)
            ]
        );
        for l in lines {
            let xs: Vec<f64> = l.points.iter().map(|p| p.x).collect();
            assert_eq!(xs, [4.0, 8.0, 12.0], "numeric order");
            let factor = if l.method == Method::Paper { 1.0 } else { 2.0 }
                * if l.solver == Solver::Vector { 1.0 } else { 3.0 };
            for p in &l.points {
                // kind b: units 3, 4, 5 are degrees 12, 4, 8.
                let unit = match p.x as u32 {
                    12 => 3.0,
                    4 => 4.0,
                    _ => 5.0,
                };
                let rms = 100.0 * 1e-3 * (1.0 + unit) * factor;
                assert!((p.rms_pct - rms).abs() < 1e-12 * rms, "{l:?}");
                // numpy.quantile([1, 2, 3, 4, 5], [0.05, 0.95]) = [1.2, 4.8], times the unit's.
                let e = 100.0 * 1e-3 * (1.0 + unit);
                assert!((p.p05_pct - 1.2 * e).abs() < 1e-12, "{p:?}");
                assert!((p.p95_pct - 4.8 * e).abs() < 1e-12, "{p:?}");
            }
        }
        // D_yz (truth 0): a note, no panel.
        let fig4 = &sets[1].against[1];
        assert!(fig4.panels.is_empty() && fig4.notes[0].starts_with("D_yz: truth 0"));
        // --solver: that solver's lines only.
        let one = Selection {
            solver: Some("vector".into()),
            ..x("degree")
        };
        let sets = build(&rows, &axes, &estimates, &eaxes, &one, None).unwrap();
        assert!(
            sets[0].against[0].panels[0]
                .lines
                .iter()
                .all(|l| l.solver == Solver::Vector)
        );
        // A text axis and an unknown axis are named.
        let e = build(&rows, &axes, &estimates, &eaxes, &x("kind"), None).unwrap_err();
        assert_eq!(
            e,
            FigureDataError::NotNumericAxis {
                axis: "kind".into(),
                values: "a, b".into()
            }
        );
        let e = build(&rows, &axes, &estimates, &eaxes, &x("rate"), None).unwrap_err();
        assert!(
            e.to_string()
                .contains("no axis `rate` (its axes: kind, degree)"),
            "{e}"
        );
    }

    #[test]
    fn the_predicted_std_and_the_bound_follow_their_cells_and_the_caption_counts_the_bias() {
        use crate::store::tables::PredictionColumns;
        // dk_x at three noise levels, both methods; predictions for every cell but the paper
        // method's at sigma_index 1, and a bound only for the traditional method.
        let mut rows = Vec::new();
        let mut columns = Vec::new();
        for s in 0..3 {
            for m in [Method::Traditional, Method::Paper] {
                let mut r = summary_row(s, m, Quantity::DkX, Some(1e-3));
                // A mean error of 10 standard errors at the last level of the paper method.
                r.rel_error_mean = Some(if m == Method::Paper && s == 2 {
                    1e-2
                } else {
                    0.0
                });
                r.rel_error_sem = Some(1e-3);
                if !(m == Method::Paper && s == 1) {
                    let scale = f64::from(s + 1) * if m == Method::Paper { 1.0 } else { 2.0 };
                    columns.push(PredictionColumns {
                        sigma_index: s,
                        pass: r.pass,
                        method: m,
                        solver: r.solver,
                        quantity: r.quantity,
                        abs_error_std_predicted: Some(scale),
                        rel_error_std_predicted: Some(1e-3 * scale),
                        abs_error_std_bound: (m == Method::Traditional).then_some(0.5 * scale),
                        rel_error_std_bound: (m == Method::Traditional).then_some(0.5e-3 * scale),
                    });
                }
                rows.push(r);
            }
        }
        let predictions = Predictions::new(Some(columns));
        let sets = build_with_predictions(
            &rows,
            &[],
            &[],
            &[],
            &predictions,
            &Selection::default(),
            None,
        )
        .unwrap();
        let fig2 = &sets[0].groups[0];
        let (paper, traditional) = (&fig2.panels[0].curves[0], &fig2.panels[1].curves[0]);
        // (sigma, %) at the cells that have them, by increasing sigma.
        let pct = |x: f64| 100.0 * x;
        assert_eq!(
            paper.predicted,
            [(1e-8, pct(1e-3)), (1e-6, pct(1e-3 * 3.0))]
        );
        assert!(paper.bound.is_empty());
        let levels = [1e-8, 1e-7, 1e-6];
        let traditional_at = |f: f64| -> Vec<(f64, f64)> {
            (0..3)
                .map(|s| (levels[s], pct(f * ((s + 1) as f64 * 2.0))))
                .collect()
        };
        assert_eq!(traditional.predicted, traditional_at(1e-3));
        assert_eq!(traditional.bound, traditional_at(0.5e-3));
        // Five points have a prediction; one of them a significant mean error.
        assert_eq!(fig2.prediction.len(), 2);
        assert!(
            fig2.prediction[1].contains("at 1 of 5 points"),
            "{:?}",
            fig2.prediction
        );
        // Without predictions: no lines and no caption.
        let plain = build(&rows, &[], &[], &[], &Selection::default(), None).unwrap();
        let fig2 = &plain[0].groups[0];
        assert!(fig2.prediction.is_empty());
        assert!(
            fig2.panels
                .iter()
                .flat_map(|p| &p.curves)
                .all(|c| c.predicted.is_empty() && c.bound.is_empty())
        );
    }

    #[test]
    fn an_unknown_pass_or_solver_is_named() {
        let rows = vec![summary_row(0, Method::Paper, Quantity::DkX, Some(1e-3))];
        let e = build(
            &rows,
            &[],
            &[],
            &[],
            &Selection {
                pass: Some(7),
                ..Selection::default()
            },
            None,
        );
        assert_eq!(e.unwrap_err(), FigureDataError::NoPass { pass: 7, last: 1 });
        let sel = Selection {
            solver: Some("magic".into()),
            ..Selection::default()
        };
        let e = build(&rows, &[], &[], &[], &sel, None);
        assert!(
            e.unwrap_err()
                .to_string()
                .contains("no solver \"magic\" in the summary table (it has closed-form)")
        );
    }
}
