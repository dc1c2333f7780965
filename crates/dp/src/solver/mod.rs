//! The solver: memory check, backward recursion (parallel over the state
//! grid) and boundary lines; the forward pass is in `forward`, the value
//! function's storage and accessors in `value`.

mod forward;
mod value;

pub use forward::Trajectory;
use value::PolicyStore;
pub use value::ValueFunction;

use std::time::Instant;

use rayon::prelude::*;

use crate::engine::{BestSink, ExtremeSink, Grid, LineNodes, Lookup, RowBest};
use crate::space::SNAP;
use crate::{
    Boundary, DpError, FinalSet, Infeasibility, NO_CONTROL, NoObserver, Observer, Point, Problem,
    Row, Settings, SolverBuilder, State, StateSpace,
};

/// The DP solver: settings plus (optionally) a dedicated thread pool.
///
/// ```no_run
/// # use capsimo_dp::*;
/// # fn demo<P: Problem>(problem: &P, x0: &Point) -> Result<(), DpError> {
/// let solver = Solver::builder().boundary(Boundary::LevelSet).threads(2).build()?;
/// let value = solver.backward(problem)?;     // cost-to-go and policy
/// let traj = value.forward(problem, x0)?;    // optimal trajectory
/// println!("cost {}", traj.total_cost);
/// # Ok(()) }
/// ```
#[derive(Debug)]
pub struct Solver {
    pub(crate) settings: Settings,
    pub(crate) pool: Option<rayon::ThreadPool>,
}

/// Memory the solver would allocate for a problem (see
/// [`Solver::estimate_memory`]). The problem's own data are not included.
#[derive(Debug, Clone, PartialEq)]
pub struct MemoryEstimate {
    /// Estimated bytes (saturating).
    pub bytes: u64,
    /// Description of the grid: stages and state dimensions.
    pub grid: String,
}

/// Counters of a backward recursion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveStats {
    /// State-control evaluations (transitions with a finite stage cost pushed
    /// by the problem; each one is an interpolation of the cost-to-go).
    pub evaluations: u64,
    /// Wall-clock time of the backward recursion, seconds.
    pub seconds: f64,
}

impl SolveStats {
    /// State-control evaluations per second.
    pub fn evaluations_per_second(&self) -> f64 {
        self.evaluations as f64 / self.seconds.max(1e-12)
    }
}

impl Solver {
    /// A builder with the documented defaults.
    pub fn builder() -> SolverBuilder {
        SolverBuilder::default()
    }

    /// The settings in force.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Memory the backward recursion would allocate for `problem`: the
    /// cost-to-go of every stage (f64), the level set (f64, level-set mode),
    /// the policy (u16 or u32) and per-stage buffers.
    pub fn estimate_memory<P: Problem>(&self, problem: &P) -> MemoryEstimate {
        self.estimate_memory_for(
            problem.state_space(),
            problem.stages(),
            problem.control_count(),
        )
    }

    /// [`Solver::estimate_memory`] from the sizes alone: a problem's state
    /// space, its number of stages and its control-id bound
    /// ([`Problem::control_count`]) — e.g. to refuse a grid before the
    /// problem's data exist.
    pub fn estimate_memory_for(
        &self,
        space: &StateSpace,
        stages: usize,
        control_count: u32,
    ) -> MemoryEstimate {
        let n = stages as u64;
        let s = space.num_states().map_or(u64::MAX, |s| s as u64);
        let policy = match (
            self.settings.store_policy,
            control_count <= u32::from(u16::MAX),
        ) {
            (false, _) => 0,
            (true, true) => 2,
            (true, false) => 4,
        };
        let per_state = 8 // values
            + if self.settings.boundary == Boundary::LevelSet { 8 } else { 0 }
            + policy;
        let bytes = s
            .saturating_mul(n.saturating_add(1))
            .saturating_mul(per_state)
            .saturating_add(s.saturating_mul(4)) // stage policy buffer
            .saturating_add(s.saturating_mul(8)); // grid values, scratch
        MemoryEstimate {
            bytes,
            grid: format!("{} stages x {}", n, space.describe()),
        }
    }

