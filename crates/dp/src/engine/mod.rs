//! The hot path: grid indexing, cost-to-go lookup and the sinks that keep the
//! best transition. Nothing here allocates after construction.

mod bests;
mod rows;
mod simd;
#[cfg(all(test, target_arch = "x86_64"))]
mod simd_tests;

pub(crate) use rows::RowBest;

use crate::space::SNAP;
use crate::{NO_CONTROL, OutOfGrid, StateSpace, TransitionSink};

/// Precomputed indexing data of a [`StateSpace`].
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    pub dc: usize,
    pub dd: usize,
    n: Vec<usize>,
    min: Vec<f64>,
    inv_step: Vec<f64>,
    /// Position of the last node per continuous dim (`n − 1`, as f64).
    last: Vec<f64>,
    values: Vec<Vec<f64>>,
    cstride: Vec<usize>,
    dn: Vec<usize>,
    dstride: Vec<usize>,
    pub n_cont: usize,
    pub n_states: usize,
    corners: Vec<usize>,
    clamp: bool,
    /// Scalar copies of the first two continuous dims (the 2-D fast path).
    plane: [Dim; 2],
}

/// One continuous dimension's indexing data, by value (no indirection).
#[derive(Debug, Clone, Copy, Default)]
struct Dim {
    min: f64,
    inv_step: f64,
    last: f64,
    n: usize,
    stride: usize,
}

/// Per-worker scratch buffers (allocated once per chunk, not per state).
pub(crate) struct Scratch {
    pub idx: Vec<usize>,
    pub x: Vec<f64>,
    pub d: Vec<u32>,
    pub w: Vec<f64>,
}

impl Grid {
    pub fn new(space: &StateSpace, out_of_grid: OutOfGrid) -> Option<Self> {
        let c = space.continuous();
        let n: Vec<usize> = c.iter().map(|a| a.len()).collect();
        let mut cstride = vec![1; n.len()];
        for j in (0..n.len().saturating_sub(1)).rev() {
            cstride[j] = cstride[j + 1] * n[j + 1];
        }
        let dn: Vec<usize> = space.discrete().iter().map(|a| a.len()).collect();
        let mut dstride = vec![1; dn.len()];
        for j in (0..dn.len().saturating_sub(1)).rev() {
            dstride[j] = dstride[j + 1] * dn[j + 1];
        }
        // Positions go through i32 (`cell_of`); such an axis could not be
        // stored anyway.
        if n.iter().any(|&n| n > i32::MAX as usize) {
            return None;
        }
        let n_cont = n.iter().try_fold(1usize, |a, &b| a.checked_mul(b))?;
        let n_states = space.num_states()?;
        let corners = (0..1usize << n.len())
            .map(|cix| {
                (0..n.len())
                    .filter(|j| cix >> j & 1 == 1)
                    .map(|j| cstride[j])
                    .sum()
            })
            .collect();
        let dim = |j: usize| {
            c.get(j).map_or(Dim::default(), |a| Dim {
                min: a.min(),
                inv_step: 1.0 / a.step(),
                last: (n[j] - 1) as f64,
                n: n[j],
                stride: cstride[j],
            })
        };
        let plane = [dim(0), dim(1)];
        Some(Self {
            plane,
            dc: n.len(),
            dd: dn.len(),
            min: c.iter().map(|a| a.min()).collect(),
            inv_step: c.iter().map(|a| 1.0 / a.step()).collect(),
            last: n.iter().map(|&n| (n - 1) as f64).collect(),
            values: c.iter().map(|a| a.values()).collect(),
            n,
            cstride,
            dn,
            dstride,
            n_cont,
            n_states,
            corners,
            clamp: out_of_grid == OutOfGrid::Clamp,
        })
    }

    pub fn scratch(&self) -> Scratch {
        Scratch {
            idx: vec![0; self.dc],
            x: vec![0.0; self.dc],
            d: vec![0; self.dd],
            w: vec![0.0; self.dc],
        }
    }

    /// Number of nodes of the last continuous dim (the length of a row of
    /// consecutive grid points), `None` without continuous dims.
    pub fn last_dim_len(&self) -> Option<usize> {
        self.n.last().copied()
    }

    /// Node values of the last continuous dim (empty without continuous dims).
    pub fn last_values(&self) -> &[f64] {
        self.values.last().map_or(&[], Vec::as_slice)
    }

