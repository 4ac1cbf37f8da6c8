//! Issue 13, rough edges found by a new user: items 4 (round grid values), 5 (the colours of the
//! figures), 9 (the width and units of `fogcal summary`), 10 (the `unit` column and the order of
//! the quantities), 11 (the time estimate) and 12 (`--help` and the docs' synopses agree), end to
//! end on the binary.

use std::collections::BTreeSet;
use std::ffi::OsStr;
use std::path::Path;

use fogcal::model::coefficients::Quantity;
use fogcal::model::names::Named;
use fogcal::store::tables::read_estimates;

use crate::support::{
    ROOT, SMOKE, SMOKE_SIGMAS, fogcal_fails, fogcal_ok, run_sweep, smoke_with, tempdir, text,
};

/// The smoke sweep with one seed, run into `dir/out`.
fn one_seed_run(dir: &Path) -> std::path::PathBuf {
    let sweep = smoke_with(dir, "one-seed.toml", &[("seeds = 4", "seeds = 1")]);
    let out = dir.join("out");
    run_sweep(&sweep, &out, &[]);
    out
}

// ---------------------------------------------------------------------------------------------
// Item 4: a log grid stores the round decimals the user writes

#[test]
fn issue_13_log_grid_points_are_stored_as_the_round_decimals_written() {
    let dir = tempdir();
    // The smoke sweep's grid, {from = 1e-8, to = 1e-6, points = 3}: its middle point is
    // exp(ln 1e-7) = 9.999999999999994e-8 unless it is rounded.
    assert!(
        std::fs::read_to_string(SMOKE)
            .unwrap()
            .contains(SMOKE_SIGMAS)
    );
    let out = one_seed_run(dir.path());
    let est = read_estimates(&out.join("estimates.parquet")).unwrap();
    // Rows are sorted by grid point: one run of rows per level.
    let mut sigmas: Vec<f64> = est.iter().map(|r| r.sigma_rad_s).collect();
    sigmas.dedup();
    assert_eq!(sigmas, [1e-8, 1e-7, 1e-6]);
    // The summary, as a user filters it, finds the level by the number written.
    let summary = fogcal::store::tables::read_summary(&out.join("summary.parquet")).unwrap();
    assert!(summary.iter().any(|r| r.sigma_rad_s == 1e-7));
}

// ---------------------------------------------------------------------------------------------
// Item 12: every flag of `fogcal COMMAND --help` is in the synopsis of docs/commands.md

/// The long flags `fogcal COMMAND --help` lists (its option lines), without `--help`.
fn help_flags(command: &str) -> BTreeSet<String> {
    let help = text(&fogcal_ok([command, "--help"]).stdout);
    help.lines()
        .filter_map(|line| {
            let line = line.trim_start();
            let line = line
                .strip_prefix('-')
                .filter(|rest| rest.len() > 3 && rest.as_bytes()[1] == b',')
                .map_or(line, |rest| rest[2..].trim_start());
            let flag = line.strip_prefix("--")?;
            let name: String = flag
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect();
            (!name.is_empty() && name != "help").then(|| format!("--{name}"))
        })
        .collect()
}

/// The long flags of the synopsis of `fogcal COMMAND` in docs/commands.md: the first line (or
/// `text` block) under its heading that starts with `fogcal COMMAND`.
fn synopsis_flags(docs: &str, command: &str) -> (String, BTreeSet<String>) {
    let heading = format!("## `fogcal {command}`");
    let section = docs
        .split(&heading)
        .nth(1)
        .unwrap_or_else(|| panic!("docs/commands.md has no heading {heading}"));
    let section = section.split("\n## ").next().unwrap();
    let synopsis = if let Some(block) = section.split("```text\n").nth(1) {
        block.split("```").next().unwrap().to_string()
    } else {
        section
            .lines()
            .find(|l| l.starts_with(&format!("`fogcal {command}")))
            .unwrap_or_else(|| panic!("no synopsis line under {heading}"))
            .to_string()
    };
    assert!(
        synopsis
            .trim_start_matches('`')
            .starts_with(&format!("fogcal {command}")),
        "{heading}: the synopsis does not start with the command: {synopsis:?}"
    );
    let flags = synopsis
        .split("--")
        .skip(1)
        .map(|rest| {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect();
            format!("--{name}")
        })
        .collect();
    (synopsis, flags)
}