    /// Backward recursion without progress reporting.
    pub fn backward<P: Problem>(&self, problem: &P) -> Result<ValueFunction, DpError> {
        self.backward_observed(problem, &mut NoObserver)
    }

    /// Backward recursion `V_k(x) = min_u g_k(x, u) + V_{k+1}(f_k(x, u))`,
    /// `V_N = phi`, over every grid point, reporting progress to `observer`.
    pub fn backward_observed<P: Problem>(
        &self,
        problem: &P,
        observer: &mut dyn Observer,
    ) -> Result<ValueFunction, DpError> {
        let t0 = Instant::now();
        let space = problem.state_space().clone();
        let n = problem.stages();
        if n == 0 {
            return Err(DpError::InvalidProblem {
                reason: "the problem has 0 stages".into(),
            });
        }
        let final_set = problem.final_set();
        let (grid, total) = self.check_problem(problem, &space, &final_set)?;
        let boundary = self.settings.boundary;
        let policy_ids = self.settings.store_policy.then(|| problem.control_count());
        let mut tables = Tables::new(boundary, policy_ids, grid.n_states, n, total);
        terminal_stage(problem, &grid, &space, &final_set, boundary, &mut tables)?;

        observer.backward_started(n, grid.n_states);
        let evaluations = self.stages(problem, &grid, &space, &final_set, &mut tables, observer)?;
        let stats = SolveStats {
            evaluations,
            seconds: t0.elapsed().as_secs_f64(),
        };
        observer.backward_finished(stats.seconds);
        let Tables {
            values,
            level,
            lines,
            policy,
        } = tables;
        Ok(ValueFunction {
            settings: self.settings.clone(),
            space,
            grid,
            final_set,
            stages: n,
            values,
            level,
            lines,
            policy,
            stats,
        })
    }

    /// Checks the problem against the settings (final set, boundary mode,
    /// memory limit) and builds its grid; also the number of stored values
    /// of the whole recursion (`(N + 1) × states`).
    fn check_problem<P: Problem>(
        &self,
        problem: &P,
        space: &StateSpace,
        final_set: &FinalSet,
    ) -> Result<(Grid, usize), DpError> {
        final_set.validate(space)?;
        if self.settings.boundary == Boundary::Line
            && (space.continuous().len() != 1 || !space.discrete().is_empty())
        {
            return Err(DpError::InvalidSettings {
                setting: "boundary",
                reason: format!(
                    "the boundary-line method needs exactly one continuous and no discrete dimension, got {}",
                    space.describe()
                ),
            });
        }
        let est = self.estimate_memory(problem);
        if est.bytes > self.settings.memory_limit_bytes {
            return Err(DpError::MemoryLimit {
                grid: est.grid,
                estimate_bytes: est.bytes,
                limit_bytes: self.settings.memory_limit_bytes,
            });
        }
        let overflow = || DpError::MemoryLimit {
            grid: est.grid.clone(),
            estimate_bytes: u64::MAX,
            limit_bytes: self.settings.memory_limit_bytes,
        };
        let grid = Grid::new(space, self.settings.out_of_grid).ok_or_else(overflow)?;
        let total = grid
            .n_states
            .checked_mul(problem.stages() + 1)
            .ok_or_else(overflow)?;
        Ok((grid, total))
    }

    /// Stages `N − 1` down to 0 of the backward recursion (the terminal
    /// stage `N` filled in); the number of evaluations.
    fn stages<P: Problem>(
        &self,
        problem: &P,
        grid: &Grid,
        space: &StateSpace,
        final_set: &FinalSet,
        t: &mut Tables,
        observer: &mut dyn Observer,
    ) -> Result<u64, DpError> {
        let (n, s) = (problem.stages(), grid.n_states);
        let boundary = self.settings.boundary;
        let cap = cap_of(boundary);
        let chunk = self.chunk_size(s, grid.last_dim_len());
        let mut stage_pol = vec![NO_CONTROL; s];
        let mut evaluations = 0u64;
        for k in (0..n).rev() {
            let data = problem.prepare_stage(k);
            let (cur_v, cur_l, lookup) =
                stage_views(boundary, &mut t.values, &mut t.level, &t.lines, k, s);
            let st = Stage {
                problem,
                grid,
                k,
                data: &data,
                lookup,
                cap,
            };
            let (ev, bad) = self.stage_states(&st, cur_v, cur_l, &mut stage_pol, chunk);
            evaluations += ev;
            if bad > 0 {
                return Err(DpError::InvalidProblem {
                    reason: format!(
                        "stage {k}: {bad} transitions pushed with the wrong number of state values (expected {} continuous, {} discrete) or the reserved control id u32::MAX",
                        grid.dc, grid.dd
                    ),
                });
            }
            t.policy.put(k * s, &stage_pol);
            stage_boundary(&st, boundary, space, final_set, cur_l, &mut t.lines)?;
            observer.stage_done(k, n - k, n);
            if observer.should_stop() {
                return Err(DpError::Stopped {
                    done: n - k,
                    total: n,
                });
            }
        }
        Ok(evaluations)
    }

