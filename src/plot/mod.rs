//! `fogcal plot RUN_DIR`: the paper's figures 2-4 and a method comparison, from a finished run.
//!
//! This module reads the run folder's tables and writes the figure files, atomically; the
//! pieces own one step each:
//! - [`data`]: the figure data types and [`data::build`], which chooses the pass and solver and
//!   turns the `summary` and `estimates` tables into what each figure shows (its doc states the
//!   choices: |relative error| in % on log axes, line = rms over seeds, band = 5-95 % of |error|
//!   over seeds, one panel per method);
//! - `groups` (the quantities that share a figure), `spread` (the band from the estimates),
//!   [`predicted`] (the summary's predicted std and bound, issue 15, drawn as dashed and dotted
//!   lines in the figures against sigma, and what their caption says),
//!   `sigma` (the figures against sigma of one axis combination) and `grid` (the figures across
//!   the grid of a sweep with extra axes);
//! - [`draw`] and `draw_grid` draw them with plotters on any backend, `style` gives each
//!   quantity its colour, marker and line; [`font`] ships the font;
//!   [`allan`] draws the Allan deviation figure of `fogcal allan`;
//! - [`PlotError`] and the errors of the steps.

pub mod allan;
pub mod data;
pub mod draw;
mod draw_grid;
mod error;
pub mod font;
mod grid;
mod groups;
pub mod predicted;
mod sigma;
mod spread;
mod style;

pub use error::{DrawError, FigureDataError, PlotError, RenderError};
pub use font::register_font;

use std::path::{Path, PathBuf};

use crate::store::manifest::Manifest;
use crate::store::run_dir::RunDir;
use crate::store::tables;

use data::{FigureSet, Selection};
use predicted::Predictions;

/// Image format of the figure files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Scalable vector graphics (text).
    Svg,
    /// A bitmap of [`draw::FigureRef::size`] pixels.
    Png,
}

impl Format {
    /// The file-name extension of the format.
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
    let manifest = Manifest::read(&RunDir::new(dir)).ok()?;
    manifest.configured_solver().map(str::to_string)
}

/// Reads a run folder's tables and computes its figures.
pub fn load_figures(dir: &Path, selection: &Selection) -> Result<Vec<FigureSet>, PlotError> {
    let run_dir = RunDir::new(dir);
    let summary_path = run_dir.summary();
    let estimates_path = run_dir.estimates();
    for p in [&summary_path, &estimates_path] {
        if !p.exists() {
            return Err(PlotError::MissingTable { path: p.clone() });
        }
    }
    let summary = tables::read_summary(&summary_path)?;
    let summary_axes = tables::read_axis_columns(&summary_path)?;
    // A summary written before issue 15 has no prediction columns: figures without the lines.
    let predictions = Predictions::new(tables::read_summary_predictions(&summary_path)?);
    let estimates = tables::read_estimates(&estimates_path)?;
    let estimates_axes = tables::read_axis_columns(&estimates_path)?;
    data::build_with_predictions(
        &summary,
        &summary_axes,
        &estimates,
        &estimates_axes,
        &predictions,
        selection,
        configured_solver(dir).as_deref(),
    )
    .map_err(|source| PlotError::Data {
        path: summary_path,
        source,
    })
}

/// Encodes an RGB buffer as PNG.
pub(crate) fn png_bytes(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header()?;
        w.write_image_data(rgb)?;
    }
    Ok(out)
}

/// Draws one figure in `format`: the file's bytes.
pub fn render(
    fig: &draw::FigureRef<'_>,
    context: &str,
    format: Format,
) -> Result<Vec<u8>, RenderError> {
    Ok(match format {
        Format::Svg => draw::to_svg(fig, context)?.into_bytes(),
        Format::Png => png_bytes(&draw::to_rgb(fig, context)?, fig.size())?,
    })
}

/// Writes every figure of `sets` into `out` (created if needed) as `<stem>.<ext>`, each file
/// atomically; returns the paths written. `progress` is told after each figure.
pub fn write_figures(
    sets: &[FigureSet],
    out: &Path,
    format: Format,
    mut progress: impl FnMut(&Path),
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(out).map_err(|source| PlotError::CreateFolder {
        dir: out.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    for set in sets {
        for fig in draw::figures(set) {
            let path = out.join(format!("{}.{}", fig.stem(), format.extension()));
            let bytes = render(&fig, &set.context, format).map_err(|source| PlotError::Render {
                path: path.clone(),
                source,
            })?;
            tables::write_bytes_atomic(&path, &bytes)?;
            progress(&path);
            written.push(path);
        }
    }
    Ok(written)
}
