//! Drawing the figures of [`super::data`] with plotters, on any backend (SVG text or a bitmap):
//! the figures against sigma (group and method figures), what every figure shares (size,
//! colours, title block, axis look, tick labels), and [`FigureRef`], one figure of any kind with
//! its file stem. The figures across the grid are drawn in `draw_grid`, those against one axis
//! in `draw_against`.

use plotters::chart::{MeshStyle, SeriesAnno};
use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::combinators::LogCoord;
use plotters::prelude::*;

use super::against::AxisFigure;
use super::data::{Curve, FigureSet, GridFigure, GridRatioFigure, GroupFigure, Panel, RatioFigure};
use super::error::DrawError;
use super::font::{FAMILY, register_font};
use super::style::{self, Marker, QuantityStyle};
use super::{draw_against, draw_grid};

/// Size of every figure, pixels.
pub const SIZE: (u32, u32) = (1400, 640);

/// Tick label of a log axis: `0.01`, `2`, `500` in the readable range, `1e-5`, `2e6` outside
/// (plotters would print `0.00001` or `10000.0`).
pub fn log_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let s = format!("{v:.1e}");
        // "1.0e-5" -> "1e-5", "2.5e6" stays.
        s.replace(".0e", "e")
    }
}

/// The result of a drawing step.
pub(crate) type DrawResult<T> = Result<T, DrawError>;

/// A plotters error as a [`DrawError`].
pub(crate) fn err<E: std::fmt::Debug>(e: E) -> DrawError {
    DrawError::from_plotters(e)
}

/// A log range over `lo..hi` with a little room (a factor of two each way for a single value).
pub(crate) fn log_range(lo: f64, hi: f64) -> (f64, f64) {
    let (lo, hi) = if lo == hi {
        (lo / 2.0, hi * 2.0)
    } else {
        (lo, hi)
    };
    // A little room on both sides, in log space.
    let f = (hi / lo).powf(0.05).max(1.2);
    (lo / f, hi * f)
}

