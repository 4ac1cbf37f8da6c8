//! The gyro error model of eq. (1) and the names of the quantities fogcal estimates.
//!
//! The quantities are the gyros' ([`Quantity::GYRO`]) and, with accelerometer errors in the
//! truth (issue 16), the accelerometers' twelve ([`Quantity::ACCELEROMETER`], the coefficients of
//! [`crate::model::accelerometer`]: biases `acc_b_*` in micro-g, scale factors `acc_k_*` in ppm,
//! misalignments `acc_v_*` in arcsec, with the signs of eq. (1)).
//!
//! In body axes x, y, z the gyro outputs are `omega = omega_k + d_omega` with
//! `d_omega = C_d + N_d omega_k + m_d` and
//!
//! ```text
//! N_d = [[ dk_x,  v_xy, -v_xz],
//!        [-v_yx,  dk_y,  v_yz],
//!        [ v_zx, -v_zy,  dk_z]]
//! ```
//!
//! exactly as the paper writes it (signs included): this is what "true coefficient" means in every
//! table. `C_d = (w_nx, w_ny, w_nz)` are the biases (rad/s internally, deg/h in the configuration),
//! `v_ij` the six misalignment angles (rad internally, deg in the configuration), `dk_i` the
//! dimensionless scale-factor errors.
//!
//! The scalar method (eqs. 8-11) sees only the symmetric part of `N_d`, so it determines nine
//! quantities: the three `dk`, the three biases and the misalignment differences
//! `D_xy = v_xy - v_yx`, `D_yz = v_yz - v_zy`, `D_xz = v_xz - v_zx`.

use nalgebra::{Matrix3, Vector3};

use crate::model::accelerometer::STANDARD_GRAVITY_M_S2;
use crate::model::names::Named;
use crate::model::units::{rad_per_s_to_deg_per_h, rad_to_deg};

/// The twelve coefficients of eq. (1), in internal units (rad/s, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroErrors {
    /// dk_x, dk_y, dk_z (dimensionless).
    pub scale_factor: [f64; 3],
    /// w_nx, w_ny, w_nz (rad/s).
    pub bias_rad_s: [f64; 3],
    /// The six misalignment angles (rad).
    pub misalignment_rad: Misalignment,
}

/// The six misalignment angles v_ij of eq. (1), in rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Misalignment {
    /// v_xy: gyro x, rate about y.
    pub xy: f64,
    /// v_yx: gyro y, rate about x.
    pub yx: f64,
    /// v_zx: gyro z, rate about x.
    pub zx: f64,
    /// v_xz: gyro x, rate about z.
    pub xz: f64,
    /// v_yz: gyro y, rate about z.
    pub yz: f64,
    /// v_zy: gyro z, rate about y.
    pub zy: f64,
}

impl Misalignment {
    /// The matrix `N` of eq. (1) with the scale-factor errors `scale_factor` on its diagonal and
    /// these angles off it: `[[k_x, v_xy, -v_xz], [-v_yx, k_y, v_yz], [v_zx, -v_zy, k_z]]` (the
    /// gyros' `N_d` and the accelerometers' `N_a` alike).
    pub fn n_matrix(&self, scale_factor: [f64; 3]) -> Matrix3<f64> {
        let [kx, ky, kz] = scale_factor;
        Matrix3::new(
            kx, self.xy, -self.xz, -self.yx, ky, self.yz, self.zx, -self.zy, kz,
        )
    }

    /// The inverse of [`Self::n_matrix`]: the diagonal and the angles of `n`.
    pub fn from_n_matrix(n: &Matrix3<f64>) -> ([f64; 3], Self) {
        (
            [n[(0, 0)], n[(1, 1)], n[(2, 2)]],
            Self {
                xy: n[(0, 1)],
                xz: -n[(0, 2)],
                yx: -n[(1, 0)],
                yz: n[(1, 2)],
                zx: n[(2, 0)],
                zy: -n[(2, 1)],
            },
        )
    }
}

impl GyroErrors {
    /// No errors at all: an ideal gyro triad (the estimate before the first pass).
    pub fn zero() -> Self {
        Self {
            scale_factor: [0.0; 3],
            bias_rad_s: [0.0; 3],
            misalignment_rad: Misalignment::default(),
        }
    }