    /// Grid points per chunk of a stage: about 16 chunks per thread, within
    /// 64..=4096 (fewer points are not worth a task), and whole rows
    /// ([`Problem::row_transitions`]) of `row` points where a row fits.
    fn chunk_size(&self, states: usize, row: Option<usize>) -> usize {
        let threads = if self.settings.parallel {
            self.pool
                .as_ref()
                .map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
        } else {
            1
        };
        let size = (states / (threads * 16)).clamp(64, 4096);
        match row {
            Some(row) if row > 0 && row <= size => size - size % row,
            // Rows split between chunks: whole SIMD steps of the row loop
            // (`engine::simd`) but in each row's last chunk.
            _ => size.next_multiple_of(8),
        }
    }

    /// The parallel state loop of one stage: the best transition of every
    /// grid point into `v` (cost-to-go), `l` (level set, may be empty) and
    /// `p` (control id), chunk by chunk on the pool; the counts of
    /// evaluations and of malformed transitions.
    fn stage_states<P: Problem>(
        &self,
        st: &Stage<'_, P>,
        v: &mut [f64],
        l: &mut [f64],
        p: &mut [u32],
        chunk: usize,
    ) -> (u64, u64) {
        let run = |(ci, (v, l, p)): (usize, Chunk<'_>)| stage_chunk(st, ci * chunk, v, l, p);
        let chunks = split_chunks(v, l, p, chunk);
        match (&self.pool, self.settings.parallel) {
            (_, false) => chunks.into_iter().enumerate().map(run).fold((0, 0), add2),
            (Some(pool), true) => pool.install(|| {
                chunks
                    .into_par_iter()
                    .enumerate()
                    .map(run)
                    .reduce(|| (0, 0), add2)
            }),
            (None, true) => chunks
                .into_par_iter()
                .enumerate()
                .map(run)
                .reduce(|| (0, 0), add2),
        }
    }

    /// Backward recursion followed by the forward pass from `initial`.
    pub fn solve<P: Problem>(
        &self,
        problem: &P,
        initial: &Point,
    ) -> Result<(ValueFunction, Trajectory), DpError> {
        let vf = self.backward(problem)?;
        let tr = vf.forward(problem, initial)?;
        Ok((vf, tr))
    }
}

/// The cap on stage totals: the penalty in penalty mode, none otherwise.
fn cap_of(boundary: Boundary) -> f64 {
    match boundary {
        Boundary::Penalty { big } => big,
        _ => f64::INFINITY,
    }
}

/// The arrays the backward recursion fills, stage by stage.
struct Tables {
    /// Cost-to-go of every stage `0..=N` (flat, stage-major).
    values: Vec<f64>,
    /// Level set of every stage (level-set mode only).
    level: Vec<f64>,
    /// Boundary lines of every stage (line mode only).
    lines: Vec<LineNodes>,
    /// Optimal control id of every stage `0..N`.
    policy: PolicyStore,
}

impl Tables {
    /// The tables of `n` stages over `s` grid points (`total` values), the
    /// policy (when stored: `Some` control-id bound) in u16 when every
    /// control id fits.
    fn new(
        boundary: Boundary,
        control_count: Option<u32>,
        s: usize,
        n: usize,
        total: usize,
    ) -> Self {
        let level = if boundary == Boundary::LevelSet {
            vec![0.0; total]
        } else {
            Vec::new()
        };
        let policy = match control_count {
            None => PolicyStore::None,
            Some(c) if c <= u32::from(u16::MAX) => PolicyStore::U16(vec![u16::MAX; s * n]),
            Some(_) => PolicyStore::U32(vec![NO_CONTROL; s * n]),
        };
        let no_line = LineNodes {
            lo: 0.0,
            hi: 0.0,
            v_lo: f64::INFINITY,
            v_hi: f64::INFINITY,
        };
        let lines = vec![no_line; if boundary == Boundary::Line { n + 1 } else { 0 }];
        Tables {
            values: vec![0.0; total],
            level,
            lines,
            policy,
        }
    }
}

/// Terminal stage `N`: `V_N = phi` on the grid (with the final set by the
/// boundary mode: penalty, level set or infinite outside), and in line mode
/// the boundary lines of the final window.
fn terminal_stage<P: Problem>(
    problem: &P,
    grid: &Grid,
    space: &StateSpace,
    final_set: &FinalSet,
    boundary: Boundary,
    t: &mut Tables,
) -> Result<(), DpError> {
    let (n, s) = (problem.stages(), grid.n_states);
    let mut sc = grid.scratch();
    for i in 0..s {
        grid.decode(i, &mut sc.idx, &mut sc.x, &mut sc.d);
        let st = State::on_grid(&sc.x, &sc.d, &sc.idx, i);
        let phi = problem.terminal_cost(&st);
        if !phi.is_finite() {
            return Err(DpError::InvalidProblem {
                reason: format!(
                    "terminal cost {phi} at grid point {i} is not finite (use final_set for hard constraints)"
                ),
            });
        }
        let lv = final_set.level(space, &sc.x);
        t.values[n * s + i] = match boundary {
            Boundary::Penalty { big } => (phi + if lv > 0.0 { big } else { 0.0 }).min(big),
            Boundary::LevelSet => {
                t.level[n * s + i] = lv;
                phi
            }
            Boundary::Line => {
                if lv <= 0.0 {
                    phi
                } else {
                    f64::INFINITY
                }
            }
        };
    }
    if boundary == Boundary::Line {
        t.lines[n] = terminal_line(problem, space, final_set);
    }
    Ok(())
}

/// The boundary lines of stage `N`: the final window within the axis.
fn terminal_line<P: Problem>(problem: &P, space: &StateSpace, final_set: &FinalSet) -> LineNodes {
    let ax = &space.continuous()[0];
    let (lo, hi) = final_set
        .windows()
        .iter()
        .fold((ax.min(), ax.max()), |(a, b), &(_, lo, hi)| {
            (a.max(lo), b.min(hi))
        });
    let phi = |x: f64| problem.terminal_cost(&State::new(&[x], &[]));
    LineNodes {
        lo,
        hi,
        v_lo: phi(lo),
        v_hi: phi(hi),
    }
}

/// The outputs of stage `k` (cost-to-go, level set: empty outside
/// level-set mode) and the cost-to-go of stage `k + 1` as the stage reads it.
fn stage_views<'a>(
    boundary: Boundary,
    values: &'a mut [f64],
    level: &'a mut [f64],
    lines: &[LineNodes],
    k: usize,
    s: usize,
) -> (&'a mut [f64], &'a mut [f64], Lookup<'a>) {
    let (head, next_v) = values.split_at_mut((k + 1) * s);
    let cur_v = &mut head[k * s..];
    let next_v = &next_v[..s];
    let (cur_l, lookup) = match boundary {
        Boundary::Penalty { .. } => (&mut [][..], Lookup::Penalty { v: next_v }),
        Boundary::LevelSet => {
            let (lh, lt) = level.split_at_mut((k + 1) * s);
            (
                &mut lh[k * s..],
                Lookup::Level {
                    v: next_v,
                    l: &lt[..s],
                },
            )
        }
        Boundary::Line => (
            &mut [][..],
            Lookup::Line {
                v: next_v,
                nodes: lines[k + 1],
            },
        ),
    };
    (cur_v, cur_l, lookup)
}

