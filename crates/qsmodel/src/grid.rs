//! Regular grids and the 3-D map type with linear interpolation, bounds and a
//! feasibility mask.
//!
//! Every map of the QS model is a [`Map3`]: a regular grid over two
//! *condition* axes (e.g. shaft speed and coolant temperature) and one *load*
//! axis (e.g. shaft torque), holding `N` outputs per node, the feasibility of
//! each node and, per condition node, the lowest and highest achievable load
//! (the operating region). Lookups are allocation-free and branch-light: the
//! axes carry their inverse spacing, the outputs of a node are contiguous.

use crate::error::QsError;

/// A regular axis `start + i·step`, `i = 0..n` (units: those of the quantity
/// on the axis, named by its owner).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    start: f64,
    step: f64,
    n: usize,
    inv_step: f64,
}

impl Axis {
    /// An axis of `n` nodes from `start` with spacing `step`.
    pub fn new(start: f64, step: f64, n: usize) -> Result<Axis, QsError> {
        if n == 0 || !start.is_finite() || !step.is_finite() || (n > 1 && step <= 0.0) {
            return Err(QsError::Config {
                key: "axis".into(),
                message: format!(
                    "a regular axis needs n >= 1 and step > 0 (start {start}, step {step}, n {n})"
                ),
            });
        }
        let step = if n == 1 { 1.0 } else { step };
        Ok(Axis {
            start,
            step,
            n,
            inv_step: 1.0 / step,
        })
    }

    /// An axis of `n` nodes from `start` to `stop` inclusive.
    pub fn linspace(start: f64, stop: f64, n: usize) -> Result<Axis, QsError> {
        let step = if n > 1 {
            (stop - start) / (n - 1) as f64
        } else {
            1.0
        };
        Axis::new(start, step, n)
    }

    /// First node.
    #[inline]
    pub fn start(&self) -> f64 {
        self.start
    }

    /// Spacing between nodes (1 for a single-node axis).
    #[inline]
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Number of nodes.
    #[inline]
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: an axis has at least one node.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Node `i`.
    #[inline]
    pub fn node(&self, i: usize) -> f64 {
        self.start + i as f64 * self.step
    }

    /// All nodes.
    pub fn nodes(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.node(i)).collect()
    }

    /// Last node.
    #[inline]
    pub fn stop(&self) -> f64 {
        self.node(self.n - 1)
    }

    /// Cell index `i` (so that `x` lies in `[node(i), node(i+1)]`) and the
    /// fraction within the cell, clamped to the axis; `inside` tells whether
    /// `x` was within the axis (up to a relative 1e-9 of a step).
    #[inline]
    pub fn locate(&self, x: f64) -> (usize, f64, bool) {
        let u = (x - self.start) * self.inv_step;
        let last = (self.n - 1) as f64;
        let inside = u >= -1e-9 && u <= last + 1e-9;
        if self.n == 1 {
            return (0, 0.0, inside);
        }
        let uc = u.clamp(0.0, last);
        let i = (uc as usize).min(self.n - 2);
        (i, uc - i as f64, inside)
    }
}

/// A regular 3-D map with `N` outputs per node: axes `[x, y, z]`, where `z`
/// is the load axis (torque or force) whose achievable range depends on
/// `(x, y)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Map3<const N: usize> {
    axes: [Axis; 3],
    /// Outputs per node, index `(ix·ny + iy)·nz + iz`.
    values: Vec<[f64; N]>,
    /// Feasibility per node (same indexing).
    feasible: Vec<bool>,
    /// Lowest achievable `z` per `(x, y)` node, index `ix·ny + iy` (NaN: none).
    lower: Vec<f64>,
    /// Highest achievable `z` per `(x, y)` node (NaN: none).
    upper: Vec<f64>,
}

