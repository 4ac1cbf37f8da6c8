//! Module D of fig. 1: the calibration coefficients from the drifts of the orientations.
//!
//! Input: for each orientation k the total gyro drift `d_omega(k)` in body axes (rad/s) and the
//! unit calibration signal `n_d(k)` ([`crate::model::turntable`]). Three solvers:
//!
//! * **closed-form**: the scalar products `S_d(k) = n_d(k)^T d_omega(k) / Omega_0` (eq. 9) and the
//!   closed forms (11) for the nine scalar quantities. They hold as printed for the standard
//!   orientation set of [`crate::model::turntable`] (checked against least squares by a test) and divide by
//!   `n_d1 n_d2` (biases; singular at latitude 0 and +-90 deg), by `n_d1 + n_d2` (singular at
//!   -45 deg) and by `n_d1^2 - n_d2^2` (misalignment differences; singular at +-45 deg).
//! * **least-squares**: the same nine unknowns from the K equations (10),
//!   `S_d = sum_i n_i^2 dk_i + n_x n_y D_xy + n_y n_z D_yz - n_x n_z D_xz + n . C_d / Omega_0`,
//!   solved by SVD with a rank check; works for any orientation set of rank 9, and at latitudes
//!   0 and 90 deg. At +-45 deg the rank is 6: the differences cannot be identified by any solver.
//! * **vector**: all twelve coefficients from the 3K components `d_omega(k) = N_d omega_k(k) + C_d`,
//!   one K x 4 least-squares problem per gyro (rank 4 at every latitude for the standard set).
//!   It is the only solver that sees the antisymmetric part of `N_d`, so the feedback uses it.
//!
//! Scaled unknowns: biases are solved as `C_d / Omega_0` (dimensionless) and converted back.
//!
//! The designs depend on the orientations and the site only: [`Designs`] keeps their rank
//! checks and factors for every pass and method of a chain; [`estimate`] makes them for one call.

use std::sync::OnceLock;

use nalgebra::{DMatrix, DVector, Vector3};

use crate::model::coefficients::{GyroErrors, Quantity, ScalarQuantities};
use crate::model::names::Named;
use crate::model::polyfit::LeastSquaresQr;
use crate::model::site::Site;
use crate::model::turntable::{self, Orientation};

/// Closed-form and least-squares solvers refuse latitudes where `|sin 2 phi|`, `|cos 2 phi|` or
/// `|cos phi + sin phi| / sqrt 2` (whichever their formulas divide by) is below this.
pub const SINGULAR_TOLERANCE: f64 = 1e-2;

/// A least-squares design whose smallest singular value relative to its largest is below this is
/// rank deficient.
pub const RANK_TOLERANCE: f64 = 1e-8;

/// How the coefficients are computed from the drifts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Solver {
    /// The paper's closed forms (11) over the 12 standard orientations.
    ClosedForm,
    /// All twelve coefficients as states of the Kalman filter of systematic calibration
    /// ([`crate::model::sequence_experiment`]): the solver of method `kalman` only, not a
    /// formula over drifts.
    Filter,
    /// The same nine scalar quantities by least squares over any orientation set.
    LeastSquares,
    /// All twelve coefficients by least squares on the drift vectors.
    Vector,
}

impl Solver {
    /// Every solver, in the order of the tables.
    pub const ALL: [Solver; 4] = [
        Solver::ClosedForm,
        Solver::Filter,
        Solver::LeastSquares,
        Solver::Vector,
    ];

    /// The solvers that turn drifts into coefficients ([`estimate`]): every one but the filter.
    pub const FROM_DRIFTS: [Solver; 3] = [Solver::ClosedForm, Solver::LeastSquares, Solver::Vector];

    /// The solver's name in the configuration and the tables.
    pub fn name(self) -> &'static str {
        self.spelling()
    }

    /// Whether a selection of solver `self` (a figure, a report table) shows rows of solver
    /// `row`: its own, and the filter's, the only solver of method `kalman`, so that a view
    /// selected by a drift solver compares the three methods.
    pub fn shows(self, row: Solver) -> bool {
        row == self || row == Solver::Filter
    }

    /// The gyro quantities the solver determines (the accelerometer fit is one least squares
    /// whatever the solver, [`crate::model::accelerometer::calibrate`]).
    pub fn quantities(self) -> &'static [Quantity] {
        match self {
            Self::Vector | Self::Filter => &Quantity::GYRO,
            _ => &Quantity::SCALAR,
        }
    }
}