/// The title in bold and the grey `lines` under it, on `area` (at its top left).
pub(crate) fn title_block<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    lines: &[String],
    line_px: u32,
) -> DrawResult<()> {
    area.draw(&Text::new(
        title.to_string(),
        (20, 10),
        (FAMILY, 26).into_font().style(FontStyle::Bold),
    ))
    .map_err(err)?;
    for (i, l) in lines.iter().enumerate() {
        area.draw(&Text::new(
            l.clone(),
            (20, 44 + 24 * i as i32),
            (FAMILY, line_px).into_font().color(&RGBColor(70, 70, 70)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// Fills `root` white, draws the title and the subtitle's lines at its top; the area below.
fn header<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    subtitle: &[String],
) -> DrawResult<DrawingArea<DB, Shift>> {
    root.fill(&WHITE).map_err(err)?;
    let (head, body) = root.split_vertically(46 + 24 * subtitle.len() as u32);
    title_block(&head, title, subtitle, 18)?;
    Ok(body)
}

/// A message in place of a chart that has nothing to show.
pub(crate) fn nothing_to_draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    message: &str,
    at: (i32, i32),
) -> DrawResult<()> {
    area.draw(&Text::new(message.to_string(), at, (FAMILY, 20)))
        .map_err(err)
}

/// The look of a chart's axes and grid lines: label and description sizes, the grey of the
/// light and the bold grid lines.
pub(crate) struct MeshLook {
    pub label_px: u32,
    pub desc_px: u32,
    pub light: u8,
    pub bold: u8,
}

/// The axes of the figures against sigma.
pub(crate) const FIGURE_MESH: MeshLook = MeshLook {
    label_px: 16,
    desc_px: 18,
    light: 235,
    bold: 200,
};

impl MeshLook {
    /// Sets the look on `mesh`.
    pub(crate) fn apply<X, Y, DB>(&self, mesh: &mut MeshStyle<'_, '_, X, Y, DB>)
    where
        X: Ranged,
        Y: Ranged,
        DB: DrawingBackend,
    {
        let grey = |v: u8| RGBColor(v, v, v);
        mesh.label_style((FAMILY, self.label_px))
            .axis_desc_style((FAMILY, self.desc_px))
            .light_line_style(grey(self.light))
            .bold_line_style(grey(self.bold));
    }
}

/// The bounds of the positive values of a group figure: `((sigma lo, hi), (value lo, hi))`.
fn positive_ranges(fig: &GroupFigure) -> Option<((f64, f64), (f64, f64))> {
    let points = fig
        .panels
        .iter()
        .flat_map(|p| &p.curves)
        .flat_map(|c| &c.points);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let lines = fig
        .panels
        .iter()
        .flat_map(|p| &p.curves)
        .flat_map(|c| c.predicted.iter().chain(&c.bound));
    let values = points
        .flat_map(|p| [p.rms_pct, p.p05_pct, p.p95_pct].map(|y| (p.sigma_rad_s, y)))
        .chain(lines.copied());
    for (x, y) in values {
        x0 = x0.min(x);
        x1 = x1.max(x);
        if y > 0.0 {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    (x0 <= x1 && y0 <= y1).then_some(((x0, x1), (y0, y1)))
}

/// Draws one group figure (one panel per method) onto `root`.
pub fn group_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &GroupFigure,
    context: &str,
) -> DrawResult<()> {
    register_font();
    let mut subtitle =
        format!("{context}. Line: rms over seeds; band: 5-95 % of |error| over seeds; log axes.");
    for n in &fig.notes {
        subtitle.push(' ');
        subtitle.push_str(n);
        subtitle.push('.');
    }
    let mut lines = vec![subtitle];
    lines.extend(fig.prediction.iter().cloned());
    let body = header(root, &fig.title, &lines)?;
    let Some(((x0, x1), (y0, y1))) = positive_ranges(fig) else {
        return nothing_to_draw(&body, "no positive values to draw on log axes", (40, 40));
    };
    let x = log_range(x0, x1);
    let y = log_range(y0, y1);
    let areas = body.split_evenly((1, fig.panels.len().max(1)));
    for (panel, area) in fig.panels.iter().zip(&areas) {
        group_panel(area, panel, x, y)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// One method's panel of a group figure: a line and band per coefficient, log-log axes.
fn group_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> DrawResult<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{} method", panel.method), (FAMILY, 22))
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    let label = |v: &f64| log_label(*v);
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_desc("gyro noise sigma, rad/s (per sample)")
            .y_desc("|relative error|, %")
            .x_label_formatter(&label)
            .y_label_formatter(&label);
        FIGURE_MESH.apply(&mut mesh);
        mesh.draw().map_err(err)?;
    }
    // Every band first, light and outlined, so that no band covers another's line.
    for curve in &panel.curves {
        let points: Vec<(f64, f64, f64)> = curve
            .points
            .iter()
            .map(|p| (p.sigma_rad_s, p.p05_pct, p.p95_pct))
            .collect();
        band(&mut chart, &points, style::of(curve.quantity).colour, y0)?;
    }
    // The line kind tells Monte Carlo (solid), prediction (dashed) and bound (dotted) apart
    // here, so every Monte Carlo line is solid (the angles' dashed line is for the method
    // figure, where 15 quantities share one chart); the colour tells the quantities apart.
    for curve in &panel.curves {
        let style = QuantityStyle {
            dashed: false,
            ..style::of(curve.quantity)
        };
        // Where the prediction agrees, its dashes lie on the Monte Carlo line: that line is
        // then drawn lighter, under them, so that both stay visible (seen on the baseline's
        // figure 2, 192 seeds, where the full-colour line hid the dashes).
        let opacity = if curve.predicted.is_empty() {
            1.0
        } else {
            UNDER_PREDICTION
        };
        curve_line(&mut chart, curve, style, opacity)?;
    }
    for curve in &panel.curves {
        predicted_lines(&mut chart, curve, style::of(curve.quantity).colour)?;
    }
    if panel.curves.iter().any(|c| !c.predicted.is_empty()) {
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(err)?
            .label(PREDICTED_LABEL)
            .legend(|(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (12, 0)], LEGEND_GREY.stroke_width(2))
                    + PathElement::new(vec![(18, 0), (30, 0)], LEGEND_GREY.stroke_width(2))
            });
    }
    if panel.curves.iter().any(|c| !c.bound.is_empty()) {
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(err)?
            .label(BOUND_LABEL)
            .legend(|(x, y)| {
                let dot = |dx: i32| Circle::new((dx, 0), DOT_RADIUS, LEGEND_GREY.filled());
                EmptyElement::at((x, y)) + dot(2) + dot(10) + dot(18) + dot(26)
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FAMILY, 18))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(150, 150, 150))
        .draw()
        .map_err(err)
}

/// One band (p05 to p95, clipped at the bottom of the axis `y0`) through `points`
/// `(x, p05, p95)`, on any x axis: a light fill (overlapping bands stay light, issue 13) and a
/// thin dashed outline of its colour, so that each band can be followed where bands overlap.
pub(crate) fn band<DB, X>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, LogCoord<f64>>>,
    points: &[(f64, f64, f64)],
    colour: RGBColor,
    y0: f64,
) -> DrawResult<()>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
{
    let upper: Vec<(f64, f64)> = points.iter().map(|&(x, _, hi)| (x, hi.max(y0))).collect();
    let lower: Vec<(f64, f64)> = points.iter().map(|&(x, lo, _)| (x, lo.max(y0))).collect();
    // The polygon: p95 left to right, then p05 right to left.
    let polygon: Vec<(f64, f64)> = upper.iter().chain(lower.iter().rev()).copied().collect();
    chart
        .draw_series(std::iter::once(Polygon::new(
            polygon,
            colour.mix(BAND_FILL).filled(),
        )))
        .map_err(err)?;
    for edge in [upper, lower] {
        chart
            .draw_series(DashedLineSeries::new(
                edge,
                6,
                4,
                colour.mix(0.7).stroke_width(1),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// The legend's entries of the predicted and the bound lines (one each per panel, in grey: the
/// line kind is what they explain, the colour is the quantity's).
pub const PREDICTED_LABEL: &str = "predicted std (dashed)";
/// See [`PREDICTED_LABEL`].
pub const BOUND_LABEL: &str = "Cramér-Rao bound (dotted)";

/// The grey of the legend's samples of the predicted and bound lines.
const LEGEND_GREY: RGBColor = RGBColor(70, 70, 70);

/// Dash and gap of a predicted line, pixels: longer than the band outlines' (6, 4), so that the
/// two dashed kinds are told apart where a band edge runs near a predicted line.
const PREDICTED_DASH: (u32, u32) = (14, 8);

/// Opacity of a Monte Carlo line that has a predicted line on it.
const UNDER_PREDICTION: f64 = 0.45;

/// Radius of the dots of a bound line, pixels.
const DOT_RADIUS: i32 = 2;

/// A curve's predicted std, dashed (thinner than the Monte Carlo line, no markers), and its
/// bound, dotted, in the quantity's colour.
fn predicted_lines<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>,
    curve: &Curve,
    colour: RGBColor,
) -> DrawResult<()> {
    let positive = |line: &[(f64, f64)]| -> Vec<(f64, f64)> {
        line.iter().copied().filter(|p| p.1 > 0.0).collect()
    };
    chart
        .draw_series(DashedLineSeries::new(
            positive(&curve.predicted),
            PREDICTED_DASH.0,
            PREDICTED_DASH.1,
            colour.stroke_width(2),
        ))
        .map_err(err)?;
    chart
        .draw_series(DottedLineSeries::new(
            positive(&curve.bound),
            0,
            8,
            move |c| Circle::new(c, DOT_RADIUS, colour.filled()),
        ))
        .map_err(err)?;
    Ok(())
}

/// Opacity of a band's fill: light enough that two or three overlapping bands do not blend into
/// a muddy colour.
const BAND_FILL: f64 = 0.07;

/// One coefficient's line (rms, solid, at `opacity`), with its markers and its legend entry, in
/// its style.
fn curve_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>,
    curve: &Curve,
    style: QuantityStyle,
    opacity: f64,
) -> DrawResult<()> {
    let line: Vec<(f64, f64)> = curve
        .points
        .iter()
        .filter(|p| p.rms_pct > 0.0)
        .map(|p| (p.sigma_rad_s, p.rms_pct))
        .collect();
    let stroke = style.colour.mix(opacity).stroke_width(3);
    chart
        .draw_series(LineSeries::new(line.clone(), stroke))
        .map_err(err)?
        .label(curve.quantity.name())
        .legend(move |(x, y)| style.legend_sample((x, y), 28));
    markers(chart, &line, style)
}

/// The markers of `style` at `points` (one series per marker kind: plotters' dynamic elements
/// would need a `'static` backend).
pub(crate) fn markers<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    points: &[(f64, f64)],
    style: QuantityStyle,
) -> DrawResult<()>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let (c, at) = (style.colour, points.iter().copied());
    match style.marker {
        Marker::Circle => chart.draw_series(at.map(|p| Circle::new(p, 5, c.filled()))),
        Marker::Triangle => chart.draw_series(at.map(|p| TriangleMarker::new(p, 7, c.filled()))),
        Marker::Square => chart.draw_series(
            at.map(|p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], c.filled())),
        ),
        Marker::Cross => chart.draw_series(at.map(|p| Cross::new(p, 5, c.stroke_width(3)))),
    }
    .map_err(err)?;
    Ok(())
}

