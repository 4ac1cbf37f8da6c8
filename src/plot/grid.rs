//! Figure data across the grid of a sweep with extra axes (no drawing here).
//!
//! A sweep with `[[axis]]` entries runs every combination of the axis values (a grid point) at
//! every noise level. Against sigma, each grid point would get its own figures; with one noise
//! level (the noise study) those are one dot per coefficient. These figures instead show, per
//! noise level and quantity group, one row per grid point, labelled by its axis values, with the
//! rms |relative error| % over seeds of each method and the 5-95 % band of |error| (the same
//! definitions as the figures against sigma, see [`super::data`]), and the ratio of the rms
//! errors of each other method to the paper method (`abs_error_rms`, as in fig 5).
//!
//! Grid points are ordered by the axes in table-column order (the sweep file's order), each
//! axis's values numerically where they parse as numbers. A row label names each axis by the
//! first word of its name (`bi_deg_per_h` -> `bi`), or its whole name when two first words
//! collide; the figure's note spells the names out.

use std::cmp::Ordering;
use std::collections::{BTreeMap, BTreeSet};

use super::data::{AxisKey, FigureSet, GridFigure, GridRatioFigure, GridValue, RatioRow, axis_key};
use super::groups::quantity_groups;
use super::sigma::truth_zero_note;
use super::spread::Spread;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::counted;
use crate::model::spec::Method;
use crate::store::tables::{AXIS_PREFIX, AxisColumn, SummaryRow};

/// An axis value as shown: `0.0` -> `0`, `0.010` -> `0.01`; text that is no number as it is.
fn value_text(v: &str) -> String {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => format!("{x}"),
        _ => v.to_string(),
    }
}

fn compare_values(a: &str, b: &str) -> Ordering {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x.total_cmp(&y),
        _ => a.cmp(b),
    }
}

/// Short names of the axes (see the module doc), in column order.
fn short_names(names: &[String]) -> Vec<String> {
    let first: Vec<String> = names
        .iter()
        .map(|n| {
            let n = n.trim_start_matches(AXIS_PREFIX);
            n.split('_').next().unwrap_or(n).to_string()
        })
        .collect();
    first
        .iter()
        .zip(names)
        .map(|(f, n)| {
            if f.is_empty() || first.iter().filter(|g| *g == f).count() > 1 {
                n.trim_start_matches(AXIS_PREFIX).to_string()
            } else {
                f.clone()
            }
        })
        .collect()
}

/// The grid points of a sweep: the axis values of each, in grid order, and their labels.
struct GridPoints {
    /// Axis values in column order, one entry per point, in grid order.
    points: Vec<Vec<String>>,
    /// The grid index of each point's axis values.
    index_of: BTreeMap<Vec<String>, usize>,
    /// Row labels, e.g. `bi 0.01, white 0.8`.
    labels: Vec<String>,
    /// The note that spells out the short axis names, if any is short.
    legend_note: Option<String>,
}

