//! The Allan deviation figure of `fogcal allan`: one log-log panel per gyro axis, in deg/h
//! against s (the units of IEEE Std 952 plots). Each panel shows the measured deviation (line and
//! dots) with its 68 % confidence band (shaded), the fitted total (black) and each fitted term
//! (dashed, one colour per term), the configured theory for a simulated record (grey, dotted),
//! and the fitted parameters as text.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::Format;
use super::draw::log_label;
use super::font::{FAMILY, register_font};
use super::style::PALETTE;
use crate::analysis::allan::analyse::{Analysis, Origin};
use crate::analysis::allan::noise_block::{AxisNoise, Param, axes};
use crate::analysis::allan::theory::Term;
use crate::model::units::rad_per_s_to_deg_per_h;

/// Figure size, pixels.
const SIZE: (u32, u32) = (1500, 620);

/// A curve of `(tau_s, adev_deg_per_h)` points.
pub type Points = Vec<(f64, f64)>;

/// One fitted term's curve.
#[derive(Debug, Clone, PartialEq)]
pub struct TermCurve {
    /// Which term (it sets the colour, the same in every panel).
    pub term: Term,
    /// Whether the record resolves it (else drawn thin and light).
    pub resolved: bool,
    /// Its points.
    pub points: Points,
}

/// One axis's panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption (`gyro x`).
    pub caption: String,
    /// Measured deviation.
    pub measured: Points,
    /// The 68 % band: `(tau, lo, hi)`.
    pub band: Vec<(f64, f64, f64)>,
    /// The fitted total.
    pub total: Points,
    /// The fitted terms (those the fit puts above 0; the unresolved say so in their label).
    pub terms: Vec<TermCurve>,
    /// The configured theory's total (simulated records).
    pub theory: Option<Points>,
    /// The fitted parameters, one line each.
    pub notes: Vec<String>,
}

/// The figure: a title and a panel per axis.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanFigure {
    /// Title.
    pub title: String,
    /// Subtitle (what the figure shows).
    pub subtitle: String,
    /// x, y, z.
    pub panels: Vec<Panel>,
}

fn deg_h(v: f64) -> f64 {
    rad_per_s_to_deg_per_h(v)
}

/// The colour of each term, the same in every panel and figure.
fn term_colour(t: Term) -> RGBColor {
    match t {
        Term::Quantization => PALETTE[1],
        Term::White => PALETTE[2],
        Term::BiasInstability => PALETTE[3],
        Term::RateRandomWalk => PALETTE[4],
        Term::RateRamp => PALETTE[5],
    }
}

fn term_label(t: Term) -> &'static str {
    match t {
        Term::Quantization => "quantization Q",
        Term::White => "angle random walk N",
        Term::BiasInstability => "bias instability (Gauss-Markov)",
        Term::RateRandomWalk => "rate random walk K",
        Term::RateRamp => "rate ramp R",
    }
}

fn note(name: &str, unit: &str, p: &Param) -> Option<String> {
    let lo = p.lo?;
    Some(format!(
        "{name} = {:.3e} {unit} [{lo:.2e}, {:.2e}]",
        p.value, p.hi
    ))
}

/// The fitted parameters of an axis as text lines.
fn notes(a: &AxisNoise) -> Vec<String> {
    let mut out: Vec<String> = [
        note("N", "deg/sqrt(h)", &a.arw_deg_sqrt_h),
        note("B", "deg/h", &a.bias_instability_deg_per_h),
        note("Tc", "s", &a.gm_tau_s),
        note("K", "deg/h/sqrt(h)", &a.rrw_deg_per_h_sqrt_h),
        note("Q", "arcsec", &a.quantization_arcsec),
        note("R", "deg/h^2", &a.rate_ramp_deg_per_h2),
    ]
    .into_iter()
    .flatten()
    .collect();
    out.push("68 % intervals".to_string());
    out
}