#[test]
fn issue_13_every_flag_of_every_command_is_in_its_docs_synopsis_and_back() {
    let docs = std::fs::read_to_string(Path::new(ROOT).join("docs/commands.md")).unwrap();
    let commands = [
        "run", "summary", "verify", "compare", "plot", "report", "allan", "merge", "slurm",
        "predict",
    ];
    // Every command of `fogcal --help` is checked.
    let top = text(&fogcal_ok(["--help"]).stdout);
    let listed: BTreeSet<&str> = top
        .split("Commands:")
        .nth(1)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .take_while(|w| !w.ends_with(':'))
        .filter(|w| *w != "help")
        .collect();
    assert_eq!(listed, commands.into_iter().collect(), "{top}");
    let mut drift = Vec::new();
    for command in commands {
        let help = help_flags(command);
        let (synopsis, documented) = synopsis_flags(&docs, command);
        for f in help.difference(&documented) {
            drift.push(format!(
                "fogcal {command} {f}: in --help, not in the synopsis {synopsis:?}"
            ));
        }
        for f in documented.difference(&help) {
            drift.push(format!(
                "fogcal {command} {f}: in the synopsis, not in --help"
            ));
        }
    }
    assert!(
        drift.is_empty(),
        "docs/commands.md drifted:\n{}",
        drift.join("\n")
    );
}