    /// `N_d` of eq. (1).
    pub fn n_matrix(&self) -> Matrix3<f64> {
        self.misalignment_rad.n_matrix(self.scale_factor)
    }

    /// `C_d` of eq. (1), rad/s.
    pub fn bias(&self) -> Vector3<f64> {
        Vector3::from(self.bias_rad_s)
    }

    /// The inverse of [`GyroErrors::n_matrix`] and [`GyroErrors::bias`].
    pub fn from_matrix(n: &Matrix3<f64>, bias_rad_s: &Vector3<f64>) -> Self {
        let (scale_factor, misalignment_rad) = Misalignment::from_n_matrix(n);
        Self {
            scale_factor,
            bias_rad_s: [bias_rad_s.x, bias_rad_s.y, bias_rad_s.z],
            misalignment_rad,
        }
    }

    /// The gyro error (without noise) for the true rate `omega_k` in body axes: `C_d + N_d omega_k`.
    pub fn systematic_error(&self, omega_k: &Vector3<f64>) -> Vector3<f64> {
        self.bias() + self.n_matrix() * omega_k
    }

    /// The nine quantities the scalar method identifies.
    pub fn scalar_quantities(&self) -> ScalarQuantities {
        let v = &self.misalignment_rad;
        ScalarQuantities {
            scale_factor: self.scale_factor,
            bias_rad_s: self.bias_rad_s,
            differences_rad: [v.xy - v.yx, v.yz - v.zy, v.xz - v.zx],
        }
    }

    /// The value of one named gyro quantity, internal units.
    ///
    /// # Panics
    /// On an accelerometer quantity (see [`crate::model::accelerometer::AccelerometerErrors::value`]).
    pub fn value(&self, q: Quantity) -> f64 {
        let v = &self.misalignment_rad;
        match q {
            Quantity::VXy => v.xy,
            Quantity::VYx => v.yx,
            Quantity::VXz => v.xz,
            Quantity::VZx => v.zx,
            Quantity::VYz => v.yz,
            Quantity::VZy => v.zy,
            scalar => self.scalar_quantities().value(scalar),
        }
    }
}

/// The nine quantities of the scalar calibration (eq. 11), internal units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarQuantities {
    /// dk_x, dk_y, dk_z.
    pub scale_factor: [f64; 3],
    /// w_nx, w_ny, w_nz, rad/s.
    pub bias_rad_s: [f64; 3],
    /// D_xy = v_xy - v_yx, D_yz = v_yz - v_zy, D_xz = v_xz - v_zx, rad.
    pub differences_rad: [f64; 3],
}

impl ScalarQuantities {
    /// The value of one of the nine quantities, internal units.
    ///
    /// # Panics
    /// On an individual misalignment angle, which the scalar method does not determine.
    pub fn value(&self, q: Quantity) -> f64 {
        match q {
            Quantity::DkX => self.scale_factor[0],
            Quantity::DkY => self.scale_factor[1],
            Quantity::DkZ => self.scale_factor[2],
            Quantity::WnX => self.bias_rad_s[0],
            Quantity::WnY => self.bias_rad_s[1],
            Quantity::WnZ => self.bias_rad_s[2],
            Quantity::DXy => self.differences_rad[0],
            Quantity::DYz => self.differences_rad[1],
            Quantity::DXz => self.differences_rad[2],
            other => panic!(
                "{} is not one of the nine scalar gyro quantities",
                other.name()
            ),
        }
    }
}