/// The figure of an analysis.
pub fn figure(an: &Analysis) -> AllanFigure {
    let noise = axes(&an.fits);
    let (t0, t1) = (an.tau(0), an.tau(an.plans.len() - 1));
    // Smooth curves: 20 points per decade over the averaging times.
    let steps = ((t1 / t0).log10() * 20.0).ceil().max(1.0) as usize;
    let grid: Vec<f64> = (0..=steps)
        .map(|i| t0 * (t1 / t0).powf(i as f64 / steps as f64))
        .collect();
    let panels = (0..3)
        .map(|a| {
            let fit = &an.fits[a];
            let rows = &an.rows;
            let terms = fit
                .terms
                .iter()
                .filter(|f| f.value > 0.0)
                .map(|f| (f.term, f.resolved))
                .map(|(t, resolved)| TermCurve {
                    term: t,
                    resolved,
                    points: grid
                        .iter()
                        .map(|&tau| (tau, deg_h(fit.model.term_avar(t, tau).sqrt())))
                        .collect(),
                })
                .collect();
            Panel {
                caption: format!("gyro {}", ["x", "y", "z"][a]),
                measured: rows
                    .iter()
                    .map(|r| (r.tau_s, deg_h(r.adev_rad_s[a])))
                    .collect(),
                band: rows
                    .iter()
                    .map(|r| {
                        (
                            r.tau_s,
                            deg_h(r.adev_lo_rad_s[a]),
                            deg_h(r.adev_hi_rad_s[a]),
                        )
                    })
                    .collect(),
                total: grid
                    .iter()
                    .map(|&tau| (tau, deg_h(fit.model.avar(tau).sqrt())))
                    .collect(),
                terms,
                theory: an.configured.map(|c| {
                    grid.iter()
                        .map(|&tau| (tau, deg_h(c[a].avar(tau).sqrt())))
                        .collect()
                }),
                notes: notes(&noise[a]),
            }
        })
        .collect();
    let title = match &an.origin {
        Origin::Recorded { path, .. } => format!("Allan deviation of {path}"),
        Origin::Simulated {
            sweep,
            point,
            rate_hz,
            duration_s,
        } => format!(
            "Allan deviation of {sweep}'s gyro noise, grid point {point}, {duration_s} s at {rate_hz} Hz"
        ),
    };
    let mut subtitle = format!(
        "{} samples per axis; dots: overlapping Allan deviation, band: its 68 % interval (EDF of NIST SP 1065); lines: the weighted least-squares fit (thin and light: terms the record does not resolve)",
        an.samples
    );
    if an.configured.is_some() {
        subtitle += "; grey dots: the configured noise";
    }
    AllanFigure {
        title,
        subtitle,
        panels,
    }
}

use super::draw::{DrawResult, err};
use super::error::{DrawError, RenderError};

