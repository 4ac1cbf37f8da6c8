//! Drawing the figures across the grid of a sweep with extra axes ([`super::grid`]): one row
//! per grid point, its label on the left, one panel per quantity (or per group for the ratio
//! figure), the value axis logarithmic (linear for the ratio, as fig 5). The figure grows with the number of rows and panels.

use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::data::{GridFigure, GridRatioFigure, GridValue, RatioRow};
use super::draw::{DrawResult, MeshLook, err, log_label, nothing_to_draw, title_block};
use super::font::{FAMILY, register_font};
use super::style::PALETTE;
use crate::model::spec::Method;

/// A panel of a grid figure: the value axis `X` across, one row per grid point down.
type RowChart<'a, DB, X> = ChartContext<'a, DB, Cartesian2d<X, RangedCoordf64>>;

/// The axes of the figures across the grid.
const GRID_MESH: MeshLook = MeshLook {
    label_px: 15,
    desc_px: 17,
    light: 240,
    bold: 205,
};

/// Height of the title block, of one grid row, of the x-axis labels; width of the row labels
/// and of one panel, pixels.
const HEAD: u32 = 125;
const ROW: u32 = 28;
const FOOT: u32 = 120;
const LABELS: u32 = 380;
const PANEL: u32 = 300;

/// Size of a figure of `rows` grid points and `panels` panels.
pub fn size(rows: usize, panels: usize) -> (u32, u32) {
    (
        (LABELS + PANEL * panels.max(1) as u32).max(1400),
        HEAD + FOOT + ROW * rows.max(1) as u32,
    )
}

/// Log range of positive `values` with some room; `None` when there is none.
fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for v in values.filter(|v| *v > 0.0 && v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    if lo == hi {
        (lo, hi) = (lo / 2.0, hi * 2.0);
    }
    let f = (hi / lo).powf(0.06).max(1.15);
    Some((lo / f, hi * f))
}

/// Fills `root` white and draws the title and the lines under it.
fn header<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    lines: &[String],
) -> DrawResult<()> {
    root.fill(&WHITE).map_err(err)?;
    title_block(root, title, lines, 17)
}

