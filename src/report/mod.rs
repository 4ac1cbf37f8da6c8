//! `fogcal report RUN_DIR`: one document about a finished run, to attach to a report or an
//! email.
//!
//! Contents, in order: provenance (from `manifest.json`: version, git commit, configuration hash,
//! times, threads, units), the noiseless verification of the run's configuration (the chain of
//! [`crate::analysis::verify`] run again without noise: it takes about a second), the figures of
//! [`crate::plot`] (those of `fogcal plot`, with the predicted std and the bound of issue 15 as
//! dashed and dotted lines, and for a sweep with a numeric axis of 3 or more values those against
//! the first such axis, as `fogcal plot --x`), the summary tables (last pass, every solver and
//! method: rms, mean and std of the relative error in % over seeds; the absolute error where the
//! truth is 0), the prediction section (`efficiency`: bound / Monte Carlo std, Monte Carlo std /
//! predicted std, and the cells where the Monte Carlo departs from the first-order prediction; a
//! sentence instead for a run written before issue 15), and the resolved configuration
//! (`config_toml`).
//!
//! The document is built once as a list of [`Block`]s and rendered as self-contained HTML
//! (figures inlined as SVG, no external resource, inline CSS) or as Markdown with the figure
//! files beside it (`render`). This module reads the run folder and assembles the document
//! (provenance, figures); `verification`, `summary_tables` and `efficiency` make their sections, and
//! [`text`] the text of `fogcal summary`. Nothing here writes a file or prints.

mod efficiency;
mod error;
mod render;
mod summary_tables;
pub mod text;
mod verification;

use std::path::Path;

use crate::config::Config;
use crate::model::names::counted;
use crate::plot::data::FigureSet;
use crate::plot::predicted::Predictions;
use crate::plot::{self, draw};
use crate::store::manifest::Manifest;
use crate::store::run_dir::RunDir;
use crate::store::tables;

pub use error::{ReportError, SummaryError};
pub use render::{to_html, to_markdown};

/// One piece of the document.
#[derive(Debug, Clone)]
pub enum Block {
    /// A heading of level 1 to 6 (the title is level 1).
    Heading(u8, String),
    /// A paragraph of text.
    Paragraph(String),
    /// Header row, then rows; the first column is a row label. A cell's text may hold line
    /// breaks: the lines after the first are details (smaller in HTML, in parentheses on the
    /// same line in Markdown).
    Table(Vec<String>, Vec<Vec<String>>),
    /// Label-value pairs (left-aligned text).
    Facts(Vec<(String, String)>),
    /// Text shown as it is (the configuration, TOML).
    Preformatted(String),
    /// File stem, title, and the figure as SVG text.
    Figure {
        /// The figure's file stem (the file `fogcal plot` writes).
        stem: String,
        /// Its title.
        title: String,
        /// The figure as SVG text.
        svg: String,
    },
}

/// The document of a run.
#[derive(Debug, Clone)]
pub struct Report {
    /// The document's title.
    pub title: String,
    /// Its content, in order.
    pub blocks: Vec<Block>,
}

/// The steps of [`build`], for a progress display.
pub const STEPS: u64 = 4;

