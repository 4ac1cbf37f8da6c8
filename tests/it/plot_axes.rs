//! Issue 4b: `fogcal plot` and `fogcal report` of a sweep with extra axes at one noise level
//! draw the figures across the grid (one row per grid point, both methods) and none against
//! sigma (one dot per coefficient).

use std::path::Path;

use crate::support::{fogcal_output, p, run_sweep, smoke_with_noise, tempdir, write};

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