/// A named quantity of a calibration report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Quantity {
    /// dk_x, the scale-factor error of gyro x.
    DkX,
    /// dk_y, the scale-factor error of gyro y.
    DkY,
    /// dk_z, the scale-factor error of gyro z.
    DkZ,
    /// w_nx, the bias of gyro x.
    WnX,
    /// w_ny, the bias of gyro y.
    WnY,
    /// w_nz, the bias of gyro z.
    WnZ,
    /// D_xy = v_xy - v_yx.
    DXy,
    /// D_yz = v_yz - v_zy.
    DYz,
    /// D_xz = v_xz - v_zx.
    DXz,
    /// v_xy (vector solver only).
    VXy,
    /// v_yx (vector solver only).
    VYx,
    /// v_xz (vector solver only).
    VXz,
    /// v_zx (vector solver only).
    VZx,
    /// v_yz (vector solver only).
    VYz,
    /// v_zy (vector solver only).
    VZy,
    /// acc_b_x, the bias of accelerometer x (issue 16; the rest likewise, in
    /// [`crate::model::accelerometer::COEFFICIENT_NAMES`] order).
    AccBX,
    /// acc_b_y, the bias of accelerometer y.
    AccBY,
    /// acc_b_z, the bias of accelerometer z.
    AccBZ,
    /// acc_k_x, the scale-factor error of accelerometer x.
    AccKX,
    /// acc_k_y, the scale-factor error of accelerometer y.
    AccKY,
    /// acc_k_z, the scale-factor error of accelerometer z.
    AccKZ,
    /// acc_v_xy, accelerometer x, force along y.
    AccVXy,
    /// acc_v_yx, accelerometer y, force along x.
    AccVYx,
    /// acc_v_xz, accelerometer x, force along z.
    AccVXz,
    /// acc_v_zx, accelerometer z, force along x.
    AccVZx,
    /// acc_v_yz, accelerometer y, force along z.
    AccVYz,
    /// acc_v_zy, accelerometer z, force along y.
    AccVZy,
}

/// The figure and table groups of the quantities, in the model's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum QuantityGroup {
    /// dk_*.
    ScaleFactors,
    /// w_n*.
    Biases,
    /// D_*.
    MisalignmentDifferences,
    /// v_* (vector solver).
    MisalignmentAngles,
    /// acc_b_*.
    AccelerometerBiases,
    /// acc_k_*.
    AccelerometerScaleFactors,
    /// acc_v_*.
    AccelerometerMisalignments,
}

/// How a quantity is shown to people.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DisplayUnit {
    /// A fraction (scale factors).
    Dimensionless,
    /// deg/h (biases).
    DegPerHour,
    /// deg (misalignments).
    Degree,
    /// micro-g, 1e-6 of standard gravity 9.80665 m/s^2 (accelerometer biases).
    MicroG,
    /// ppm, 1e-6 (accelerometer scale factors).
    Ppm,
    /// arcsec (accelerometer misalignments).
    Arcsec,
}

impl DisplayUnit {
    /// The unit's symbol ("" for dimensionless).
    pub fn symbol(self) -> &'static str {
        match self {
            Self::Dimensionless => "",
            Self::DegPerHour => "deg/h",
            Self::Degree => "deg",
            Self::MicroG => "micro-g",
            Self::Ppm => "ppm",
            Self::Arcsec => "arcsec",
        }
    }

    /// From internal units (rad/s, rad, m/s^2, dimensionless) to this unit.
    pub fn from_internal(self, x: f64) -> f64 {
        match self {
            Self::Dimensionless => x,
            Self::DegPerHour => rad_per_s_to_deg_per_h(x),
            Self::Degree => rad_to_deg(x),
            Self::MicroG => x / (1e-6 * STANDARD_GRAVITY_M_S2),
            Self::Ppm => x * 1e6,
            Self::Arcsec => rad_to_deg(x) * 3600.0,
        }
    }
}

/// The spellings of the tables' `unit` column: `1` for dimensionless (the SI's unit one, so that
/// no cell is empty), `deg/h`, `deg`, and for the accelerometers `micro-g`, `ppm`, `arcsec`.
impl Named for DisplayUnit {
    const WHAT: &'static str = "unit";
    const NAMES: &'static [(&'static str, Self)] = &[
        ("1", Self::Dimensionless),
        ("deg/h", Self::DegPerHour),
        ("deg", Self::Degree),
        ("micro-g", Self::MicroG),
        ("ppm", Self::Ppm),
        ("arcsec", Self::Arcsec),
    ];
}

impl Quantity {
    /// The nine quantities of the scalar method, in the paper's order.
    pub const SCALAR: [Quantity; 9] = [
        Quantity::DkX,
        Quantity::DkY,
        Quantity::DkZ,
        Quantity::WnX,
        Quantity::WnY,
        Quantity::WnZ,
        Quantity::DXy,
        Quantity::DYz,
        Quantity::DXz,
    ];

