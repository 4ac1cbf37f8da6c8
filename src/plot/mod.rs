//! `fogcal plot RUN_DIR`: the paper's figures 2-4 and a method comparison, from a finished run.
//!
//! [`data`] turns the `summary` and `estimates` tables into what each figure shows (its doc
//! states the choices: |relative error| in % on log axes, line = rms over seeds, band = 5-95 %
//! of |error| over seeds, one panel per method); [`grid`] the figures across the grid of a sweep
//! with extra axes; [`draw`] and [`draw_grid`] draw them with plotters as SVG or PNG;
//! [`font`] ships the font. This module reads the run folder and writes the files, atomically.

pub mod allan;
pub mod data;
pub mod draw;
pub mod draw_grid;
pub mod font;
pub mod grid;

pub use font::register_font;

use std::path::{Path, PathBuf};

use crate::error::Error;
use crate::store::tables;

use data::{FigureSet, Selection};

/// Image format of the figure files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Svg,
    Png,
}

impl Format {
    pub fn extension(self) -> &'static str {
        match self {
            Self::Svg => "svg",
            Self::Png => "png",
        }
    }
}

/// Reads the solver the run was configured with from its `manifest.json` (`None` when the file
/// or the field is missing: the figures then use the first solver of the tables).
pub fn configured_solver(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("manifest.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.pointer("/config/identification/solver")?
        .as_str()
        .map(str::to_string)
}

/// Reads a run folder's tables and computes its figures.
pub fn load_figures(dir: &Path, selection: &Selection) -> Result<Vec<FigureSet>, Error> {
    let table_err = |e: tables::TableError| Error::Other(e.to_string());
    let summary_path = dir.join("summary.parquet");
    let estimates_path = dir.join("estimates.parquet");
    for p in [&summary_path, &estimates_path] {
        if !p.exists() {
            return Err(Error::Other(format!(
                "{}: no such file; give the output folder of a finished `fogcal run`",
                p.display()
            )));
        }
    }
    let summary = tables::read_summary(&summary_path).map_err(table_err)?;
    let summary_axes = tables::read_axis_columns(&summary_path).map_err(table_err)?;
    let estimates = tables::read_estimates(&estimates_path).map_err(table_err)?;
    let estimates_axes = tables::read_axis_columns(&estimates_path).map_err(table_err)?;
    data::build(
        &summary,
        &summary_axes,
        &estimates,
        &estimates_axes,
        selection,
        configured_solver(dir).as_deref(),
    )
    .map_err(|e| Error::Other(format!("{}: {e}", summary_path.display())))
}

/// Encodes an RGB buffer as PNG.
pub(crate) fn png_bytes(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(rgb).map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Draws one figure in `format`: the file's bytes.
pub fn render(fig: &draw::FigureRef<'_>, context: &str, format: Format) -> Result<Vec<u8>, String> {
    match format {
        Format::Svg => draw::to_svg(fig, context).map(String::into_bytes),
        Format::Png => png_bytes(&draw::to_rgb(fig, context)?, fig.size()),
    }
}

/// Writes every figure of `sets` into `out` (created if needed) as `<stem>.<ext>`, each file
/// atomically; returns the paths written. `progress` is told after each figure.
pub fn write_figures(
    sets: &[FigureSet],
    out: &Path,
    format: Format,
    mut progress: impl FnMut(&Path),
) -> Result<Vec<PathBuf>, Error> {
    std::fs::create_dir_all(out).map_err(|e| {
        Error::Other(format!(
            "cannot create the figure folder {}: {e}",
            out.display()
        ))
    })?;
    let mut written = Vec::new();
    for set in sets {
        for fig in draw::figures(set) {
            let path = out.join(format!("{}.{}", fig.stem(), format.extension()));
            let bytes = render(&fig, &set.context, format)
                .map_err(|e| Error::Other(format!("{}: {e}", path.display())))?;
            tables::write_bytes_atomic(&path, &bytes).map_err(|e| Error::Other(e.to_string()))?;
            progress(&path);
            written.push(path);
        }
    }
    Ok(written)
}
