//! Small matrices whose entries are vector lanes ([`crate::model::lanes`]): the 3x3 and 2x3
//! (and 3x2, 2x2) blocks of the prediction's backward pass and covariance sums, for `V::N` orientations at
//! once.
//!
//! Row-major arrays, `m[r][c]`; the products are written out as loops over the indices (no
//! closures for lane arithmetic, [`crate::model::lanes`]), each entry a left-to-right sum
//! `a[r][0] b[0][c] + a[r][1] b[1][c] + a[r][2] b[2][c]`, the same operations in every lane and
//! at every width. Everything is `#[inline(always)]`, so that it compiles inside the kernel that
//! [`crate::model::lanes::dispatch`] runs for the instruction set of `V`.

use nalgebra::Matrix3;

use crate::model::lanes::Lanes;

/// `R x C`, row-major.
pub(crate) type Mat<V, const R: usize, const C: usize> = [[V; C]; R];
/// 3x3.
pub(crate) type M3<V> = Mat<V, 3, 3>;

/// Zeros.
#[inline(always)]
pub(crate) fn zeros<V: Lanes, const R: usize, const C: usize>() -> Mat<V, R, C> {
    [[V::splat(0.0); C]; R]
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

/// The columns `cols` of `m`.
#[inline(always)]
pub(crate) fn columns<V: Lanes, const R: usize, const C: usize, const K: usize>(
    m: &Mat<V, R, K>,
    cols: &[usize; C],
) -> Mat<V, R, C> {
    let mut out = zeros();
    for r in 0..R {
        for (x, &c) in cols.iter().enumerate() {
            out[r][x] = m[r][c];
        }
    }
    out
}

/// `a + b`.
#[inline(always)]
pub(crate) fn add<V: Lanes, const R: usize, const C: usize>(
    a: &Mat<V, R, C>,
    b: &Mat<V, R, C>,
) -> Mat<V, R, C> {
    let mut out = *a;
    for r in 0..R {
        for c in 0..C {
            out[r][c] = a[r][c] + b[r][c];
        }
    }
    out
}

/// `a - b`.
#[inline(always)]
pub(crate) fn sub<V: Lanes, const R: usize, const C: usize>(
    a: &Mat<V, R, C>,
    b: &Mat<V, R, C>,
) -> Mat<V, R, C> {
    let mut out = *a;
    for r in 0..R {
        for c in 0..C {
            out[r][c] = a[r][c] - b[r][c];
        }
    }
    out
}

/// `a x`.
#[inline(always)]
pub(crate) fn scale<V: Lanes, const R: usize, const C: usize>(
    a: &Mat<V, R, C>,
    x: V,
) -> Mat<V, R, C> {
    let mut out = *a;
    for r in 0..R {
        for c in 0..C {
            out[r][c] = a[r][c] * x;
        }
    }
    out
}

/// `a b`.
#[inline(always)]
pub(crate) fn mul<V: Lanes, const R: usize, const K: usize, const C: usize>(
    a: &Mat<V, R, K>,
    b: &Mat<V, K, C>,
) -> Mat<V, R, C> {
    let mut out = zeros();
    for r in 0..R {
        for c in 0..C {
            let mut sum = a[r][0] * b[0][c];
            for k in 1..K {
                sum = sum + a[r][k] * b[k][c];
            }
            out[r][c] = sum;
        }
    }
    out
}

/// `a^T b`.
#[inline(always)]
pub(crate) fn tr_mul<V: Lanes, const R: usize, const K: usize, const C: usize>(
    a: &Mat<V, K, R>,
    b: &Mat<V, K, C>,
) -> Mat<V, R, C> {
    let mut out = zeros();
    for r in 0..R {
        for c in 0..C {
            let mut sum = a[0][r] * b[0][c];
            for k in 1..K {
                sum = sum + a[k][r] * b[k][c];
            }
            out[r][c] = sum;
        }
    }
    out
}

/// `x^T b` for a `K`-vector `x` (a row).
#[inline(always)]
pub(crate) fn row_times<V: Lanes, const K: usize, const C: usize>(
    x: &[V; K],
    b: &Mat<V, K, C>,
) -> [V; C] {
    mul(&[*x], b)[0]
}

/// Column `c` of `m`.
#[inline(always)]
pub(crate) fn column<V: Lanes, const R: usize, const C: usize>(
    m: &Mat<V, R, C>,
    c: usize,
) -> [V; R] {
    let mut out = [V::splat(0.0); R];
    for (r, x) in out.iter_mut().enumerate() {
        *x = m[r][c];
    }
    out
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
        let two: Mat<f64, 3, 2> = columns(&la, &[2, 0]);
        let rect = mul(&lb, &two);
        let expected = b * a.select_columns(&[2, 0]);
        assert!((0..3).all(|r| (0..2).all(|c| (rect[r][c] - expected[(r, c)]).abs() < 1e-15)));
        let t = tr_mul(&lb, &two);
        let expected = b.transpose() * a.select_columns(&[2, 0]);
        assert!((0..3).all(|r| (0..2).all(|c| (t[r][c] - expected[(r, c)]).abs() < 1e-15)));
        assert_eq!(lane(&pack::<f64>(&[a]), 0), a);
    }
}