    /// Grid indices and values of flat point `s`.
    pub fn decode(&self, s: usize, idx: &mut [usize], x: &mut [f64], d: &mut [u32]) {
        let (mut disc, mut cont) = (s / self.n_cont, s % self.n_cont);
        for j in 0..self.dc {
            idx[j] = cont / self.cstride[j];
            cont %= self.cstride[j];
            x[j] = self.values[j][idx[j]];
        }
        for (dj, &stride) in d.iter_mut().zip(&self.dstride) {
            *dj = (disc / stride) as u32;
            disc %= stride;
        }
    }

    /// Position of `x` along continuous dim `j` in grid steps, `None` when
    /// outside the box (unless clamping); snapped onto nodes within [`SNAP`].
    #[inline(always)]
    pub fn position(&self, j: usize, x: f64) -> Option<f64> {
        let t = (x - self.min[j]) * self.inv_step[j];
        self.position_of(t, self.last[j])
    }

    /// [`Grid::position`] from the position `t` in steps and the last node.
    #[inline(always)]
    fn position_of(&self, t: f64, last: f64) -> Option<f64> {
        if t >= 0.0 && t <= last {
            Some(t)
        } else if t < 0.0 && (t >= -SNAP || (self.clamp && t > f64::NEG_INFINITY)) {
            Some(0.0)
        } else if t > last && (t <= last + SNAP || (self.clamp && t < f64::INFINITY)) {
            Some(last)
        } else {
            None
        }
    }

    /// Flat index of the lower interpolation corner of `(x, d)`, with the
    /// weights of the upper corners in `w`; `None` when outside the grid.
    #[inline(always)]
    pub fn locate(&self, x: &[f64], d: &[u32], w: &mut [f64]) -> Option<usize> {
        let mut base = self.discrete_base(d)?;
        for j in 0..self.dc {
            let (i, f) = self.cell(j, x[j])?;
            w[j] = f;
            base += i * self.cstride[j];
        }
        Some(base)
    }

    /// Flat index of the first grid point with discrete indices `d`;
    /// `None` when `d` is outside the discrete axes.
    #[inline(always)]
    fn discrete_base(&self, d: &[u32]) -> Option<usize> {
        let mut base = 0usize;
        for ((&dj, &n), &stride) in d.iter().zip(&self.dn).zip(&self.dstride) {
            if dj as usize >= n {
                return None;
            }
            base += dj as usize * stride;
        }
        Some(base * self.n_cont)
    }

    /// Lower node index and weight of the upper node along dim `j`.
    #[inline(always)]
    fn cell(&self, j: usize, x: f64) -> Option<(usize, f64)> {
        let t = self.position(j, x)?;
        Self::cell_of(t, self.n[j])
    }

    /// [`Grid::cell`] from a position `t` in steps on an axis of `n` nodes.
    #[inline(always)]
    fn cell_of(t: f64, n: usize) -> Option<(usize, f64)> {
        // t >= 0, so truncation is floor (and avoids a libm call); through
        // i32: one instruction each way, where u64 <-> f64 takes several on
        // x86-64 (this was a fifth of a 1-D solve).
        // SAFETY: every caller passes a position from `position_of`, in
        // [0, n − 1] (never NaN), and `Grid::new` refuses axes of more than
        // i32::MAX nodes, so it fits an i32; unchecked, the conversion needs
        // no saturation (max, min, NaN select).
        let i: i32 = unsafe { t.to_int_unchecked() };
        let (mut i, mut f) = (i as usize, t - f64::from(i));
        if f < SNAP {
            f = 0.0;
        } else if f > 1.0 - SNAP {
            i += 1;
            f = 0.0;
        }
        if i + 1 >= n {
            i = n - 2;
            f = 1.0;
        }
        Some((i, f))
    }

    /// [`Grid::locate`] for exactly two continuous dims, with the scalar
    /// copies of their data: the lower corner and the two upper weights.
    #[inline(always)]
    fn locate2(&self, x: &[f64], d: &[u32]) -> Option<(usize, f64, f64)> {
        let base = self.discrete_base(d)?;
        let [a, b] = &self.plane;
        let (i0, f0) = Self::cell_of(self.position_of((x[0] - a.min) * a.inv_step, a.last)?, a.n)?;
        let (i1, f1) = Self::cell_of(self.position_of((x[1] - b.min) * b.inv_step, b.last)?, b.n)?;
        Some((base + i0 * a.stride + i1 * b.stride, f0, f1))
    }

