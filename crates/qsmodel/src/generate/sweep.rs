//! The sweep of one line: the first point, the sweeps down and up the load
//! nodes from the previous equilibrium, and the bisection of a found bound.

use std::time::Instant;

use super::lines::LineSpec;
use super::options::Mode;
use super::report::PointStatus;
use super::worker::{Point, Worker};
use crate::error::QsError;

/// Largest relative drop of a response slope between neighbouring points
/// away from a zero key.
const SLOPE_TOL: f64 = 0.03;

/// Load steps a line's first point may move away from zero load when the
/// plant cannot hold the speed there (see `Worker::first_point`).
const START_STEPS: usize = 4;

/// All points of one line.
#[derive(Clone, Debug)]
pub(super) struct LineResult {
    pub spec_index: usize,
    pub points: Vec<Point>,
    pub simulated_s: f64,
    /// Worker wall time of the line, s.
    pub _wall_s: f64,
}

/// Where a sweep direction stands: the last equilibrium and what was
/// learnt of the line's slopes up to it.
struct Sweep {
    prev: Point,
    /// Secant slope of the key vs the load between the last two equilibria.
    slope: f64,
    /// Slope of the response signal vs the load between the last two good points.
    resp_slope: Option<f64>,
    /// Load of the first unsettled point after `prev` (the bound lies between).
    first_unsettled: Option<f64>,
}

impl Worker<'_> {
    /// Simulates every point of a line (one infeasible point when the line
    /// is not runnable).
    pub fn run_line(&mut self, spec: &LineSpec) -> Result<LineResult, QsError> {
        let start = Instant::now();
        let sim0 = self.simulated_s;
        let mut points = Vec::new();
        if spec.runnable {
            match self.mode {
                Mode::Adaptive => self.sweep_adaptive(spec, &mut points)?,
                Mode::FixedHorizon { horizon_s } => {
                    self.sweep_fixed(spec, horizon_s, &mut points)?
                }
            }
        } else {
            points.push(Point::skipped());
        }
        Ok(LineResult {
            spec_index: spec.index,
            points,
            simulated_s: self.simulated_s - sim0,
            _wall_s: start.elapsed().as_secs_f64(),
        })
    }

    fn sweep_fixed(
        &mut self,
        spec: &LineSpec,
        horizon_s: f64,
        points: &mut Vec<Point>,
    ) -> Result<(), QsError> {
        let p0 = self.first_point(spec, Some(horizon_s), points)?;
        points.push(p0);
        if p0.status != PointStatus::Settled {
            return Ok(());
        }
        for &node in &spec.nodes {
            self.reset(spec)?;
            let p = self.run_point(spec, p0.load + node - p0.key, Some(horizon_s))?;
            points.push(p);
        }
        Ok(())
    }

    /// The first point of a line, from a reset: at zero load, or, when the
    /// plant cannot hold the demanded speed there and the line may move its
    /// start (`LineSpec::move_start`), at the nearest load (in steps of the
    /// load axis' spacing, at most [`START_STEPS`], each from a reset,
    /// towards the side that helps: a negative load when the speed fell
    /// short) at which it can. Without this, a machine that cannot carry the
    /// road load alone (EM2 above its battery-limited top speed) would get no
    /// map at all at that speed, although every smaller force is within its
    /// reach. The failed attempts are pushed to `points`; the returned one is
    /// not.
    fn first_point(
        &mut self,
        spec: &LineSpec,
        horizon: Option<f64>,
        points: &mut Vec<Point>,
    ) -> Result<Point, QsError> {
        self.reset(spec)?;
        let mut p = self.run_point(spec, 0.0, horizon)?;
        let step = match spec.nodes.as_slice() {
            [a, b, ..] => (b - a).abs(),
            _ => 0.0,
        };
        let mut dir = 0.0;
        for _ in 0..START_STEPS {
            if !spec.move_start || p.status != PointStatus::Infeasible || step == 0.0 {
                break;
            }
            // Too slow: the sources cannot drive the road load, a negative load helps.
            let (speed, target) = spec.hold.speed(&self.obs);
            let d = if speed < target { -1.0 } else { 1.0 };
            if dir != 0.0 && d != dir {
                break; // it fails on both sides
            }
            dir = d;
            points.push(p);
            self.reset(spec)?;
            p = self.run_point(spec, p.load + d * step, horizon)?;
        }
        Ok(p)
    }

    /// From the first equilibrium, sweeps down through the nodes below its
    /// key, then up through those above it.
    fn sweep_adaptive(&mut self, spec: &LineSpec, points: &mut Vec<Point>) -> Result<(), QsError> {
        let p0 = self.first_point(spec, None, points)?;
        points.push(p0);
        if p0.status != PointStatus::Settled || spec.nodes.is_empty() {
            return Ok(());
        }
        let eps = 1e-6
            * (spec.nodes.last().copied().unwrap_or(0.0) - spec.nodes[0])
                .abs()
                .max(1.0);
        let down = spec.nodes.iter().rev().filter(|&&z| z < p0.key - eps);
        let up = spec.nodes.iter().filter(|&&z| z > p0.key + eps);
        self.sweep_direction(spec, p0, down.copied(), points)?;
        self.sweep_direction(spec, p0, up.copied(), points)
    }

    /// Sweeps the nodes of one direction, each point from the previous
    /// equilibrium with the load predicted by the secant, until the nodes run
    /// out, the key saturates or a bound is found (and bisected).
    fn sweep_direction(
        &mut self,
        spec: &LineSpec,
        p0: Point,
        nodes: impl Iterator<Item = f64>,
        points: &mut Vec<Point>,
    ) -> Result<(), QsError> {
        let sat = self.grids.feasibility.saturation_ratio;
        let mut sw = Sweep {
            prev: p0,
            slope: 1.0,
            resp_slope: None,
            first_unsettled: None,
        };
        // Unsettled points passed over since the last equilibrium: inside
        // the region if a later point settles, edge probes if none does.
        let mut passed = Vec::new();
        for node in nodes {
            let load = sw.prev.load + (node - sw.prev.key) / sw.slope;
            let p = self.run_checked(spec, &sw.prev, load, sw.resp_slope, points)?;
            let index = points.len() - 1;
            let moved = (p.key - sw.prev.key).abs();
            let asked = (node - sw.prev.key).abs();
            match p.status {
                // An unsettled point is not recorded, and the sweep goes on while
                // its key still follows the load.
                PointStatus::Unsettled if !(moved < sat * asked) => {
                    sw.first_unsettled.get_or_insert(load);
                    passed.push(index);
                    continue;
                }
                // An infeasible point ends the sweep, and so does an unsettled one
                // whose key stopped following the load. The bound (e.g. an engine's
                // drag torque) lies between the last equilibrium and the first
                // point that did not settle.
                PointStatus::Unsettled | PointStatus::Infeasible => {
                    passed.push(index);
                    mark_edge_probes(points, &passed);
                    let failed = sw.first_unsettled.take().unwrap_or(load);
                    return self.refine_bound(spec, sw.prev, failed, sw.resp_slope, points);
                }
                PointStatus::Settled => {
                    if moved < sat * asked {
                        mark_edge_probes(points, &passed);
                        break; // the key saturated: brakes or a limit took over
                    }
                    passed.clear();
                    sw.advance(spec, p);
                }
            }
        }
        mark_edge_probes(points, &passed);
        // The nodes ran out beyond an unsettled point: the bound lies between.
        match sw.first_unsettled {
            Some(failed) => self.refine_bound(spec, sw.prev, failed, sw.resp_slope, points),
            None => Ok(()),
        }
    }

    /// Bisects between the last good point and a failed load.
    fn refine_bound(
        &mut self,
        spec: &LineSpec,
        good: Point,
        failed_load: f64,
        resp_slope: Option<f64>,
        points: &mut Vec<Point>,
    ) -> Result<(), QsError> {
        let (mut lg, mut lf) = (good.load, failed_load);
        for _ in 0..self.grids.feasibility.bound_refinements {
            let mid = 0.5 * (lg + lf);
            let p = self.run_checked(spec, &good, mid, resp_slope, points)?;
            // Bisection points lie between the last equilibrium and a failure.
            let last = points.len() - 1;
            mark_edge_probes(points, &[last]);
            if p.status == PointStatus::Settled {
                lg = mid;
            } else {
                lf = mid;
            }
        }
        Ok(())
    }

    /// Runs a point of an adaptive sweep from the current equilibrium and
    /// records it; a settled point whose response stopped following the load
    /// from `prev` is outside this map's region (the brakes act) and counts
    /// as infeasible.
    fn run_checked(
        &mut self,
        spec: &LineSpec,
        prev: &Point,
        load: f64,
        resp_slope: Option<f64>,
        points: &mut Vec<Point>,
    ) -> Result<Point, QsError> {
        let sat = self.grids.feasibility.saturation_ratio;
        let mut p = self.run_point(spec, load, None)?;
        if p.status == PointStatus::Settled && !follows(spec, prev, &p, resp_slope, sat) {
            p.status = PointStatus::Infeasible;
        }
        points.push(p);
        Ok(p)
    }
}

