//! Issue 4b: `fogcal plot` and `fogcal report` of a sweep with extra axes at one noise level
//! draw the figures across the grid (one row per grid point, both methods) and none against
//! sigma (one dot per coefficient). Issue 14: `fogcal plot --x AXIS` draws the errors against a
//! numeric axis (and the report against its first numeric axis of 3 or more values); `fogcal
//! run` gives the grid and the cost of each point on its start line, in `sweep.json` and in the
//! manifest.

use std::path::Path;

use crate::support::{
    fogcal_fails, fogcal_ok, fogcal_output, manifest, p, run_sweep, smoke_with_noise, tables,
    tempdir, text, write,
};

/// The smoke sweep (50 Hz, 120 s) at one sigma, 3 seeds, bias instability off/on.
fn axis_run(dir: &Path) -> std::path::PathBuf {
    let cfg = write(
        dir,
        "axes.toml",
        &smoke_with_noise(
            "sigma_rad_s = [1e-6]\nseeds = 3\nmaster_seed = 5\n\
             bias_instability = { sigma_deg_per_h = 0.0, tau_s = 60 }\n\n\
             [[axis]]\nname = \"bi_deg_per_h\"\nkeys = [\"noise.bias_instability.sigma_deg_per_h\"]\nvalues = [0.0, 0.01]\n",
        ),
    );
    let out = dir.join("run");
    run_sweep(&cfg, &out, &["--yes"]);
    out
}

/// Whether the SVG text holds `s` as a whole text element.
fn has_text(svg: &str, s: &str) -> bool {
    svg.contains(&format!(">{s}<")) || svg.contains(&format!(">\n{s}\n<"))
}

const GRID_FIGURES: [&str; 4] = [
    "fig2_scale_factors_grid",
    "fig3_biases_grid",
    "fig4_misalignment_differences_grid",
    "fig5_methods_traditional_vs_paper_grid",
];

