//! `fogcal summary DIR`: a readable table of a finished run, from its `summary.parquet`.
//!
//! One block per (method, solver) of the chosen pass (default: the last): a row per grid point
//! (noise level and sweep axes), a column per quantity, each cell the mean and, in parentheses,
//! the standard deviation over seeds of the relative error in percent (the absolute error, in
//! the quantity's unit, where the truth is 0 and the relative error is undefined). For the Kalman
//! filter a second line per grid point, `filter std`, holds the mean of the filter's own std
//! (the summary's `filter_std_mean`) under the Monte Carlo std, in its unit. Blocks and columns
//! are in the model's order (the paper method first, solvers by name, the quantities in the
//! paper's order); rows by grid index.
//!
//! The text fits [`WIDTH`] columns (issue 13): a block is cut into tables of a quantity group
//! each (scale factors, biases, misalignment differences, misalignment angles), a group into
//! equal parts where it does not fit, and every column head names its unit (`dk_x, %`, or
//! `D_yz abs, deg` for an absolute error).

use crate::config::AxisValue;
use std::collections::BTreeSet;
use std::fmt::Write;

use super::error::SummaryError;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::{Named, counted};
use crate::model::spec::Method;
use crate::store::tables::SummaryRow;

/// Which part of the summary to show. Method and solver are spellings as the user gave them;
/// [`render`] checks them against the run.
#[derive(Debug, Clone, Default)]
pub struct Filter {
    /// Only this method.
    pub method: Option<String>,
    /// Only this solver.
    pub solver: Option<String>,
    /// This pass (default: the last).
    pub pass: Option<u32>,
}

/// The sweep-axis values of a grid point: `(axis_<name>, value)`.
type AxisValues = [(String, AxisValue)];

/// Width of a quantity's column.
const CELL: usize = 19;

/// Width of the sigma column.
const SIGMA: usize = 11;

/// Widest line of the text, unless the sigma and axis columns alone are wider.
pub const WIDTH: usize = 100;

/// Renders the part of `rows` that `filter` selects as text; an error names an unknown filter
/// value and what the run has, rather than showing nothing.
pub fn render(rows: &[SummaryRow], filter: &Filter) -> Result<String, SummaryError> {
    let (pass, selected) = select(rows, filter)?;
    let blocks: BTreeSet<(Method, Solver)> =
        selected.iter().map(|r| (r.method, r.solver)).collect();
    let mut out = String::new();
    for (method, solver) in blocks {
        let block: Vec<&SummaryRow> = selected
            .iter()
            .copied()
            .filter(|r| r.method == method && r.solver == solver)
            .collect();
        write_block(&mut out, method, solver, pass, &block);
    }
    Ok(out)
}

/// The spellings of `values`, comma-separated, in the order of the spellings.
fn list<T: Named>(values: impl Iterator<Item = T>) -> String {
    let names: BTreeSet<&str> = values.map(T::spelling).collect();
    names.into_iter().collect::<Vec<_>>().join(", ")
}

/// The value of `T` spelled `given`, if the run has it; else an error from `unknown` with the
/// spellings the run has.
fn resolve<T: Named + Ord>(
    given: Option<&str>,
    present: &BTreeSet<T>,
    unknown: impl FnOnce(String, String) -> SummaryError,
) -> Result<Option<T>, SummaryError> {
    let Some(given) = given else {
        return Ok(None);
    };
    match T::from_name(given).filter(|v| present.contains(v)) {
        Some(v) => Ok(Some(v)),
        None => Err(unknown(given.to_string(), list(present.iter().copied()))),
    }
}

/// The pass and the rows of the filter.
fn select<'r>(
    rows: &'r [SummaryRow],
    filter: &Filter,
) -> Result<(u32, Vec<&'r SummaryRow>), SummaryError> {
    let last = rows
        .iter()
        .map(|r| r.pass)
        .max()
        .ok_or(SummaryError::Empty)?;
    let pass = filter.pass.unwrap_or(last);
    let methods: BTreeSet<Method> = rows.iter().map(|r| r.method).collect();
    let solvers: BTreeSet<Solver> = rows.iter().map(|r| r.solver).collect();
    let method = resolve(filter.method.as_deref(), &methods, |given, available| {
        SummaryError::UnknownMethod { given, available }
    })?;
    let solver = resolve(filter.solver.as_deref(), &solvers, |given, available| {
        SummaryError::UnknownSolver { given, available }
    })?;
    if pass > last {
        return Err(SummaryError::NoPass { pass, last });
    }
    let selected: Vec<&SummaryRow> = rows
        .iter()
        .filter(|r| {
            r.pass == pass
                && method.is_none_or(|m| r.method == m)
                && solver.is_none_or(|s| s.shows(r.solver))
        })
        .collect();
    if selected.is_empty() {
        return Err(SummaryError::NothingMatches {
            last,
            methods: list(methods.into_iter()),
            solvers: list(solvers.into_iter()),
        });
    }
    Ok((pass, selected))
}