    /// Multilinear interpolation of `a` at a located point. Corners of zero
    /// weight are never read, so an infinite value there does not leak.
    #[inline(always)]
    pub fn interp(&self, base: usize, w: &[f64], a: &[f64]) -> f64 {
        self.interp_by(base, w, |i| a[i])
    }

    /// [`Grid::interp`] of the values `get(i)` of the grid points `i`.
    #[inline(always)]
    pub fn interp_by(&self, base: usize, w: &[f64], get: impl Fn(usize) -> f64) -> f64 {
        if self.dc == 1 {
            // The common case, unrolled.
            let f = w[0];
            return if f == 0.0 {
                get(base)
            } else if f == 1.0 {
                get(base + 1)
            } else {
                (1.0 - f) * get(base) + f * get(base + 1)
            };
        }
        let mut acc = 0.0;
        for (c, &off) in self.corners.iter().enumerate() {
            let mut wt = 1.0;
            for (j, &wj) in w.iter().enumerate() {
                wt *= if c >> j & 1 == 1 { wj } else { 1.0 - wj };
            }
            if wt != 0.0 {
                acc += wt * get(base + off);
            }
        }
        acc
    }

    /// Products of the per-dimension weights for every corner (`dc <= 4`);
    /// returns the number of corners.
    #[inline(always)]
    fn corner_weights(&self, w: &[f64], cw: &mut [f64; 16]) -> usize {
        let nc = 1usize << self.dc;
        cw[0] = 1.0;
        // Corner c's weight is built dimension by dimension (bit j = dim j).
        for (j, &wj) in w.iter().enumerate() {
            let half = 1usize << j;
            for c in 0..half {
                cw[c + half] = cw[c] * wj;
                cw[c] *= 1.0 - wj;
            }
        }
        nc
    }

    /// Nearest grid point of `(x, d)` (for the stored-policy forward mode).
    pub fn nearest(&self, x: &[f64], d: &[u32], w: &mut [f64]) -> Option<usize> {
        let base = self.locate(x, d, w)?;
        Some(
            base + (0..self.dc)
                .filter(|&j| w[j] >= 0.5)
                .map(|j| self.cstride[j])
                .sum::<usize>(),
        )
    }
}

/// Boundary-line nodes of one stage (1-D problems only): the band
/// `[lo, hi]` of states from which the final window is reachable and the
/// optimal cost-to-go on each line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LineNodes {
    pub lo: f64,
    pub hi: f64,
    pub v_lo: f64,
    pub v_hi: f64,
}

/// The cost-to-go of stage `k+1` as seen from stage `k`.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Lookup<'a> {
    Penalty { v: &'a [f64] },
    Level { v: &'a [f64], l: &'a [f64] },
    Line { v: &'a [f64], nodes: LineNodes },
}

impl Lookup<'_> {
    /// `(level, cost-to-go)` at a next state, `None` if infeasible. `level`
    /// is `<= 0` for feasible transitions (always `-1` outside level-set mode).
    #[inline(always)]
    pub fn eval(
        &self,
        g: &Grid,
        x: &[f64],
        d: &[u32],
        w: &mut [f64],
        feasible_found: bool,
    ) -> Option<(f64, f64)> {
        if g.dc == 1 && g.dd == 0 {
            // One continuous state, no discrete: the common small case.
            if let Lookup::Line { v, nodes } = *self {
                return line_eval(g, x[0], v, nodes).map(|val| (-1.0, val));
            }
            let (i, f) = g.cell(0, x[0])?;
            return self.combine(&Lerp { i, f }, feasible_found);
        }
        if g.dc == 2 {
            // Two continuous dims (the HEV's T and soc): the corner weights
            // and sums of the general path below, written out (the same
            // products in the same order of summation).
            let (base, w0, w1) = g.locate2(x, d)?;
            let plane = Plane::new(base, (w0, w1), (g.plane[0].stride, g.plane[1].stride));
            return self.combine(&plane, feasible_found);
        }
        let base = g.locate(x, d, w)?;
        multilinear(self, g, base, w, feasible_found)
    }
}