impl<const N: usize> Map3<N> {
    /// Assembles a map, checking the sizes.
    pub fn new(
        axes: [Axis; 3],
        values: Vec<[f64; N]>,
        feasible: Vec<bool>,
        lower: Vec<f64>,
        upper: Vec<f64>,
    ) -> Result<Self, QsError> {
        let nodes = axes[0].n * axes[1].n * axes[2].n;
        let lines = axes[0].n * axes[1].n;
        if values.len() != nodes
            || feasible.len() != nodes
            || lower.len() != lines
            || upper.len() != lines
        {
            return Err(QsError::Format {
                message: format!(
                    "map sizes do not match its axes: {} values, {} mask, {}/{} bounds for {nodes} nodes",
                    values.len(),
                    feasible.len(),
                    lower.len(),
                    upper.len()
                ),
            });
        }
        Ok(Map3 {
            axes,
            values,
            feasible,
            lower,
            upper,
        })
    }

    /// The axes `[x, y, z]`.
    pub fn axes(&self) -> &[Axis; 3] {
        &self.axes
    }

    /// Outputs of every node, index `(ix·ny + iy)·nz + iz`.
    pub fn values(&self) -> &[[f64; N]] {
        &self.values
    }

    /// Feasibility of every node (same index as [`Map3::values`]).
    pub fn feasible(&self) -> &[bool] {
        &self.feasible
    }

    /// Lowest achievable `z` per `(x, y)` node, index `ix·ny + iy`.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Highest achievable `z` per `(x, y)` node, index `ix·ny + iy`.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Flat index of node `(ix, iy, iz)`.
    #[inline]
    pub fn index(&self, ix: usize, iy: usize, iz: usize) -> usize {
        (ix * self.axes[1].n + iy) * self.axes[2].n + iz
    }

    /// Bilinear weights and line indices of `(x, y)`; `None` outside the axes.
    #[inline]
    fn corners(&self, x: f64, y: f64) -> Option<([usize; 4], [f64; 4])> {
        let (ix, fx, inx) = self.axes[0].locate(x);
        let (iy, fy, iny) = self.axes[1].locate(y);
        if !(inx & iny) {
            return None;
        }
        let ny = self.axes[1].n;
        let ix1 = (ix + 1).min(self.axes[0].n - 1);
        let iy1 = (iy + 1).min(ny - 1);
        let lines = [ix * ny + iy, ix * ny + iy1, ix1 * ny + iy, ix1 * ny + iy1];
        let w = [
            (1.0 - fx) * (1.0 - fy),
            (1.0 - fx) * fy,
            fx * (1.0 - fy),
            fx * fy,
        ];
        Some((lines, w))
    }

    /// Achievable `z` range at `(x, y)` by bilinear interpolation of the
    /// bounds; `(NaN, NaN)` outside the axes or where no line holds data.
    #[inline]
    pub fn bounds(&self, x: f64, y: f64) -> (f64, f64) {
        match self.corners(x, y) {
            Some((lines, w)) => self.bounds_at(&lines, &w),
            None => (f64::NAN, f64::NAN),
        }
    }

    /// [`Map3::bounds`] at located corners.
    #[inline]
    fn bounds_at(&self, lines: &[usize; 4], w: &[f64; 4]) -> (f64, f64) {
        let mut lo = 0.0;
        let mut hi = 0.0;
        for c in 0..4 {
            lo += w[c] * self.lower[lines[c]];
            hi += w[c] * self.upper[lines[c]];
        }
        (lo, hi)
    }

    /// Trilinear interpolation of the outputs at `(x, y, z)`, without the
    /// feasibility check (values beyond the bounds are extrapolated from the
    /// sweep line); `None` outside the axes.
    #[inline]
    pub fn interpolate(&self, x: f64, y: f64, z: f64) -> Option<[f64; N]> {
        let (lines, w) = self.corners(x, y)?;
        self.interpolate_at(&lines, &w, z)
    }