/// The final set after stage `st.k`: in level-set mode some grid point must
/// still reach it, in line mode the stage's boundary lines are found (and
/// must enclose a band).
fn stage_boundary<P: Problem>(
    st: &Stage<'_, P>,
    boundary: Boundary,
    space: &StateSpace,
    final_set: &FinalSet,
    cur_l: &[f64],
    lines: &mut [LineNodes],
) -> Result<(), DpError> {
    let k = st.k;
    let unreachable = || DpError::Infeasible {
        stage: k,
        constraint: Infeasibility::FinalSet,
        reason: unreachable_reason(space, final_set),
    };
    match boundary {
        Boundary::LevelSet if !cur_l.iter().any(|&l| l <= 0.0) => Err(unreachable()),
        Boundary::Line => {
            lines[k] = boundary_line(st, space, lines[k + 1]).ok_or_else(unreachable)?;
            Ok(())
        }
        _ => Ok(()),
    }
}

/// Everything one stage of either pass needs: the problem, its prepared
/// stage data, and the cost-to-go of the next stage.
struct Stage<'a, P: Problem> {
    problem: &'a P,
    grid: &'a Grid,
    k: usize,
    data: &'a P::StageData,
    lookup: Lookup<'a>,
    /// Stage totals are capped at this (the penalty), `INFINITY` otherwise.
    cap: f64,
}