impl Named for Solver {
    const WHAT: &'static str = "solver";
    const NAMES: &'static [(&'static str, Self)] = &[
        ("closed-form", Self::ClosedForm),
        ("filter", Self::Filter),
        ("least-squares", Self::LeastSquares),
        ("vector", Self::Vector),
    ];
}

impl std::fmt::Display for Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a solver cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// The solver's formulas divide by zero (or nearly) at this latitude.
    #[error("solver {solver} is singular at latitude {latitude_deg} deg: {reason}; {advice}")]
    SingularLatitude {
        /// The solver.
        solver: Solver,
        /// The latitude, deg.
        latitude_deg: f64,
        /// Which denominator vanishes.
        reason: &'static str,
        /// What to use instead.
        advice: &'static str,
    },
    /// The closed forms need the paper's 12 orientations.
    #[error(
        "solver closed-form needs the 12 standard orientations of the paper; use solver \"least-squares\" or \"vector\" with other orientations"
    )]
    NotStandardSet,
    /// The filter is not a formula over drifts.
    #[error(
        "solver filter is the Kalman filter of method \"kalman\" on a table sequence; it does not turn drifts into coefficients"
    )]
    NotFromDrifts,
    /// The orientation set leaves some quantities undetermined.
    #[error("solver {solver}: the orientations cannot identify {}; add orientations that excite them", missing.join(", "))]
    Unidentifiable {
        /// The solver.
        solver: Solver,
        /// The quantities it cannot determine.
        missing: Vec<String>,
    },
    /// The drifts do not match the orientations one to one.
    #[error(
        "solver {solver} needs one drift per orientation: {drifts} drifts for {orientations} orientations"
    )]
    Mismatch {
        /// The solver.
        solver: Solver,
        /// Drifts given.
        drifts: usize,
        /// Orientations of the set.
        orientations: usize,
    },
}

/// The result of one solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The solver that produced it.
    pub solver: Solver,
    /// The nine scalar quantities (every solver).
    pub scalar: ScalarQuantities,
    /// All twelve coefficients (vector solver only).
    pub full: Option<GyroErrors>,
}

impl Estimate {
    /// The value of a quantity (internal units), if the solver determines it.
    pub fn value(&self, q: Quantity) -> Option<f64> {
        match (&self.full, Quantity::SCALAR.contains(&q)) {
            (Some(full), _) => Some(full.value(q)),
            (None, true) => Some(self.scalar.value(q)),
            (None, false) => None,
        }
    }

    /// A full coefficient set for feedback: the vector estimate itself, or for a scalar solver the
    /// nine quantities with a symmetric `N_d` (the antisymmetric part is invisible to it).
    pub fn feedback(&self) -> GyroErrors {
        if let Some(full) = self.full {
            return full;
        }
        let [dxy, dyz, dxz] = self.scalar.differences_rad;
        GyroErrors {
            scale_factor: self.scalar.scale_factor,
            bias_rad_s: self.scalar.bias_rad_s,
            misalignment_rad: crate::model::coefficients::Misalignment {
                xy: dxy / 2.0,
                yx: -dxy / 2.0,
                yz: dyz / 2.0,
                zy: -dyz / 2.0,
                xz: dxz / 2.0,
                zx: -dxz / 2.0,
            },
        }
    }
}

/// `S_d(k) = n_d(k)^T d_omega(k) / Omega_0`, eq. (9).
pub fn scalar_products(site: &Site, n_d: &[Vector3<f64>], drifts: &[Vector3<f64>]) -> Vec<f64> {
    n_d.iter()
        .zip(drifts)
        .map(|(n, d)| n.dot(d) / site.omega0())
        .collect()
}

/// Check, before any data exists, that `solver` can identify its quantities with these
/// orientations at this site ([`Designs::check`] on designs made for this call).
pub fn check_solver(
    solver: Solver,
    site: &Site,
    orientations: &[Orientation],
) -> Result<(), CalibrationError> {
    Designs::new(site, orientations).check(solver)
}