impl Read for Lookup<'_> {
    /// [`Read::combine`] of the mode's kind.
    #[inline(always)]
    fn combine<I: Interp>(&self, interp: &I, feasible_found: bool) -> Option<(f64, f64)> {
        match *self {
            Lookup::Level { v, l } => ReadLevel { v, l }.combine(interp, feasible_found),
            Lookup::Penalty { v } | Lookup::Line { v, .. } => {
                ReadValue { v }.combine(interp, feasible_found)
            }
        }
    }
}

/// Multilinear interpolation in mode `r` at a located point: lower corner
/// `base`, upper weights `w` of every continuous dim.
#[inline(always)]
fn multilinear<R: Read>(
    r: &R,
    g: &Grid,
    base: usize,
    w: &[f64],
    feasible_found: bool,
) -> Option<(f64, f64)> {
    if g.dc <= 4 {
        // Corner weights once, shared by the level set and the value.
        let mut cw = [0.0f64; 16];
        let nc = g.corner_weights(w, &mut cw);
        return r.combine(
            &Corners {
                base,
                cw: &cw[..nc],
                offs: &g.corners,
            },
            feasible_found,
        );
    }
    r.combine(&Multi { g, base, w }, feasible_found)
}

/// How a stage's cost-to-go is read, as a type: [`Lookup`]'s modes, for
/// code monomorphised on the mode (the row path).
trait Read: Copy {
    /// `(level, value)` from an interpolation of the stored arrays.
    fn combine<I: Interp>(&self, interp: &I, feasible_found: bool) -> Option<(f64, f64)>;

    /// `(level, value)` at `x` on a grid of one continuous dim `a` and no
    /// discrete one ([`Lookup::eval`]'s first case).
    #[inline(always)]
    fn single(&self, g: &Grid, a: Dim, x: f64, feasible_found: bool) -> Option<(f64, f64)> {
        let (i, f) = Grid::cell_of(g.position_of((x - a.min) * a.inv_step, a.last)?, a.n)?;
        self.combine(&Lerp { i, f }, feasible_found)
    }
}

/// Level-set mode: the level set decides feasibility.
#[derive(Clone, Copy)]
struct ReadLevel<'a> {
    v: &'a [f64],
    l: &'a [f64],
}

impl Read for ReadLevel<'_> {
    /// An infinite level (a corner with no admissible control at all) makes
    /// the transition infeasible.
    #[inline(always)]
    fn combine<I: Interp>(&self, interp: &I, feasible_found: bool) -> Option<(f64, f64)> {
        let lv = interp.at(|i| self.l[i]);
        if !lv.is_finite() {
            return None;
        }
        // Once a feasible transition is found, an infeasible one can never
        // be better: its level counts (the level set is the least level),
        // its cost-to-go does not.
        if feasible_found && lv > 0.0 {
            return Some((lv, f64::INFINITY));
        }
        Some((lv, interp.at(|i| self.v[i])))
    }
}

/// Penalty mode: the cost-to-go alone (level −1).
#[derive(Clone, Copy)]
struct ReadValue<'a> {
    v: &'a [f64],
}

impl Read for ReadValue<'_> {
    #[inline(always)]
    fn combine<I: Interp>(&self, interp: &I, _feasible_found: bool) -> Option<(f64, f64)> {
        Some((-1.0, interp.at(|i| self.v[i])))
    }
}

/// Boundary-line mode: the cost-to-go, and on a grid of one dim the band
/// between the boundary lines.
#[derive(Clone, Copy)]
struct ReadLine<'a> {
    v: &'a [f64],
    nodes: LineNodes,
}

impl Read for ReadLine<'_> {
    #[inline(always)]
    fn combine<I: Interp>(&self, interp: &I, feasible_found: bool) -> Option<(f64, f64)> {
        ReadValue { v: self.v }.combine(interp, feasible_found)
    }
    #[inline(always)]
    fn single(&self, g: &Grid, _a: Dim, x: f64, _feasible_found: bool) -> Option<(f64, f64)> {
        line_eval(g, x, self.v, self.nodes).map(|val| (-1.0, val))
    }
}

/// An interpolation at a located point, of the values `get(i)` of grid points `i`.
trait Interp {
    fn at(&self, get: impl Fn(usize) -> f64) -> f64;
}

/// Linear, one dim: lower node `i`, weight `f` of the upper.
struct Lerp {
    i: usize,
    f: f64,
}

