//! Drawing the figures against one sweep axis ([`super::against`]): one panel per quantity, three
//! to a row, the axis across (log or linear, as the figure says), |relative error| % up on a log
//! axis shared by the panels, and in each panel a line (rms) and a light band (5-95 %) per method
//! and solver. A line's colour is its solver's, its line and marker its method's (paper: solid,
//! circles; traditional: dashed, triangles), so that the two methods of one solver pair up; the
//! legend is under the panels.

use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::combinators::LogCoord;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use super::against::{AxisFigure, AxisLine, AxisPanel};
use super::draw::{
    DrawResult, FIGURE_MESH, band, err, log_label, log_range, markers, nothing_to_draw,
    styled_line, title_block,
};
use super::font::{FAMILY, register_font};
use super::style::{Marker, PALETTE, QuantityStyle};
use crate::model::calibration::Solver;
use crate::model::spec::Method;

/// Panels per row.
const COLUMNS: usize = 3;
/// Width of a figure; height of the title block, of a row of panels and of the legend, pixels.
const WIDTH: u32 = 1400;
const HEAD: u32 = 100;
const ROW: u32 = 460;
const LEGEND: u32 = 64;
/// Height of one row of the legend, pixels.
const LEGEND_ROW: i32 = 28;

/// Size of a figure of `panels` panels.
pub fn size(panels: usize) -> (u32, u32) {
    let rows = panels.max(1).div_ceil(COLUMNS) as u32;
    (WIDTH, HEAD + ROW * rows + LEGEND)
}

/// How the line of `method` and `solver` is drawn: the colour of the solver, the marker of the
/// method (paper circles, traditional triangles, the filter squares), solid for the paper's.
fn line_style(method: Method, solver: Solver) -> QuantityStyle {
    let s = Solver::ALL.iter().position(|&x| x == solver).unwrap_or(0);
    QuantityStyle {
        colour: PALETTE[s % PALETTE.len()],
        marker: match method {
            Method::Paper => Marker::Circle,
            Method::Traditional => Marker::Triangle,
            Method::Kalman => Marker::Square,
        },
        dashed: method != Method::Paper,
    }
}

/// The x range of `xs` with some room: in log space for a log axis.
fn x_range(xs: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in xs {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if lo > hi {
        return None;
    }
    if log {
        return Some(log_range(lo, hi));
    }
    let pad = if hi > lo {
        0.04 * (hi - lo)
    } else {
        0.1 * lo.abs().max(1.0)
    };
    Some((lo - pad, hi + pad))
}

/// The positive range of the values (rms and band) of every panel.
fn y_range(panels: &[AxisPanel]) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in panels.iter().flat_map(|p| &p.lines).flat_map(|l| &l.points) {
        for y in [p.rms_pct, p.p05_pct, p.p95_pct] {
            if y > 0.0 && y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    (lo <= hi).then(|| log_range(lo, hi))
}

/// Draws one figure against an axis onto `root`.
pub fn axis_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &AxisFigure,
    context: &str,
) -> DrawResult<()> {
    register_font();
    root.fill(&WHITE).map_err(err)?;
    let mut lines = vec![
        format!("{context}."),
        format!(
            "Line: rms over seeds of |relative error|; band: 5-95 % of |error| over seeds; log y axis, {} x axis. A line not seen lies under another (equal estimates).",
            if fig.log_x { "log" } else { "linear" }
        ),
    ];
    if !fig.notes.is_empty() {
        lines.push(format!("{}.", fig.notes.join(". ")));
    }
    let (head, body) = root.split_vertically(HEAD);
    title_block(&head, &fig.title, &lines, 17)?;
    let xs = fig
        .panels
        .iter()
        .flat_map(|p| &p.lines)
        .flat_map(|l| &l.points)
        .map(|p| p.x);
    let (Some(x), Some(y)) = (x_range(xs, fig.log_x), y_range(&fig.panels)) else {
        nothing_to_draw(&body, "no positive values to draw on a log axis", (40, 40))?;
        return root.present().map_err(err);
    };
    let (grid, legend) = body.split_vertically(body.dim_in_pixel().1 - LEGEND);
    let rows = fig.panels.len().div_ceil(COLUMNS).max(1);
    let areas = grid.split_evenly((rows, COLUMNS));
    for (panel, area) in fig.panels.iter().zip(&areas) {
        if fig.log_x {
            draw_panel(area, panel, &fig.axis, (x.0..x.1).log_scale(), y)?;
        } else {
            draw_panel(area, panel, &fig.axis, x.0..x.1, y)?;
        }
    }
    draw_legend(&legend, fig)?;
    root.present().map_err(err)
}

/// One quantity's panel: the bands first (so that none covers a line), then the lines.
fn draw_panel<DB, X>(
    area: &DrawingArea<DB, Shift>,
    panel: &AxisPanel,
    axis: &str,
    x: X,
    (y0, y1): (f64, f64),
) -> DrawResult<()>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(panel.quantity.name(), (FAMILY, 22))
        .margin(12)
        .margin_right(22)
        .x_label_area_size(50)
        .y_label_area_size(75)
        .build_cartesian_2d(x, (y0..y1).log_scale())
        .map_err(err)?;
    let label = |v: &f64| log_label(*v);
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(axis)
            .y_desc("|relative error|, %")
            .x_labels(6)
            .x_label_formatter(&label)
            .y_label_formatter(&label);
        FIGURE_MESH.apply(&mut mesh);
        mesh.draw().map_err(err)?;
    }
    for line in &panel.lines {
        let points: Vec<(f64, f64, f64)> = line
            .points
            .iter()
            .map(|p| (p.x, p.p05_pct, p.p95_pct))
            .collect();
        band(
            &mut chart,
            &points,
            line_style(line.method, line.solver).colour,
            y0,
        )?;
    }
    for line in &panel.lines {
        draw_line(&mut chart, line)?;
    }
    Ok(())
}

