//! The configuration's unit tests: parsing, validation messages, grids and axes.

use super::*;
use crate::model::calibration::Solver;
use crate::model::spec::{Method, Scheme};
use crate::model::turntable;
use crate::model::units::deg_per_h_to_rad_per_s;

type Edit = dyn FnOnce(&mut RawConfig);

fn paper_with(edit: impl FnOnce(&mut RawConfig)) -> Result<Config, ConfigError> {
    let mut raw: RawConfig = toml::from_str(PAPER_TOML).unwrap();
    edit(&mut raw);
    Config::validate(raw)
}

#[test]
fn embedded_sweeps_are_valid() {
    let c = Config::paper();
    assert_eq!(c.spec(0).autonomous_samples, 60_000);
    assert_eq!(c.points.len(), 9);
    assert_eq!(c.points[0].level.sigma_rad_s, 1e-8);
    assert_eq!(c.points[8].level.sigma_rad_s, 1e-6);
    assert!((c.points[4].level.sigma_rad_s - 1e-7).abs() < 1e-21);
    Config::from_toml(DEFAULT_TOML, "default").unwrap();
}

#[test]
fn every_shipped_sweep_is_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let c = Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            // ... and builds the chain of every grid point (a valid file whose experiment the
            // model refuses, such as a default method of the other scheme, fails here).
            for (k, point) in c.points.iter().enumerate() {
                crate::model::chain::Chain::new(&point.spec)
                    .unwrap_or_else(|e| panic!("{}: grid point {k}: {e}", path.display()));
            }
            n += 1;
        }
    }
    assert!(n >= 5, "{n} sweep files");
}

#[test]
fn unknown_keys_get_a_suggestion_when_close() {
    let text = PAPER_TOML.replace("latitude_deg", "latitud_deg");
    let e = Config::from_toml(&text, "x.toml").unwrap_err().to_string();
    assert!(e.contains("did you mean `latitude_deg`?"), "{e}");
    assert!(e.contains("line"), "{e}");
    let text = PAPER_TOML.replace("rate_hz", "completely_unrelated");
    let e = Config::from_toml(&text, "x.toml").unwrap_err().to_string();
    assert!(!e.contains("did you mean"), "{e}");
}

#[test]
fn unknown_keys_are_named() {
    let text = PAPER_TOML.replace("latitude_deg", "latitud_deg");
    let e = Config::from_toml(&text, "x.toml").unwrap_err().to_string();
    assert!(e.contains("latitud_deg") && e.contains("x.toml"), "{e}");
}

#[test]
fn out_of_range_values_name_key_value_and_reason() {
    let cases: Vec<(Box<Edit>, &str)> = vec![
        (
            Box::new(|r| r.site.latitude_deg = 95.0),
            "site.latitude_deg",
        ),
        (Box::new(|r| r.name = "../../x".into()), "name"),
        (Box::new(|r| r.name = "/abs".into()), "name"),
        (Box::new(|r| r.name = "".into()), "name"),
        (
            Box::new(|r| r.site.gravity_m_s2 = -1.0),
            "site.gravity_m_s2",
        ),
        (Box::new(|r| r.imu.rate_hz = 0.0), "imu.rate_hz"),
        (Box::new(|r| r.run.autonomous_s = -5.0), "run.autonomous_s"),
        (Box::new(|r| r.run.autonomous_s = 0.005), "run.autonomous_s"),
        (
            Box::new(|r| r.identification.polynomial_degree = 0),
            "identification.polynomial_degree",
        ),
        (Box::new(|r| r.noise.seeds = 0), "noise.seeds"),
        (
            Box::new(|r| {
                r.noise.sigma_rad_s = Some(RawGrid::Log {
                    from: 1e-6,
                    to: 1e-8,
                    points: 3,
                })
            }),
            "noise.sigma_rad_s.from",
        ),
        (
            Box::new(|r| {
                r.noise.sigma_rad_s = Some(RawGrid::Log {
                    from: 1e-8,
                    to: 1e-6,
                    points: 0,
                })
            }),
            "noise.sigma_rad_s.points",
        ),
        (
            Box::new(|r| {
                r.noise.sigma_rad_s = Some(RawGrid::Log {
                    from: 0.0,
                    to: 1e-6,
                    points: 3,
                })
            }),
            "noise.sigma_rad_s.from",
        ),
        (
            Box::new(|r| r.noise.sigma_rad_s = Some(RawGrid::List(vec![1e-8, -1e-7]))),
            "noise.sigma_rad_s[1]",
        ),
        (
            Box::new(|r| r.noise.sigma_rad_s = Some(RawGrid::List(vec![f64::NAN]))),
            "noise.sigma_rad_s[0]",
        ),
        (
            Box::new(|r| r.truth.scale_factor[1] = f64::INFINITY),
            "truth.scale_factor",
        ),
    ];
    for (edit, key) in cases {
        let e = paper_with(edit).unwrap_err().to_string();
        assert!(e.contains(key), "expected {key} in: {e}");
    }
}