/// One grid point of a block: its grid index, sigma and sweep-axis values.
type Point<'r> = (u32, f64, &'r AxisValues);

/// One block: its heading, then a table per quantity group (or part of one), each with its
/// column heads and one line per grid point.
fn write_block(out: &mut String, method: Method, solver: Solver, pass: u32, block: &[&SummaryRow]) {
    let quantities: BTreeSet<Quantity> = block.iter().map(|r| r.quantity).collect();
    // One line per grid point (sigma and the sweep axes, if any).
    let mut points: Vec<Point<'_>> = block
        .iter()
        .map(|r| (r.sigma_index, r.sigma_rad_s, r.axes.as_slice()))
        .collect();
    points.sort_by_key(|s| s.0);
    points.dedup_by_key(|s| s.0);
    let n = block.iter().map(|r| r.n_total).max().unwrap_or(0);
    let filter = block.iter().any(|r| r.filter_std_mean.is_some());
    let _ = writeln!(
        out,
        "\nmethod {method}, solver {solver}, pass {pass}: mean (std) over {}{}",
        counted(u64::from(n), "seed"),
        if filter {
            "; filter std: its own, mean"
        } else {
            ""
        }
    );
    let axes = points.first().map_or(&[][..], |p| p.2);
    let axis_widths: Vec<usize> = axes.iter().map(|(a, _)| a.len().max(12)).collect();
    let prefix = SIGMA + axis_widths.iter().map(|w| w + 1).sum::<usize>();
    let per_line = (WIDTH.saturating_sub(prefix) / (CELL + 1)).max(1);
    for (i, part) in parts(&quantities, per_line).into_iter().enumerate() {
        if i > 0 {
            let _ = writeln!(out);
        }
        let _ = write!(out, "{:>SIGMA$}", "sigma rad/s");
        for ((a, _), w) in axes.iter().zip(&axis_widths) {
            let _ = write!(out, " {a:>w$}");
        }
        for &q in &part {
            let _ = write!(out, " {:>CELL$}", head(q, block));
        }
        let _ = writeln!(out);
        for &(si, sigma, axes) in &points {
            let _ = write!(out, "{sigma:>SIGMA$.3e}");
            for ((_, v), w) in axes.iter().zip(&axis_widths) {
                let _ = match v {
                    AxisValue::Number(x) => write!(out, " {x:>w$.4e}"),
                    AxisValue::Bool(b) => write!(out, " {b:>w$}"),
                    AxisValue::Text(t) => write!(out, " {t:>w$}"),
                };
            }
            let cell = |q: Quantity| {
                block
                    .iter()
                    .copied()
                    .find(|r| r.sigma_index == si && r.quantity == q)
            };
            for &q in &part {
                let _ = write!(out, " {:>CELL$}", cell_text(cell(q)));
            }
            let _ = writeln!(out);
            if filter {
                let _ = write!(out, "{:>SIGMA$}", "filter std");
                for w in &axis_widths {
                    let _ = write!(out, " {:>w$}", "");
                }
                for &q in &part {
                    let _ = write!(out, " {:>CELL$}", filter_text(cell(q)));
                }
                let _ = writeln!(out);
            }
        }
    }
}

/// The quantity group of `q`: scale factors, biases, misalignment differences, angles, and the
/// accelerometers' biases, scale factors and misalignments.
fn group(q: Quantity) -> crate::model::coefficients::QuantityGroup {
    q.group()
}

/// The quantities cut into tables: one per group, a group cut into equal parts of at most
/// `per_line` quantities where it is wider.
fn parts(quantities: &BTreeSet<Quantity>, per_line: usize) -> Vec<Vec<Quantity>> {
    let mut groups: Vec<Vec<Quantity>> = Vec::new();
    for &q in quantities {
        match groups.last_mut() {
            Some(g) if group(g[0]) == group(q) => g.push(q),
            _ => groups.push(vec![q]),
        }
    }
    groups
        .into_iter()
        .flat_map(|g| {
            let pieces = g.len().div_ceil(per_line);
            let size = g.len().div_ceil(pieces);
            g.chunks(size).map(<[Quantity]>::to_vec).collect::<Vec<_>>()
        })
        .collect()
}