/// One method and solver's rms line with its markers.
fn draw_line<'a, DB, X>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, LogCoord<f64>>>,
    line: &AxisLine,
) -> DrawResult<()>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64>,
{
    let style = line_style(line.method, line.solver);
    let points: Vec<(f64, f64)> = line
        .points
        .iter()
        .filter(|p| p.rms_pct > 0.0)
        .map(|p| (p.x, p.rms_pct))
        .collect();
    styled_line(chart, &points, style)?;
    markers(chart, &points, style)
}

/// The legend under the panels: a row per method, a column per solver (so that the entries
/// of one solver stand above each other; one row of six overlapped, seen in the PNG).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &AxisFigure,
) -> DrawResult<()> {
    let mut methods: Vec<Method> = Vec::new();
    let mut solvers: Vec<Solver> = Vec::new();
    for l in fig.panels.iter().flat_map(|p| &p.lines) {
        if !methods.contains(&l.method) {
            methods.push(l.method);
        }
        if !solvers.contains(&l.solver) {
            solvers.push(l.solver);
        }
    }
    methods.sort();
    solvers.sort();
    let step = (WIDTH as i32 - 40) / solvers.len().max(1) as i32;
    let entries: std::collections::BTreeSet<(Method, Solver)> = fig
        .panels
        .iter()
        .flat_map(|p| &p.lines)
        .map(|l| (l.method, l.solver))
        .collect();
    for (method, solver) in entries {
        let row = methods.iter().position(|&m| m == method).unwrap_or(0) as i32;
        let col = solvers.iter().position(|&s| s == solver).unwrap_or(0) as i32;
        let (x, y) = (20 + step * col, 14 + LEGEND_ROW * row);
        area.draw(&line_style(method, solver).legend_sample((x, y), 40))
            .map_err(err)?;
        area.draw(&Text::new(
            format!("{method}, {solver}"),
            (x + 50, y - 10),
            (FAMILY, 18).into_font(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_solver_keeps_its_colour_and_a_method_its_line() {
        let a = line_style(Method::Paper, Solver::Vector);
        let b = line_style(Method::Traditional, Solver::Vector);
        assert_eq!(a.colour, b.colour);
        assert!(!a.dashed && b.dashed && a.marker != b.marker);
        assert_ne!(
            line_style(Method::Paper, Solver::ClosedForm).colour,
            line_style(Method::Paper, Solver::LeastSquares).colour
        );
        assert_eq!(size(3).1 + ROW, size(6).1);
        assert_eq!(size(1), size(3));
    }
}