    /// [`Map3::interpolate`] at located corners.
    #[inline]
    fn interpolate_at(&self, lines: &[usize; 4], w: &[f64; 4], z: f64) -> Option<[f64; N]> {
        let (iz, fz, inz) = self.axes[2].locate(z);
        if !inz {
            return None;
        }
        let nz = self.axes[2].n;
        let iz1 = (iz + 1).min(nz - 1);
        let mut out = [0.0; N];
        for c in 0..4 {
            let base = lines[c] * nz;
            let a = &self.values[base + iz];
            let b = &self.values[base + iz1];
            let wa = w[c] * (1.0 - fz);
            let wb = w[c] * fz;
            for o in 0..N {
                out[o] += wa * a[o] + wb * b[o];
            }
        }
        Some(out)
    }

    /// The outputs at `(x, y, z)` if the point lies in the operating region
    /// (within the axes and the interpolated bounds) and every output is
    /// finite; `None` otherwise.
    #[inline]
    pub fn eval(&self, x: f64, y: f64, z: f64) -> Option<[f64; N]> {
        // Located once for the bounds and the outputs.
        let (lines, w) = self.corners(x, y)?;
        let (lo, hi) = self.bounds_at(&lines, &w);
        if !(z >= lo - 1e-9 * (1.0 + lo.abs()) && z <= hi + 1e-9 * (1.0 + hi.abs())) {
            return None;
        }
        let out = self.interpolate_at(&lines, &w, z)?;
        if out.iter().all(|v| v.is_finite()) {
            Some(out)
        } else {
            None
        }
    }
}

/// A 1-D table with `N` outputs per node, linearly interpolated and clamped
/// at the ends (used for the engine-off curves).
#[derive(Clone, Debug, PartialEq)]
pub struct Table1<const N: usize> {
    axis: Axis,
    values: Vec<[f64; N]>,
}

impl<const N: usize> Table1<N> {
    /// A table of one row per node of `axis`.
    pub fn new(axis: Axis, values: Vec<[f64; N]>) -> Result<Self, QsError> {
        if values.len() != axis.n {
            return Err(QsError::Format {
                message: format!("table has {} rows for {} nodes", values.len(), axis.n),
            });
        }
        Ok(Table1 { axis, values })
    }

    /// The axis.
    pub fn axis(&self) -> &Axis {
        &self.axis
    }

    /// One row per node.
    pub fn values(&self) -> &[[f64; N]] {
        &self.values
    }

    /// Linear interpolation at `x`, clamped to the end nodes.
    #[inline]
    pub fn eval(&self, x: f64) -> [f64; N] {
        let (i, f, _) = self.axis.locate(x);
        let j = (i + 1).min(self.axis.n - 1);
        std::array::from_fn(|o| (1.0 - f) * self.values[i][o] + f * self.values[j][o])
    }
}

/// Piecewise-linear interpolation of the points `(xs, ys)` (`xs` strictly
/// increasing) at `x`, extrapolating linearly from the end segments. One point
/// gives a constant; none gives NaN.
pub fn interp_extrapolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    match xs.len() {
        0 => f64::NAN,
        1 => ys[0],
        n => {
            let k = xs.partition_point(|&v| v <= x).clamp(1, n - 1);
            let (x0, x1, y0, y1) = (xs[k - 1], xs[k], ys[k - 1], ys[k]);
            y0 + (y1 - y0) * (x - x0) / (x1 - x0)
        }
    }
}