impl<'a, P: Problem> Stage<'a, P> {
    /// The best transition from `state`.
    fn best<const RECORD: bool>(
        &self,
        w: &'a mut [f64],
        state: &State<'_>,
    ) -> BestSink<'a, RECORD> {
        let mut sink = BestSink::<RECORD>::new(self.grid, self.lookup, w, self.cap);
        self.problem
            .transitions(self.k, self.data, state, &mut sink);
        sink
    }
}

fn add2(a: (u64, u64), b: (u64, u64)) -> (u64, u64) {
    (a.0 + b.0, a.1 + b.1)
}

type Chunk<'a> = (&'a mut [f64], &'a mut [f64], &'a mut [u32]);

/// Splits a stage's outputs into matching chunks (`l` may be empty).
fn split_chunks<'a>(
    mut v: &'a mut [f64],
    mut l: &'a mut [f64],
    mut p: &'a mut [u32],
    size: usize,
) -> Vec<Chunk<'a>> {
    let mut out = Vec::with_capacity(v.len() / size + 1);
    while !v.is_empty() {
        let m = size.min(v.len());
        let (va, vb) = v.split_at_mut(m);
        let (pa, pb) = p.split_at_mut(m);
        let (la, lb) = l.split_at_mut(m.min(l.len()));
        out.push((va, la, pa));
        (v, l, p) = (vb, lb, pb);
    }
    out
}

/// One chunk of one stage of the backward recursion: every grid point's
/// minimum is computed independently, so the result does not depend on how
/// the stage is split between threads. Runs of points along the last
/// continuous dim are offered to the problem as rows
/// ([`Problem::row_transitions`]); point by point otherwise.
fn stage_chunk<P: Problem>(
    st: &Stage<'_, P>,
    start: usize,
    v: &mut [f64],
    l: &mut [f64],
    p: &mut [u32],
) -> (u64, u64) {
    let grid = st.grid;
    let mut sc = grid.scratch();
    let mut w_row = sc.w.clone();
    let mut sink = BestSink::<false>::new(grid, st.lookup, &mut sc.w, st.cap);
    let mut rows = RowBest::new(grid, st.lookup, &mut w_row, st.cap);
    let run_len = grid.last_dim_len();
    let mut off = 0;
    while off < v.len() {
        let i = start + off;
        // The run of points from `i` that share every index but the last
        // continuous one (1 without continuous dims).
        let n = run_len.map_or(1, |len| (len - i % len).min(v.len() - off));
        grid.decode(i, &mut sc.idx, &mut sc.x, &mut sc.d);
        let dc = grid.dc;
        let row_done = dc > 0 && {
            let last_first = sc.idx[dc - 1];
            let row = Row {
                head: &sc.x[..dc - 1],
                head_index: &sc.idx[..dc - 1],
                discrete: &sc.d,
                last: &grid.last_values()[last_first..last_first + n],
                last_first,
            };
            rows.reset(n);
            st.problem.row_transitions(st.k, st.data, &row, &mut rows)
        };
        for j in 0..n {
            let best = if row_done {
                rows.best.get(j)
            } else {
                if j > 0 {
                    grid.decode(i + j, &mut sc.idx, &mut sc.x, &mut sc.d);
                }
                sink.reset();
                st.problem.transitions(
                    st.k,
                    st.data,
                    &State::on_grid(&sc.x, &sc.d, &sc.idx, i + j),
                    &mut sink,
                );
                sink.best
            };
            v[off + j] = best.value(st.cap);
            p[off + j] = best.id;
            if let Some(lo) = l.get_mut(off + j) {
                *lo = best.min_level;
            }
        }
        off += n;
    }
    (sink.evals + rows.evals, sink.bad + rows.bad)
}