#[test]
fn issue_13_a_negative_pass_or_thread_count_is_explained_not_sent_to_dash_dash() {
    let dir = tempdir();
    let missing = dir.path().join("none");
    for args in [
        vec![
            OsStr::new("summary"),
            missing.as_os_str(),
            OsStr::new("--pass"),
            OsStr::new("-1"),
        ],
        vec![
            OsStr::new("plot"),
            missing.as_os_str(),
            OsStr::new("--pass"),
            OsStr::new("-1"),
        ],
        vec![OsStr::new("run"), OsStr::new("--threads"), OsStr::new("-1")],
    ] {
        let (status, stderr) = fogcal_fails(&args);
        assert_eq!(status.code(), Some(2), "{stderr}");
        assert!(!stderr.contains("'-- -1'"), "{args:?}: {stderr}");
        assert!(
            stderr.contains("-1") && stderr.contains("whole number"),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn issue_13_counts_of_one_are_singular() {
    let dir = tempdir();
    let sweep = smoke_with(
        dir.path(),
        "one.toml",
        &[
            ("seeds = 4", "seeds = 1"),
            (SMOKE_SIGMAS, "sigma_rad_s = [1e-7]"),
        ],
    );
    let out = dir.path().join("out");
    let run = fogcal_ok([
        OsStr::new("run"),
        sweep.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--threads"),
        OsStr::new("1"),
    ]);
    let all = format!("{}{}", text(&run.stderr), text(&run.stdout));
    for plural in ["1 threads", "1 seeds", "1 units", "1 noise levels"] {
        assert!(!all.contains(plural), "{plural:?} in:\n{all}");
    }
    assert!(all.contains("1 thread") && all.contains("1 seed"), "{all}");
}

// ---------------------------------------------------------------------------------------------
// Item 9: `fogcal summary` fits 100 columns, with the unit in every head

#[test]
fn issue_13_summary_fits_100_columns_with_the_unit_in_every_head() {
    let dir = tempdir();
    let out = one_seed_run(dir.path());
    let stdout = text(&fogcal_ok([OsStr::new("summary"), out.as_os_str()]).stdout);
    let widest = stdout.lines().map(str::len).max().unwrap();
    assert!(widest <= 100, "{widest} columns:\n{stdout}");
    // Every quantity of the 6 blocks (2 methods x 3 solvers; the vector solver's 15) has a
    // head naming the unit of its cells.
    let mut heads = Vec::new();
    for line in stdout.lines().filter(|l| l.starts_with("sigma rad/s")) {
        for head in line.as_bytes()[11..].chunks(20) {
            heads.push(std::str::from_utf8(head).unwrap().trim().to_string());
        }
    }
    assert_eq!(heads.len(), 2 * (9 + 9 + 15), "{stdout}");
    for head in &heads {
        let (name, unit) = head.split_once(", ").unwrap_or_else(|| panic!("{head:?}"));
        // D_yz's truth is 0 in the paper's values: its cells are absolute errors, in deg.
        let want = if name == "D_yz abs" { "deg" } else { "%" };
        assert_eq!(unit, want, "{head:?} in\n{stdout}");
    }
}

// ---------------------------------------------------------------------------------------------
// Item 10: a `unit` column, fractions named, quantities in the model's order

/// `(quantity, unit)` of every row of the table `path`, read as a user reads it (polars).
fn quantity_units(path: &Path) -> Vec<(String, String)> {
    use polars::prelude::*;
    let df = ParquetReader::new(std::fs::File::open(path).unwrap())
        .finish()
        .unwrap();
    let column = |name: &str| -> Vec<String> {
        let c = df
            .column(name)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .str()
            .unwrap();
        (0..c.len())
            .map(|i| c.get(i).unwrap().to_string())
            .collect()
    };
    column("quantity").into_iter().zip(column("unit")).collect()
}

#[test]
fn issue_13_tables_name_the_unit_of_every_row_and_keep_the_models_order() {
    let dir = tempdir();
    let out = one_seed_run(dir.path());
    for table in ["estimates", "summary"] {
        let rows = quantity_units(&out.join(format!("{table}.parquet")));
        assert!(!rows.is_empty());
        for (q, unit) in &rows {
            let want = match &q[..2] {
                "dk" => "1",
                "w_" => "deg/h",
                _ => "deg",
            };
            assert_eq!(unit, want, "{table}: {q}");
        }
        // Within a (grid point, seed, pass, method, solver) the quantities run in the model's
        // order: dk_x first, D_xy after the biases, never sorted as strings.
        let names: Vec<&str> = rows.iter().map(|(q, _)| q.as_str()).collect();
        let scalar: Vec<&str> = Quantity::SCALAR.iter().map(|q| q.spelling()).collect();
        let all: Vec<&str> = Quantity::GYRO.iter().map(|q| q.spelling()).collect();
        let mut rest = &names[..];
        while !rest.is_empty() {
            let n = if rest.len() >= 15 && rest[..15] == all[..] {
                15
            } else {
                9
            };
            assert_eq!(
                &rest[..n],
                if n == 15 { &all[..] } else { &scalar[..] },
                "{table}"
            );
            rest = &rest[n..];
        }
    }
    let docs = std::fs::read_to_string(Path::new(ROOT).join("docs/tables.md")).unwrap();
    assert!(
        docs.contains("| `unit` | String |"),
        "docs/tables.md has no `unit` column"
    );
}

// ---------------------------------------------------------------------------------------------
// Item 11: the start line's figure is an estimate; the guard measures before it refuses

#[test]
fn issue_13_the_start_line_says_its_figure_is_a_first_estimate() {
    let dir = tempdir();
    let out = dir.path().join("out");
    let run = fogcal_ok([
        OsStr::new("run"),
        OsStr::new(SMOKE),
        OsStr::new("--out"),
        out.as_os_str(),
    ]);
    let stderr = text(&run.stderr);
    let start = stderr.lines().next().unwrap();
    assert!(
        start.contains("first estimate")
            && start.contains("assumed")
            && start.contains("corrected"),
        "{start}"
    );
}

#[test]
fn issue_13_the_max_minutes_guard_refuses_on_a_measured_throughput() {
    let dir = tempdir();
    let out = dir.path().join("out");
    let (status, stderr) = fogcal_fails([
        OsStr::new("run"),
        OsStr::new(SMOKE),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--max-minutes"),
        OsStr::new("0.0001"),
    ]);
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("measured") && stderr.contains("calibration") && stderr.contains("--yes"),
        "{stderr}"
    );
    // The calibration wrote nothing.
    assert!(!out.exists(), "a refused run created its folder");
}

// ---------------------------------------------------------------------------------------------
// Item 5: 15 quantities, 15 colours; light bands

/// The values of attribute `attr` of the elements `<tag ...>` of an SVG file.
fn svg_attrs(svg: &str, tag: &str, attr: &str) -> Vec<String> {
    svg.split(&format!("<{tag} "))
        .skip(1)
        .filter_map(|element| {
            // With a space before the first attribute too.
            let element = format!(" {}", element.split('>').next().unwrap());
            let value = element.split(&format!(" {attr}=\"")).nth(1)?;
            Some(value.split('"').next().unwrap().to_string())
        })
        .collect()
}

#[test]
fn issue_13_figures_give_the_15_quantities_15_colours_and_light_bands() {
    let dir = tempdir();
    let out = one_seed_run(dir.path());
    let figures = dir.path().join("figures");
    fogcal_ok([
        OsStr::new("plot"),
        out.as_os_str(),
        OsStr::new("--solver"),
        OsStr::new("vector"),
        OsStr::new("--out"),
        figures.as_os_str(),
        OsStr::new("--quiet"),
    ]);
    // Figure 5 of the vector solver: a line per quantity, each of its own colour.
    let fig5 =
        std::fs::read_to_string(figures.join("fig5_methods_traditional_vs_paper.svg")).unwrap();
    let lines: BTreeSet<String> = fig5
        .split("<polyline ")
        .skip(1)
        .map(|e| e.split('>').next().unwrap())
        .filter(|e| e.contains("stroke-width=\"3\""))
        .filter_map(|e| e.split("stroke=\"").nth(1).map(|v| v[..7].to_string()))
        .filter(|c| c != "#000000")
        .collect();
    assert_eq!(lines.len(), 15, "colours of fig5's lines: {lines:?}");
    // Figure 2: the 5-95 % bands are light (overlaps stay light) and outlined.
    let fig2 = std::fs::read_to_string(figures.join("fig2_scale_factors.svg")).unwrap();
    let fills: Vec<f64> = svg_attrs(&fig2, "polygon", "opacity")
        .iter()
        .map(|o| o.parse().unwrap())
        .filter(|&o: &f64| o < 1.0)
        .collect();
    assert_eq!(fills.len(), 6, "3 bands x 2 panels: {fills:?}");
    assert!(fills.iter().all(|&o| o <= 0.1), "band opacities {fills:?}");
    let thin = fig2
        .split("<polyline ")
        .filter(|e| e.contains("stroke-width=\"1\"") && e.contains("opacity=\"0.7\""))
        .count();
    assert!(thin >= 6, "no band outlines in fig2");
}
