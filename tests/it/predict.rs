//! `fogcal predict` and the prediction columns of `summary.parquet` (issue 15): the table, its
//! JSON and text forms, the folder rules, and the Monte Carlo of real sweeps against the
//! predicted spread (chi-square intervals per cell).

use std::path::Path;

use fogcal::model::names::Named;
use fogcal::plot::draw::{BOUND_LABEL, PREDICTED_LABEL};
use fogcal::store::tables::{
    PREDICTION_COLUMNS, PredictedRow, read_predicted, read_prediction_columns, read_summary,
    write_summary_rows,
};
use statrs::distribution::{Binomial, ChiSquared, ContinuousCDF, DiscreteCDF};

use crate::support::{
    SMOKE, fogcal_fails, fogcal_ok, p, run_sweep, smoke_with_noise, tempdir, text, write,
};

fn predicted(dir: &Path) -> Vec<PredictedRow> {
    read_predicted(&dir.join("predicted.parquet")).expect("predicted.parquet reads back")
}

#[test]
fn issue_15_predict_writes_the_summarys_keys_and_the_run_records_the_same_columns() {
    let dir = tempdir();
    let (pred_dir, run_dir) = (dir.path().join("pred"), dir.path().join("run"));
    let out = fogcal_ok(["predict", SMOKE, "--json", "--out", p(&pred_dir)]);
    let rows = predicted(&pred_dir);
    run_sweep(Path::new(SMOKE), &run_dir, &[]);
    let summary = read_summary(&run_dir.join("summary.parquet")).unwrap();
    let columns = read_prediction_columns(&run_dir.join("summary.parquet")).unwrap();

    // One prediction per summary row (every pass), with its keys, truth and axes.
    assert_eq!(rows.len(), summary.len());
    for ((r, s), c) in rows.iter().zip(&summary).zip(&columns) {
        let key = (s.sigma_index, s.pass, s.method, s.solver, s.quantity);
        assert_eq!((r.sigma_index, r.pass, r.method, r.solver, r.quantity), key);
        assert_eq!(r.sigma_rad_s.to_bits(), s.sigma_rad_s.to_bits());
        assert_eq!(r.arw_rad_sqrt_s.to_bits(), s.arw_rad_sqrt_s.to_bits());
        assert_eq!(r.truth.to_bits(), s.truth.to_bits(), "{key:?}");
        assert_eq!(r.axes, s.axes);
        // The run's summary holds the same numbers as predicted.parquet, bit for bit.
        let bits = |x: Option<f64>| x.map(f64::to_bits);
        assert_eq!(
            bits(c.abs_error_std_predicted),
            bits(Some(r.abs_error_std_predicted))
        );
        assert_eq!(
            bits(c.rel_error_std_predicted),
            bits(r.rel_error_std_predicted)
        );
        assert_eq!(bits(c.abs_error_std_bound), bits(r.abs_error_std_bound));
        assert_eq!(bits(c.rel_error_std_bound), bits(r.rel_error_std_bound));
        // Relative columns null exactly where the truth is 0; no method below the bound.
        assert_eq!(
            r.rel_error_std_predicted.is_none(),
            r.truth == 0.0,
            "{key:?}"
        );
        assert!(r.abs_error_std_predicted > 0.0, "{key:?}");
        let bound = r
            .abs_error_std_bound
            .expect("the smoke sweep identifies every quantity");
        assert!(
            r.abs_error_std_predicted >= bound * (1.0 - 1e-9),
            "{key:?}: predicted {} below the bound {bound}",
            r.abs_error_std_predicted
        );
    }

    // The JSON holds the same rows.
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("--json is JSON");
    let jrows = json["rows"].as_array().expect("rows");
    assert_eq!(jrows.len(), rows.len());
    for (j, r) in jrows.iter().zip(&rows) {
        assert_eq!(j["quantity"], r.quantity.spelling());
        assert_eq!(j["method"], r.method.spelling());
        assert_eq!(
            j["abs_error_std_predicted"].as_f64().unwrap().to_bits(),
            r.abs_error_std_predicted.to_bits()
        );
    }
    // The text table: one block per method and solver of the last pass.
    let table = text(&fogcal_ok(["predict", SMOKE]).stdout);
    for method in ["paper", "traditional"] {
        let head = format!("method {method}, solver closed-form, pass 2:");
        assert!(table.contains(&head), "no {head:?} in\n{table}");
    }
}

