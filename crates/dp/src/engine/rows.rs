//! The row fast path of the backward pass: a run of grid points that differ
//! only along the last continuous dimension ([`crate::Row`]). A row push
//! locates the shared part of one control's next states once, then
//! evaluates the cost-to-go point by point in one tight loop. Every value
//! is computed by the same arithmetic, in the same order, as
//! [`Lookup::eval`] of a single push, so both paths give identical results.

use super::bests::Bests;
#[cfg(target_arch = "x86_64")]
use super::simd::Shape;
use super::{Dim, Edge, Grid, Lookup, Plane, Read, ReadLevel, ReadLine, ReadValue, multilinear};
use crate::{NO_CONTROL, RowSink};

/// The shared part of a row push's next states, located once.
#[derive(Debug, Clone, Copy)]
enum Head {
    /// One continuous dim and no discrete one: nothing is shared.
    Single,
    /// Two continuous dims: the flat index of the lower corner of the first
    /// dim's cell (discrete part included) and that dim's upper weight.
    Plane { base: usize, w0: f64 },
    /// Two continuous dims, the first exactly on a node: the flat index of
    /// that node (discrete part included).
    Node { base: usize },
    /// Any other shape: the flat index of the lower corner of every dim but
    /// the last; their weights are in the sink's scratch `w`.
    General { base: usize },
}

impl Grid {
    /// Locates the head (every continuous dim but the last) and the
    /// discrete part of next states; `None` when outside the grid.
    #[inline(always)]
    fn locate_head(&self, head: &[f64], d: &[u32], w: &mut [f64]) -> Option<Head> {
        if self.dc == 1 && self.dd == 0 {
            return Some(Head::Single);
        }
        let mut base = self.discrete_base(d)?;
        if self.dc == 2 {
            let a = &self.plane[0];
            let (i0, f0) = Self::cell_of(
                self.position_of((head[0] - a.min) * a.inv_step, a.last)?,
                a.n,
            )?;
            let base = base + i0 * a.stride;
            // On a node of the first dim, two of the four corners weigh 0.
            return Some(if f0 == 0.0 {
                Head::Node { base }
            } else if f0 == 1.0 {
                Head::Node {
                    base: base + a.stride,
                }
            } else {
                Head::Plane { base, w0: f0 }
            });
        }
        for j in 0..self.dc - 1 {
            let (i, f) = self.cell(j, head[j])?;
            w[j] = f;
            base += i * self.cstride[j];
        }
        Some(Head::General { base })
    }
}

/// [`Lookup::eval`] in mode `r` at `(head, last)` for [`Head::Plane`]: the second
/// dim and the first one's stride, the head's corner and weight.
#[inline(always)]
fn eval_plane<R: Read>(
    r: R,
    g: &Grid,
    (b, s0): (Dim, usize),
    (base, w0): (usize, f64),
    last: f64,
    feasible_found: bool,
) -> Option<(f64, f64)> {
    let (i1, w1) = Grid::cell_of(g.position_of((last - b.min) * b.inv_step, b.last)?, b.n)?;
    let plane = Plane::new(base + i1 * b.stride, (w0, w1), (s0, b.stride));
    r.combine(&plane, feasible_found)
}

/// [`Lookup::eval`] in mode `r` at `(head, last)` for [`Head::Node`]: the bilinear
/// sum of [`Lookup::eval`] without its two zero-weight corners (adding
/// their `+0.0` terms changes no sum: it is never `-0.0`).
#[inline(always)]
fn eval_node<R: Read>(
    r: R,
    g: &Grid,
    b: Dim,
    base: usize,
    last: f64,
    feasible_found: bool,
) -> Option<(f64, f64)> {
    let (i1, w1) = Grid::cell_of(g.position_of((last - b.min) * b.inv_step, b.last)?, b.n)?;
    r.combine(
        &Edge {
            base: base + i1 * b.stride,
            cw: [1.0 - w1, w1],
            offs: [0, b.stride],
        },
        feasible_found,
    )
}

/// [`Lookup::eval`] in mode `r` at `(head, last)` for [`Head::General`], the head's
/// weights in `w`.
#[inline(always)]
fn eval_general<R: Read>(
    r: R,
    g: &Grid,
    base: usize,
    last: f64,
    w: &mut [f64],
    feasible_found: bool,
) -> Option<(f64, f64)> {
    let j = g.dc - 1;
    let (i, f) = g.cell(j, last)?;
    w[j] = f;
    multilinear(&r, g, base + i * g.cstride[j], w, feasible_found)
}

/// Keeps the [`Best`](super::Best) transition of every point of a row.
pub(crate) struct RowBest<'a> {
    g: &'a Grid,
    lookup: Lookup<'a>,
    w: &'a mut [f64],
    cap: f64,
    /// The best transition per point of the current row.
    pub best: Bests,
    pub evals: u64,
    pub bad: u64,
    /// Whether the CPU runs the AVX2 row loop ([`simd`](super::simd)).
    avx2: bool,
}

impl<'a> RowBest<'a> {
    /// `cap`: stage totals are capped at it (the penalty), `INFINITY` otherwise.
    pub fn new(g: &'a Grid, lookup: Lookup<'a>, w: &'a mut [f64], cap: f64) -> Self {
        Self {
            g,
            lookup,
            w,
            cap,
            best: Bests::default(),
            evals: 0,
            bad: 0,
            avx2: super::simd::avx2(),
        }
    }