    /// The six individual misalignment angles, which only the vector method determines.
    pub const MISALIGNMENTS: [Quantity; 6] = [
        Quantity::VXy,
        Quantity::VYx,
        Quantity::VXz,
        Quantity::VZx,
        Quantity::VYz,
        Quantity::VZy,
    ];

    /// Every gyro quantity: the nine scalar ones then the six misalignments (the vector
    /// solver's).
    pub const GYRO: [Quantity; 15] = {
        let mut all = [Quantity::DkX; 15];
        let mut i = 0;
        while i < 15 {
            all[i] = if i < 9 {
                Self::SCALAR[i]
            } else {
                Self::MISALIGNMENTS[i - 9]
            };
            i += 1;
        }
        all
    };

    /// The twelve accelerometer coefficients (issue 16), in
    /// [`crate::model::accelerometer::AccelerometerErrors::values`] order.
    pub const ACCELEROMETER: [Quantity; 12] = [
        Quantity::AccBX,
        Quantity::AccBY,
        Quantity::AccBZ,
        Quantity::AccKX,
        Quantity::AccKY,
        Quantity::AccKZ,
        Quantity::AccVXy,
        Quantity::AccVYx,
        Quantity::AccVXz,
        Quantity::AccVZx,
        Quantity::AccVYz,
        Quantity::AccVZy,
    ];

    /// Every quantity, in the model's order: the gyros' then the accelerometers'.
    pub const ALL: [Quantity; 27] = {
        let mut all = [Quantity::DkX; 27];
        let mut i = 0;
        while i < 27 {
            all[i] = if i < 15 {
                Self::GYRO[i]
            } else {
                Self::ACCELEROMETER[i - 15]
            };
            i += 1;
        }
        all
    };

    /// Whether this is an accelerometer coefficient (`acc_*`).
    pub fn is_accelerometer(self) -> bool {
        self.group() >= QuantityGroup::AccelerometerBiases
    }

    /// The quantity's group (its figure, its table of `fogcal summary`).
    pub fn group(self) -> QuantityGroup {
        use QuantityGroup as G;
        match self {
            Self::DkX | Self::DkY | Self::DkZ => G::ScaleFactors,
            Self::WnX | Self::WnY | Self::WnZ => G::Biases,
            Self::DXy | Self::DYz | Self::DXz => G::MisalignmentDifferences,
            Self::VXy | Self::VYx | Self::VXz | Self::VZx | Self::VYz | Self::VZy => {
                G::MisalignmentAngles
            }
            Self::AccBX | Self::AccBY | Self::AccBZ => G::AccelerometerBiases,
            Self::AccKX | Self::AccKY | Self::AccKZ => G::AccelerometerScaleFactors,
            _ => G::AccelerometerMisalignments,
        }
    }

    /// The name used in `verify --json` and in the tables (its [`Named`] spelling).
    pub fn name(self) -> &'static str {
        self.spelling()
    }

    /// The unit the quantity is reported in (the tables' `unit` column).
    pub fn unit(self) -> DisplayUnit {
        use QuantityGroup as G;
        match self.group() {
            G::ScaleFactors => DisplayUnit::Dimensionless,
            G::Biases => DisplayUnit::DegPerHour,
            G::MisalignmentDifferences | G::MisalignmentAngles => DisplayUnit::Degree,
            G::AccelerometerBiases => DisplayUnit::MicroG,
            G::AccelerometerScaleFactors => DisplayUnit::Ppm,
            G::AccelerometerMisalignments => DisplayUnit::Arcsec,
        }
    }
}