/// Draws the row labels right-aligned left of the panels, at the pixel rows of `ys`.
fn row_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    labels: &[String],
    ys: &[i32],
) -> DrawResult<()> {
    let style = (FAMILY, 16)
        .into_font()
        .into_text_style(root)
        .pos(Pos::new(HPos::Right, VPos::Center));
    for (l, &y) in labels.iter().zip(ys) {
        root.draw(&Text::new(
            l.clone(),
            (LABELS as i32 - 12, y),
            style.clone(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The y coordinate of grid point `i` of `n` (the first on top).
fn row_y(i: usize, n: usize) -> f64 {
    (n - 1 - i) as f64
}

/// The marker of method `m` (paper: circle, other: triangle, further: cross), centred at `c`.
fn marker<DB: DrawingBackend>(
    m: usize,
    c: (f64, f64),
    colour: RGBColor,
) -> DynElement<'static, DB, (f64, f64)> {
    match m {
        0 => Circle::new(c, 5, colour.filled()).into_dyn(),
        1 => TriangleMarker::new(c, 6, colour.filled()).into_dyn(),
        _ => Cross::new(c, 6, colour.stroke_width(2)).into_dyn(),
    }
}

/// The legend of the methods, right of the title: each method's marker and name.
fn method_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    methods: &[Method],
) -> DrawResult<()> {
    let (w, _) = root.dim_in_pixel();
    // 200 px per method, flush with the right edge (three methods once a sequence is swept).
    let first = w as i32 - 20 - 200 * methods.len() as i32;
    for (m, name) in methods.iter().enumerate() {
        let x = first + 200 * m as i32;
        let colour = PALETTE[m % PALETTE.len()];
        root.draw(&PathElement::new(
            vec![(x - 14, 22), (x + 14, 22)],
            colour.stroke_width(2),
        ))
        .map_err(err)?;
        root.draw(&match m {
            0 => Circle::new((x, 22), 6, colour.filled()).into_dyn(),
            1 => TriangleMarker::new((x, 22), 7, colour.filled()).into_dyn(),
            _ => Cross::new((x, 22), 6, colour.stroke_width(2)).into_dyn(),
        })
        .map_err(err)?;
        root.draw(&Text::new(
            format!("{name} method"),
            (x + 20, 12),
            (FAMILY, 19).into_font(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The panel areas of a figure of `panels` panels: right of the row labels, below the title.
fn panel_areas<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: usize,
) -> Vec<DrawingArea<DB, Shift>> {
    let (_, body) = root.split_vertically(HEAD);
    let (_, panels_area) = body.split_horizontally(LABELS);
    panels_area.split_evenly((1, panels.max(1)))
}

/// A panel's chart: `caption` on top, the value axis `x` across, `n` grid rows down.
fn row_chart<'a, DB, X>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    x: X,
    n: usize,
) -> DrawResult<RowChart<'a, DB, X::CoordDescType>>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
{
    ChartBuilder::on(area)
        .caption(caption, (FAMILY, 20))
        .margin_right(20)
        .margin_left(8)
        .x_label_area_size(50)
        .y_label_area_size(0)
        .build_cartesian_2d(x, -0.5..(n as f64 - 0.5))
        .map_err(err)
}

/// A panel's value axis (`desc`, tick labels by `label`) and the faint lines between its `n`
/// rows, across `x0..x1`.
fn row_mesh<DB, X>(
    chart: &mut RowChart<'_, DB, X>,
    desc: &str,
    label: &dyn Fn(&f64) -> String,
    (x0, x1): (f64, f64),
    n: usize,
) -> DrawResult<()>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    {
        let mut mesh = chart.configure_mesh();
        mesh.disable_y_mesh()
            .x_labels(6)
            .x_desc(desc)
            .x_label_formatter(label);
        GRID_MESH.apply(&mut mesh);
        mesh.draw().map_err(err)?;
    }
    chart
        .draw_series((1..n).map(|k| {
            let y = k as f64 - 0.5;
            PathElement::new(vec![(x0, y), (x1, y)], RGBColor(225, 225, 225))
        }))
        .map_err(err)?;
    Ok(())
}

/// The pixel rows of the `n` grid rows of a panel (for the row labels).
fn row_pixels<DB, X>(chart: &RowChart<'_, DB, X>, x0: f64, n: usize) -> Vec<i32>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
{
    (0..n)
        .map(|i| chart.backend_coord(&(x0, row_y(i, n))).1)
        .collect()
}

/// Draws one grid figure (one panel per quantity, the methods side by side in each row).
pub fn grid_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &GridFigure,
    context: &str,
) -> DrawResult<()> {
    register_font();
    let mut lines = vec![
        format!("{context}."),
        "Marker: rms over seeds of |relative error|; bar: 5-95 % of |error| over seeds; log axis."
            .to_string(),
    ];
    if !fig.notes.is_empty() {
        lines.push(format!("{}.", fig.notes.join(". ")));
    }
    header(root, &fig.title, &lines)?;
    method_legend(root, &fig.methods)?;
    let Some((x0, x1)) = range(
        fig.values
            .iter()
            .flat_map(|v| [v.rms_pct, v.p05_pct, v.p95_pct]),
    ) else {
        nothing_to_draw(
            root,
            "no positive values to draw on a log axis",
            (40, HEAD as i32 + 20),
        )?;
        return root.present().map_err(err);
    };
    let n = fig.points.len();
    let areas = panel_areas(root, fig.quantities.len());
    let mut ys = Vec::new();
    for (qi, (q, area)) in fig.quantities.iter().zip(&areas).enumerate() {
        let mut chart = row_chart(area, q.name(), (x0..x1).log_scale(), n)?;
        row_mesh(
            &mut chart,
            "|relative error|, %",
            &|v| log_label(*v),
            (x0, x1),
            n,
        )?;
        let values = fig.values.iter().filter(|v| v.quantity == qi);
        grid_values(&mut chart, values, fig.methods.len().max(1), x0, n)?;
        if qi == 0 {
            ys = row_pixels(&chart, x0, n);
        }
    }
    row_labels(root, &fig.points, &ys)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The values of one panel: per value a bar (p05 to p95) and the method's marker at the rms,
/// the `methods` side by side in the row (the first on top).
fn grid_values<'v, DB, X>(
    chart: &mut RowChart<'_, DB, X>,
    values: impl Iterator<Item = &'v GridValue>,
    methods: usize,
    x0: f64,
    n: usize,
) -> DrawResult<()>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
{
    for v in values {
        let colour = PALETTE[v.method % PALETTE.len()];
        let off = 0.36 * ((methods - 1) as f64 / 2.0 - v.method as f64);
        let y = row_y(v.point, n) + off;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(v.p05_pct.max(x0), y), (v.p95_pct.max(x0), y)],
                colour.mix(0.7).stroke_width(2),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(marker::<DB>(
                v.method,
                (v.rms_pct.max(x0), y),
                colour,
            )))
            .map_err(err)?;
    }
    Ok(())
}

/// The range of the ratio axis: linear, as fig 5 (the ratios of the noise study lie within a
/// factor of a few of 1), always including 1, with some room.
fn ratio_range(fig: &GridRatioFigure) -> (f64, f64) {
    let (mut x0, mut x1) = (1.0_f64, 1.0_f64);
    for &(_, r) in fig.panels.iter().flat_map(|(_, c)| c).flat_map(|(_, p)| p) {
        x0 = x0.min(r);
        x1 = x1.max(r);
    }
    let pad = ((x1 - x0) * 0.08).max(0.02);
    ((x0 - pad).max(0.0), x1 + pad)
}

/// Draws the method comparison across the grid (one panel per group, one colour per quantity).
pub fn grid_ratio_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &GridRatioFigure,
    context: &str,
) -> DrawResult<()> {
    register_font();
    let lines = vec![
        format!("{context}."),
        format!(
            "rms error of the {} method / that of the {} method; above 1: the {} method is more accurate.",
            fig.other, fig.reference, fig.reference
        ),
    ];
    header(root, &fig.title, &lines)?;
    let (x0, x1) = ratio_range(fig);
    let n = fig.points.len();
    let desc = format!("rms error {} / {}", fig.other, fig.reference);
    let areas = panel_areas(root, fig.panels.len());
    let mut ys = Vec::new();
    for (pi, ((title, curves), area)) in fig.panels.iter().zip(&areas).enumerate() {
        let (plot_area, legend_area) = area.split_vertically(area.dim_in_pixel().1 - 44);
        let mut chart = row_chart(&plot_area, title, x0..x1, n)?;
        row_mesh(&mut chart, &desc, &|v| format!("{v:.2}"), (x0, x1), n)?;
        ratio_points(&mut chart, curves, n)?;
        quantity_legend(&legend_area, curves)?;
        if pi == 0 {
            ys = row_pixels(&chart, x0, n);
        }
    }
    row_labels(root, &fig.points, &ys)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The line of equal accuracy and one dot per quantity and grid point, the quantities side by
/// side in the row.
fn ratio_points<DB: DrawingBackend>(
    chart: &mut RowChart<'_, DB, RangedCoordf64>,
    curves: &[RatioRow],
    n: usize,
) -> DrawResult<()> {
    chart
        .draw_series(DashedLineSeries::new(
            vec![(1.0, -0.5), (1.0, n as f64 - 0.5)],
            8,
            5,
            BLACK.stroke_width(2),
        ))
        .map_err(err)?;
    let k = curves.len().max(1);
    for (ci, (_, pts)) in curves.iter().enumerate() {
        let colour = PALETTE[ci % PALETTE.len()];
        let off = if k > 1 {
            0.3 - 0.6 * ci as f64 / (k - 1) as f64
        } else {
            0.0
        };
        chart
            .draw_series(
                pts.iter()
                    .map(|&(p, r)| Circle::new((r, row_y(p, n) + off), 5, colour.filled())),
            )
            .map_err(err)?;
    }
    Ok(())
}

/// The legend under a ratio panel, one entry per quantity.
fn quantity_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    curves: &[RatioRow],
) -> DrawResult<()> {
    let k = curves.len().max(1);
    let step = (area.dim_in_pixel().0 as i32 - 20) / k as i32;
    for (ci, (q, _)) in curves.iter().enumerate() {
        let colour = PALETTE[ci % PALETTE.len()];
        let x = 20 + step * ci as i32;
        area.draw(&Circle::new((x, 16), 5, colour.filled()))
            .map_err(err)?;
        area.draw(&Text::new(q.name(), (x + 10, 7), (FAMILY, 16)))
            .map_err(err)?;
    }
    Ok(())
}