#[test]
fn issue4b_an_axis_sweep_at_one_sigma_gets_figures_across_its_grid_only() {
    let work = tempdir();
    let run_dir = axis_run(work.path());
    let o = fogcal_output(["plot", p(&run_dir), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let figures = run_dir.join("figures");
    let mut names: Vec<String> = std::fs::read_dir(&figures)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut want: Vec<String> = GRID_FIGURES.iter().map(|s| format!("{s}.svg")).collect();
    want.sort();
    // Exactly the grid figures: no per-axis-value figure against the single sigma.
    assert_eq!(names, want);
    for stem in GRID_FIGURES {
        let svg = std::fs::read_to_string(figures.join(format!("{stem}.svg"))).unwrap();
        assert!(
            !svg.contains("gyro noise sigma, rad/s ("),
            "{stem}: no sigma axis"
        );
        for row in ["bi 0", "bi 0.01"] {
            assert!(has_text(&svg, row), "{stem}: row label {row:?}");
        }
        assert!(svg.contains("paper"), "{stem}: the paper method");
        assert!(
            svg.contains("traditional"),
            "{stem}: the traditional method"
        );
        assert!(svg.contains("1.00e-6 rad/s"), "{stem}: the noise level");
    }
    let fig2 = std::fs::read_to_string(figures.join("fig2_scale_factors_grid.svg")).unwrap();
    for q in [
        "dk_x",
        "dk_y",
        "dk_z",
        "|relative error|, %",
        "paper method",
        "traditional method",
    ] {
        assert!(has_text(&fig2, q), "fig 2 across the grid shows {q:?}");
    }
    let fig4 =
        std::fs::read_to_string(figures.join("fig4_misalignment_differences_grid.svg")).unwrap();
    assert!(
        fig4.contains("D_yz: truth 0"),
        "fig 4 says why D_yz is absent"
    );

    let png = work.path().join("png");
    let o = fogcal_output([
        "plot",
        p(&run_dir),
        "--format",
        "png",
        "--out",
        p(&png),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for stem in GRID_FIGURES {
        let bytes = std::fs::read(png.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png is a PNG");
    }

    // The report inlines the same figures, and only those.
    let o = fogcal_output(["report", p(&run_dir), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(run_dir.join("report.html")).unwrap();
    for stem in GRID_FIGURES {
        assert!(html.contains(&format!("{stem}.svg")), "report holds {stem}");
    }
    assert!(!html.contains("fig2_scale_factors_bi_deg_per_h"));
    assert!(has_text(&html, "bi 0.01"));
}

/// The smoke sweep at one noise level, 2 seeds, over the autonomous time (3 values spanning
/// 1.52 decades) and the yaw reset (a Bool axis).
fn time_run(dir: &Path) -> (std::path::PathBuf, String) {
    let cfg = write(
        dir,
        "time.toml",
        &smoke_with_noise(
            "sigma_rad_s = [1e-6]\nseeds = 2\nmaster_seed = 5\n\n\
             [[axis]]\nname = \"t_s\"\nkeys = [\"run.autonomous_s\"]\nvalues = [24, 120, 800]\n\n\
             [[axis]]\nname = \"yaw\"\nkeys = [\"run.yaw_reset\"]\nvalues = [true, false]\n",
        )
        .replace(
            "autonomous_s = 120.0",
            "autonomous_s = 120.0\nyaw_reset = true",
        ),
    );
    let out = dir.join("run");
    // Not quiet: the start line.
    let o = fogcal_ok(["run", p(&cfg), "--out", p(&out), "--yes"]);
    (out, text(&o.stderr))
}

/// The stems of the figure files in `dir`, sorted.
fn stems(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            name.rsplit_once('.').unwrap().0.to_string()
        })
        .collect();
    names.sort();
    names
}

#[test]
fn issue_14_plot_x_draws_every_group_against_the_axis_one_line_per_method_and_solver() {
    let work = tempdir();
    let (run_dir, start) = time_run(work.path());

    // The start line gives every axis combination and its cost: 36 tasks x 50 Hz x t.
    for (i, (t, yaw)) in [(24, true), (24, false), (120, true)].iter().enumerate() {
        let line = format!(
            "point {i}: t_s = {t}, yaw = {yaw}: {:.3e} IMU steps per unit",
            36.0 * 50.0 * f64::from(*t)
        );
        assert!(start.contains(&line), "{line:?} in:\n{start}");
    }
    // sweep.json and the manifest list the grid: 6 points with their typed values and costs.
    let stamp: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run_dir.join("sweep.json")).unwrap()).unwrap();
    let m = manifest(&run_dir);
    for grid in [&stamp["grid"], &m["grid"]] {
        assert_eq!(grid["axes"], serde_json::json!(["t_s", "yaw"]));
        assert_eq!(grid["units"], 12);
        let points = grid["points"].as_array().unwrap();
        assert_eq!(points.len(), 6);
        assert_eq!(points[5]["axis_values"], serde_json::json!([800.0, false]));
        assert_eq!(points[5]["imu_steps_per_unit"], 36 * 50 * 800);
        assert_eq!(points[5]["imu_steps"], 2 * 36 * 50 * 800);
        let total: u64 = points
            .iter()
            .map(|p| p["imu_steps"].as_u64().unwrap())
            .sum();
        assert_eq!(grid["imu_steps"], total);
        // The cost the run itself counted.
        assert_eq!(m["steps_simulated"].as_u64(), Some(total));
    }

    let o = fogcal_ok(["plot", p(&run_dir), "--x", "t_s", "--quiet"]);
    let figures = run_dir.join("figures");
    // One figure per group and per value of the other axis, and nothing else.
    let mut want = Vec::new();
    for yaw in ["false", "true"] {
        for g in [
            "fig2_scale_factors",
            "fig3_biases",
            "fig4_misalignment_differences",
            "fig4b_misalignment_angles",
        ] {
            want.push(format!("{g}_vs_t_s_yaw_{yaw}"));
        }
    }
    want.sort();
    assert_eq!(stems(&figures), want);
    assert_eq!(
        text(&o.stdout).lines().count(),
        8,
        "one path printed per file"
    );
    let t = tables(&run_dir);
    let solvers: std::collections::BTreeSet<String> =
        t.summary.iter().map(|r| r.solver.to_string()).collect();
    assert_eq!(solvers.len(), 3, "{solvers:?}");
    let fig2 =
        std::fs::read_to_string(figures.join("fig2_scale_factors_vs_t_s_yaw_true.svg")).unwrap();
    for method in ["paper", "traditional"] {
        for solver in &solvers {
            let entry = format!("{method}, {solver}");
            assert!(has_text(&fig2, &entry), "legend entry {entry:?}");
        }
    }
    for s in [
        "dk_x",
        "dk_y",
        "dk_z",
        "t_s",
        "|relative error|, %",
        "yaw=true",
    ] {
        assert!(fig2.contains(s), "fig 2 against t_s shows {s:?}");
    }
    // 24 to 800 s spans 1.52 decades: a log axis, its ticks on the decades.
    assert!(fig2.contains("log y axis, log x axis"), "a log x axis");
    assert!(has_text(&fig2, "100"), "a decade tick");
    // The angles come from the vector solver only: two lines.
    let fig4b =
        std::fs::read_to_string(figures.join("fig4b_misalignment_angles_vs_t_s_yaw_true.svg"))
            .unwrap();
    assert!(has_text(&fig4b, "paper, vector") && has_text(&fig4b, "traditional, vector"));
    assert!(!fig4b.contains("closed-form"));
    let fig4 =
        std::fs::read_to_string(figures.join("fig4_misalignment_differences_vs_t_s_yaw_true.svg"))
            .unwrap();
    assert!(
        fig4.contains("D_yz: truth 0"),
        "fig 4 says why D_yz is absent"
    );

    // --solver keeps one solver's lines; PNG as well.
    let png = work.path().join("png");
    fogcal_ok([
        "plot",
        p(&run_dir),
        "--x",
        "axis_t_s",
        "--solver",
        "vector",
        "--format",
        "png",
        "--out",
        p(&png),
        "--quiet",
    ]);
    assert_eq!(stems(&png).len(), 8);
    let bytes = std::fs::read(png.join("fig3_biases_vs_t_s_yaw_false.png")).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");

    // Errors: an unknown axis (the run's axes listed), a Bool axis, exit 2, nothing written.
    let none = work.path().join("none");
    let (status, err) = fogcal_fails(["plot", p(&run_dir), "--x", "dwell", "--out", p(&none)]);
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(
        err.contains("--x dwell: the run has no axis `dwell` (its axes: t_s, yaw)"),
        "{err}"
    );
    let (status, err) = fogcal_fails(["plot", p(&run_dir), "--x", "yaw", "--out", p(&none)]);
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(
        err.contains("axis `yaw` are not numbers (false, true)"),
        "{err}"
    );
    assert!(!none.exists(), "nothing written");

    // The report draws against the first numeric axis of 3 or more values, and keeps the
    // figures across the grid.
    fogcal_ok(["report", p(&run_dir), "--quiet"]);
    let html = std::fs::read_to_string(run_dir.join("report.html")).unwrap();
    for stem in [
        "fig2_scale_factors_vs_t_s_yaw_true",
        "fig2_scale_factors_grid",
    ] {
        assert!(html.contains(&format!("{stem}.svg")), "report holds {stem}");
    }
    // Its provenance gives the grid and the range of the costs (24 s and 800 s per unit).
    assert!(
        html.contains("6 (1 noise level x 6 combinations of t_s, yaw)"),
        "the grid in the provenance"
    );
    assert!(html.contains(&format!("{} to {}", 36 * 50 * 24, 36 * 50 * 800)));
}

#[test]
fn issue_14_plot_x_of_a_run_without_axes_says_so() {
    let work = tempdir();
    let cfg = write(
        work.path(),
        "plain.toml",
        &smoke_with_noise("sigma_rad_s = [1e-7, 1e-6]\nseeds = 2\nmaster_seed = 5\n"),
    );
    let out = work.path().join("run");
    run_sweep(&cfg, &out, &[]);
    let (status, err) = fogcal_fails(["plot", p(&out), "--x", "rate_hz"]);
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("no axes beyond the noise level"), "{err}");
    // Without axes the report has no figure against an axis.
    fogcal_ok(["report", p(&out), "--quiet"]);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        !html.contains("fig2_scale_factors_vs_"),
        "no figure against an axis"
    );
}