#[test]
fn issue_15_predict_follows_the_output_folder_rules() {
    let dir = tempdir();
    let out = dir.path().join("pred");
    fogcal_ok(["predict", SMOKE, "--out", p(&out)]);
    let first = std::fs::read(out.join("predicted.parquet")).unwrap();
    // Its own earlier output: refused without --force, overwritten (same bits) with it.
    let (_, err) = fogcal_fails(["predict", SMOKE, "--out", p(&out)]);
    assert!(err.contains("--force"), "{err}");
    fogcal_ok(["predict", SMOKE, "--out", p(&out), "--force"]);
    assert_eq!(std::fs::read(out.join("predicted.parquet")).unwrap(), first);
    // A foreign folder: refused even with --force, and left as it was.
    let foreign = dir.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    write(&foreign, "notes.txt", "mine");
    let (status, err) = fogcal_fails(["predict", SMOKE, "--out", p(&foreign), "--force"]);
    assert_eq!(status.code(), Some(2));
    assert!(err.contains("not the output of fogcal predict"), "{err}");
    assert!(!foreign.join("predicted.parquet").exists());
    // A bad configuration names the field.
    let bad = write(
        dir.path(),
        "bad.toml",
        &smoke_with_noise("sigma_rad_s = [-1e-7]\nseeds = 2\nmaster_seed = 1\n"),
    );
    let (status, err) = fogcal_fails(["predict", p(&bad)]);
    assert_eq!(status.code(), Some(2));
    assert!(err.contains("sigma_rad_s"), "{err}");
}

/// The cells of a finished run tested against the prediction: `(n - 1) s^2 / sigma^2 ~
/// chi^2(n - 1)` for Gaussian errors of std `sigma` (first order, the errors are linear in
/// Gaussian noise), so the Monte Carlo std `s` of a cell over `n` seeds lies in the interval of
/// that distribution at `confidence` by chance with that probability.
struct Agreement {
    /// Cells with a Monte Carlo std and a prediction.
    tested: usize,
    /// The named cells outside the interval, with the ratio s / sigma.
    outside: Vec<String>,
    /// The cells of the smallest and the largest ratio s / sigma: `(ratio, cell)`.
    extremes: [(f64, String); 2],
}

/// The name of a summary cell in messages.
fn cell_name(s: &fogcal::store::tables::SummaryRow) -> String {
    format!(
        "sigma_index={} {:?} pass={} {} {} {}",
        s.sigma_index,
        s.axes,
        s.pass,
        s.method.spelling(),
        s.solver.spelling(),
        s.quantity.spelling(),
    )
}

/// [`Agreement`] of the run in `run` at `confidence`.
fn agreement(run: &Path, confidence: f64) -> Agreement {
    let path = run.join("summary.parquet");
    let summary = read_summary(&path).unwrap();
    let columns = read_prediction_columns(&path).unwrap();
    let mut tested = 0;
    let mut outside = Vec::new();
    let mut extremes = [(f64::INFINITY, String::new()), (0.0, String::new())];
    for (s, c) in summary.iter().zip(&columns) {
        let (Some(mc), Some(pred)) = (s.abs_error_std, c.abs_error_std_predicted) else {
            continue;
        };
        if s.n_total < 2 {
            continue;
        }
        let dof = f64::from(s.n_total - 1);
        let chi2 = ChiSquared::new(dof).unwrap();
        let (lo, hi) = (
            chi2.inverse_cdf((1.0 - confidence) / 2.0),
            chi2.inverse_cdf((1.0 + confidence) / 2.0),
        );
        let ratio = mc / pred;
        let statistic = dof * ratio.powi(2);
        tested += 1;
        if ratio < extremes[0].0 {
            extremes[0] = (ratio, cell_name(s));
        }
        if ratio > extremes[1].0 {
            extremes[1] = (ratio, cell_name(s));
        }
        if !(lo..=hi).contains(&statistic) {
            outside.push(format!("{}: MC/predicted = {ratio:.3}", cell_name(s)));
        }
    }
    Agreement {
        tested,
        outside,
        extremes,
    }
}

