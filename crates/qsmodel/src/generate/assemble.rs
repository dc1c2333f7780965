//! From the equilibria of a map's lines to the regular-grid map: 1-D
//! resampling of each line onto the load axis, bounds and mask.

use super::lines::LineSpec;
use super::report::{GenerationReport, PointStatus};
use super::signals::Signals;
use super::sweep::LineResult;
use crate::error::QsError;
use crate::grid::{Axis, Map3, interp_extrapolate_spanned};
use crate::maps::MapKind;

/// Resamples the lines onto the regular load axis (`axes[2]`), extrapolated
/// beyond a line's bounds where the mask says infeasible; `out` maps the
/// watched signals of an equilibrium of a line to the map's outputs.
pub(super) fn assemble<const N: usize>(
    axes: [Axis; 3],
    lines: &[LineSpec],
    results: &[LineResult],
    out: impl Fn(&LineSpec, &Signals) -> [f64; N],
) -> Result<Map3<N>, QsError> {
    let (nl, nz) = (axes[0].len() * axes[1].len(), axes[2].len());
    let mut values = vec![[f64::NAN; N]; nl * nz];
    let mut feasible = vec![false; nl * nz];
    let mut lower = vec![f64::NAN; nl];
    let mut upper = vec![f64::NAN; nl];
    let z = axes[2].nodes();
    let step = axes[2].step();
    for r in results {
        let spec = &lines[r.spec_index];
        let li = spec.index;
        let pts = equilibria(r, step, |s| out(spec, s));
        if pts.is_empty() {
            continue;
        }
        let xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
        lower[li] = xs[0];
        upper[li] = xs[xs.len() - 1];
        let tol = 1e-6 * step;
        // Each output's values along the line.
        let ys: [Vec<f64>; N] = std::array::from_fn(|o| pts.iter().map(|p| p.1[o]).collect());
        for (v, &zk) in values[li * nz..(li + 1) * nz].iter_mut().zip(z.iter()) {
            for (v, ys) in v.iter_mut().zip(&ys) {
                *v = interp_extrapolate_spanned(&xs, ys, zk, step.abs());
            }
        }
        for (k, &zk) in z.iter().enumerate() {
            feasible[li * nz + k] = zk >= lower[li] - tol && zk <= upper[li] + tol;
        }
    }
    Map3::new(axes, values, feasible, lower, upper)
}

/// The settled points of a line as (key, outputs), sorted by key, keys
/// closer than a millionth of the load step (plus 1e-6) merged.
fn equilibria<const N: usize>(
    r: &LineResult,
    step: f64,
    out: impl Fn(&Signals) -> [f64; N],
) -> Vec<(f64, [f64; N])> {
    let merge = 1e-6 * (step.abs() + 1.0);
    let mut pts: Vec<(f64, [f64; N])> = r
        .points
        .iter()
        .filter(|p| p.status == PointStatus::Settled)
        .map(|p| (p.key, out(&p.signals)))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts.dedup_by(|b, a| (b.0 - a.0).abs() < merge);
    pts
}

/// Books the node counts of a finished map.
pub(super) fn finish_stats<const N: usize>(
    report: &mut GenerationReport,
    map: MapKind,
    m: &Map3<N>,
) {
    let s = report.stats_mut(map);
    s.nodes = m.feasible().len();
    s.feasible_nodes = m.feasible().iter().filter(|f| **f).count();
}