impl GridPoints {
    /// The points of the summary rows `selected`, whose `axis_*` columns are `axes`.
    fn new(axes: &[AxisColumn], selected: &[usize]) -> Self {
        let names: Vec<String> = axes.iter().map(|a| a.name.clone()).collect();
        let shorts = short_names(&names);
        let mut points: Vec<Vec<String>> = selected
            .iter()
            .map(|&i| Self::values(axes, i))
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        points.sort_by(|a, b| {
            a.iter()
                .zip(b)
                .map(|(x, y)| compare_values(x, y))
                .find(|o| o.is_ne())
                .unwrap_or(Ordering::Equal)
        });
        let labels = points
            .iter()
            .map(|p| {
                shorts
                    .iter()
                    .zip(p)
                    .map(|(n, v)| format!("{n} {}", value_text(v)))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .collect();
        let spelled: Vec<String> = shorts
            .iter()
            .zip(&names)
            .filter(|(s, n)| n.trim_start_matches(AXIS_PREFIX) != s.as_str())
            .map(|(s, n)| format!("{s} = {}", n.trim_start_matches(AXIS_PREFIX)))
            .collect();
        let legend_note = (!spelled.is_empty()).then(|| format!("Rows: {}", spelled.join(", ")));
        let index_of = points
            .iter()
            .enumerate()
            .map(|(i, p)| (p.clone(), i))
            .collect();
        Self {
            points,
            index_of,
            labels,
            legend_note,
        }
    }

    /// The axis values of row `row`, in column order.
    fn values(axes: &[AxisColumn], row: usize) -> Vec<String> {
        axes.iter().map(|a| a.values[row].clone()).collect()
    }

    /// The grid index of row `row`.
    fn index(&self, axes: &[AxisColumn], row: usize) -> usize {
        self.index_of[&Self::values(axes, row)]
    }

    fn len(&self) -> usize {
        self.points.len()
    }
}

/// The summary rows of one noise level, by grid point, method and quantity.
struct Level<'a> {
    sigma_rad_s: f64,
    cells: BTreeMap<(usize, Method, Quantity), &'a SummaryRow>,
    /// The axis combination of each grid point (the key of the band's estimates).
    axis_keys: BTreeMap<usize, AxisKey>,
    /// In the model's order: the paper method first.
    methods: Vec<Method>,
    /// In the paper's order.
    quantities: Vec<Quantity>,
    /// Appended to every file stem: `_grid`, or `_grid_sigma<level>` for several levels.
    suffix: String,
}

/// The figures across the grid, one set per noise level. `spread` holds the band of every cell
/// (from the estimates table).
pub(super) fn build(
    summary: &[SummaryRow],
    summary_axes: &[AxisColumn],
    spread: &Spread,
    pass: u32,
    solver: Solver,
) -> Vec<FigureSet> {
    let selected: Vec<usize> = (0..summary.len())
        .filter(|&i| summary[i].pass == pass && solver.shows(summary[i].solver))
        .collect();
    let grid = GridPoints::new(summary_axes, &selected);
    // Noise levels by value: a sweep with axes numbers its units (and so `sigma_index`) over the
    // grid points too.
    let levels: BTreeSet<u64> = selected
        .iter()
        .map(|&i| summary[i].sigma_rad_s.to_bits())
        .collect();
    let mut levels: Vec<f64> = levels.into_iter().map(f64::from_bits).collect();
    levels.sort_by(f64::total_cmp);
    let several_levels = levels.len() > 1;
    levels
        .iter()
        .enumerate()
        .map(|(level, &sigma_rad_s)| {
            let rows = selected
                .iter()
                .filter(|&&i| summary[i].sigma_rad_s == sigma_rad_s)
                .map(|&i| (i, &summary[i]));
            let suffix = if several_levels {
                format!("_grid_sigma{level}")
            } else {
                "_grid".to_string()
            };
            let level = Level::new(rows, summary_axes, &grid, sigma_rad_s, suffix);
            level.figure_set(&grid, spread, pass, solver)
        })
        .collect()
}

impl<'a> Level<'a> {
    /// The level of `rows` (`(row index, row)` of the summary, all at `sigma_rad_s`).
    fn new(
        rows: impl Iterator<Item = (usize, &'a SummaryRow)>,
        axes: &[AxisColumn],
        grid: &GridPoints,
        sigma_rad_s: f64,
        suffix: String,
    ) -> Self {
        let mut cells = BTreeMap::new();
        let mut axis_keys = BTreeMap::new();
        for (i, r) in rows {
            let pi = grid.index(axes, i);
            axis_keys.entry(pi).or_insert_with(|| axis_key(axes, i));
            cells.insert((pi, r.method, r.quantity), r);
        }
        let methods: BTreeSet<Method> = cells.keys().map(|&(_, m, _)| m).collect();
        let quantities: BTreeSet<Quantity> = cells.keys().map(|&(_, _, q)| q).collect();
        Self {
            sigma_rad_s,
            cells,
            axis_keys,
            methods: methods.into_iter().collect(),
            quantities: quantities.into_iter().collect(),
            suffix,
        }
    }

    /// The grid figure and the ratio panel of every group, and the ratio figure.
    fn figure_set(
        &self,
        grid: &GridPoints,
        spread: &Spread,
        pass: u32,
        solver: Solver,
    ) -> FigureSet {
        let mut grids = Vec::new();
        let mut ratio_panels = Vec::new();
        for (stem, title, members) in quantity_groups(self.quantities.iter().copied()) {
            if let Some(panel) = self.ratio_panel(grid.len(), title, &members) {
                ratio_panels.push(panel);
            }
            grids.push(self.grid_figure(grid, spread, stem, title, &members));
        }
        let mut grid_ratios = Vec::new();
        if let [reference, other, ..] = *self.methods.as_slice()
            && !ratio_panels.is_empty()
        {
            grid_ratios.push(GridRatioFigure {
                stem: format!("fig5_methods_{other}_vs_{reference}{}", self.suffix),
                title: format!(
                    "Method comparison: rms error of the {other} method / {reference} method"
                ),
                reference,
                other,
                points: grid.labels.clone(),
                panels: ratio_panels,
            });
        }
        let seeds = self.cells.values().map(|r| r.n_total).max().unwrap_or(0);
        FigureSet {
            context: format!(
                "pass {pass}, solver {solver}, {}, gyro noise sigma {:.2e} rad/s, {}",
                counted(u64::from(seeds), "seed"),
                self.sigma_rad_s,
                counted(grid.len() as u64, "grid point")
            ),
            groups: Vec::new(),
            ratios: Vec::new(),
            grids,
            grid_ratios,
            against: Vec::new(),
        }
    }

    /// The grid figure of one group: a panel per member with a relative error.
    fn grid_figure(
        &self,
        grid: &GridPoints,
        spread: &Spread,
        stem: &str,
        title: &str,
        members: &[Quantity],
    ) -> GridFigure {
        let mut notes = Vec::new();
        let mut shown: Vec<Quantity> = Vec::new();
        let mut values = Vec::new();
        for &q in members {
            let relative = self
                .cells
                .iter()
                .any(|(&(_, _, x), r)| x == q && r.rel_error_rms.is_some());
            if !relative {
                notes.push(truth_zero_note(q));
                continue;
            }
            values.extend(self.values(grid.len(), spread, q, shown.len()));
            shown.push(q);
        }
        if let Some(n) = &grid.legend_note {
            notes.push(n.clone());
        }
        GridFigure {
            stem: format!("{stem}{}", self.suffix),
            title: format!("{title}: relative error at each grid point"),
            points: grid.labels.clone(),
            quantities: shown,
            methods: self.methods.clone(),
            values,
            notes,
        }
    }

    /// The values of quantity `q` (panel `qi`) of every method at every one of the `points`
    /// grid points that has a relative error.
    fn values(&self, points: usize, spread: &Spread, q: Quantity, qi: usize) -> Vec<GridValue> {
        let mut values = Vec::new();
        for (mi, &m) in self.methods.iter().enumerate() {
            for pi in 0..points {
                let Some(r) = self.cells.get(&(pi, m, q)) else {
                    continue;
                };
                let Some(rms) = r.rel_error_rms else {
                    continue;
                };
                let (p05, p95) = spread.band(&self.axis_keys[&pi], r.sigma_index, m, q, rms);
                values.push(GridValue {
                    point: pi,
                    quantity: qi,
                    method: mi,
                    rms_pct: 100.0 * rms,
                    p05_pct: 100.0 * p05,
                    p95_pct: 100.0 * p95,
                });
            }
        }
        values
    }

    /// The ratio panel of one group: every member, D_yz included (absolute errors), the second
    /// method over the first at each of the `points` grid points where both are positive.
    fn ratio_panel(
        &self,
        points: usize,
        title: &str,
        members: &[Quantity],
    ) -> Option<(String, Vec<RatioRow>)> {
        let reference = *self.methods.first()?;
        let curves: Vec<RatioRow> = members
            .iter()
            .map(|&q| {
                let pts = (0..points)
                    .filter_map(|pi| {
                        let a = self.cells.get(&(pi, reference, q))?;
                        let b = self.cells.get(&(pi, *self.methods.get(1)?, q))?;
                        match (a.abs_error_rms, b.abs_error_rms) {
                            (Some(a), Some(b)) if a > 0.0 && b > 0.0 => Some((pi, b / a)),
                            _ => None,
                        }
                    })
                    .collect();
                (q, pts)
            })
            .filter(|(_, p): &RatioRow| !p.is_empty())
            .collect();
        (!curves.is_empty()).then(|| (title.to_string(), curves))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_names_take_the_first_word_unless_two_collide() {
        let n = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(
            short_names(&n(&[
                "axis_bi_deg_per_h",
                "axis_rrw_x",
                "axis_white_correlation"
            ])),
            ["bi", "rrw", "white"]
        );
        assert_eq!(
            short_names(&n(&["axis_bi_a", "axis_bi_b", "axis_rate"])),
            ["bi_a", "bi_b", "rate"]
        );
    }

    #[test]
    fn values_read_as_numbers_sort_numerically() {
        assert_eq!(value_text("0.0"), "0");
        assert_eq!(value_text("0.010"), "0.01");
        assert_eq!(value_text("fast"), "fast");
        assert_eq!(compare_values("9", "10"), Ordering::Less);
    }
}