/// The head of a quantity's column, with the unit of its cells: `dk_x, %`, or `D_yz abs, deg`
/// where the truth is 0 and the cells are absolute errors.
fn head(q: Quantity, block: &[&SummaryRow]) -> String {
    let relative = block.iter().any(|r| r.quantity == q && r.n > 0);
    if relative {
        format!("{q}, %")
    } else {
        format!("{q} abs, {}", q.unit().spelling())
    }
}

/// A cell: the relative error's mean (std) in %, or the absolute error where the truth is 0.
fn cell_text(r: Option<&SummaryRow>) -> String {
    match r {
        Some(r) if r.n > 0 => mean_std(r.rel_error_mean, r.rel_error_std, 100.0),
        Some(r) => format!("abs {}", mean_std(r.abs_error_mean, None, 1.0)),
        None => "-".to_string(),
    }
}

/// The filter's own std under a cell, in the unit of the cell's std (`(4.1e-2)`, placed under
/// the Monte Carlo std): percent of |truth| where the cell is relative.
fn filter_text(r: Option<&SummaryRow>) -> String {
    let relative = r.is_some_and(|r| r.n > 0);
    let scale = if relative { 100.0 } else { 1.0 };
    match r.and_then(|r| r.filter_std_in(relative)) {
        Some(f) => format!("({:.1e})", scale * f),
        None => "-".to_string(),
    }
}