impl Named for Quantity {
    const WHAT: &'static str = "quantity";
    const NAMES: &'static [(&'static str, Self)] = &[
        ("dk_x", Self::DkX),
        ("dk_y", Self::DkY),
        ("dk_z", Self::DkZ),
        ("w_nx", Self::WnX),
        ("w_ny", Self::WnY),
        ("w_nz", Self::WnZ),
        ("D_xy", Self::DXy),
        ("D_yz", Self::DYz),
        ("D_xz", Self::DXz),
        ("v_xy", Self::VXy),
        ("v_yx", Self::VYx),
        ("v_xz", Self::VXz),
        ("v_zx", Self::VZx),
        ("v_yz", Self::VYz),
        ("v_zy", Self::VZy),
        ("acc_b_x", Self::AccBX),
        ("acc_b_y", Self::AccBY),
        ("acc_b_z", Self::AccBZ),
        ("acc_k_x", Self::AccKX),
        ("acc_k_y", Self::AccKY),
        ("acc_k_z", Self::AccKZ),
        ("acc_v_xy", Self::AccVXy),
        ("acc_v_yx", Self::AccVYx),
        ("acc_v_xz", Self::AccVXz),
        ("acc_v_zx", Self::AccVZx),
        ("acc_v_yz", Self::AccVYz),
        ("acc_v_zy", Self::AccVZy),
    ];
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // `pad`, so that a width in the format string (`{:>8}`) applies.
        f.pad(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> GyroErrors {
        GyroErrors {
            scale_factor: [0.1, 0.2, 0.3],
            bias_rad_s: [1.0, 2.0, 3.0],
            misalignment_rad: Misalignment {
                xy: 11.0,
                yx: 12.0,
                zx: 13.0,
                xz: 14.0,
                yz: 15.0,
                zy: 16.0,
            },
        }
    }

    #[test]
    fn n_matrix_has_the_signs_of_eq_1() {
        let n = sample().n_matrix();
        assert_eq!(n[(0, 1)], 11.0);
        assert_eq!(n[(0, 2)], -14.0);
        assert_eq!(n[(1, 0)], -12.0);
        assert_eq!(n[(1, 2)], 15.0);
        assert_eq!(n[(2, 0)], 13.0);
        assert_eq!(n[(2, 1)], -16.0);
        assert_eq!([n[(0, 0)], n[(1, 1)], n[(2, 2)]], [0.1, 0.2, 0.3]);
    }

    #[test]
    fn matrix_round_trip() {
        let e = sample();
        assert_eq!(GyroErrors::from_matrix(&e.n_matrix(), &e.bias()), e);
    }

    #[test]
    fn differences_are_what_the_quadratic_form_sees() {
        // n^T N n only sees the symmetric part: its off-diagonal coefficients are the differences.
        let e = sample();
        let n = e.n_matrix();
        let q = e.scalar_quantities();
        let v = Vector3::new(0.3, -0.5, 0.7);
        let form = (v.transpose() * n * v)[0];
        let [dx, dy, dz] = q.differences_rad;
        let expected =
            0.1 * 0.09 + 0.2 * 0.25 + 0.3 * 0.49 + dx * v.x * v.y + dy * v.y * v.z - dz * v.x * v.z;
        assert!((form - expected).abs() < 1e-12, "{form} {expected}");
    }

    #[test]
    fn names_are_unique() {
        let mut names: Vec<_> = Quantity::ALL.iter().map(|q| q.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 27);
        // The accelerometer quantities are spelled as the model's coefficient names, in order.
        let acc: Vec<_> = Quantity::ACCELEROMETER.iter().map(|q| q.name()).collect();
        assert_eq!(acc, crate::model::accelerometer::COEFFICIENT_NAMES);
        assert!(Quantity::ACCELEROMETER.iter().all(|q| q.is_accelerometer()));
        assert!(!Quantity::GYRO.iter().any(|q| q.is_accelerometer()));
        assert_eq!(Quantity::ALL[..15], Quantity::GYRO);
        assert_eq!(Quantity::ALL[15..], Quantity::ACCELEROMETER);
    }

    #[test]
    fn accelerometer_units_convert_as_documented() {
        // 50 micro-g, 30 ppm, 10 arcsec in internal units come back as 50, 30, 10.
        let ug = DisplayUnit::MicroG.from_internal(50e-6 * 9.80665);
        assert!((ug - 50.0).abs() < 1e-12, "{ug}");
        assert!((DisplayUnit::Ppm.from_internal(30e-6) - 30.0).abs() < 1e-12);
        let arcsec = DisplayUnit::Arcsec.from_internal(crate::model::units::arcsec_to_rad(10.0));
        assert!((arcsec - 10.0).abs() < 1e-12, "{arcsec}");
        assert_eq!(Quantity::AccBY.unit().spelling(), "micro-g");
        assert_eq!(Quantity::AccKZ.unit().spelling(), "ppm");
        assert_eq!(Quantity::AccVZy.unit().spelling(), "arcsec");
    }
}