/// Marks the unsettled points among `indices` as edge probes.
fn mark_edge_probes(points: &mut [Point], indices: &[usize]) {
    for &i in indices {
        if points[i].status == PointStatus::Unsettled {
            points[i].edge_probe = true;
        }
    }
}

impl Sweep {
    /// Moves on to the equilibrium `p`, updating the slopes.
    fn advance(&mut self, spec: &LineSpec, p: Point) {
        let prev = &self.prev;
        if (p.load - prev.load).abs() > 0.0 {
            self.slope = ((p.key - prev.key) / (p.load - prev.load)).clamp(0.2, 5.0);
            if let Some(r) = spec.response {
                self.resp_slope = Some((p.signals[r] - prev.signals[r]) / (p.load - prev.load));
            }
        }
        self.prev = p;
        self.first_unsettled = None;
    }
}

/// Whether the response signal of `spec` still follows the load from `prev`
/// to `p` (at least `1 − sat` of the slope seen before); always true for lines
/// whose key is the response.
///
/// Away from a zero key the slope of a smooth map changes little between
/// neighbouring nodes, so a drop by more than [`SLOPE_TOL`] means a limit
/// acted within the step; across a zero key (where a transmission's
/// efficiency makes a kink) only a drop below `1 − sat` counts.
fn follows(spec: &LineSpec, prev: &Point, p: &Point, resp_slope: Option<f64>, sat: f64) -> bool {
    match (spec.response, resp_slope) {
        (Some(r), Some(s)) if p.load != prev.load => {
            let actual = (p.signals[r] - prev.signals[r]) / (p.load - prev.load);
            let step = (p.key - prev.key).abs();
            let near_zero = p.key * prev.key <= 0.0 || p.key.abs().min(prev.key.abs()) < step;
            let tol = if near_zero { sat } else { SLOPE_TOL };
            actual * s.signum() >= (1.0 - tol) * s.abs()
        }
        _ => true,
    }
}