/// A line through `points` in `style` (solid or dashed), without markers.
pub(crate) fn styled_line<'c, 'a, DB, X, Y>(
    chart: &'c mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    points: &[(f64, f64)],
    style: QuantityStyle,
) -> DrawResult<&'c mut SeriesAnno<'a, DB>>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let stroke = style.colour.stroke_width(3);
    if style.dashed {
        chart
            .draw_series(DashedLineSeries::new(points.to_vec(), 12, 6, stroke))
            .map_err(err)
    } else {
        chart
            .draw_series(LineSeries::new(points.to_vec(), stroke))
            .map_err(err)
    }
}

/// Draws the method comparison (ratio of rms errors) onto `root`.
pub fn ratio_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &RatioFigure,
    context: &str,
) -> DrawResult<()> {
    register_font();
    let subtitle = format!(
        "{context}. Above 1: the {} method is more accurate; below 1: the {} method is. Log x axis.",
        fig.reference, fig.other
    );
    let body = header(root, &fig.title, &[subtitle])?;
    let pts = fig.curves.iter().flat_map(|(_, p)| p);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, 1.0_f64, 1.0_f64);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return nothing_to_draw(&body, "no noise level with both methods", (40, 40));
    }
    let pad = ((y1 - y0) * 0.08).max(0.02);
    // The legend right of the chart, where it hides no line.
    let (plot_area, legend_area) = body.split_horizontally(SIZE.0 - 190);
    let legend = ratio_chart(&plot_area, fig, log_range(x0, x1), (y0 - pad, y1 + pad))?;
    side_legend(&legend_area, &legend)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The chart of the method comparison: the line of equal accuracy and one line per quantity;
