//! Issue 4: `fogcal compare`, `fogcal plot` and `fogcal report` end to end, as the nightly job
//! and a user run them: the binary on sweep files and on the committed baseline.
//!
//! The compare tests run `sweeps/nightly.toml` (384 units, several seconds in the dev build)
//! once each, with the edit under test; the plot and report tests use `sweeps/smoke.toml`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use fogcal::model::calibration::Solver;
use fogcal::model::coefficients::Quantity;
use fogcal::model::spec::Method;
use fogcal::store::tables::{read_estimates, write_estimates};

use crate::support::{ROOT, SMOKE, edited, fogcal_output, manifest, p, run_sweep, tempdir, text};

fn nightly() -> PathBuf {
    Path::new(ROOT).join("sweeps/nightly.toml")
}

fn baseline() -> PathBuf {
    Path::new(ROOT).join("results/baseline")
}

fn compare(a: &Path, b: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec!["compare", p(a), p(b)];
    args.extend_from_slice(extra);
    let o = fogcal_output(&args);
    (
        o.status.code().expect("exit code"),
        text(&o.stdout),
        text(&o.stderr),
    )
}

fn json(stdout: &str) -> serde_json::Value {
    serde_json::from_str(stdout).expect("compare --json prints JSON")
}

/// Copies the files of a run folder (not its subfolders).
fn copy_run(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap().flatten() {
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
        }
    }
}

/// Replaces the manifest's `config_hash`: the copy then stands for another build or
/// configuration, which `compare` must judge statistically.
fn set_config_hash(dir: &Path, hash: &str) {
    let path = dir.join("manifest.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    m["config_hash"] = hash.into();
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
}

#[test]
fn issue4_nightly_recipe_passes_on_an_unchanged_build() {
    let work = tempdir();
    let out = work.path().join("nightly");
    run_sweep(&nightly(), &out, &[]);
    let (code, stdout, stderr) = compare(&baseline(), &out, &[]);
    assert!(
        stdout.contains("mode: exact"),
        "the baseline is stale: sweeps/nightly.toml no longer resolves to the configuration of results/baseline; regenerate it (results/README.md)\n{stdout}{stderr}"
    );
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("differences: 0"), "{stdout}");
    assert!(stdout.contains("result: no regression"), "{stdout}");
}

#[test]
fn issue4_a_noise_level_raised_by_20_percent_is_flagged() {
    let work = tempdir();
    // The noise +20 %, and another master seed, so that the samples are independent (with the
    // same seed the errors would simply scale by 1.2).
    let sweep = edited(
        &nightly(),
        work.path(),
        "sweep.toml",
        &[
            (
                "sigma_rad_s = [1e-9, 1e-7]",
                "sigma_rad_s = [1.2e-9, 1.2e-7]",
            ),
            ("master_seed = 1", "master_seed = 2"),
        ],
    );
    let out = work.path().join("noisier");
    run_sweep(&sweep, &out, &[]);
    let (code, stdout, stderr) = compare(&baseline(), &out, &["--json"]);
    assert_eq!(code, 1, "{stdout}{stderr}");
    let r = json(&stdout);
    assert_eq!(r["mode"], "statistical");
    let regressed = r["regressed"].as_array().unwrap();
    assert!(!regressed.is_empty());
    // Every flagged cell got worse by at least the min effect, and none improved.
    for c in regressed {
        assert!(c["rms_change"].as_f64().unwrap() >= 0.10, "{c}");
        assert!(c["q_spread"].as_f64().unwrap() <= 0.01 || c["q_mean"].as_f64().unwrap() <= 0.01);
    }
    assert!(r["improved"].as_array().unwrap().is_empty(), "{stdout}");
    // The text report names the changed noise grid.
    let (_, text_out, _) = compare(&baseline(), &out, &[]);
    assert!(text_out.contains("noise level 1 differs"), "{text_out}");
    assert!(text_out.contains("REGRESSION"), "{text_out}");
}