#[test]
fn singular_latitudes_are_refused_for_the_solvers_that_cannot_work_there() {
    let e = paper_with(|r| r.site.latitude_deg = 45.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("identification.solver") && e.contains("45"),
        "{e}"
    );
    let e = paper_with(|r| r.site.latitude_deg = 0.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("least-squares"), "{e}");
    paper_with(|r| {
        r.site.latitude_deg = 45.0;
        r.identification.solver = Solver::Vector;
    })
    .unwrap();
    paper_with(|r| {
        r.site.latitude_deg = 0.0;
        r.identification.solver = Solver::LeastSquares;
    })
    .unwrap();
}

#[test]
fn arw_is_converted_exactly() {
    let c = paper_with(|r| {
        r.noise.sigma_rad_s = None;
        r.noise.arw_rad_sqrt_s = Some(RawGrid::List(vec![1e-8]));
    })
    .unwrap();
    assert!((c.points[0].level.sigma_rad_s - 1e-7).abs() < 1e-22);
    assert_eq!(c.points[0].level.arw_rad_sqrt_s, 1e-8);
}

const COLORED: &str = "white_correlation = [[1, 0.5, 0], [0.5, 1, 0], [0, 0, 1]]
bias_instability = { sigma_deg_per_h = [0.003, 0.004, 0.005], tau_s = 100 }
rrw_deg_per_h_sqrt_h = 0.002
quantization_arcsec = [0.5, 0.5, 0.1]
";

fn paper_with_noise(extra: &str) -> Result<Config, ConfigError> {
    Config::from_toml(&format!("{PAPER_TOML}{extra}"), "colored.toml")
}

#[test]
fn noise_models_are_parsed_and_converted_to_si_once() {
    let c = paper_with_noise(COLORED).unwrap();
    let m = &c.points[0].spec.noise_model;
    let l = m.white_cholesky.unwrap();
    assert!(((l * l.transpose())[(0, 1)] - 0.5).abs() < 1e-15);
    let bi = m.bias_instability.unwrap();
    assert_eq!(bi.tau_s, [100.0; 3]);
    assert!((bi.sigma_rad_s[1] - 0.004 * std::f64::consts::PI / 180.0 / 3600.0).abs() < 1e-22);
    let k = m.rate_random_walk.unwrap();
    assert!((k[2] - 0.002 * std::f64::consts::PI / 180.0 / 3600.0 / 60.0).abs() < 1e-24);
    let q = m.quantization_rad.unwrap();
    assert!((q[2] - 0.1 * std::f64::consts::PI / 180.0 / 3600.0).abs() < 1e-22);
    // The paper's files have none of it, and zero parameters are no process at all.
    assert!(Config::paper().spec(0).noise_model.is_white());
    let zero = "white_correlation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
bias_instability = { sigma_deg_per_h = 0, tau_s = 100 }
rrw_deg_per_h_sqrt_h = [0, 0, 0]
quantization_arcsec = 0
";
    assert!(
        paper_with_noise(zero)
            .unwrap()
            .spec(0)
            .noise_model
            .is_white()
    );
    // ... and the resolved configuration (hashed in the manifest) of a file without them
    // has no trace of the new keys.
    let text = toml::to_string(&Config::paper().raw).unwrap();
    for key in [
        "white_correlation",
        "bias_instability",
        "rrw_",
        "quantization",
        "arw_deg",
    ] {
        assert!(!text.contains(key), "{text}");
    }
}

#[test]
fn arw_in_deg_per_sqrt_h_is_a_third_form_of_the_white_noise() {
    let text = PAPER_TOML.replace(
        "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 9 }",
        "arw_deg_sqrt_h = [0.002]",
    );
    let c = Config::from_toml(&text, "x").unwrap();
    let arw = 0.002 * std::f64::consts::PI / 180.0 / 60.0;
    assert!((c.points[0].level.arw_rad_sqrt_s - arw).abs() < 1e-20);
    assert!((c.points[0].level.sigma_rad_s - arw * 10.0).abs() < 1e-19);
    let both = PAPER_TOML.replace("seeds = 32", "seeds = 32\narw_deg_sqrt_h = [0.002]");
    let e = Config::from_toml(&both, "x").unwrap_err().to_string();
    assert!(e.contains("only one of"), "{e}");
}