/// returns the legend's entries.
fn ratio_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &RatioFigure,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> DrawResult<Vec<(String, Option<QuantityStyle>)>> {
    let mut chart = ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
        .map_err(err)?;
    let (x_label, y_label) = (|v: &f64| log_label(*v), |v: &f64| format!("{v:.3}"));
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_desc("gyro noise sigma, rad/s (per sample)")
            .y_desc(format!("rms error {} / {}", fig.other, fig.reference))
            .x_label_formatter(&x_label)
            .y_label_formatter(&y_label);
        FIGURE_MESH.apply(&mut mesh);
        mesh.draw().map_err(err)?;
    }
    chart
        .draw_series(DashedLineSeries::new(
            vec![(x0, 1.0), (x1, 1.0)],
            10,
            6,
            BLACK.stroke_width(2),
        ))
        .map_err(err)?;
    let mut legend: Vec<(String, Option<QuantityStyle>)> = vec![("equal accuracy".into(), None)];
    for (q, points) in &fig.curves {
        let style = style::of(*q);
        styled_line(&mut chart, points, style)?;
        markers(&mut chart, points, style)?;
        legend.push((q.name().to_string(), Some(style)));
    }
    Ok(legend)
}

/// A legend in its own area: one sample (line and marker; a dashed black line without a style)
/// and label per entry, top down.
fn side_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, Option<QuantityStyle>)],
) -> DrawResult<()> {
    for (i, (label, style)) in entries.iter().enumerate() {
        let y = 30 + 28 * i as i32;
        match style {
            Some(style) => area.draw(&style.legend_sample((10, y), 30)),
            None => area.draw(&PathElement::new(
                vec![(10, y), (40, y)],
                BLACK.stroke_width(3),
            )),
        }
        .map_err(err)?;
        area.draw(&Text::new(
            label.clone(),
            (50, y - 9),
            (FAMILY, 18).into_font(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// One figure ready to be drawn: its file stem and how to draw it.
pub enum FigureRef<'a> {
    /// A group figure against sigma.
    Group(&'a GroupFigure),
    /// A method figure against sigma.
    Ratio(&'a RatioFigure),
    /// A group figure across the grid.
    Grid(&'a GridFigure),
    /// A method figure across the grid.
    GridRatio(&'a GridRatioFigure),
    /// A group figure against one axis (`--x`).
    Against(&'a AxisFigure),
}

impl FigureRef<'_> {
    /// File name without extension.
    pub fn stem(&self) -> &str {
        match self {
            Self::Group(g) => &g.stem,
            Self::Ratio(r) => &r.stem,
            Self::Grid(g) => &g.stem,
            Self::GridRatio(r) => &r.stem,
            Self::Against(a) => &a.stem,
        }
    }

    /// Size in pixels: [`SIZE`], or larger for a grid of many points.
    pub fn size(&self) -> (u32, u32) {
        match self {
            Self::Group(_) | Self::Ratio(_) => SIZE,
            Self::Grid(g) => draw_grid::size(g.points.len(), g.quantities.len()),
            Self::GridRatio(r) => draw_grid::size(r.points.len(), r.panels.len()),
            Self::Against(a) => draw_against::size(a.panels.len()),
        }
    }

    /// The figure's title.
    pub fn title(&self) -> &str {
        match self {
            Self::Group(g) => &g.title,
            Self::Ratio(r) => &r.title,
            Self::Grid(g) => &g.title,
            Self::GridRatio(r) => &r.title,
            Self::Against(a) => &a.title,
        }
    }

    /// Draws the figure onto `root`, with `context` in its subtitle.
    pub fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        context: &str,
    ) -> DrawResult<()> {
        match self {
            Self::Group(g) => group_figure(root, g, context),
            Self::Ratio(r) => ratio_figure(root, r, context),
            Self::Grid(g) => draw_grid::grid_figure(root, g, context),
            Self::GridRatio(r) => draw_grid::grid_ratio_figure(root, r, context),
            Self::Against(a) => draw_against::axis_figure(root, a, context),
        }
    }
}

/// Every figure of a set, in order.
pub fn figures(set: &FigureSet) -> Vec<FigureRef<'_>> {
    set.groups
        .iter()
        .map(FigureRef::Group)
        .chain(set.ratios.iter().map(FigureRef::Ratio))
        .chain(set.grids.iter().map(FigureRef::Grid))
        .chain(set.grid_ratios.iter().map(FigureRef::GridRatio))
        .chain(set.against.iter().map(FigureRef::Against))
        .collect()
}

/// Draws a figure as SVG text.
pub fn to_svg(fig: &FigureRef<'_>, context: &str) -> DrawResult<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, fig.size()).into_drawing_area();
        fig.draw(&root, context)?;
    }
    Ok(svg)
}

/// Draws a figure into an RGB pixel buffer (width x height x 3 bytes of [`FigureRef::size`]).
pub fn to_rgb(fig: &FigureRef<'_>, context: &str) -> DrawResult<Vec<u8>> {
    let size = fig.size();
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        fig.draw(&root, context)?;
    }
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::coefficients::Quantity;
    use crate::model::spec::Method;
    use crate::plot::data::Point;

    /// A one-panel figure of dk_x at two noise levels, with or without the predicted lines.
    fn figure(with_prediction: bool) -> GroupFigure {
        let points = [1e-8, 1e-6]
            .map(|s| Point {
                sigma_rad_s: s,
                rms_pct: 1e6 * s,
                p05_pct: 0.5e6 * s,
                p95_pct: 2e6 * s,
            })
            .to_vec();
        let line = |f: f64| {
            if with_prediction {
                points
                    .iter()
                    .map(|p| (p.sigma_rad_s, f * p.rms_pct))
                    .collect()
            } else {
                Vec::new()
            }
        };
        GroupFigure {
            stem: "fig2".into(),
            title: "Scale factors".into(),
            panels: vec![Panel {
                method: Method::Paper,
                curves: vec![Curve {
                    quantity: Quantity::DkX,
                    predicted: line(0.9),
                    bound: line(0.5),
                    points,
                }],
            }],
            notes: Vec::new(),
            prediction: if with_prediction {
                vec!["Dashed: predicted".into()]
            } else {
                Vec::new()
            },
        }
    }

    /// The elements of `svg` of `tag` whose attributes hold every one of `attributes`.
    fn count(svg: &str, tag: &str, attributes: &[&str]) -> usize {
        svg.split('<')
            .filter(|e| e.starts_with(tag) && attributes.iter().all(|a| e.contains(a)))
            .count()
    }

    #[test]
    fn the_predicted_std_is_dashed_and_the_bound_dotted_in_the_quantitys_colour() {
        let colour = "#1F77B4"; // dk_x's
        let draw = |with: bool| {
            let fig = figure(with);
            to_svg(&FigureRef::Group(&fig), "pass 1").unwrap()
        };
        let (with, without) = (draw(true), draw(false));
        let stroke = format!("stroke=\"{colour}\"");
        let fill = format!("fill=\"{colour}\"");
        let dashes = |svg: &str| count(svg, "polyline", &[&stroke, "stroke-width=\"2\""]);
        let dots = |svg: &str| count(svg, "circle", &[&fill, "r=\"2\""]);
        // The Monte Carlo line (width 3, with its legend sample) is the same in both.
        let solid = |svg: &str| count(svg, "polyline", &[&stroke, "stroke-width=\"3\""]);
        assert!(solid(&with) >= 1);
        assert_eq!(solid(&with), solid(&without));
        // A dashed line is many short polylines, a dotted line many small dots; the legend
        // names both (in grey, with two dashes and four dots of its own).
        assert!(dashes(&with) > 20, "{} dashes", dashes(&with));
        assert!(dots(&with) > 40, "{} dots", dots(&with));
        assert!(with.contains(PREDICTED_LABEL) && with.contains(BOUND_LABEL));
        assert!(with.contains("Dashed: predicted"), "the caption line");
        let grey = "#464646";
        assert_eq!(count(&with, "polyline", &[grey, "stroke-width=\"2\""]), 2);
        assert_eq!(count(&with, "circle", &[grey, "r=\"2\""]), 4);
        // Without predictions, neither the lines nor their legend.
        assert_eq!((dashes(&without), dots(&without)), (0, 0));
        assert!(!without.contains(PREDICTED_LABEL) && !without.contains(BOUND_LABEL));
    }

    #[test]
    fn log_labels_are_short() {
        assert_eq!(log_label(10000.0), "1e4");
        assert_eq!(log_label(1e-7), "1e-7");
        assert_eq!(log_label(2e-8), "2e-8");
        assert_eq!(log_label(0.01), "0.01");
        assert_eq!(log_label(1.0), "1");
        assert_eq!(log_label(500.0), "500");
        assert_eq!(log_label(0.002), "0.002");
    }
}