/// Runs `sweep` into `out` and asserts that at most the number of cells that chance explains
/// (as if the cells were independent: the smallest `k` with `P(X > k) < 1e-4`, `X` binomial of
/// the cells and 0.1 %) lie outside the 99.9 % interval; prints the cells outside.
fn assert_monte_carlo_agrees(sweep: &Path, out: &Path, what: &str) {
    run_sweep(sweep, out, &[]);
    let Agreement {
        tested,
        outside,
        extremes: [(low, low_cell), (high, high_cell)],
    } = agreement(out, 0.999);
    let chance = Binomial::new(0.001, tested as u64).unwrap();
    let allowed = (0..).find(|&k| chance.sf(k) < 1e-4).unwrap();
    eprintln!(
        "{what}: {tested} cells, {} outside the 99.9 % interval ({:.2} expected by chance, at most {allowed} accepted):",
        outside.len(),
        0.001 * tested as f64
    );
    for cell in &outside {
        eprintln!("  {cell}");
    }
    eprintln!("{what}: MC/predicted from {low:.4} ({low_cell}) to {high:.4} ({high_cell})");
    assert!(tested > 0, "{what}: no cell has a prediction");
    assert!(
        outside.len() as u64 <= allowed,
        "{what}: {} of {tested} cells outside the 99.9 % interval:\n{}",
        outside.len(),
        outside.join("\n")
    );
}

/// The smoke sweep at one noise level with 64 seeds; `extra` adds to its `[noise]` table.
fn smoke_monte_carlo(extra: &str) -> String {
    smoke_with_noise(&format!(
        "sigma_rad_s = [1e-7, 1e-6]\nseeds = 64\nmaster_seed = 15\n{extra}"
    ))
}

#[test]
fn issue_15_monte_carlo_of_white_and_coloured_noise_agrees_with_the_prediction() {
    let dir = tempdir();
    let white = write(dir.path(), "white.toml", &smoke_monte_carlo(""));
    assert_monte_carlo_agrees(&white, &dir.path().join("white"), "white noise");
    let coloured = write(
        dir.path(),
        "coloured.toml",
        &smoke_monte_carlo(
            "bias_instability = { sigma_deg_per_h = 0.01, tau_s = 30.0 }\n\
             rrw_deg_per_h_sqrt_h = 0.02\n\
             quantization_arcsec = 0.1\n\
             white_correlation = [[1.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 1.0]]\n",
        ),
    );
    assert_monte_carlo_agrees(&coloured, &dir.path().join("coloured"), "coloured noise");
}

/// Runs the committed sweep `sweeps/<name>.toml` with 200 seeds (its `seeds = ...` line
/// replaced) and asserts that its Monte Carlo agrees with the prediction.
fn monte_carlo_of_committed_sweep(name: &str, seeds: &str) {
    let dir = tempdir();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sweep = crate::support::edited(
        &root.join(format!("sweeps/{name}.toml")),
        dir.path(),
        &format!("{name}.toml"),
        &[(seeds, "seeds = 200")],
    );
    assert_monte_carlo_agrees(&sweep, &dir.path().join(name), name);
}

/// The paper's sweep (9 noise levels, 4 passes, 3 solvers) with 200 seeds: white noise.
#[test]
#[ignore = "minutes in the release build: the paper sweep with 200 seeds (not in .ci/run)"]
fn issue_15_monte_carlo_of_the_paper_sweep_agrees_with_the_prediction() {
    monte_carlo_of_committed_sweep("paper", "seeds = 32");
}

/// The noise study (24 noise models: Gauss-Markov bias, rate random walk, quantization,
/// correlated white noise) with 200 seeds.
#[test]
#[ignore = "minutes in the release build: the noise study with 200 seeds (not in .ci/run)"]
fn issue_15_monte_carlo_of_the_noise_study_agrees_with_the_prediction() {
    monte_carlo_of_committed_sweep("noise-study", "seeds = 30");
}

