//! Small matrices whose entries are vector lanes ([`crate::model::lanes`]): the 3x3 and 2x3
//! blocks of the prediction's backward pass and covariance sums, for `V::N` orientations at
//! once.
//!
//! Row-major arrays, `m[r][c]`; the products are written out as loops over the indices (no
//! closures for lane arithmetic, [`crate::model::lanes`]), each entry a left-to-right sum
//! `a[r][0] b[0][c] + a[r][1] b[1][c] + a[r][2] b[2][c]`, the same operations in every lane and
//! at every width. Everything is `#[inline(always)]`, so that it compiles inside the kernel that
//! [`crate::model::lanes::dispatch`] runs for the instruction set of `V`.

use nalgebra::Matrix3;

use crate::model::lanes::Lanes;

/// `R x 3` (rows of three lanes each).
pub(crate) type Rows<V, const R: usize> = [[V; 3]; R];
/// 3x3.
pub(crate) type M3<V> = Rows<V, 3>;
/// 2x3.
pub(crate) type M23<V> = Rows<V, 2>;

/// Zeros.
#[inline(always)]
pub(crate) fn zeros<V: Lanes, const R: usize>() -> Rows<V, R> {
    [[V::splat(0.0); 3]; R]
}

/// Every lane `m`.
#[inline(always)]
pub(crate) fn splat<V: Lanes>(m: &Matrix3<f64>) -> M3<V> {
    let mut out = zeros();
    for (r, row) in out.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = V::splat(m[(r, c)]);
        }
    }
    out
}

/// Lane `l` is `m[l]` (`m` has at least `V::N` matrices).
#[inline(always)]
pub(crate) fn pack<V: Lanes>(m: &[Matrix3<f64>]) -> M3<V> {
    let mut out = zeros();
    for (r, row) in out.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = V::from_fn(|l| m[l][(r, c)]);
        }
    }
    out
}

/// Lane `l` of `m`.
#[inline(always)]
pub(crate) fn lane<V: Lanes>(m: &M3<V>, l: usize) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| m[r][c].lane(l))
}

/// `a + b`.
#[inline(always)]
pub(crate) fn add<V: Lanes, const R: usize>(a: &Rows<V, R>, b: &Rows<V, R>) -> Rows<V, R> {
    let mut out = *a;
    for r in 0..R {
        for c in 0..3 {
            out[r][c] = a[r][c] + b[r][c];
        }
    }
    out
}

/// `a - b`.
#[inline(always)]
pub(crate) fn sub<V: Lanes, const R: usize>(a: &Rows<V, R>, b: &Rows<V, R>) -> Rows<V, R> {
    let mut out = *a;
    for r in 0..R {
        for c in 0..3 {
            out[r][c] = a[r][c] - b[r][c];
        }
    }
    out
}

/// `a x`.
#[inline(always)]
pub(crate) fn scale<V: Lanes, const R: usize>(a: &Rows<V, R>, x: V) -> Rows<V, R> {
    let mut out = *a;
    for r in 0..R {
        for c in 0..3 {
            out[r][c] = a[r][c] * x;
        }
    }
    out
}

/// `a b`.
#[inline(always)]
pub(crate) fn mul<V: Lanes>(a: &M3<V>, b: &M3<V>) -> M3<V> {
    let mut out = zeros();
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c];
        }
    }
    out
}

/// `a^T b`.
#[inline(always)]
pub(crate) fn tr_mul<V: Lanes>(a: &M3<V>, b: &M3<V>) -> M3<V> {
    let mut out = zeros();
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = a[0][r] * b[0][c] + a[1][r] * b[1][c] + a[2][r] * b[2][c];
        }
    }
    out
}

/// `x^T b` for a 3-vector `x` (a row).
#[inline(always)]
pub(crate) fn row_times<V: Lanes>(x: &[V; 3], b: &M3<V>) -> [V; 3] {
    let mut out = [V::splat(0.0); 3];
    for (c, o) in out.iter_mut().enumerate() {
        *o = x[0] * b[0][c] + x[1] * b[1][c] + x[2] * b[2][c];
    }
    out
}

/// Column `c` of `m`.
#[inline(always)]
pub(crate) fn column<V: Lanes>(m: &M3<V>, c: usize) -> [V; 3] {
    [m[0][c], m[1][c], m[2][c]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_are_nalgebras() {
        let a = Matrix3::from_fn(|r, c| (1.0 + r as f64 * 3.0 + c as f64).sin());
        let b = Matrix3::from_fn(|r, c| (2.0 - r as f64 + 5.0 * c as f64).cos());
        let (la, lb) = (splat::<f64>(&a), splat::<f64>(&b));
        let close = |x: &M3<f64>, y: Matrix3<f64>| (lane(x, 0) - y).abs().max() < 1e-15;
        assert!(close(&mul(&la, &lb), a * b));
        assert!(close(&tr_mul(&la, &lb), a.transpose() * b));
        assert!(close(&add(&la, &lb), a + b));
        assert!(close(&sub(&la, &lb), a - b));
        assert!(close(&scale(&la, 3.0), a * 3.0));
        let x = [0.3, -1.2, 2.0];
        let row = row_times(&x, &lb);
        let expected = nalgebra::RowVector3::new(x[0], x[1], x[2]) * b;
        assert!((0..3).all(|c| (row[c] - expected[c]).abs() < 1e-15));
        assert_eq!(column(&la, 1), [a[(0, 1)], a[(1, 1)], a[(2, 1)]]);
        assert_eq!(lane(&pack::<f64>(&[a]), 0), a);
    }
}