    /// The same sink without the AVX2 row loop (its tests' reference).
    #[cfg(test)]
    pub fn scalar_only(mut self) -> Self {
        self.avx2 = false;
        self
    }

    /// Which head a row push from first-dim value `head` and discrete state
    /// `d` has, on a grid of two continuous dims: 0 outside the grid, 1 on
    /// a node ([`Head::Node`]), 2 between nodes (its tests' coverage).
    #[cfg(test)]
    pub fn shape_of(&mut self, head: f64, d: &[u32]) -> usize {
        match self.g.locate_head(&[head], d, self.w) {
            None => 0,
            Some(Head::Node { .. }) => 1,
            Some(_) => 2,
        }
    }

    /// Starts a row of `n` points.
    pub fn reset(&mut self, n: usize) {
        self.best.reset(n);
    }

    /// The shape of the AVX2 row loop for head `h`, `None` where it does
    /// not run (no AVX2, or more than two continuous dims).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn simd_shape(&self, h: Head) -> Option<Shape> {
        if !self.avx2 {
            return None;
        }
        Some(match h {
            Head::Single => Shape::Single,
            Head::Node { base } => Shape::Edge { base },
            Head::Plane { base, w0 } => Shape::Plane {
                base,
                s0: self.g.plane[0].stride,
                w0,
            },
            Head::General { .. } => return None,
        })
    }

    /// [`RowSink::push_row`] in mode `r` with the head located.
    #[inline(always)]
    fn push_read<R: Read>(&mut self, r: R, control: u32, h: Head, last: &[f64], cost: &[f64]) {
        let g = self.g;
        match h {
            Head::Single => {
                let a = g.plane[0];
                self.consider_all(control, last, cost, |x, _, ff| r.single(g, a, x, ff))
            }
            Head::Plane { base, w0 } => {
                let (b, s0) = (g.plane[1], g.plane[0].stride);
                self.consider_all(control, last, cost, |x, _, ff| {
                    eval_plane(r, g, (b, s0), (base, w0), x, ff)
                })
            }
            Head::Node { base } => {
                let b = g.plane[1];
                self.consider_all(control, last, cost, |x, _, ff| {
                    eval_node(r, g, b, base, x, ff)
                })
            }
            Head::General { base } => self.consider_all(control, last, cost, |x, w, ff| {
                eval_general(r, g, base, x, w, ff)
            }),
        }
    }

    /// The row loop: one control's transitions from every point, the
    /// cost-to-go at the last dim's next value `x` given by `eval(x, w)`.
    #[inline(always)]
    fn consider_all(
        &mut self,
        control: u32,
        last: &[f64],
        cost: &[f64],
        eval: impl Fn(f64, &mut [f64], bool) -> Option<(f64, f64)>,
    ) {
        let cap = self.cap;
        let mut evals = 0;
        let mut f = self.best.fields();
        let n = f.level.len();
        let (last, cost) = (&last[..n], &cost[..n]);
        for j in 0..n {
            let c = cost[j];
            if !c.is_finite() {
                continue;
            }
            evals += 1;
            if let Some((lv, ctg)) = eval(last[j], self.w, f.level[j] <= 0.0) {
                f.consider(j, control, lv, c + ctg, cap);
            }
        }
        self.evals += evals;
    }
}

impl RowSink for RowBest<'_> {
    #[inline(always)]
    fn push_row(&mut self, control: u32, head: &[f64], nd: &[u32], last: &[f64], cost: &[f64]) {
        let n = self.best.len();
        if head.len() + 1 != self.g.dc
            || nd.len() != self.g.dd
            || control == NO_CONTROL
            || last.len() != n
            || cost.len() != n
        {
            self.bad += n as u64;
            return;
        }
        let Some(h) = self.g.locate_head(head, nd, self.w) else {
            self.evals += cost.iter().filter(|c| c.is_finite()).count() as u64;
            return;
        };
        // One monomorphic loop per mode and head shape: the dispatch is per
        // row push.
        #[cfg(target_arch = "x86_64")]
        if let (Lookup::Level { v, l }, Some(shape)) = (self.lookup, self.simd_shape(h)) {
            let (r, g, cap) = (ReadLevel { v, l }, self.g, self.cap);
            // SAFETY: `simd_shape` is `Some` only when the CPU has AVX2.
            self.evals += unsafe {
                super::simd::row_level(r, g, shape, &mut self.best, control, (last, cost), cap)
            };
            return;
        }
        match self.lookup {
            Lookup::Level { v, l } => self.push_read(ReadLevel { v, l }, control, h, last, cost),
            Lookup::Penalty { v } => self.push_read(ReadValue { v }, control, h, last, cost),
            Lookup::Line { v, nodes } => {
                self.push_read(ReadLine { v, nodes }, control, h, last, cost)
            }
        }
    }

    #[inline(always)]
    fn push_one(&mut self, point: usize, control: u32, nx: &[f64], nd: &[u32], cost: f64) {
        if nx.len() != self.g.dc || nd.len() != self.g.dd || control == NO_CONTROL {
            self.bad += 1;
            return;
        }
        if point >= self.best.len() {
            self.bad += 1;
            return;
        }
        if !cost.is_finite() {
            return; // not admissible: not an evaluation
        }
        self.evals += 1;
        let ff = self.best.feasible(point);
        if let Some((lv, ctg)) = self.lookup.eval(self.g, nx, nd, self.w, ff) {
            self.best.consider(point, control, lv, cost + ctg, self.cap);
        }
    }
}