impl Interp for Lerp {
    #[inline(always)]
    fn at(&self, get: impl Fn(usize) -> f64) -> f64 {
        let (i, f) = (self.i, self.f);
        if f == 0.0 {
            get(i)
        } else {
            (1.0 - f) * get(i) + f * get(i + 1)
        }
    }
}

/// `N` corners from `base`; corners of zero weight are left out (an
/// infinite value there must not leak), without a branch.
struct Fixed<const N: usize> {
    base: usize,
    cw: [f64; N],
    offs: [usize; N],
}

/// Bilinear: the four corners of a cell in two dims.
type Plane = Fixed<4>;

/// Two corners of a [`Plane`] (the other two weigh 0), summed as it does.
type Edge = Fixed<2>;

impl Plane {
    /// The corners of the cell from `base` with upper weights `(w0, w1)`
    /// along dims of strides `(s0, s1)`.
    #[inline(always)]
    fn new(base: usize, (w0, w1): (f64, f64), (s0, s1): (usize, usize)) -> Self {
        Fixed {
            base,
            cw: [
                (1.0 - w0) * (1.0 - w1),
                w0 * (1.0 - w1),
                (1.0 - w0) * w1,
                w0 * w1,
            ],
            offs: [0, s0, s1, s0 + s1],
        }
    }
}

impl<const N: usize> Interp for Fixed<N> {
    #[inline(always)]
    fn at(&self, get: impl Fn(usize) -> f64) -> f64 {
        let mut acc = 0.0;
        for c in 0..N {
            let term = self.cw[c] * get(self.base + self.offs[c]);
            acc += if self.cw[c] != 0.0 { term } else { 0.0 };
        }
        acc
    }
}

/// Multilinear with precomputed corner weights (up to 4 dims).
struct Corners<'a> {
    base: usize,
    cw: &'a [f64],
    offs: &'a [usize],
}

impl Interp for Corners<'_> {
    #[inline(always)]
    fn at(&self, get: impl Fn(usize) -> f64) -> f64 {
        let mut acc = 0.0;
        for (&wt, &off) in self.cw.iter().zip(self.offs) {
            if wt != 0.0 {
                acc += wt * get(self.base + off);
            }
        }
        acc
    }
}

/// Multilinear in any number of dims ([`Grid::interp_by`]).
struct Multi<'a> {
    g: &'a Grid,
    base: usize,
    w: &'a [f64],
}

impl Interp for Multi<'_> {
    #[inline(always)]
    fn at(&self, get: impl Fn(usize) -> f64) -> f64 {
        self.g.interp_by(self.base, self.w, get)
    }
}

/// Interpolation between grid points inside the band and the two lines.
#[inline]
fn line_eval(g: &Grid, x: f64, v: &[f64], nd: LineNodes) -> Option<f64> {
    let tol = SNAP / g.inv_step[0];
    if !(x >= nd.lo - tol && x <= nd.hi + tol) {
        return None;
    }
    let x = x.clamp(nd.lo, nd.hi);
    let t = g.position(0, x)?;
    let i = (t as usize).min(g.n[0] - 2);
    let (xl, xr) = (g.values[0][i], g.values[0][i + 1]);
    let (pl, vl) = if xl >= nd.lo {
        (xl, v[i])
    } else {
        (nd.lo, nd.v_lo)
    };
    let (pr, vr) = if xr <= nd.hi {
        (xr, v[i + 1])
    } else {
        (nd.hi, nd.v_hi)
    };
    let span = pr - pl;
    let f = if span > 0.0 { (x - pl) / span } else { 0.0 };
    let val = if f <= SNAP {
        vl
    } else if f >= 1.0 - SNAP {
        vr
    } else {
        (1.0 - f) * vl + f * vr
    };
    val.is_finite().then_some(val)
}

/// The best transition found so far from one state: feasible ones (level
/// `<= 0`) first, by total cost; otherwise the least-violating one. Ties
/// keep the first considered. The one home of this rule (both sinks use it).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Best {
    /// Stage cost plus cost-to-go of the best transition (capped).
    pub total: f64,
    /// Level of the best transition.
    pub level: f64,
    pub feasible: bool,
    /// Control id of the best transition, [`NO_CONTROL`] when none.
    pub id: u32,
    /// Least level of all transitions considered (the level set's value).
    pub min_level: f64,
}

impl Best {
    /// Nothing considered yet.
    pub const NONE: Best = Best {
        total: f64::INFINITY,
        level: f64::INFINITY,
        feasible: false,
        id: NO_CONTROL,
        min_level: f64::INFINITY,
    };