#[test]
fn issue_15_summary_has_the_prediction_columns_before_the_axes() {
    // The column order of the schema: statistics, the four prediction columns, then axis_*.
    let dir = tempdir();
    let sweep = write(
        dir.path(),
        "axis.toml",
        &smoke_with_noise(
            "sigma_rad_s = [1e-7]\nseeds = 2\nmaster_seed = 3\nrrw_deg_per_h_sqrt_h = 0.0\n\
             [[axis]]\nname = \"rrw\"\nkeys = [\"noise.rrw_deg_per_h_sqrt_h\"]\nvalues = [0.0, 0.01]\n",
        ),
    );
    let out = dir.path().join("run");
    run_sweep(&sweep, &out, &[]);
    let names = parquet_column_names(&out.join("summary.parquet"));
    let at = |n: &str| {
        names
            .iter()
            .position(|x| x == n)
            .unwrap_or_else(|| panic!("no {n}"))
    };
    assert!(at("abs_error_max") < at(PREDICTION_COLUMNS[0]));
    for w in PREDICTION_COLUMNS.windows(2) {
        assert_eq!(at(w[0]) + 1, at(w[1]));
    }
    assert_eq!(at(PREDICTION_COLUMNS[3]) + 1, at("axis_rrw"));
    // Both grid points have their own prediction: rate random walk raises the spread.
    let columns = read_prediction_columns(&out.join("summary.parquet")).unwrap();
    let std_of = |point: u32| {
        columns
            .iter()
            .find(|c| c.sigma_index == point && c.pass == 0 && c.quantity.spelling() == "w_nx")
            .and_then(|c| c.abs_error_std_predicted)
            .unwrap()
    };
    assert!(std_of(1) > std_of(0), "{} vs {}", std_of(1), std_of(0));
}

/// The column names of a Parquet file, in order.
fn parquet_column_names(path: &Path) -> Vec<String> {
    use polars::prelude::*;
    let file = std::fs::File::open(path).unwrap();
    let mut reader = ParquetReader::new(file);
    reader
        .schema()
        .unwrap()
        .iter_names()
        .map(|n| n.to_string())
        .collect()
}

/// The elements of `svg` of `tag` whose attributes hold every one of `attributes`.
fn svg_elements(svg: &str, tag: &str, attributes: &[&str]) -> usize {
    svg.split('<')
        .filter(|e| e.starts_with(tag) && attributes.iter().all(|a| e.contains(a)))
        .count()
}

/// The section of a Markdown report that starts at the heading `heading`, up to the next one of
/// level 2.
fn md_section<'a>(md: &'a str, heading: &str) -> &'a str {
    let start = md
        .find(heading)
        .unwrap_or_else(|| panic!("no {heading:?} in\n{md}"));
    let rest = &md[start + heading.len()..];
    &rest[..rest.find("\n## ").unwrap_or(rest.len())]
}

/// `fogcal report RUN --format markdown` into `work/md/report.md`: its text.
fn markdown_report(run: &Path, work: &Path) -> String {
    let md = work.join("md/report.md");
    let args = [
        "report",
        p(run),
        "--format",
        "markdown",
        "--out",
        p(&md),
        "--quiet",
    ];
    fogcal_ok(args);
    std::fs::read_to_string(&md).unwrap()
}

/// The cells of the first Markdown table of `section`: `(header, rows)`.
fn md_table(section: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let cells = |line: &str| -> Vec<String> {
        line.trim()
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect()
    };
    let mut lines = section.lines().skip_while(|l| !l.starts_with('|'));
    let header = cells(lines.next().expect("a table"));
    let rows = lines
        .skip(1)
        .take_while(|l| l.starts_with('|'))
        .map(cells)
        .collect();
    (header, rows)
}