#[test]
fn issue4_a_change_of_the_master_seed_alone_is_not_flagged() {
    let work = tempdir();
    let sweep = edited(
        &nightly(),
        work.path(),
        "sweep.toml",
        &[("master_seed = 1", "master_seed = 2")],
    );
    let out = work.path().join("reseeded");
    run_sweep(&sweep, &out, &[]);
    let (code, stdout, stderr) = compare(&baseline(), &out, &["--json"]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let r = json(&stdout);
    assert_eq!(r["mode"], "statistical");
    assert_eq!(
        r["cells_compared"], 264,
        "2 sigma x 2 passes x 2 methods x 33 quantities"
    );
    assert!(r["regressed"].as_array().unwrap().is_empty());
    assert!(r["not_comparable"].as_array().unwrap().is_empty());
}

#[test]
fn issue4_a_biased_estimator_is_flagged_in_exactly_its_cells() {
    let work = tempdir();
    let cand = work.path().join("biased");
    copy_run(&baseline(), &cand);
    set_config_hash(&cand, "a-build-with-a-biased-w_ny");
    // The paper method's closed-form w_ny of the last pass, shifted by 0.5 of its spread over
    // seeds at each noise level: the mean error moves, the rms error grows by ~12 %.
    let path = cand.join("estimates.parquet");
    let mut rows = read_estimates(&path).unwrap();
    let target = |r: &fogcal::store::tables::EstimateRow| {
        r.pass == 1
            && r.method == Method::Paper
            && r.solver == Solver::ClosedForm
            && r.quantity == Quantity::WnY
    };
    for sigma in [0, 1] {
        let errs: Vec<f64> = rows
            .iter()
            .filter(|r| target(r) && r.sigma_index == sigma)
            .map(|r| r.abs_error)
            .collect();
        let n = errs.len() as f64;
        let mean = errs.iter().sum::<f64>() / n;
        let std = (errs.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        // Away from 0, in the direction of the existing mean error.
        let shift = 0.5 * std * mean.signum();
        for r in rows
            .iter_mut()
            .filter(|r| target(r) && r.sigma_index == sigma)
        {
            r.estimate += shift;
            r.abs_error = r.estimate - r.truth;
            r.rel_error = Some(r.abs_error / r.truth);
        }
    }
    write_estimates(&path, &rows).unwrap();
    let (code, stdout, stderr) = compare(&baseline(), &cand, &["--json"]);
    assert_eq!(code, 1, "{stdout}{stderr}");
    let r = json(&stdout);
    let flagged: BTreeSet<(u64, u64, String, String, String)> = r["regressed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["sigma_index"].as_u64().unwrap(),
                c["pass"].as_u64().unwrap(),
                c["method"].as_str().unwrap().to_string(),
                c["solver"].as_str().unwrap().to_string(),
                c["quantity"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let want: BTreeSet<_> = [0, 1]
        .map(|s| (s, 1, "paper".into(), "closed-form".into(), "w_ny".into()))
        .into_iter()
        .collect();
    assert_eq!(flagged, want, "{stdout}");
    for c in r["regressed"].as_array().unwrap() {
        assert!(
            c["q_mean"].as_f64().unwrap() < 1e-3,
            "the mean test sees the bias: {c}"
        );
    }
    // The same edit with the min effect above the change is not a regression.
    let (code, stdout, _) = compare(&baseline(), &cand, &["--min-effect", "0.2"]);
    assert_eq!(code, 0, "{stdout}");
    assert!(
        stdout.contains("less than the min effect: 2 cells"),
        "{stdout}"
    );
}

#[test]
fn issue4_exact_mode_reports_each_changed_estimate() {
    let work = tempdir();
    let cand = work.path().join("one-ulp");
    copy_run(&baseline(), &cand);
    let path = cand.join("estimates.parquet");
    let mut rows = read_estimates(&path).unwrap();
    rows[7].estimate = f64::from_bits(rows[7].estimate.to_bits() + 1);
    rows[9000].estimate *= 1.0 + 1e-9;
    write_estimates(&path, &rows).unwrap();
    let (code, stdout, _) = compare(&baseline(), &cand, &["--json"]);
    assert_eq!(code, 1, "{stdout}");
    let r = json(&stdout);
    assert_eq!(r["mode"], "exact");
    let diffs = r["differences"].as_array().unwrap();
    assert_eq!(diffs.len(), 2, "{stdout}");
    assert_eq!(diffs[0]["seed"], rows[7].seed);
    assert_eq!(diffs[0]["quantity"], rows[7].quantity.name());
    // A relative tolerance of 1e-8 accepts both.
    let (code, stdout, _) = compare(&baseline(), &cand, &["--tolerance", "1e-8"]);
    assert_eq!(code, 0, "{stdout}");
}

#[test]
fn issue4_a_different_truth_or_a_missing_cell_is_not_comparable() {
    let work = tempdir();
    let cand = work.path().join("other-truth");
    copy_run(&baseline(), &cand);
    set_config_hash(&cand, "another-truth");
    let path = cand.join("estimates.parquet");
    let rows: Vec<_> = read_estimates(&path)
        .unwrap()
        .into_iter()
        // A solver that the candidate no longer has...
        .filter(|r| r.solver != Solver::Vector)
        .map(|mut r| {
            // ...and another truth of dk_x.
            if r.quantity == Quantity::DkX {
                r.truth *= 1.01;
                r.abs_error = r.estimate - r.truth;
                r.rel_error = Some(r.abs_error / r.truth);
            }
            r
        })
        .collect();
    write_estimates(&path, &rows).unwrap();
    let (code, stdout, stderr) = compare(&baseline(), &cand, &["--json"]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let r = json(&stdout);
    let nc = r["not_comparable"].as_array().unwrap();
    let truth = nc
        .iter()
        .filter(|c| c["reason"].as_str().unwrap().starts_with("different truth"))
        .count();
    let missing = nc
        .iter()
        .filter(|c| c["reason"] == "only in the baseline")
        .count();
    // dk_x of closed-form and least-squares: 2 sigma x 2 passes x 2 methods x 2 solvers.
    assert_eq!(truth, 16, "{stdout}");
    // The vector solver's 15 quantities: 2 x 2 x 2 x 15.
    assert_eq!(missing, 120, "{stdout}");
    assert_eq!(r["cells_compared"], 264 - 120 - 16);
}

#[test]
fn issue4_missing_or_foreign_tables_exit_2_naming_the_file() {
    let work = tempdir();
    let w = work.path();
    // No such folder.
    let (code, _, err) = compare(&baseline(), &w.join("absent"), &[]);
    assert_eq!(code, 2);
    assert!(
        err.contains("absent") && err.contains("no such folder"),
        "{err}"
    );
    // A folder without estimates.
    let no_est = w.join("no-estimates");
    copy_run(&baseline(), &no_est);
    std::fs::remove_file(no_est.join("estimates.parquet")).unwrap();
    let (code, _, err) = compare(&baseline(), &no_est, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("no-estimates/estimates.parquet"), "{err}");
    // A folder without manifest (an unfinished run).
    let no_manifest = w.join("no-manifest");
    copy_run(&baseline(), &no_manifest);
    std::fs::remove_file(no_manifest.join("manifest.json")).unwrap();
    let (code, _, err) = compare(&no_manifest, &baseline(), &[]);
    assert_eq!(code, 2);
    assert!(err.contains("no-manifest/manifest.json"), "{err}");
    // A foreign table: the summary where the estimates should be.
    let foreign = w.join("foreign");
    copy_run(&baseline(), &foreign);
    std::fs::copy(
        foreign.join("summary.parquet"),
        foreign.join("estimates.parquet"),
    )
    .unwrap();
    let (code, _, err) = compare(&baseline(), &foreign, &[]);
    assert_eq!(code, 2);
    assert!(
        err.contains("foreign/estimates.parquet") && err.contains("has no column `seed`"),
        "{err}"
    );
    // Not Parquet at all.
    std::fs::write(foreign.join("estimates.parquet"), b"not parquet").unwrap();
    let (code, _, err) = compare(&baseline(), &foreign, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("foreign/estimates.parquet"), "{err}");
    // A bad flag value.
    let (code, _, err) = compare(&baseline(), &baseline(), &["--fdr", "2"]);
    assert_eq!(code, 2);
    assert!(err.contains("--fdr"), "{err}");
}

fn smoke_run(dir: &Path) -> PathBuf {
    let out = dir.join("smoke");
    run_sweep(Path::new(SMOKE), &out, &[]);
    out
}

const FIGURES: [&str; 4] = [
    "fig2_scale_factors",
    "fig3_biases",
    "fig4_misalignment_differences",
    "fig5_methods_traditional_vs_paper",
];

#[test]
fn issue4_plot_writes_the_papers_figures_as_svg_and_png() {
    let work = tempdir();
    let run_dir = smoke_run(work.path());
    let o = fogcal_output(["plot", p(&run_dir), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for stem in FIGURES {
        let svg = std::fs::read_to_string(run_dir.join("figures").join(format!("{stem}.svg")))
            .unwrap_or_else(|e| panic!("{stem}.svg: {e}"));
        assert!(svg.starts_with("<svg"), "{stem}");
        assert!(svg.contains("gyro noise sigma, rad/s"), "{stem}: x label");
        assert!(svg.contains("paper"), "{stem}: the paper method");
        assert!(
            svg.contains("traditional"),
            "{stem}: the traditional method"
        );
        // Log-axis labels are short (1e-7), never plotters' "0.0000001" or "10000.0".
        assert!(
            svg.contains(">\n1e-7\n<") || svg.contains(">1e-7<"),
            "{stem}: sigma label"
        );
        assert!(
            !svg.contains("0.0000001") && !svg.contains("10000.0"),
            "{stem}"
        );
    }
    let fig2 = std::fs::read_to_string(run_dir.join("figures/fig2_scale_factors.svg")).unwrap();
    for q in ["dk_x", "dk_y", "dk_z", "|relative error|, %"] {
        assert!(fig2.contains(q), "fig 2 shows {q}");
    }
    let fig4 =
        std::fs::read_to_string(run_dir.join("figures/fig4_misalignment_differences.svg")).unwrap();
    assert!(
        fig4.contains("D_yz: truth 0"),
        "fig 4 says why D_yz is absent"
    );
    let png_dir = work.path().join("png");
    let o = fogcal_output([
        "plot",
        p(&run_dir),
        "--format",
        "png",
        "--out",
        p(&png_dir),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for stem in FIGURES {
        let bytes = std::fs::read(png_dir.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png is a PNG");
        assert!(bytes.len() > 20_000, "{stem}.png has content");
    }
    // No temporary files are left behind.
    for e in std::fs::read_dir(&png_dir).unwrap().flatten() {
        assert!(!e.file_name().to_string_lossy().starts_with('.'));
    }
}

#[test]
fn issue4_report_is_one_self_contained_html_file() {
    let work = tempdir();
    let run_dir = smoke_run(work.path());
    let o = fogcal_output(["report", p(&run_dir), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let html = std::fs::read_to_string(run_dir.join("report.html")).unwrap();
    let manifest = manifest(&run_dir);
    for want in [
        "<h2>Provenance</h2>",
        "<h2>Noiseless verification</h2>",
        "<h2>Figures</h2>",
        "<h2>Summary tables</h2>",
        "<h2>Configuration</h2>",
        manifest["config_hash"].as_str().unwrap(),
        manifest["git_commit"].as_str().unwrap(),
        manifest["start_time"].as_str().unwrap(),
        "master_seed = 7",
    ] {
        assert!(html.contains(want), "the report holds {want:?}");
    }
    assert_eq!(html.matches("<svg").count(), 4, "the four figures inline");
    // Nothing to fetch: no links, scripts, images or style sheets from elsewhere. The only URL
    // is the SVG namespace, which is a name, not a resource.
    for bad in ["src=", "href=", "<link", "<script", "url("] {
        assert!(!html.contains(bad), "{bad}");
    }
    assert_eq!(
        html.replace("http://www.w3.org/2000/svg", "")
            .matches("http")
            .count(),
        0
    );
    // Markdown, with the figures beside it.
    let md_dir = work.path().join("md");
    let md = md_dir.join("report.md");
    let o = fogcal_output([
        "report",
        p(&run_dir),
        "--format",
        "markdown",
        "--out",
        p(&md),
        "--figure-format",
        "png",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let text_md = std::fs::read_to_string(&md).unwrap();
    for stem in FIGURES {
        assert!(text_md.contains(&format!("]({stem}.png)")), "{stem}");
        assert!(md_dir.join(format!("{stem}.png")).is_file(), "{stem}.png");
    }
    assert!(text_md.contains("## Noiseless verification"));
}

#[test]
fn issue4_plot_and_report_of_a_missing_run_exit_2_naming_the_file() {
    let work = tempdir();
    for cmd in ["plot", "report"] {
        let o = fogcal_output([cmd, p(work.path())]);
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        let err = text(&o.stderr);
        let named = if cmd == "plot" {
            "summary.parquet"
        } else {
            "manifest.json"
        };
        assert!(err.contains(named), "{cmd}: {err}");
    }
}

/// The false-positive rate of the nightly comparison on real runs: `PAIRS` pairs of runs of
/// `sweeps/nightly.toml` that differ only in the master seed (2 x PAIRS runs: about 10 min in
/// release). Prints the rate of runs flagged (exit 1) and of raw per-test p-values below 0.05.
/// `FOGCAL_FPR_PAIRS=50 cargo test --release --test it -- --ignored --nocapture issue4_false_positive`
#[test]
#[ignore]
fn issue4_false_positive_rate_over_master_seed_pairs() {
    let pairs: usize = std::env::var("FOGCAL_FPR_PAIRS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(50);
    let work = tempdir();
    let (mut flagged, mut any_significant, mut tests, mut below) = (0, 0, 0usize, 0usize);
    for i in 0..pairs {
        let mut dirs = Vec::new();
        for k in 0..2 {
            let seed = 1000 + 2 * i + k;
            let d = work.path().join(format!("s{seed}"));
            std::fs::create_dir_all(&d).unwrap();
            let sweep = edited(
                &nightly(),
                &d,
                "sweep.toml",
                &[("master_seed = 1", &format!("master_seed = {seed}"))],
            );
            run_sweep(&sweep, &d.join("run"), &[]);
            dirs.push(d.join("run"));
        }
        let (code, stdout, stderr) = compare(&dirs[0], &dirs[1], &["--json", "--min-effect", "0"]);
        assert!(code == 0 || code == 1, "{stderr}");
        let r = json(&stdout);
        let significant = !r["regressed"].as_array().unwrap().is_empty()
            || !r["improved"].as_array().unwrap().is_empty();
        any_significant += usize::from(significant);
        let (code, _, _) = compare(&dirs[0], &dirs[1], &[]);
        flagged += usize::from(code == 1);
        // Raw p-values: both tests of every compared cell.
        for c in r["cells"].as_array().unwrap() {
            for key in ["p_mean", "p_spread"] {
                tests += 1;
                below += usize::from(c[key].as_f64().unwrap() < 0.05);
            }
        }
        for d in dirs {
            std::fs::remove_dir_all(d).unwrap();
        }
    }
    println!(
        "{pairs} seed pairs: {flagged} flagged as regression (exit 1), {any_significant} with any BH-significant cell at --min-effect 0; raw p < 0.05 in {below} of {tests} tests"
    );
    // BH at 1 % over true nulls: at most about 1 % of the pairs with any significant cell.
    assert!(flagged as f64 <= 0.06 * pairs as f64 + 1.0);
}
