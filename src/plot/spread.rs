//! The band of the figures: the 5 % and 95 % quantiles over seeds of |relative error| of each
//! cell, from the `estimates` table (the summary's signed p05/p95 straddle 0, which a log axis
//! cannot show). Quantiles interpolate linearly between order statistics (numpy's default).

use std::collections::BTreeMap;

use super::data::{AxisKey, axis_key};
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::spec::Method;
use crate::store::tables::{AxisColumn, EstimateRow};

/// A cell of one axis combination: (grid index, method, quantity).
type Cell = (u32, Method, Quantity);

/// The sorted |relative error| of every seed, per cell of one pass and solver.
#[derive(Debug, Default)]
pub(crate) struct Spread {
    /// axis combination -> cell -> sorted magnitudes.
    cells: BTreeMap<AxisKey, BTreeMap<Cell, Vec<f64>>>,
}

impl Spread {
    /// The magnitudes of the rows of `estimates` (whose `axis_*` columns are `axes`) of `pass`
    /// and `solver`; rows without a relative error (truth 0) are left out.
    pub fn of(estimates: &[EstimateRow], axes: &[AxisColumn], pass: u32, solver: Solver) -> Self {
        let mut spread = Self::default();
        for (i, r) in estimates.iter().enumerate() {
            if r.pass != pass || !solver.shows(r.solver) {
                continue;
            }
            if let Some(e) = r.rel_error {
                spread
                    .cells
                    .entry(axis_key(axes, i))
                    .or_default()
                    .entry((r.sigma_index, r.method, r.quantity))
                    .or_default()
                    .push(e.abs());
            }
        }
        for v in spread.cells.values_mut().flat_map(|c| c.values_mut()) {
            v.sort_by(f64::total_cmp);
        }
        spread
    }

    /// The band (p05, p95) of a cell; `(rms, rms)` when the estimates hold none of its values
    /// (the band collapses onto the line).
    pub fn band(
        &self,
        axes: &AxisKey,
        sigma_index: u32,
        method: Method,
        quantity: Quantity,
        rms: f64,
    ) -> (f64, f64) {
        match self
            .cells
            .get(axes)
            .and_then(|c| c.get(&(sigma_index, method, quantity)))
        {
            Some(m) if !m.is_empty() => (quantile(m, 0.05), quantile(m, 0.95)),
            _ => (rms, rms),
        }
    }
}

/// Linear-interpolation quantile of sorted, non-empty `x` (numpy's default).
pub(crate) fn quantile(x: &[f64], q: f64) -> f64 {
    let h = q * (x.len() - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(x.len() - 1);
    x[lo] + (h - lo as f64) * (x[hi] - x[lo])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_is_numpys_linear() {
        // numpy.quantile([1, 2, 3, 4, 10], [0.05, 0.5, 0.95]) = [1.2, 3.0, 8.8]
        let x = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert!((quantile(&x, 0.05) - 1.2).abs() < 1e-12);
        assert!((quantile(&x, 0.5) - 3.0).abs() < 1e-12);
        assert!((quantile(&x, 0.95) - 8.8).abs() < 1e-12);
        assert_eq!(quantile(&[2.5], 0.95), 2.5);
    }

    #[test]
    fn a_cell_without_estimates_has_the_rms_as_its_band() {
        let spread = Spread::default();
        assert_eq!(
            spread.band(&Vec::new(), 0, Method::Paper, Quantity::DkX, 0.3),
            (0.3, 0.3)
        );
    }
}