/// Run `solver` on the total drifts (body axes, rad/s) of the orientations ([`Designs::estimate`]
/// on designs made for this call; a chain that estimates many times keeps its [`Designs`]).
pub fn estimate(
    solver: Solver,
    site: &Site,
    orientations: &[Orientation],
    drifts: &[Vector3<f64>],
) -> Result<Estimate, CalibrationError> {
    Designs::new(site, orientations).estimate(solver, drifts)
}

/// What the solvers need of a set of orientations at a site, independent of the drifts: the
/// calibration signals `n_d(k)`, the closed form's check, each least-squares design's rank check
/// and Householder factors. Each is computed the first time a solver needs it and kept: a chain
/// estimates every pass and method from the same designs (factorising the 12 x 9 and 12 x 4
/// designs again each time was a few per cent of a sweep of short runs), with the same numbers,
/// bit for bit, as factorising again.
#[derive(Debug, Clone)]
pub struct Designs {
    site: Site,
    orientations: Vec<Orientation>,
    n_d: Vec<Vector3<f64>>,
    closed_form: OnceLock<Result<(), CalibrationError>>,
    scalar: OnceLock<Result<LeastSquaresQr, CalibrationError>>,
    /// One per gyro: the same design, the unknowns named per gyro.
    vector: OnceLock<[Result<LeastSquaresQr, CalibrationError>; 3]>,
}

impl Designs {
    /// The designs of `orientations` at `site` (nothing factorised yet).
    pub fn new(site: &Site, orientations: &[Orientation]) -> Self {
        Self {
            site: *site,
            orientations: orientations.to_vec(),
            n_d: orientations.iter().map(|o| o.n_d(site)).collect(),
            closed_form: OnceLock::new(),
            scalar: OnceLock::new(),
            vector: OnceLock::new(),
        }
    }

    /// The calibration signals `n_d(k)` of the orientations.
    pub fn signals(&self) -> &[Vector3<f64>] {
        &self.n_d
    }

    fn scalar(&self) -> &Result<LeastSquaresQr, CalibrationError> {
        self.scalar.get_or_init(|| {
            factor(
                Solver::LeastSquares,
                &scalar_design(&self.n_d),
                &scalar_names(),
            )
        })
    }

    fn vector(&self) -> &[Result<LeastSquaresQr, CalibrationError>; 3] {
        self.vector.get_or_init(|| {
            let design = vector_design(&self.n_d);
            VECTOR_NAMES.map(|names| factor(Solver::Vector, &design, &names))
        })
    }

    /// Check, before any data exists, that `solver` can identify its quantities with these
    /// orientations at this site (the least-squares designs' rank checks are the kept ones).
    pub fn check(&self, solver: Solver) -> Result<(), CalibrationError> {
        let (site, orientations) = (&self.site, &self.orientations[..]);
        let phi = site.latitude_rad;
        let lat = phi.to_degrees();
        let near_45 = (2.0 * phi).cos().abs() < SINGULAR_TOLERANCE;
        match solver {
            Solver::Filter => Err(CalibrationError::NotFromDrifts),
            Solver::ClosedForm => {
                if !turntable::is_standard_set(orientations) {
                    return Err(CalibrationError::NotStandardSet);
                }
                let advice = "use solver \"least-squares\" or \"vector\"";
                if (2.0 * phi).sin().abs() < SINGULAR_TOLERANCE {
                    return Err(CalibrationError::SingularLatitude {
                        solver,
                        latitude_deg: lat,
                        reason: "the bias formulas divide by cos(phi) sin(phi)",
                        advice,
                    });
                }
                if (phi.cos() + phi.sin()).abs() / 2f64.sqrt() < SINGULAR_TOLERANCE {
                    return Err(CalibrationError::SingularLatitude {
                        solver,
                        latitude_deg: lat,
                        reason: "the bias formulas divide by cos(phi) + sin(phi)",
                        advice,
                    });
                }
                if near_45 {
                    return Err(CalibrationError::SingularLatitude {
                        solver,
                        latitude_deg: lat,
                        reason: "the misalignment differences divide by cos^2(phi) - sin^2(phi)",
                        advice: "the differences D_xy, D_yz, D_xz are unidentifiable from scalar products there; use solver \"vector\"",
                    });
                }
                Ok(())
            }
            Solver::LeastSquares => {
                if near_45 && turntable::is_standard_set(orientations) {
                    return Err(CalibrationError::SingularLatitude {
                        solver,
                        latitude_deg: lat,
                        reason: "the 12 scalar equations have rank 6 at |phi| = 45 deg",
                        advice: "the differences D_xy, D_yz, D_xz are unidentifiable from scalar products there; use solver \"vector\"",
                    });
                }
                self.scalar().as_ref().map(|_| ()).map_err(Clone::clone)
            }
            Solver::Vector => {
                let mut missing = Vec::new();
                for design in self.vector() {
                    if let Err(CalibrationError::Unidentifiable { missing: m, .. }) = design {
                        missing.extend(m.iter().cloned());
                    }
                }
                if missing.is_empty() {
                    Ok(())
                } else {
                    Err(CalibrationError::Unidentifiable { solver, missing })
                }
            }
        }
    }