fn provenance(m: &Manifest) -> Block {
    let rows = [
        ("sweep", m.sweep.clone()),
        ("fogcal version", m.fogcal_version.clone()),
        ("git commit", m.git_commit.clone()),
        ("configuration hash (BLAKE3)", m.config_hash.clone()),
        ("master seed", m.master_seed.to_string()),
        ("start (UTC)", m.start_time.clone()),
        ("end (UTC)", m.end_time.clone()),
        ("wall time, s", format!("{:.1}", m.wall_time_s)),
        ("threads", m.threads.to_string()),
        ("units (grid points x seeds)", m.units_total.to_string()),
        (
            "units run / resumed / failed",
            format!("{} / {} / {}", m.units_run, m.units_resumed, m.units_failed),
        ),
        (
            "tasks (units x passes x orientations)",
            m.tasks_total.to_string(),
        ),
        ("IMU steps simulated", m.steps_simulated.to_string()),
    ]
    .into_iter()
    .map(|(label, v)| (label.to_string(), v))
    .collect::<Vec<_>>();
    // The grid and its costs (issue 14), where the manifest lists them.
    let mut rows = rows;
    if let Some(g) = &m.grid {
        let levels = counted(g.noise_levels as u64, "noise level");
        let shape = if g.axes.is_empty() {
            levels
        } else {
            format!(
                "{levels} x {} of {}",
                counted(g.axis_combinations as u64, "combination"),
                g.axes.join(", ")
            )
        };
        rows.insert(
            9,
            (
                "grid points".to_string(),
                format!("{} ({shape})", g.points.len()),
            ),
        );
        let costs = g.points.iter().map(|p| p.imu_steps_per_unit);
        if let (Some(lo), Some(hi)) = (costs.clone().min(), costs.max()) {
            rows.push((
                "IMU steps per unit, cheapest to dearest point".to_string(),
                format!("{lo} to {hi}"),
            ));
        }
    }
    Block::Facts(rows)
}

/// Every figure of `sets`, drawn as SVG.
fn figure_blocks(sets: &[FigureSet]) -> Result<Vec<Block>, ReportError> {
    let mut blocks = Vec::new();
    for set in sets {
        for fig in draw::figures(set) {
            let svg = draw::to_svg(&fig, &set.context).map_err(|source| ReportError::Figure {
                stem: fig.stem().to_string(),
                source,
            })?;
            blocks.push(Block::Figure {
                stem: fig.stem().to_string(),
                title: fig.title().to_string(),
                svg,
            });
        }
    }
    Ok(blocks)
}

/// Builds the report of the run in `dir`; `step` is called after each of the [`STEPS`] steps.
pub fn build(dir: &Path, mut step: impl FnMut(&str)) -> Result<Report, ReportError> {
    let run_dir = RunDir::new(dir);
    let manifest = Manifest::read(&run_dir)?;
    let origin = format!("{} (config_toml)", run_dir.manifest().display());
    let cfg = Config::from_toml(&manifest.config_toml, &origin)?;
    let summary_path = run_dir.summary();
    let summary = tables::read_summary(&summary_path)?;
    let predictions = Predictions::new(tables::read_summary_predictions(&summary_path)?);
    step("tables read");
    let sets = plot::load_document_figures(dir)?;
    let figures = figure_blocks(&sets)?;
    step("figures drawn");
    let verification = verification::blocks(&cfg)?;
    step("noiseless verification run");
    let name = manifest.sweep.clone();
    let mut blocks = vec![
        Block::Paragraph(format!(
            "Monte Carlo sweep \u{201c}{name}\u{201d} of fogcal: calibration of the fiber-optic gyros of a strapdown INS from its navigation errors \
             (after Nikolaev & Ivshina, 2014). Relative error = (estimate - truth) / truth; sigma is the per-sample standard deviation of the gyro noise."
        )),
        Block::Heading(2, "Provenance".into()),
        provenance(&manifest),
        Block::Heading(2, "Noiseless verification".into()),
    ];
    blocks.extend(verification);
    blocks.push(Block::Heading(2, "Figures".into()));
    blocks.extend(figures);
    blocks.push(Block::Heading(2, "Summary tables".into()));
    blocks.extend(summary_tables::blocks(&summary));
    blocks.push(Block::Heading(
        2,
        "Prediction: efficiency and agreement".into(),
    ));
    blocks.extend(efficiency::blocks(&summary, &predictions));
    blocks.push(Block::Heading(2, "Configuration".into()));
    blocks.push(Block::Paragraph(
        "The resolved configuration (defaults filled in), as hashed into the configuration hash:"
            .into(),
    ));
    blocks.push(Block::Preformatted(manifest.config_toml.clone()));
    step("document assembled");
    Ok(Report {
        title: format!("fogcal report: sweep {name}"),
        blocks,
    })
}