fn mean_std(mean: Option<f64>, std: Option<f64>, scale: f64) -> String {
    match (mean, std) {
        (Some(m), Some(s)) => format!("{:+.2e} ({:.1e})", m * scale, s * scale),
        (Some(m), None) => format!("{:+.2e}", m * scale),
        _ => "-".to_string(),
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A summary row of unit truth whose statistics are all 1e-3 (no filter std).
    pub(in crate::report) fn row(
        method: Method,
        solver: Solver,
        quantity: Quantity,
        sigma_index: u32,
    ) -> SummaryRow {
        let some = Some(1e-3);
        SummaryRow {
            sigma_index,
            sigma_rad_s: 1e-7 * f64::from(sigma_index + 1),
            arw_rad_sqrt_s: 1e-8,
            pass: 0,
            method,
            solver,
            quantity,
            truth: 1.0,
            n: 2,
            n_total: 2,
            rel_error_mean: some,
            rel_error_std: some,
            rel_error_sem: some,
            rel_error_rms: some,
            rel_error_min: some,
            rel_error_p05: some,
            rel_error_median: some,
            rel_error_p95: some,
            rel_error_max: some,
            abs_error_mean: some,
            abs_error_std: some,
            abs_error_sem: some,
            abs_error_rms: some,
            abs_error_min: some,
            abs_error_p05: some,
            abs_error_median: some,
            abs_error_p95: some,
            abs_error_max: some,
            filter_std_mean: None,
            axes: Vec::new(),
        }
    }

    /// The Kalman filter's row of `dk_x`: truth -2e-5, the Monte Carlo std 1e-6 (0.05 of
    /// |truth|), the filter's own 1.2e-6 (0.06 of |truth|).
    pub(in crate::report) fn kalman_dk_x() -> SummaryRow {
        let mut r = row(Method::Kalman, Solver::Filter, Quantity::DkX, 0);
        r.truth = -2e-5;
        r.rel_error_std = Some(0.05);
        r.abs_error_std = Some(1e-6);
        r.filter_std_mean = Some(1.2e-6);
        r
    }

    #[test]
    fn a_method_or_solver_the_run_lacks_is_named_with_what_it_has() {
        let rows = vec![row(Method::Paper, Solver::Vector, Quantity::DkX, 0)];
        let filter = |method: &str, solver: &str| Filter {
            method: (!method.is_empty()).then(|| method.to_string()),
            solver: (!solver.is_empty()).then(|| solver.to_string()),
            pass: None,
        };
        // A known spelling that this run does not have is as unknown as a misspelling.
        assert_eq!(
            render(&rows, &filter("traditional", "")).unwrap_err(),
            SummaryError::UnknownMethod {
                given: "traditional".into(),
                available: "paper".into()
            }
        );
        let e = render(&rows, &filter("", "closed-form")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown solver \"closed-form\": this run has solvers vector"
        );
        assert_eq!(render(&[], &Filter::default()), Err(SummaryError::Empty));
    }

    #[test]
    fn columns_follow_the_papers_order_and_rows_the_grid() {
        let rows = vec![
            row(Method::Paper, Solver::ClosedForm, Quantity::WnX, 1),
            row(Method::Paper, Solver::ClosedForm, Quantity::DXy, 0),
            row(Method::Paper, Solver::ClosedForm, Quantity::DkY, 1),
            row(Method::Paper, Solver::ClosedForm, Quantity::DkX, 1),
            row(Method::Paper, Solver::ClosedForm, Quantity::DkX, 0),
        ];
        let text = render(&rows, &Filter::default()).unwrap();
        let heads: Vec<&str> = text
            .lines()
            .filter(|l| l.starts_with("sigma rad/s"))
            .collect();
        // One table per quantity group, in the paper's order.
        assert_eq!(heads.len(), 3, "{text}");
        assert!(heads[0].ends_with("dk_x, %             dk_y, %"), "{text}");
        assert!(
            heads[1].ends_with("w_nx, %") && heads[2].ends_with("D_xy, %"),
            "{text}"
        );
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[3].starts_with("   1.000e-7"), "{text}");
        assert!(lines[4].starts_with("   2.000e-7"), "{text}");
        // A cell the run does not have is a dash.
        assert_eq!(lines[3].split_whitespace().last(), Some("-"), "{text}");
    }

    /// Every quantity of the vector solver at three noise levels, D_yz with a truth of 0, and
    /// `axes` sweep axes.
    fn vector_rows(axes: usize) -> Vec<SummaryRow> {
        let mut rows = Vec::new();
        for si in 0..3 {
            for q in Quantity::ALL {
                let mut r = row(Method::Paper, Solver::Vector, q, si);
                if q == Quantity::DYz {
                    r.n = 0;
                }
                r.axes = (0..axes)
                    .map(|a| (format!("axis_p{a}"), AxisValue::Number(f64::from(si) * 0.1)))
                    .collect();
                rows.push(r);
            }
        }
        rows
    }

    #[test]
    fn the_text_fits_100_columns_and_every_head_names_its_unit() {
        for axes in [0, 2, 4] {
            let text = render(&vector_rows(axes), &Filter::default()).unwrap();
            for line in text.lines() {
                assert!(
                    line.len() <= WIDTH,
                    "{} columns: {line}\n{text}",
                    line.len()
                );
            }
            // Every quantity once, under a head that names the unit of its cells.
            let mut seen = Vec::new();
            for head in text.lines().filter(|l| l.starts_with("sigma rad/s")) {
                for cell in head.as_bytes()[SIGMA + 13 * axes..].chunks(CELL + 1) {
                    let cell = std::str::from_utf8(cell).unwrap().trim();
                    let (name, unit) = cell.split_once(", ").expect(cell);
                    let q = Quantity::from_name(name.trim_end_matches(" abs")).expect(name);
                    if q == Quantity::DYz {
                        assert_eq!(cell, "D_yz abs, deg");
                    } else {
                        assert_eq!(unit, "%", "{cell}");
                    }
                    seen.push(q);
                }
            }
            assert_eq!(seen, Quantity::ALL, "{text}");
        }
    }

    /// The Kalman filter's own std under the Monte Carlo std of each cell, in its unit: relative
    /// to |truth| in % where the cell is relative, absolute where the truth is 0; the other
    /// methods have no such line.
    #[test]
    fn the_kalman_block_shows_the_filters_own_std_under_each_line() {
        let relative = kalman_dk_x();
        let mut absolute = row(Method::Kalman, Solver::Filter, Quantity::DYz, 0);
        absolute.truth = 0.0;
        absolute.n = 0;
        absolute.filter_std_mean = Some(3e-6);
        let paper = row(Method::Paper, Solver::Vector, Quantity::DkX, 0);
        let text = render(&[relative, absolute, paper], &Filter::default()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let filter_lines: Vec<usize> = (0..lines.len())
            .filter(|&i| lines[i].starts_with(" filter std"))
            .collect();
        // One per table of the Kalman block (scale factors, misalignment angles), none for the
        // paper method's.
        assert_eq!(filter_lines.len(), 2, "{text}");
        let (dk, dyz) = (lines[filter_lines[0]], lines[filter_lines[1]]);
        assert!(dk.ends_with("(6.0e0)"), "{text}");
        assert!(dyz.ends_with("(3.0e-6)"), "{text}");
        // The filter's std sits under the Monte Carlo std, the closing parentheses aligned (an
        // absolute cell shows its mean alone).
        let above = lines[filter_lines[0] - 1];
        assert!(above.ends_with("(5.0e0)"), "{text}");
        assert_eq!(dk.len(), above.len(), "{text}");
        assert!(text.contains("filter std: its own, mean"));
        assert_eq!(text.matches("filter std: its own").count(), 1, "{text}");
    }
}
