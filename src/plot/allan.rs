//! The Allan deviation figure: measured curves per gyro axis and the theoretical curves per noise
//! model, log-log, in deg/h against s (the units of IEEE Std 952 plots).

use plotters::prelude::*;

use super::font::{FAMILY, register_font};

/// One curve: a label and its points `(tau_s, adev_deg_per_h)`; non-positive values are skipped.
#[derive(Debug, Clone)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Measured (solid, marked) or theory (dashed).
    pub measured: bool,
}

/// Figure size, pixels.
const SIZE: (u32, u32) = (900, 640);

/// Render the figure as SVG text.
pub fn render_svg(title: &str, curves: &[Curve]) -> Result<String, String> {
    let mut svg = String::new();
    draw(
        SVGBackend::with_string(&mut svg, SIZE).into_drawing_area(),
        title,
        curves,
    )?;
    Ok(svg)
}

/// Render the figure as a PNG file at `path` (the caller makes the write atomic).
pub fn render_png(path: &std::path::Path, title: &str, curves: &[Curve]) -> Result<(), String> {
    draw(
        BitMapBackend::new(path, SIZE).into_drawing_area(),
        title,
        curves,
    )
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    curves: &[Curve],
) -> Result<(), String> {
    register_font();
    let pts = || {
        curves
            .iter()
            .flat_map(|c| c.points.iter())
            .filter(|(t, a)| *t > 0.0 && *a > 0.0 && t.is_finite() && a.is_finite())
    };
    let (mut t0, mut t1, mut a0, mut a1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(t, a) in pts() {
        t0 = t0.min(t);
        t1 = t1.max(t);
        a0 = a0.min(a);
        a1 = a1.max(a);
    }
    if t0 >= t1 || a0 > a1 {
        return Err("no positive points to plot".to_string());
    }
    // Whole decades around the data.
    let decade_floor = |x: f64| 10f64.powf(x.log10().floor());
    let decade_ceil = |x: f64| 10f64.powf(x.log10().ceil());
    let (t0, t1) = (decade_floor(t0), decade_ceil(t1));
    let (a0, a1) = (decade_floor(a0), decade_ceil(a1 * 1.0001));
    {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(80)
            .build_cartesian_2d((t0..t1).log_scale(), (a0..a1).log_scale())
            .map_err(|e| e.to_string())?;
        let sci = |v: &f64| format!("{v:.0e}");
        chart
            .configure_mesh()
            .x_desc("averaging time tau, s")
            .y_desc("Allan deviation, deg/h")
            .x_label_formatter(&sci)
            .y_label_formatter(&sci)
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, c) in curves.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let points: Vec<(f64, f64)> = c
                .points
                .iter()
                .copied()
                .filter(|(t, a)| *t > 0.0 && *a > 0.0 && t.is_finite() && a.is_finite())
                .collect();
            if points.is_empty() {
                continue;
            }
            let style = if c.measured {
                color.stroke_width(2)
            } else {
                color.stroke_width(1)
            };
            let series = if c.measured {
                chart.draw_series(LineSeries::new(points.clone(), style))
            } else {
                chart.draw_series(DashedLineSeries::new(points.clone(), 6, 4, style))
            }
            .map_err(|e| e.to_string())?;
            series
                .label(c.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            if c.measured {
                chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, 2, color.filled())))
                    .map_err(|e| e.to_string())?;
            }
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 12))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_log_log_svg_with_text() {
        let curves = vec![
            Curve {
                label: "x".into(),
                points: vec![(0.01, 1e-2), (1.0, 1e-3), (100.0, 1e-4)],
                measured: true,
            },
            Curve {
                label: "theory".into(),
                points: vec![(0.01, 1.1e-2), (100.0, 1.1e-4), (1.0, 0.0)],
                measured: false,
            },
        ];
        let svg = render_svg("test", &curves).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..50]);
        assert!(svg.contains("Allan deviation, deg/h") && svg.contains("theory"));
        assert!(render_svg("empty", &[]).is_err());
    }
}