fn unreachable_reason(space: &StateSpace, fs: &FinalSet) -> String {
    if fs.windows().is_empty() {
        return "no grid point has an admissible control".into();
    }
    let w: Vec<String> = fs
        .windows()
        .iter()
        .map(|&(d, lo, hi)| format!("{} in [{lo}, {hi}]", space.continuous()[d].name()))
        .collect();
    format!(
        "the final-state window {} cannot be reached from any grid state",
        w.join(", ")
    )
}

/// Boundary lines of stage `k` from those of `k+1`: `lo_k` is where the
/// largest reachable next state meets `lo_{k+1}`, `hi_k` where the smallest
/// meets `hi_{k+1}` (bisection on the problem's own transitions). `None` when
/// the band is empty.
fn boundary_line<P: Problem>(
    st: &Stage<'_, P>,
    space: &StateSpace,
    next: LineNodes,
) -> Option<LineNodes> {
    let ax = &space.continuous()[0];
    let extremes = |x: f64| {
        let mut s = ExtremeSink {
            max: f64::NEG_INFINITY,
            min: f64::INFINITY,
        };
        st.problem
            .transitions(st.k, st.data, &State::new(&[x], &[]), &mut s);
        s
    };
    let reaches_lo = |x: f64| extremes(x).max >= next.lo;
    let below_hi = |x: f64| extremes(x).min <= next.hi;
    let step = ax.step();
    let tol = 0.1 * SNAP * step;
    // Finds the boundary between `f_end` (predicate false) and `t_end` (true).
    let boundary = |mut f_end: f64, mut t_end: f64, pred: &dyn Fn(f64) -> bool| {
        while (t_end - f_end).abs() > tol {
            let m = 0.5 * (f_end + t_end);
            if pred(m) {
                t_end = m;
            } else {
                f_end = m;
            }
        }
        t_end
    };
    // The end of the band on the side of axis end `a`: `a` itself where
    // `pred` holds, else the boundary towards the other end `b`; `None` when
    // `pred` holds at neither end.
    let band_end = |a: f64, b: f64, pred: &dyn Fn(f64) -> bool| {
        if pred(a) {
            Some(a)
        } else if pred(b) {
            Some(boundary(a, b, pred))
        } else {
            None
        }
    };
    let lo = band_end(ax.min(), ax.max(), &reaches_lo)?;
    let hi = band_end(ax.max(), ax.min(), &below_hi)?;
    if lo > hi {
        return None;
    }
    let mut w = [0.0];
    let mut cost_at = |x: f64| st.best::<false>(&mut w, &State::new(&[x], &[])).best.total;
    // A line within snapping distance of a grid node is put on the node (so
    // grid-aligned problems stay exact), unless the node is infeasible.
    let mut snapped = |x: f64| {
        let node = ax.value(
            ((x - ax.min()) / step)
                .round()
                .clamp(0.0, (ax.len() - 1) as f64) as usize,
        );
        let v_node = if (node - x).abs() <= SNAP * step {
            cost_at(node)
        } else {
            f64::INFINITY
        };
        if v_node.is_finite() {
            (node, v_node)
        } else {
            (x, cost_at(x))
        }
    };
    let ((lo, v_lo), (hi, v_hi)) = (snapped(lo), snapped(hi));
    Some(LineNodes { lo, hi, v_lo, v_hi })
}