    /// Considers a transition of level `lv` and stage cost plus cost-to-go
    /// `sum`, totals capped at `cap`; whether it is the new best.
    #[inline(always)]
    pub fn consider(&mut self, control: u32, lv: f64, sum: f64, cap: f64) -> bool {
        // Comparisons, not f64::min: the same here (`lv` is never NaN, a NaN
        // total takes the cap as min would), without min's NaN handling.
        let total = if sum < cap { sum } else { cap };
        let feasible = lv <= 0.0;
        let better = if feasible {
            !self.feasible || total < self.total
        } else {
            !self.feasible && (lv < self.level || (lv == self.level && total < self.total))
        };
        if lv < self.min_level {
            self.min_level = lv;
        }
        if better {
            self.total = total;
            self.level = lv;
            self.feasible = feasible;
            self.id = control;
        }
        better
    }

    /// The cost-to-go this state gets: the best total, or `cap` when no
    /// transition was admissible.
    #[inline(always)]
    pub fn value(&self, cap: f64) -> f64 {
        if self.id == NO_CONTROL {
            cap
        } else {
            self.total
        }
    }
}

/// Keeps the [`Best`] transition pushed from one state. With `RECORD` it
/// also copies the best next state (forward pass).
pub(crate) struct BestSink<'a, const RECORD: bool> {
    g: &'a Grid,
    lookup: Lookup<'a>,
    w: &'a mut [f64],
    cap: f64,
    pub best: Best,
    pub stage_cost: f64,
    pub next_x: Vec<f64>,
    pub next_d: Vec<u32>,
    pub evals: u64,
    pub bad: u64,
}

impl<'a, const RECORD: bool> BestSink<'a, RECORD> {
    /// `cap`: stage totals are capped at it (the penalty), `INFINITY` otherwise.
    pub fn new(g: &'a Grid, lookup: Lookup<'a>, w: &'a mut [f64], cap: f64) -> Self {
        let (nx, nd) = if RECORD { (g.dc, g.dd) } else { (0, 0) };
        Self {
            g,
            lookup,
            w,
            cap,
            best: Best::NONE,
            stage_cost: f64::NAN,
            next_x: vec![0.0; nx],
            next_d: vec![0; nd],
            evals: 0,
            bad: 0,
        }
    }
    pub fn reset(&mut self) {
        self.best = Best::NONE;
    }
}

impl<const RECORD: bool> TransitionSink for BestSink<'_, RECORD> {
    // Inlined into the problem's loop, the sink's fields stay in registers.
    #[inline(always)]
    fn push(&mut self, control: u32, nx: &[f64], nd: &[u32], cost: f64) {
        if nx.len() != self.g.dc || nd.len() != self.g.dd || control == NO_CONTROL {
            self.bad += 1;
            return;
        }
        if !cost.is_finite() {
            return; // not admissible: not an evaluation
        }
        self.evals += 1;
        let Some((lv, ctg)) = self.lookup.eval(self.g, nx, nd, self.w, self.best.feasible) else {
            return;
        };
        if self.best.consider(control, lv, cost + ctg, self.cap) && RECORD {
            self.stage_cost = cost;
            self.next_x.copy_from_slice(nx);
            self.next_d.copy_from_slice(nd);
        }
    }
}

/// Finds the transition with a given control id (stored-policy replay).
pub(crate) struct ReplaySink {
    pub target: u32,
    pub found: Option<(Vec<f64>, Vec<u32>, f64)>,
}

impl TransitionSink for ReplaySink {
    fn push(&mut self, control: u32, nx: &[f64], nd: &[u32], cost: f64) {
        if control == self.target && self.found.is_none() && cost.is_finite() {
            self.found = Some((nx.to_vec(), nd.to_vec(), cost));
        }
    }
}

/// Extremes of the first continuous next-state value (boundary lines).
pub(crate) struct ExtremeSink {
    pub max: f64,
    pub min: f64,
}

impl TransitionSink for ExtremeSink {
    fn push(&mut self, _control: u32, nx: &[f64], _nd: &[u32], cost: f64) {
        if let Some(&x) = nx.first() {
            if cost.is_finite() && x.is_finite() {
                self.max = self.max.max(x);
                self.min = self.min.min(x);
            }
        }
    }
}
