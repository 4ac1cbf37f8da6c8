//! `fogcal plot RUN_DIR`: the paper's figures 2-4 and a method comparison, from a finished run,
//! or (`--x AXIS`) the errors against one sweep axis.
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
//!   `sigma` (the figures against sigma of one axis combination), `grid` (the figures across
//!   the grid of a sweep with extra axes) and [`against`] (the figures against one axis,
//!   `fogcal plot --x AXIS`);
//! - [`draw`], `draw_grid` and `draw_against` draw them with plotters on any backend, `style`
//!   gives each quantity its colour, marker and line (and holds the one palette of every
//!   figure); [`font`] ships the font;
//!   [`allan`] draws the Allan deviation figure of `fogcal allan`;
//! - [`PlotError`] and the errors of the steps.

pub mod against;
pub mod allan;
pub mod data;
pub mod draw;
mod draw_against;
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

/// The tables of a run folder that the figures are made from.
struct FigureTables {
    summary_path: PathBuf,
    summary: Vec<tables::SummaryRow>,
    summary_axes: Vec<tables::AxisColumn>,
    estimates: Vec<tables::EstimateRow>,
    estimates_axes: Vec<tables::AxisColumn>,
    /// The summary's prediction columns; empty for a summary written before issue 15, whose
    /// figures are drawn without the predicted lines.
    predictions: Predictions,
    solver: Option<String>,
}

impl FigureTables {
    fn read(dir: &Path) -> Result<Self, PlotError> {
        let run_dir = RunDir::new(dir);
        let summary_path = run_dir.summary();
        let estimates_path = run_dir.estimates();
        for p in [&summary_path, &estimates_path] {
            if !p.exists() {
                return Err(PlotError::MissingTable { path: p.clone() });
            }
        }
        Ok(Self {
            summary: tables::read_summary(&summary_path)?,
            summary_axes: tables::read_axis_columns(&summary_path)?,
            predictions: Predictions::new(tables::read_summary_predictions(&summary_path)?),
            estimates: tables::read_estimates(&estimates_path)?,
            estimates_axes: tables::read_axis_columns(&estimates_path)?,
            solver: configured_solver(dir),
            summary_path,
        })
    }

    fn figures(&self, selection: &Selection) -> Result<Vec<FigureSet>, PlotError> {
        data::build_with_predictions(
            &self.summary,
            &self.summary_axes,
            &self.estimates,
            &self.estimates_axes,
            &self.predictions,
            selection,
            self.solver.as_deref(),
        )
        .map_err(|source| PlotError::Data {
            path: self.summary_path.clone(),
            source,
        })
    }
}

/// Reads a run folder's tables and computes its figures.
pub fn load_figures(dir: &Path, selection: &Selection) -> Result<Vec<FigureSet>, PlotError> {
    FigureTables::read(dir)?.figures(selection)
}

/// The figures of a run's document (`fogcal report`): those of `fogcal plot`, then those against
/// the first numeric axis with 3 or more values ([`against::document_axis`]), if any.
pub fn load_document_figures(dir: &Path) -> Result<Vec<FigureSet>, PlotError> {
    let t = FigureTables::read(dir)?;
    let mut sets = t.figures(&Selection::default())?;
    if let Some(axis) = against::document_axis(&t.summary_axes) {
        sets.extend(t.figures(&Selection {
            x: Some(axis),
            ..Selection::default()
        })?);
    }
    Ok(sets)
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