    /// Run `solver` on the total drifts (body axes, rad/s) of the orientations.
    pub fn estimate(
        &self,
        solver: Solver,
        drifts: &[Vector3<f64>],
    ) -> Result<Estimate, CalibrationError> {
        if drifts.len() != self.n_d.len() {
            return Err(CalibrationError::Mismatch {
                solver,
                drifts: drifts.len(),
                orientations: self.n_d.len(),
            });
        }
        let (site, n_d) = (&self.site, &self.n_d);
        match solver {
            Solver::Filter => Err(CalibrationError::NotFromDrifts),
            Solver::ClosedForm => {
                self.closed_form
                    .get_or_init(|| self.check(solver))
                    .clone()?;
                let s = scalar_products(site, n_d, drifts);
                Ok(Estimate {
                    solver,
                    scalar: closed_form(site, &s),
                    full: None,
                })
            }
            Solver::LeastSquares => {
                let s = scalar_products(site, n_d, drifts);
                let x = self
                    .scalar()
                    .as_ref()
                    .map_err(Clone::clone)?
                    .solve(&DVector::from_vec(s))
                    .expect("full column rank was checked");
                let w = site.omega0();
                Ok(Estimate {
                    solver,
                    scalar: ScalarQuantities {
                        scale_factor: [x[0], x[1], x[2]],
                        bias_rad_s: [x[3] * w, x[4] * w, x[5] * w],
                        differences_rad: [x[6], x[7], x[8]],
                    },
                    full: None,
                })
            }
            Solver::Vector => {
                let w = site.omega0();
                let mut n = nalgebra::Matrix3::zeros();
                let mut bias = Vector3::zeros();
                for (gyro, design) in self.vector().iter().enumerate() {
                    let y =
                        DVector::from_iterator(drifts.len(), drifts.iter().map(|d| d[gyro] / w));
                    let x = design
                        .as_ref()
                        .map_err(Clone::clone)?
                        .solve(&y)
                        .expect("full column rank was checked");
                    for j in 0..3 {
                        n[(gyro, j)] = x[j];
                    }
                    bias[gyro] = x[3] * w;
                }
                let full = GyroErrors::from_matrix(&n, &bias);
                Ok(Estimate {
                    solver,
                    scalar: full.scalar_quantities(),
                    full: Some(full),
                })
            }
        }
    }
}

