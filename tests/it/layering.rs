//! Issue 12: the layers of `src/` stay apart. The sources are read as text:
//!
//! - a file of a layer uses only its own layer and those below it, in the order
//!   model < config < engine < store < analysis < plot < report < app;
//! - `model/` uses none of polars, clap, indicatif, serde, serde_json, toml, rayon, and neither
//!   files nor threads (`std::fs`, `std::thread`);
//! - only `app/` (and `main.rs`) prints, exits, reads the environment or handles signals.
//!
//! Unit-test modules (`#[cfg(test)] mod ...` to the end of a file, and `tests.rs` files) are
//! left out: tests may build what they test from any layer.

use std::path::{Path, PathBuf};

const LAYERS: [&str; 8] = [
    "model", "config", "engine", "store", "analysis", "plot", "report", "app",
];

const MODEL_FORBIDDEN: [&str; 9] = [
    "polars",
    "clap",
    "indicatif",
    "serde",
    "serde_json",
    "toml",
    "rayon",
    "std::fs",
    "std::thread",
];

const APP_ONLY: [&str; 10] = [
    "println!(",
    "print!(",
    "eprintln!(",
    "eprint!(",
    "dbg!(",
    "std::io::stdout",
    "std::io::stderr",
    "std::process::exit",
    "std::env::var",
    "ctrlc::",
];

/// The violations of the rules in one file, `path` relative to `src/`, as
/// `src/<path>:<line>: <what> (<rule>)`.
fn violations(path: &str, text: &str) -> Vec<String> {
    let layer = path.split('/').next().unwrap_or("");
    let rank = LAYERS.iter().position(|l| *l == layer);
    let file_name = path.rsplit('/').next().unwrap_or("");
    if file_name == "tests.rs" {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let trimmed = raw.trim_start();
        if trimmed.starts_with("#[cfg(test)]") {
            let next = text.lines().nth(i + 1).unwrap_or("").trim_start();
            if next.starts_with("mod ") || next.starts_with("pub(crate) mod ") {
                break;
            }
        }
        // Code only: comments and doc comments may name anything.
        let code = match trimmed.find("//") {
            Some(0) => continue,
            Some(k) => &trimmed[..k],
            None => trimmed,
        };
        let at = |what: &str, rule: &str| format!("src/{path}:{}: `{what}` ({rule})", i + 1);
        if let Some(rank) = rank {
            for other in LAYERS.iter().skip(rank + 1) {
                for pattern in [format!("crate::{other}::"), format!("crate::{other};")] {
                    if code.contains(&pattern) {
                        out.push(at(
                            code.trim(),
                            &format!("{layer} is below {other}: it may not use it"),
                        ));
                    }
                }
            }
            if code.contains("crate::error::") || code.contains("crate::error;") {
                out.push(at(
                    code.trim(),
                    "the layers' errors are their own, not crate::error",
                ));
            }
        }
        if layer == "model" {
            for name in MODEL_FORBIDDEN {
                let used = code.contains(&format!("{name}::"))
                    || code.contains(&format!("use {name};"))
                    || code.contains(&format!("{name}!"));
                let own_path = code.contains(&format!("crate::{name}"));
                if used && !own_path {
                    out.push(at(code.trim(), &format!("model/ knows nothing of {name}")));
                }
            }
            if code.contains("derive(")
                && (code.contains("Serialize") || code.contains("Deserialize"))
            {
                out.push(at(code.trim(), "model/ knows nothing of serde"));
            }
        }
        if layer != "app" && path != "main.rs" && APP_ONLY.iter().any(|name| code.contains(name)) {
            out.push(at(
                code.trim(),
                "only app/ prints, exits, reads the environment or handles signals",
            ));
        }
    }
    out.dedup();
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn issue_12_layers_use_only_the_layers_below_and_only_app_prints() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    assert!(files.len() > 40, "{} source files", files.len());
    let mut all = Vec::new();
    for f in &files {
        let rel = f
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        all.extend(violations(&rel, &std::fs::read_to_string(f).unwrap()));
    }
    assert!(
        all.is_empty(),
        "{} layering violations:\n{}",
        all.len(),
        all.join("\n")
    );
}

#[test]
fn issue_12_the_layering_check_catches_each_kind_of_violation() {
    let bad_import = violations("model/imu.rs", "use crate::config::Config;\n");
    assert_eq!(bad_import.len(), 1, "{bad_import:?}");
    assert!(
        bad_import[0].starts_with("src/model/imu.rs:1:"),
        "{bad_import:?}"
    );
    assert!(
        bad_import[0].contains("crate::config::Config"),
        "{bad_import:?}"
    );
    assert_eq!(
        violations("engine/plan.rs", "use crate::store::tables;\n").len(),
        1
    );
    assert_eq!(violations("model/x.rs", "use serde::Serialize;\n").len(), 1);
    assert_eq!(
        violations("model/x.rs", "#[derive(Debug, Serialize)]\n").len(),
        1
    );
    assert_eq!(
        violations("model/x.rs", "let f = std::fs::read(p);\n").len(),
        1
    );
    assert_eq!(
        violations("store/x.rs", "    eprintln!(\"hi\");\n").len(),
        1
    );
    assert_eq!(violations("plot/x.rs", "    println!(\"hi\");\n").len(), 1);
    assert_eq!(
        violations("analysis/x.rs", "let v = std::env::var(\"X\");\n").len(),
        1
    );
    // Allowed: a layer below, its own layer, app printing, comments, test modules.
    assert!(
        violations(
            "store/x.rs",
            "use crate::engine::plan;\nuse crate::store::tables;\n"
        )
        .is_empty()
    );
    assert!(
        violations(
            "app/x.rs",
            "eprintln!(\"fogcal: ...\");\nuse crate::store::tables;\n"
        )
        .is_empty()
    );
    assert!(violations("model/x.rs", "//! see crate::config and serde\n").is_empty());
    assert!(
        violations(
            "model/x.rs",
            "fn f() {}\n#[cfg(test)]\nmod tests {\n use crate::config::Config;\n}\n"
        )
        .is_empty()
    );
    assert!(
        violations(
            "report/x.rs",
            "let s = format!(\"x\"); writeln!(out, \"x\")?;\n"
        )
        .is_empty()
    );
}