/// As [`interp_extrapolate`], but beyond the ends the slope is taken over at
/// least `min_span` of `x` (from the end point back to the first point that
/// far away, or the farthest one). Measured points crowd at an operating-region
/// bound (bisection), where a limit already acts; a slope over such a sliver
/// extrapolates wildly, one over a grid step does not.
pub fn interp_extrapolate_spanned(xs: &[f64], ys: &[f64], x: f64, min_span: f64) -> f64 {
    let n = xs.len();
    if n < 2 || (x >= xs[0] && x <= xs[n - 1]) {
        return interp_extrapolate(xs, ys, x);
    }
    let (end, back) = if x < xs[0] {
        let k = (1..n).find(|&k| xs[k] - xs[0] >= min_span).unwrap_or(n - 1);
        (0, k)
    } else {
        let k = (0..n - 1)
            .rev()
            .find(|&k| xs[n - 1] - xs[k] >= min_span)
            .unwrap_or(0);
        (n - 1, k)
    };
    let slope = (ys[end] - ys[back]) / (xs[end] - xs[back]);
    ys[end] + slope * (x - xs[end])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spanned_extrapolation_ignores_slivers_at_the_ends() {
        // A limit bends the last sliver: 0..3 linear (slope 1), then a jump.
        let xs = [0.0, 1.0, 2.0, 3.0, 3.01];
        let ys = [0.0, 1.0, 2.0, 3.0, 4.0];
        // Slope over [2, 3.01]: (4 − 2) / 1.01.
        assert!(
            (interp_extrapolate_spanned(&xs, &ys, 4.01, 1.0) - (4.0 + 2.0 / 1.01)).abs() < 1e-12
        );
        assert!(interp_extrapolate(&xs, &ys, 4.01) > 100.0);
        // Inside and with few points it is the plain interpolation.
        assert_eq!(interp_extrapolate_spanned(&xs, &ys, 1.5, 1.0), 1.5);
        assert_eq!(interp_extrapolate_spanned(&[1.0], &[2.0], 5.0, 1.0), 2.0);
        assert_eq!(interp_extrapolate_spanned(&xs, &ys, -1.0, 1.0), -1.0);
    }

    fn map() -> Map3<2> {
        let ax = Axis::new(0.0, 1.0, 3).unwrap();
        let az = Axis::new(-1.0, 0.5, 5).unwrap();
        let mut values = Vec::new();
        for i in 0..3 {
            for j in 0..3 {
                for k in 0..5 {
                    let (x, y, z) = (ax.node(i), ax.node(j), az.node(k));
                    values.push([x + 2.0 * y + 3.0 * z, x * y]);
                }
            }
        }
        Map3::new(
            [ax, ax, az],
            values,
            vec![true; 45],
            vec![-1.0; 9],
            vec![0.5; 9],
        )
        .unwrap()
    }

    #[test]
    fn trilinear_is_exact_on_linear_data_and_bounds_apply() {
        let m = map();
        let v = m.eval(0.3, 1.7, 0.2).unwrap();
        assert!((v[0] - (0.3 + 3.4 + 0.6)).abs() < 1e-12);
        assert!((v[1] - 0.3 * 1.7).abs() < 1e-12);
        assert!(m.eval(0.3, 1.7, 0.6).is_none());
        assert!(m.eval(2.1, 1.0, 0.0).is_none());
        assert_eq!(m.bounds(1.0, 1.0), (-1.0, 0.5));
        assert!(m.eval(2.0, 2.0, 0.5).is_some());
    }

    #[test]
    fn interpolation_extrapolates_from_end_segments() {
        let xs = [0.0, 1.0, 3.0];
        let ys = [0.0, 2.0, 3.0];
        assert_eq!(interp_extrapolate(&xs, &ys, 2.0), 2.5);
        assert_eq!(interp_extrapolate(&xs, &ys, -1.0), -2.0);
        assert_eq!(interp_extrapolate(&xs, &ys, 5.0), 4.0);
        assert!(interp_extrapolate(&[], &[], 1.0).is_nan());
    }

    #[test]
    fn locate_clamps_and_flags() {
        let a = Axis::linspace(10.0, 20.0, 11).unwrap();
        assert_eq!(a.locate(20.0), (9, 1.0, true));
        assert!(!a.locate(20.5).2);
        let (i, f, _) = a.locate(12.5);
        assert_eq!(i, 2);
        assert!((f - 0.5).abs() < 1e-12);
    }
}