/// The closed forms (11) on the 12 scalar products of the standard set.
pub fn closed_form(site: &Site, s: &[f64]) -> ScalarQuantities {
    let (n2, n1) = site.latitude_rad.sin_cos();
    let sum = |ks: &[usize]| ks.iter().map(|&k| s[k - 1]).sum::<f64>();
    let g1 = sum(&[1, 2, 3, 4]);
    let g2 = sum(&[5, 6, 7, 8]);
    let g3 = sum(&[9, 10, 11, 12]);
    let dk = [
        (g1 - g2 + g3) / 4.0,
        (g1 + g2 - g3) / 4.0,
        (-g1 + g2 + g3) / 4.0,
    ];
    let kb = -1.0 / (2.0 * 2f64.sqrt() * (n1 + n2));
    let bx =
        kb * (n1 / n2 * (sum(&[3, 4, 5, 6]) - sum(&[1, 2, 7, 8])) + sum(&[11, 12]) - sum(&[9, 10]));
    let by =
        kb * (n2 / n1 * (sum(&[1, 2, 11, 12]) - sum(&[3, 4, 9, 10])) + sum(&[5, 6]) - sum(&[7, 8]));
    let bz = kb * (sum(&[1, 2, 7, 8, 11, 12]) - sum(&[3, 4, 5, 6, 9, 10]));
    let kd = 1.0 / (2.0 * (n1 * n1 - n2 * n2));
    let c = 2.0 * n1 * n2;
    let dxy = kd * (sum(&[2, 4]) - sum(&[1, 3]) + c * (g3 - g2));
    let dyz = kd * (sum(&[6, 8]) - sum(&[5, 7]) - c * (g1 - g3));
    let dxz = kd * (sum(&[10, 12]) - sum(&[9, 11]) + c * (g1 - g2));
    let w = site.omega0();
    ScalarQuantities {
        scale_factor: dk,
        bias_rad_s: [bx * w, by * w, bz * w],
        differences_rad: [dxy, dyz, dxz],
    }
}

fn scalar_names() -> [&'static str; 9] {
    Quantity::SCALAR.map(Quantity::name)
}

const VECTOR_NAMES: [[&str; 4]; 3] = [
    ["dk_x", "v_xy", "v_xz", "w_nx"],
    ["v_yx", "dk_y", "v_yz", "w_ny"],
    ["v_zx", "v_zy", "dk_z", "w_nz"],
];

/// Rows `[n_x^2, n_y^2, n_z^2, n_x, n_y, n_z, n_x n_y, n_y n_z, -n_x n_z]` of eq. (10).
fn scalar_design(n_d: &[Vector3<f64>]) -> DMatrix<f64> {
    DMatrix::from_fn(n_d.len(), 9, |k, j| {
        let n = &n_d[k];
        match j {
            0..=2 => n[j] * n[j],
            3..=5 => n[j - 3],
            6 => n.x * n.y,
            7 => n.y * n.z,
            _ => -n.x * n.z,
        }
    })
}

/// Rows `[n_x, n_y, n_z, 1]` of one gyro's equations `d_omega_i / Omega_0 = N_i. n_d + C_i / Omega_0`.
fn vector_design(n_d: &[Vector3<f64>]) -> DMatrix<f64> {
    DMatrix::from_fn(n_d.len(), 4, |k, j| if j < 3 { n_d[k][j] } else { 1.0 })
}