/// The range of the data (band and theory), whole decades around it and one more below.
fn ranges(fig: &AllanFigure) -> Option<((f64, f64), (f64, f64))> {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &fig.panels {
        for &(t, lo, hi) in &p.band {
            for v in [lo, hi] {
                if v > 0.0 && v.is_finite() && t > 0.0 {
                    (x0, x1, y0, y1) = (x0.min(t), x1.max(t), y0.min(v), y1.max(v));
                }
            }
        }
        for &(_, v) in p.theory.iter().flatten() {
            if v > 0.0 && v.is_finite() {
                (y0, y1) = (y0.min(v), y1.max(v));
            }
        }
    }
    if x0 >= x1 || y0 > y1 {
        return None;
    }
    let floor = |x: f64| 10f64.powf(x.log10().floor());
    let ceil = |x: f64| 10f64.powf(x.log10().ceil());
    // A decade below the data, so that the fitted terms show where they leave the total.
    Some(((floor(x0), ceil(x1)), (floor(y0) / 10.0, ceil(y1 * 1.0001))))
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
) -> DrawResult<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(&p.caption, (FAMILY, 20))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("averaging time tau, s")
        .y_desc("Allan deviation, deg/h")
        .x_label_formatter(&|v| log_label(*v))
        .y_label_formatter(&|v| log_label(*v))
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(err)?;
    let inside = |v: f64| v >= y0 && v <= y1 && v.is_finite();
    let clip = |pts: &[(f64, f64)]| -> Points {
        pts.iter().copied().filter(|&(_, v)| inside(v)).collect()
    };
    let blue = PALETTE[0];
    let band: Points = p
        .band
        .iter()
        .map(|&(t, _, hi)| (t, hi.clamp(y0, y1)))
        .chain(p.band.iter().rev().map(|&(t, lo, _)| (t, lo.clamp(y0, y1))))
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(band, blue.mix(0.2).filled())))
        .map_err(err)?
        .label("measured, 68 % band")
        .legend(move |(x, y)| {
            Rectangle::new([(x, y - 5), (x + 22, y + 5)], blue.mix(0.3).filled())
        });
    for t in &p.terms {
        let colour = term_colour(t.term);
        let style = if t.resolved {
            colour.stroke_width(2)
        } else {
            colour.mix(0.45).stroke_width(1)
        };
        chart
            .draw_series(DashedLineSeries::new(clip(&t.points), 7, 4, style))
            .map_err(err)?;
    }
    if let Some(th) = &p.theory {
        let grey = RGBColor(120, 120, 120);
        chart
            .draw_series(DashedLineSeries::new(clip(th), 2, 4, grey.stroke_width(2)))
            .map_err(err)?
            .label("configured theory")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], grey.stroke_width(2))
            });
    }
    chart
        .draw_series(LineSeries::new(clip(&p.total), BLACK.stroke_width(2)))
        .map_err(err)?;
    let measured = clip(&p.measured);
    chart
        .draw_series(LineSeries::new(measured.clone(), blue.stroke_width(1)))
        .map_err(err)?;
    chart
        .draw_series(measured.iter().map(|&pt| Circle::new(pt, 3, blue.filled())))
        .map_err(err)?;
    let (w, _) = area.dim_in_pixel();
    for (i, line) in p.notes.iter().enumerate() {
        area.draw(&Text::new(
            line.clone(),
            (w as i32 - 290, 40 + 16 * i as i32),
            (FAMILY, 12).into_font().color(&RGBColor(40, 40, 40)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// How a legend item is drawn.
enum Key {
    Band,
    Line(ShapeStyle),
    Dashed(ShapeStyle),
}

/// One row of legend under the subtitle: the measurement, the fit, each term drawn, the theory.
fn legend<DB: DrawingBackend>(head: &DrawingArea<DB, Shift>, fig: &AllanFigure) -> DrawResult<()> {
    let mut items: Vec<(String, Key)> = vec![
        ("measured, 68 % band".to_string(), Key::Band),
        ("fitted total".to_string(), Key::Line(BLACK.stroke_width(2))),
    ];
    for term in Term::ALL {
        if fig
            .panels
            .iter()
            .any(|p| p.terms.iter().any(|t| t.term == term))
        {
            let style = term_colour(term).stroke_width(2);
            items.push((term_label(term).to_string(), Key::Dashed(style)));
        }
    }
    if fig.panels.iter().any(|p| p.theory.is_some()) {
        let grey = RGBColor(120, 120, 120).stroke_width(2);
        items.push(("configured noise".to_string(), Key::Dashed(grey)));
    }
    let (mut x, y) = (16, 70);
    for (label, key) in items {
        match key {
            Key::Band => {
                let blue = PALETTE[0];
                head.draw(&Rectangle::new(
                    [(x, y - 6), (x + 24, y + 6)],
                    blue.mix(0.25).filled(),
                ))
                .map_err(err)?;
                head.draw(&Circle::new((x + 12, y), 3, blue.filled()))
                    .map_err(err)?;
            }
            Key::Line(style) => {
                head.draw(&PathElement::new(vec![(x, y), (x + 24, y)], style))
                    .map_err(err)?;
            }
            Key::Dashed(style) => {
                for k in 0..3 {
                    let a = x + 9 * k;
                    head.draw(&PathElement::new(vec![(a, y), (a + 6, y)], style))
                        .map_err(err)?;
                }
            }
        }
        head.draw(&Text::new(label.clone(), (x + 30, y - 7), (FAMILY, 13)))
            .map_err(err)?;
        x += 44 + 7 * label.len() as i32;
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &AllanFigure) -> DrawResult<()> {
    register_font();
    root.fill(&WHITE).map_err(err)?;
    let Some(r) = ranges(fig) else {
        return Err(DrawError(
            "no positive Allan deviation to draw on log axes".to_string(),
        ));
    };
    let (head, body) = root.split_vertically(86);
    head.draw(&Text::new(
        fig.title.clone(),
        (16, 8),
        (FAMILY, 22).into_font().style(FontStyle::Bold),
    ))
    .map_err(err)?;
    head.draw(&Text::new(
        fig.subtitle.clone(),
        (16, 38),
        (FAMILY, 14).into_font().color(&RGBColor(70, 70, 70)),
    ))
    .map_err(err)?;
    legend(&head, fig)?;
    let areas = body.split_evenly((1, fig.panels.len().max(1)));
    for (p, area) in fig.panels.iter().zip(&areas) {
        draw_panel(area, p, r)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// The figure's file in `format`: SVG text or PNG bytes.
pub fn render(fig: &AllanFigure, format: Format) -> Result<Vec<u8>, RenderError> {
    match format {
        Format::Svg => {
            let mut svg = String::new();
            draw(
                SVGBackend::with_string(&mut svg, SIZE).into_drawing_area(),
                fig,
            )?;
            Ok(svg.into_bytes())
        }
        Format::Png => {
            let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
            draw(
                BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area(),
                fig,
            )?;
            Ok(super::png_bytes(&rgb, SIZE)?)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel() -> Panel {
        Panel {
            caption: "gyro x".into(),
            measured: vec![(0.01, 1e-2), (1.0, 1e-3), (100.0, 1e-4)],
            band: vec![
                (0.01, 0.9e-2, 1.1e-2),
                (1.0, 0.9e-3, 1.1e-3),
                (100.0, 0.5e-4, 2e-4),
            ],
            total: vec![(0.01, 1e-2), (100.0, 1e-4)],
            terms: vec![TermCurve {
                term: Term::White,
                resolved: true,
                points: vec![(0.01, 1e-2), (100.0, 1e-4), (1e3, 1e-30)],
            }],
            theory: Some(vec![(0.01, 1.1e-2), (100.0, 1.1e-4)]),
            notes: vec!["N = 1e-3 deg/sqrt(h)".into()],
        }
    }

    #[test]
    fn renders_svg_and_png() {
        let fig = AllanFigure {
            title: "test".into(),
            subtitle: "sub".into(),
            panels: vec![panel(), panel(), panel()],
        };
        let svg = String::from_utf8(render(&fig, Format::Svg).unwrap()).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..50]);
        for text in [
            "Allan deviation, deg/h",
            "angle random walk N",
            "configured noise",
            "68 % band",
            "N = 1e-3",
        ] {
            assert!(svg.contains(text), "{text}");
        }
        let png = render(&fig, Format::Png).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let empty = AllanFigure {
            panels: vec![],
            ..fig
        };
        assert!(render(&empty, Format::Svg).is_err());
    }
}