#[test]
fn issue_15_figures_and_report_show_the_prediction_and_the_bound() {
    let dir = tempdir();
    let run = dir.path().join("run");
    run_sweep(Path::new(SMOKE), &run, &[]);
    let summary_path = run.join("summary.parquet");
    let summary = read_summary(&summary_path).unwrap();
    let columns = read_prediction_columns(&summary_path).unwrap();

    // Figures 2-4: the predicted std dashed (many short polylines of width 2) and the bound
    // dotted (dots of radius 2) in the colour of each quantity (the first of each figure's:
    // dk_x, w_nx, D_xy), and the legend and the caption that say so.
    fogcal_ok(["plot", p(&run), "--quiet"]);
    for (stem, colour) in [
        ("fig2_scale_factors", "#1F77B4"),
        ("fig3_biases", "#D62728"),
        ("fig4_misalignment_differences", "#E377C2"),
    ] {
        let svg = std::fs::read_to_string(run.join(format!("figures/{stem}.svg"))).unwrap();
        let (stroke, fill) = (format!("stroke=\"{colour}\""), format!("fill=\"{colour}\""));
        let dashes = svg_elements(&svg, "polyline", &[&stroke, "stroke-width=\"2\""]);
        let dots = svg_elements(&svg, "circle", &[&fill, "r=\"2\""]);
        assert!(
            dashes > 20 && dots > 40,
            "{stem}: {dashes} dashes, {dots} dots"
        );
        for want in [
            PREDICTED_LABEL,
            BOUND_LABEL,
            "Dashed: predicted std",
            "sqrt(mean^2 + std^2)",
        ] {
            assert!(svg.contains(want), "{stem}: no {want:?}");
        }
    }

    // The report's efficiency table: bound / Monte Carlo std of the last pass, median over the
    // noise levels (range in parentheses), recomputed here from the summary's columns.
    let md = markdown_report(&run, dir.path());
    let section = md_section(&md, "## Prediction: efficiency and agreement");
    let (header, rows) = md_table(section);
    let last = summary.iter().map(|s| s.pass).max().unwrap();
    let mut checked = 0;
    for (j, head) in header.iter().enumerate().skip(1) {
        for row in &rows {
            let mut ratios: Vec<f64> = summary
                .iter()
                .zip(&columns)
                .filter(|(s, _)| {
                    s.pass == last
                        && s.quantity.name() == row[0]
                        && *head == format!("{} ({})", s.method.spelling(), s.solver.spelling())
                })
                .filter_map(|(s, c)| Some(c.abs_error_std_bound? / s.abs_error_std?))
                .collect();
            ratios.sort_by(f64::total_cmp);
            let n = ratios.len();
            if n == 0 {
                assert_eq!(row[j], "-", "{head} {}: no cell", row[0]);
                continue;
            }
            assert!(n > 1, "{head} {}: {n} noise levels", row[0]);
            let median = if n % 2 == 1 {
                ratios[n / 2]
            } else {
                0.5 * (ratios[n / 2 - 1] + ratios[n / 2])
            };
            let want = format!("{median:.3} ({:.3}-{:.3})", ratios[0], ratios[n - 1]);
            assert_eq!(row[j], want, "{head} {}", row[0]);
            checked += 1;
        }
    }
    assert!(
        checked >= 2 * 9,
        "both methods, at least nine quantities: {checked}"
    );
    // The sentence on the agreement counts the cells outside the 99.9 % interval as the Monte
    // Carlo test of this file does.
    let agree = agreement(&run, 0.999);
    let count = format!("{} of {} cells", agree.outside.len(), agree.tested);
    assert!(section.contains(&count), "no {count:?} in\n{section}");
    assert!(section.contains("expected by chance"), "{section}");
}

#[test]
fn issue_15_a_run_without_the_prediction_columns_still_plots_and_reports() {
    // A summary written before issue 15: the same rows without the four columns.
    let dir = tempdir();
    let run = dir.path().join("run");
    run_sweep(Path::new(SMOKE), &run, &[]);
    let path = run.join("summary.parquet");
    write_summary_rows(&path, &read_summary(&path).unwrap()).unwrap();
    assert!(
        read_prediction_columns(&path).is_err(),
        "the columns are gone"
    );

    let figures = dir.path().join("figures");
    let out = fogcal_ok(["plot", p(&run), "--out", p(&figures)]);
    assert!(
        !text(&out.stderr).contains("predict"),
        "{}",
        text(&out.stderr)
    );
    let svg = std::fs::read_to_string(figures.join("fig2_scale_factors.svg")).unwrap();
    assert!(!svg.contains(PREDICTED_LABEL) && !svg.contains(BOUND_LABEL));
    assert!(!svg.contains("Dashed: predicted std"));
    assert!(svg.contains("dk_x"), "the Monte Carlo lines are drawn");

    let md = markdown_report(&run, dir.path());
    let section = md_section(&md, "## Prediction: efficiency and agreement");
    assert!(section.contains("no prediction columns"), "{section}");
    assert!(!section.contains('|'), "no table: {section}");
    assert!(
        md.contains("## Summary tables"),
        "the rest of the report is there"
    );
}