/// The rank check of a least-squares design, refusing rank-deficient designs and naming the
/// unknowns in the null space, then its factors.
fn factor(
    solver: Solver,
    design: &DMatrix<f64>,
    names: &[&str],
) -> Result<LeastSquaresQr, CalibrationError> {
    let svd = design.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let v_t = svd.v_t.as_ref().expect("SVD computed with V");
    let mut missing: Vec<String> = Vec::new();
    for (i, &s) in svd.singular_values.iter().enumerate() {
        if s.is_nan() || s <= RANK_TOLERANCE * smax {
            for (j, &name) in names.iter().enumerate() {
                if v_t[(i, j)].abs() > 0.1 && !missing.iter().any(|m| m == name) {
                    missing.push(name.to_string());
                }
            }
        }
    }
    if design.nrows() < names.len() || !missing.is_empty() {
        if missing.is_empty() {
            missing = names.iter().map(|s| s.to_string()).collect();
        }
        return Err(CalibrationError::Unidentifiable { solver, missing });
    }
    // The SVD above only judges the rank; the solution comes from Householder QR, which is
    // backward stable (nalgebra's SVD solve lost 1e-8 relative near 45 deg latitude).
    Ok(LeastSquaresQr::new(design))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::coefficients::Misalignment;
    use crate::model::turntable::standard_orientations;
    use crate::model::units::{deg_per_h_to_rad_per_s, deg_to_rad};

    fn site(lat: f64) -> Site {
        crate::model::site::test_site(lat)
    }

    fn truth() -> GyroErrors {
        GyroErrors {
            scale_factor: [0.02297554, 0.0229639, 0.02293191],
            bias_rad_s: [0.0124, -0.0041, 0.0351].map(deg_per_h_to_rad_per_s),
            misalignment_rad: Misalignment {
                xy: deg_to_rad(-0.00025),
                yx: deg_to_rad(0.0145),
                zx: deg_to_rad(0.0145),
                xz: deg_to_rad(-0.0426),
                yz: deg_to_rad(-0.0142),
                zy: deg_to_rad(-0.0142),
            },
        }
    }

    fn other_truth() -> GyroErrors {
        GyroErrors {
            scale_factor: [-1e-3, 4e-4, 2e-3],
            bias_rad_s: [3e-8, 1e-7, -7e-8],
            misalignment_rad: Misalignment {
                xy: 1e-4,
                yx: -3e-4,
                zx: 2e-5,
                xz: 5e-4,
                yz: -1e-4,
                zy: 6e-5,
            },
        }
    }

    #[test]
    fn kept_designs_give_the_bits_of_a_fresh_factorisation_for_every_drift_set() {
        let site = site(58.0);
        let set = standard_orientations();
        let designs = Designs::new(&site, &set);
        let n_d: Vec<_> = set.iter().map(|o| o.n_d(&site)).collect();
        let bits = |e: &Estimate| {
            let mut b: Vec<u64> = Quantity::GYRO
                .iter()
                .filter_map(|&q| e.value(q))
                .map(f64::to_bits)
                .collect();
            b.extend(
                e.full
                    .map(|f| f.bias_rad_s.map(f64::to_bits))
                    .into_iter()
                    .flatten(),
            );
            b
        };
        for k in 0..5 {
            // Different drifts through the same kept factors.
            let drifts: Vec<_> = exact_drifts(&site, &truth())
                .into_iter()
                .enumerate()
                .map(|(i, d)| d * (1.0 + 0.1 * k as f64) + Vector3::repeat(1e-9 * (i * k) as f64))
                .collect();
            for solver in Solver::FROM_DRIFTS {
                let kept = designs.estimate(solver, &drifts).unwrap();
                let fresh = Designs::new(&site, &set).estimate(solver, &drifts).unwrap();
                assert_eq!(bits(&kept), bits(&fresh), "{solver}, drifts {k}");
            }
            // The least-squares solution is the direct Householder solve of the design.
            let s = DVector::from_vec(scalar_products(&site, &n_d, &drifts));
            let direct = crate::model::polyfit::least_squares_qr(&scalar_design(&n_d), &s).unwrap();
            let x = designs
                .estimate(Solver::LeastSquares, &drifts)
                .unwrap()
                .scalar;
            assert_eq!(x.scale_factor[0].to_bits(), direct[0].to_bits());
            assert_eq!(x.differences_rad[2].to_bits(), direct[8].to_bits());
        }
        // A mismatch is still an error, the designs untouched.
        assert!(matches!(
            designs.estimate(Solver::Vector, &[Vector3::zeros(); 3]),
            Err(CalibrationError::Mismatch { drifts: 3, .. })
        ));
    }

    fn exact_drifts(site: &Site, e: &GyroErrors) -> Vec<Vector3<f64>> {
        standard_orientations()
            .iter()
            .map(|o| e.systematic_error(&o.earth_rate_body(site)))
            .collect()
    }

    /// Relative agreement, with the largest quantity of the same group (dk, biases, differences)
    /// as the scale where the truth is 0 (the paper's D_yz).
    fn assert_close(
        a: &ScalarQuantities,
        b: &ScalarQuantities,
        truth: &ScalarQuantities,
        tol: f64,
    ) {
        for (i, q) in Quantity::SCALAR.into_iter().enumerate() {
            let group = &Quantity::SCALAR[i / 3 * 3..i / 3 * 3 + 3];
            let floor = group
                .iter()
                .map(|&g| truth.value(g).abs())
                .fold(0.0, f64::max);
            let (x, y, t) = (a.value(q), b.value(q), truth.value(q));
            let scale = if t == 0.0 { floor } else { t.abs() };
            assert!((x - y).abs() <= tol * scale, "{}: {x:e} vs {y:e}", q.name());
        }
    }

    #[test]
    fn closed_forms_equal_least_squares_on_noiseless_drifts() {
        for lat in [58.0, 20.0, 43.0, 44.0, 70.0, -30.0] {
            for e in [truth(), other_truth()] {
                let st = site(lat);
                let set = standard_orientations();
                let d = exact_drifts(&st, &e);
                let cf = estimate(Solver::ClosedForm, &st, &set, &d).unwrap();
                let ls = estimate(Solver::LeastSquares, &st, &set, &d).unwrap();
                assert_close(&cf.scalar, &ls.scalar, &e.scalar_quantities(), 1e-10);
                // and both equal the truth's nine quantities
                assert_close(
                    &cf.scalar,
                    &e.scalar_quantities(),
                    &e.scalar_quantities(),
                    1e-10,
                );
            }
        }
    }

    #[test]
    fn vector_method_recovers_all_twelve_at_any_latitude() {
        for lat in [58.0, 45.0, 0.0, 90.0, -45.0, 12.0] {
            let st = site(lat);
            let set = standard_orientations();
            let e = other_truth();
            let est = estimate(Solver::Vector, &st, &set, &exact_drifts(&st, &e)).unwrap();
            let full = est.full.unwrap();
            for q in Quantity::GYRO {
                let (x, y) = (full.value(q), e.value(q));
                assert!(
                    (x - y).abs() <= 1e-11 * y.abs(),
                    "lat {lat} {}: {x:e} vs {y:e}",
                    q.name()
                );
            }
        }
    }

    #[test]
    fn singular_latitudes_are_clear_errors_and_least_squares_survives_the_poles() {
        let set = standard_orientations();
        for lat in [0.0, 90.0, -90.0, 45.0, -45.0] {
            let err = check_solver(Solver::ClosedForm, &site(lat), &set).unwrap_err();
            assert!(
                matches!(err, CalibrationError::SingularLatitude { .. }),
                "{lat}: {err}"
            );
            assert!(err.to_string().contains("latitude"));
        }
        for lat in [45.0, -45.0, 45.2] {
            let err = check_solver(Solver::LeastSquares, &site(lat), &set).unwrap_err();
            assert!(err.to_string().contains("D_xy"), "{err}");
        }
        for lat in [0.0, 90.0] {
            let st = site(lat);
            check_solver(Solver::LeastSquares, &st, &set).unwrap();
            let e = other_truth();
            let ls = estimate(Solver::LeastSquares, &st, &set, &exact_drifts(&st, &e)).unwrap();
            assert_close(
                &ls.scalar,
                &e.scalar_quantities(),
                &e.scalar_quantities(),
                1e-9,
            );
        }
        check_solver(Solver::Vector, &site(45.0), &set).unwrap();
    }

    #[test]
    fn a_degenerate_set_names_what_it_cannot_identify() {
        // Only the first group: the z gyro is never excited.
        let st = site(58.0);
        let set: Vec<_> = standard_orientations().into_iter().take(4).collect();
        let err = check_solver(Solver::Vector, &st, &set).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("v_zx") || msg.contains("dk_z"), "{msg}");
        assert!(matches!(
            check_solver(Solver::ClosedForm, &st, &set),
            Err(CalibrationError::NotStandardSet)
        ));
        let err = check_solver(Solver::LeastSquares, &st, &set).unwrap_err();
        assert!(
            matches!(err, CalibrationError::Unidentifiable { .. }),
            "{err}"
        );
    }

    #[test]
    fn scalar_feedback_is_symmetric_with_the_same_nine_quantities() {
        let st = site(58.0);
        let set = standard_orientations();
        let e = truth();
        let ls = estimate(Solver::LeastSquares, &st, &set, &exact_drifts(&st, &e)).unwrap();
        let fb = ls.feedback();
        let n = fb.n_matrix();
        assert!((n - n.transpose()).abs().max() < 1e-18);
        assert_close(
            &fb.scalar_quantities(),
            &e.scalar_quantities(),
            &e.scalar_quantities(),
            1e-9,
        );
    }
}