#[test]
fn bad_noise_parameters_name_their_key() {
    let cases = [
        (
            "bias_instability = { sigma_deg_per_h = 0.003, tau_s = 0 }",
            "noise.bias_instability.tau_s",
        ),
        (
            "bias_instability = { sigma_deg_per_h = [0.003, -1, 0], tau_s = 10 }",
            "noise.bias_instability.sigma_deg_per_h[1]",
        ),
        ("rrw_deg_per_h_sqrt_h = -0.1", "noise.rrw_deg_per_h_sqrt_h"),
        (
            "quantization_arcsec = [0, 0, -1]",
            "noise.quantization_arcsec[2]",
        ),
        (
            "white_correlation = [[1, 0.9, 0.9], [0.9, 1, -0.9], [0.9, -0.9, 1]]",
            "positive definite",
        ),
        (
            "white_correlation = [[1, 0.5, 0], [0.4, 1, 0], [0, 0, 1]]",
            "not symmetric",
        ),
        (
            "bias_instability = { sigma_deg_per_h = 0.003, tau = 10 }",
            "unknown field `tau`",
        ),
    ];
    for (line, expected) in cases {
        let e = paper_with_noise(&format!("{line}\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(expected), "{line}: {e}");
        if expected.contains("definite") || expected.contains("symmetric") {
            assert!(e.contains("noise.white_correlation"), "{e}");
        }
    }
    let e = paper_with_noise("rrw_deg_per_h_sqrt_h = nan\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("noise.rrw_deg_per_h_sqrt_h") && e.contains("finite"),
        "{e}"
    );
}

#[test]
fn axes_make_a_product_grid_sigma_slowest() {
    let text = PAPER_TOML.replace(
        "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 9 }",
        "sigma_rad_s = [1e-8, 1e-7]\nbias_instability = { sigma_deg_per_h = [0.0, 0.0, 0.0], tau_s = 50 }\nquantization_arcsec = 0",
    ) + "[[axis]]\nname = \"bi_y\"\nkeys = [\"noise.bias_instability.sigma_deg_per_h.1\"]\nvalues = [0, 0.01, 0.02]\n[[axis]]\nname = \"q\"\nkeys = [\"noise.quantization_arcsec\"]\nvalues = [0, 0.5]\n";
    let c = Config::from_toml(&text, "axes.toml").unwrap();
    assert_eq!(c.points.len(), 2 * 3 * 2);
    let num = |xs: [f64; 2]| xs.map(AxisValue::Number).to_vec();
    assert_eq!(c.points[0].axis_values, num([0.0, 0.0]));
    assert_eq!(c.points[1].axis_values, num([0.0, 0.5]));
    assert_eq!(c.points[2].axis_values, num([0.01, 0.0]));
    assert_eq!(c.points[6].axis_values, num([0.0, 0.0]));
    assert_eq!(c.points[5].level.sigma_rad_s, 1e-8);
    assert_eq!(c.points[6].level.sigma_rad_s, 1e-7);
    assert!(c.points[0].spec.noise_model.is_white() && c.points[6].spec.noise_model.is_white());
    let m = c.points[5].spec.noise_model;
    let bi = m.bias_instability.unwrap();
    assert_eq!(bi.sigma_rad_s[0], 0.0);
    assert!((bi.sigma_rad_s[1] - deg_per_h_to_rad_per_s(0.02)).abs() < 1e-22);
    assert!(m.quantization_rad.is_some());
    assert_eq!(
        c.axis_columns(5),
        [
            ("axis_bi_y".to_string(), AxisValue::Number(0.02)),
            ("axis_q".to_string(), AxisValue::Number(0.5))
        ]
    );
}

#[test]
fn explicit_orientations_are_accepted_and_checked() {
    let text = format!(
        "{PAPER_TOML}\n[table]\norientations = [{}]\n",
        (0..12)
            .map(|k| {
                let theta = 45.0 + 90.0 * (k % 4) as f64;
                let then = [
                    "",
                    ", { axis = \"up\", angle_deg = 90.0 }",
                    ", { axis = \"north\", angle_deg = 90.0 }",
                ][k / 4];
                format!("{{ rotations = [{{ axis = \"east\", angle_deg = {theta:.1} }}{then}] }}")
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    let c = Config::from_toml(&text, "explicit").unwrap();
    assert!(turntable::is_standard_set(&c.spec(0).orientations));
    // A repeated orientation is refused.
    let dup = text.replacen("angle_deg = 135.0", "angle_deg = 45.0", 1);
    let e = Config::from_toml(&dup, "dup").unwrap_err().to_string();
    assert!(e.contains("distinct"), "{e}");
}

#[cfg(test)]
mod bad_input_tests {
    //! Issue 6: every kind of bad input in a sweep file gets an error that names the key (or
    //! the line and column) and the reason.

    use super::*;

    /// The paper's sweep with `from` replaced by `to` (which must occur in it).
    fn edited(from: &str, to: &str) -> String {
        assert!(
            PAPER_TOML.contains(from),
            "sweeps/paper.toml has no {from:?}"
        );
        PAPER_TOML.replacen(from, to, 1)
    }

    fn error_of(text: &str) -> String {
        match Config::from_toml(text, "bad.toml") {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn issue_6_syntax_type_and_missing_key_errors_name_the_place() {
        let e = error_of(&edited("rate_hz = 100.0", "rate_hz = = 100.0"));
        assert!(
            e.contains("bad.toml") && e.contains("line") && e.contains("column"),
            "{e}"
        );
        let e = error_of(&edited("rate_hz = 100.0", "rate_hz = \"fast\""));
        assert!(e.contains("rate_hz") && e.contains("line"), "{e}");
        let e = error_of(&edited("seeds = ", "seedz = "));
        assert!(
            e.contains("seedz") && e.contains("did you mean `seeds`"),
            "{e}"
        );
        let start = PAPER_TOML.find("master_seed").unwrap();
        let end = start + PAPER_TOML[start..].find('\n').unwrap();
        let e = error_of(&format!("{}{}", &PAPER_TOML[..start], &PAPER_TOML[end..]));
        assert!(e.contains("missing field `master_seed`"), "{e}");
    }

    #[test]
    fn issue_6_out_of_range_values_in_the_file_name_key_value_and_reason() {
        let cases = [
            (("rate_hz = 100.0", "rate_hz = 1e9"), "imu.rate_hz"),
            (("rate_hz = 100.0", "rate_hz = -100.0"), "imu.rate_hz"),
            (
                ("polynomial_degree = 12", "polynomial_degree = 1000"),
                "polynomial_degree",
            ),
            (
                ("latitude_deg = 58.0", "latitude_deg = 44.99999"),
                "identification.solver",
            ),
            (
                ("latitude_deg = 58.0", "latitude_deg = -91.0"),
                "site.latitude_deg",
            ),
            (("seeds = ", "seeds = 0 #"), "noise.seeds"),
        ];
        for ((from, to), key) in cases {
            let e = error_of(&edited(from, to));
            assert!(e.contains(key), "{to}: expected {key} in: {e}");
        }
        // Too high a degree for the samples of the autonomous interval (31 at 0.05 Hz).
        let few = edited("rate_hz = 100.0", "rate_hz = 0.05").replacen(
            "polynomial_degree = 12",
            "polynomial_degree = 35",
            1,
        );
        let e = error_of(&few);
        assert!(
            e.contains("polynomial_degree") && e.contains("samples"),
            "{e}"
        );
        for arw in ["-1e-8", "nan", "inf"] {
            let text =
                PAPER_TOML.replacen("sigma_rad_s", &format!("arw_rad_sqrt_s = [{arw}]\n#"), 1);
            let e = error_of(&text);
            assert!(e.contains("noise.arw_rad_sqrt_s[0]"), "arw {arw}: {e}");
        }
    }
}

#[cfg(test)]
mod orientation_set_tests {
    //! Issue 6: an orientation list of the wrong length, or one that cannot identify the
    //! coefficients, is refused with what is missing.

    use super::*;

    fn with_orientations(solver: &str, list: &[&str]) -> String {
        let mut text = PAPER_TOML.replacen(
            "solver = \"closed-form\"",
            &format!("solver = \"{solver}\""),
            1,
        );
        text.push_str(&format!(
            "\n[table]\norientations = [{}]\n",
            list.join(", ")
        ));
        text
    }

    fn about(axis: &str, deg: f64) -> String {
        format!("{{ rotations = [{{ axis = \"{axis}\", angle_deg = {deg:.1} }}] }}")
    }

    #[test]
    fn issue_6_short_and_degenerate_orientation_sets_are_refused_naming_what_is_missing() {
        assert!(PAPER_TOML.contains("solver = \"closed-form\""));
        // Closed forms need the paper's twelve.
        let four: Vec<String> = (0..4)
            .map(|k| about("east", 45.0 + 90.0 * k as f64))
            .collect();
        let four: Vec<&str> = four.iter().map(String::as_str).collect();
        let e = Config::from_toml(&with_orientations("closed-form", &four), "short")
            .unwrap_err()
            .to_string();
        assert!(e.contains("12 standard orientations"), "{e}");
        // Twelve turns about one axis cannot separate the coefficients of the other two.
        let twelve: Vec<String> = (0..12).map(|k| about("east", 30.0 * k as f64)).collect();
        let twelve: Vec<&str> = twelve.iter().map(String::as_str).collect();
        for solver in ["least-squares", "vector"] {
            let e = Config::from_toml(&with_orientations(solver, &twelve), "degenerate")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("cannot identify") && e.contains("add orientations"),
                "{solver}: {e}"
            );
        }
    }
}

/// The paper's file at one noise level with `axes` appended.
fn paper_with_axes(axes: &str) -> Result<Config, ConfigError> {
    let text = PAPER_TOML.replace(
        "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 9 }",
        "sigma_rad_s = [1e-8, 1e-7]",
    ) + axes;
    Config::from_toml(&text, "axes.toml")
}

/// Issue 14: keys of every section, of each type, and tuples that move several keys together.
#[test]
fn issue_14_axes_over_any_key_make_one_experiment_per_point() {
    let c = paper_with_axes(
        "[[axis]]\nname = \"pair\"\nkeys = [\"imu.rate_hz\", \"identification.polynomial_degree\"]\nvalues = [[50, 10], [200, 14]]\n\
         [[axis]]\nname = \"reset\"\nkeys = [\"run.yaw_reset\"]\nvalues = [true, false]\n\
         [[axis]]\nname = \"solver\"\nkeys = [\"identification.solver\"]\nvalues = [\"closed-form\", \"vector\"]\n",
    )
    .unwrap();
    assert_eq!(c.points.len(), 2 * 2 * 2 * 2);
    let p = &c.points[5]; // sigma 1e-8; pair step 1, reset step 0, solver step 1
    assert_eq!(p.spec.rate_hz, 200.0);
    assert_eq!(p.spec.polynomial_degree, 14);
    assert_eq!(p.spec.autonomous_samples, 120_000);
    assert!(p.spec.yaw_reset);
    assert_eq!(p.spec.solver, Solver::Vector);
    assert_eq!(
        p.axis_values,
        [
            AxisValue::Number(200.0),
            AxisValue::Bool(true),
            AxisValue::Text("vector".into())
        ]
    );
    let q = &c.points[2];
    assert_eq!((q.spec.rate_hz, q.spec.polynomial_degree), (50.0, 10));
    assert!(!q.spec.yaw_reset);
    assert_eq!(q.spec.solver, Solver::ClosedForm);
    // The sigma grid is slowest and the same at every point.
    assert_eq!(c.points[8].level.sigma_rad_s, 1e-7);
    // A file without axes gives the same spec as the axis point with the file's values.
    let plain = Config::paper();
    assert_eq!(c.points[0].spec.noise_model, plain.spec(0).noise_model);
    let at = paper_with_axes(
        "[[axis]]\nname = \"lat\"\nkeys = [\"site.latitude_deg\"]\nvalues = [58.0, 30.0]\n",
    )
    .unwrap();
    assert_eq!(at.points[0].spec, *plain.spec(0));
    assert_ne!(at.points[1].spec, *plain.spec(0));
}

/// Issue 14: `[table.sets]` names orientation lists that `table.orientations` and an axis name.
#[test]
fn issue_14_named_orientation_sets_can_be_chosen_and_swept() {
    let reversed = (0..12)
        .rev()
        .map(|k| {
            let theta = 45.0 + 90.0 * (k % 4) as f64;
            let then = [
                "",
                ", { axis = \"up\", angle_deg = 90.0 }",
                ", { axis = \"north\", angle_deg = 90.0 }",
            ][k / 4];
            format!("{{ rotations = [{{ axis = \"east\", angle_deg = {theta:.1} }}{then}] }}")
        })
        .collect::<Vec<_>>()
        .join(", ");
    let sets = format!("[table.sets]\nreversed = [{reversed}]\n");
    let axis = "[[axis]]\nname = \"set\"\nkeys = [\"table.orientations\"]\nvalues = [\"standard\", \"reversed\"]\n";
    // The closed-form solver needs the standard set in its order: the vector solver.
    let vector = |axes: &str| {
        let text = PAPER_TOML.replace("solver = \"closed-form\"", "solver = \"vector\"") + axes;
        Config::from_toml(&text, "sets.toml")
    };
    let c = vector(&format!("{sets}{axis}")).unwrap();
    let (a, b) = (
        &c.points[0].spec.orientations,
        &c.points[1].spec.orientations,
    );
    assert_eq!(a.len(), 12);
    assert_eq!(b.len(), 12);
    assert!((a[0].c_b_n - b[11].c_b_n).abs().max() < 1e-12);
    assert!((a[0].c_b_n - b[0].c_b_n).abs().max() > 0.1);
    // A name of no set, with the nearest name.
    let e = vector(&format!(
        "{sets}[[axis]]\nname = \"set\"\nkeys = [\"table.orientations\"]\nvalues = [\"standard\", \"revresed\"]\n"
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("table.orientations")
            && e.contains("did you mean \"reversed\"")
            && e.contains("axis `set`"),
        "{e}"
    );
    // No set may be called "standard".
    let e = paper_with_axes("[table.sets]\nstandard = []\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("table.sets.standard"), "{e}");
}

/// Issue 14: steps must label their points apart, and a tuple has one value per key.
#[test]
fn issue_14_axis_steps_are_checked_before_the_points() {
    let e = paper_with_axes(
        "[[axis]]\nname = \"t\"\nkeys = [\"run.autonomous_s\"]\nvalues = [600, 600]\n",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("axis[0].values[1]") && e.contains("two steps"),
        "{e}"
    );
    let e = paper_with_axes("[[axis]]\nname = \"x\"\nkeys = [\"noise.seeds\"]\nvalues = [1]\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cannot be swept") && e.contains("axis `x`"),
        "{e}"
    );
}

/// Issue 17: the paper's file with a `[table]` (and more) appended, and its methods line
/// replaced by `methods` (absent: removed).
fn sequence_file(table: &str, methods: Option<&str>) -> String {
    let methods_line = "methods = [\"paper\", \"traditional\"]\n";
    let text = PAPER_TOML.replace(
        "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 9 }",
        "sigma_rad_s = [1e-8]",
    );
    let text = match methods {
        Some(m) => text.replace(methods_line, &format!("methods = {m}\n")),
        None => text.replace(methods_line, ""),
    };
    format!("{text}\n{table}")
}

const NINETEEN: &str = "[table]\nscheme = \"sequence\"\nsequence = \"nineteen-position\"\nturn_rate_deg_s = 9.0\ndwell_s = 20.0\n";

/// Issue 17: the named 19-position sequence: 19 dwells and 18 turns, radians inside, the
/// sequence's methods by default, one run per pass of the whole sequence.
#[test]
fn issue_17_the_nineteen_position_sequence_is_built_from_the_file() {
    let cfg = Config::from_toml(&sequence_file(NINETEEN, None), "seq").unwrap();
    let spec = cfg.spec(0);
    let seq = spec.sequence.as_ref().expect("a sequence");
    assert_eq!(spec.scheme(), Scheme::Sequence);
    assert_eq!(spec.methods, Method::SEQUENCE);
    assert_eq!(seq.sequence.steps.len(), 37);
    assert_eq!(seq.positions().len(), 19);
    // 19 dwells of 20 s and 18 quarter turns at a mean 9 deg/s (10 s each).
    assert!((seq.sequence.duration_s() - 560.0).abs() < 1e-9);
    assert_eq!(spec.steps_per_run(), 56_000);
    assert_eq!(spec.runs_per_pass(), 1);
    assert_eq!(
        spec.steps_per_unit(),
        4 * 56_000,
        "iterations = 3: four passes"
    );
    match seq.sequence.steps[1] {
        crate::model::table_sequence::SequenceStep::Turn {
            angle_rad,
            rate_rad_s,
            profile,
            ..
        } => {
            assert!((angle_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
            assert!((rate_rad_s - 9f64.to_radians()).abs() < 1e-15);
            assert_eq!(profile, crate::model::table_sequence::TurnProfile::Smooth);
        }
        other => panic!("a turn, not {other:?}"),
    }
    assert!((seq.filter.measurement_interval_s - 0.1).abs() < 1e-15);
}

/// Issue 17: explicit `[[table.sequence]]` steps: named and vector axes, both frames, both
/// profiles, a start orientation.
#[test]
fn issue_17_explicit_steps_are_converted_once() {
    let table = "[table]\nscheme = \"sequence\"\nstart = { rotations = [{ axis = \"north\", angle_deg = 90 }] }\n\
        [[table.sequence]]\ndwell_s = 5\n\
        [[table.sequence]]\nturn = \"-z\"\nangle_deg = 180\nrate_deg_s = 10\nprofile = \"constant\"\n\
        [[table.sequence]]\naxis = [0, 2, 0]\nframe = \"table\"\nangle_deg = -90\nrate_deg_s = 15\n\
        [[table.sequence]]\ndwell_s = 5\n\
        [kalman]\nmeasurement_interval_s = 0.05\n";
    let cfg = Config::from_toml(&sequence_file(table, None), "steps").unwrap();
    let seq = cfg.spec(0).sequence.clone().unwrap();
    use crate::model::table_sequence::{AxisFrame, SequenceStep, TurnProfile};
    assert_eq!(seq.sequence.steps.len(), 4);
    assert_eq!(
        seq.sequence.steps[1],
        SequenceStep::Turn {
            axis: nalgebra::Vector3::new(0.0, 0.0, -1.0),
            frame: AxisFrame::Body,
            angle_rad: std::f64::consts::PI,
            rate_rad_s: 10f64.to_radians(),
            profile: TurnProfile::Constant,
        }
    );
    assert!(matches!(
        seq.sequence.steps[2],
        SequenceStep::Turn {
            frame: AxisFrame::Table,
            profile: TurnProfile::Smooth,
            ..
        }
    ));
    // 5 + 18 + 6 + 5 s.
    assert!((seq.sequence.duration_s() - 34.0).abs() < 1e-12);
    let start = turntable::Orientation::from_rotations(&[(
        turntable::NavAxis::North,
        std::f64::consts::FRAC_PI_2,
    )]);
    assert_eq!(seq.sequence.start, start);
    assert!((seq.filter.measurement_interval_s - 0.05).abs() < 1e-15);
}

/// Issue 17: the filter's priors from `[kalman]`, in the file's units (deg/h, ppm, micro-g,
/// arcsec), converted once; the keys not given keep the defaults.
#[test]
fn issue_17_the_filters_priors_come_from_the_file() {
    let kalman = "[kalman]\nprior_gyro_bias_deg_h = 0.05\nprior_gyro_matrix_ppm = 1000\n\
        prior_accelerometer_bias_ug = 200\nprior_accelerometer_matrix_ppm = 500\n\
        prior_attitude_arcsec = 2\nzupt_std_m_s = 1e-5\n";
    let cfg = Config::from_toml(&sequence_file(&format!("{NINETEEN}{kalman}"), None), "p").unwrap();
    let p = cfg.spec(0).sequence.as_ref().unwrap().filter.priors;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(close(
        p.gyro_bias_rad_s,
        0.05 / 3600.0 * std::f64::consts::PI / 180.0
    ));
    assert!(close(p.gyro_n, 1e-3));
    assert!(close(p.accelerometer_bias_m_s2, 200e-6 * 9.80665));
    assert!(close(p.accelerometer_n, 5e-4));
    assert!(close(p.attitude_rad, 2.0 / 206_264.806_247_096_36));
    assert!(close(p.zupt_m_s, 1e-5));
    let defaults = crate::model::spec::FilterPriors::default();
    assert_eq!(p.velocity_m_s, defaults.velocity_m_s);
    let cfg = Config::from_toml(&sequence_file(NINETEEN, None), "d").unwrap();
    assert_eq!(
        cfg.spec(0).sequence.as_ref().unwrap().filter.priors,
        defaults
    );
}

/// Issue 17: every mistake in a sequence or its filter names its key and the reason.
#[test]
fn issue_17_bad_sequences_name_their_key() {
    let steps = |s: &str| format!("[table]\nscheme = \"sequence\"\n[[table.sequence]]\n{s}\n");
    let cases: Vec<(String, Option<&str>, &str, &str)> = vec![
        (
            "[table]\nscheme = \"sequence\"\n".into(),
            None,
            "table.sequence",
            "needs a sequence",
        ),
        (
            NINETEEN.replace("nineteen-position", "eighteen"),
            None,
            "table.sequence",
            "names no sequence",
        ),
        (
            NINETEEN.replace("turn_rate_deg_s = 9.0\n", ""),
            None,
            "table.turn_rate_deg_s",
            "needs its turn rate",
        ),
        (
            NINETEEN.replace("dwell_s = 20.0", "dwell_s = -1"),
            None,
            "table.dwell_s",
            "negative",
        ),
        (
            NINETEEN.replace("dwell_s = 20.0", "dwell_s = 20.001"),
            None,
            "table.sequence",
            "whole number of samples",
        ),
        (
            steps("dwell_s = 5\nangle_deg = 90"),
            None,
            "table.sequence[0].angle_deg",
            "split it in two",
        ),
        (
            steps("turn = \"+w\"\nangle_deg = 90\nrate_deg_s = 9"),
            None,
            "table.sequence[0].turn",
            "signed axis",
        ),
        (
            steps("axis = [0, 0, 0]\nangle_deg = 90\nrate_deg_s = 9"),
            None,
            "table.sequence[0].axis",
            "nonzero",
        ),
        (
            steps("turn = \"+x\"\naxis = [1, 0, 0]\nangle_deg = 90\nrate_deg_s = 9"),
            None,
            "table.sequence[0].axis",
            "not both",
        ),
        (
            steps("turn = \"+x\"\nangle_deg = 0\nrate_deg_s = 9"),
            None,
            "table.sequence[0].angle_deg",
            "zero",
        ),
        (
            steps("turn = \"+x\"\nangle_deg = 90\nrate_deg_s = -9"),
            None,
            "table.sequence[0].rate_deg_s",
            "positive",
        ),
        (
            steps("turn = \"+x\"\nangle_deg = 90"),
            None,
            "table.sequence[0].rate_deg_s",
            "needs its rate",
        ),
        (
            steps("frame = \"body\""),
            None,
            "table.sequence[0].dwell_s",
            "a step needs",
        ),
        (
            steps("dwell_s = 5").replace(
                "[[table.sequence]]",
                "turn_rate_deg_s = 9\n[[table.sequence]]",
            ),
            None,
            "table.turn_rate_deg_s",
            "named sequence only",
        ),
        (
            format!("{NINETEEN}[kalman]\nmeasurement_interval_s = 0.015\n"),
            None,
            "kalman.measurement_interval_s",
            "whole number",
        ),
        (
            format!("{NINETEEN}[kalman]\nprior_gyro_matrix_ppm = 0\n"),
            None,
            "kalman.prior_gyro_matrix_ppm",
            "positive",
        ),
        (
            format!("{NINETEEN}[kalman]\nprior_gyro_bias = 0.1\n"),
            None,
            "prior_gyro_bias_deg_h",
            "unknown field `prior_gyro_bias`",
        ),
        (
            NINETEEN.into(),
            Some("[\"paper\", \"kalman\"]"),
            "identification.methods",
            "does not run on the sequence scheme",
        ),
        (
            "".into(),
            Some("[\"kalman\"]"),
            "identification.methods",
            "does not run on the static scheme",
        ),
    ];
    for (table, methods, key, reason) in cases {
        let text = sequence_file(&table, methods);
        let e = match Config::from_toml(&text, "seq") {
            Ok(_) => panic!("accepted:\n{table}"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(key) && e.contains(reason), "{table}\n-> {e}");
    }
    let sensors = sequence_file(NINETEEN, None)
        .replace("alignment = \"reference\"", "alignment = \"sensors\"");
    let e = Config::from_toml(&sensors, "seq").unwrap_err().to_string();
    assert!(
        e.contains("run.alignment") && e.contains("reference"),
        "{e}"
    );
    let filter = sequence_file("", None).replace("solver = \"closed-form\"", "solver = \"filter\"");
    let e = Config::from_toml(&filter, "seq").unwrap_err().to_string();
    assert!(
        e.contains("identification.solver") && e.contains("kalman"),
        "{e}"
    );
}

/// Issue 17: an axis over `table.scheme` puts the static runs and the sequence in one sweep,
/// each grid point with the methods of its scheme; a file without the new keys serialises as
/// before (its hash, hence exact comparisons and resumes of older runs, unchanged).
#[test]
fn issue_17_an_axis_over_the_scheme_keeps_each_points_methods() {
    let table = NINETEEN.replace("scheme = \"sequence\"", "scheme = \"static\"")
        + "[[axis]]\nname = \"scheme\"\nkeys = [\"table.scheme\"]\nvalues = [\"static\", \"sequence\"]\n";
    let text = sequence_file(&table, Some("[\"paper\", \"traditional\", \"kalman\"]"));
    let cfg = Config::from_toml(&text, "schemes").unwrap();
    assert_eq!(cfg.points.len(), 2);
    assert_eq!(cfg.spec(0).scheme(), Scheme::Static);
    assert_eq!(cfg.spec(0).methods, Method::STATIC);
    assert_eq!(cfg.spec(1).scheme(), Scheme::Sequence);
    assert_eq!(cfg.spec(1).methods, Method::SEQUENCE);
    let raw: RawConfig = toml::from_str(PAPER_TOML).unwrap();
    let written = toml::to_string(&raw).unwrap();
    for key in [
        "scheme",
        "sequence",
        "kalman",
        "turn_rate",
        "dwell_s",
        "start",
    ] {
        assert!(!written.contains(key), "{key} in:\n{written}");
    }
}
