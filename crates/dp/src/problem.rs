//! The problem trait: what the solver needs to know about an optimal-control
//! problem, and nothing about how it is solved.

use crate::{FinalSet, State, StateSpace};

/// Control id reserved for "no admissible control" in stored policies.
pub const NO_CONTROL: u32 = u32::MAX;

/// Receives the feasible transitions a [`Problem`] enumerates from one state.
///
/// The solver implements this; a problem only calls [`push`](Self::push).
/// Implementations are monomorphised into the problem's loop, so pushing is
/// as cheap as an inlined function call.
pub trait TransitionSink {
    /// Reports one admissible control.
    ///
    /// * `control` — a compact id the problem can decode later (the forward
    ///   pass returns these ids); must not be [`NO_CONTROL`].
    /// * `next_continuous` — next continuous state values (off-grid allowed);
    ///   one per continuous dimension.
    /// * `next_discrete` — next discrete indices (exact); one per discrete
    ///   dimension.
    /// * `cost` — the stage cost `g_k(x, u)`; a non-finite cost is treated as
    ///   an infeasible control.
    ///
    /// A next state outside the grid is handled according to
    /// [`OutOfGrid`](crate::OutOfGrid); the order of pushes decides ties (the
    /// first pushed of equal-cost controls wins).
    fn push(&mut self, control: u32, next_continuous: &[f64], next_discrete: &[u32], cost: f64);
}

/// Receives the transitions a [`Problem`] enumerates from a whole [`Row`] of
/// grid points at once ([`Problem::row_transitions`]).
///
/// The solver implements this. A row push hands over one control's
/// transitions from every point of the row: the solver locates the shared
/// part of the next states once and evaluates the cost-to-go point by point
/// in one tight loop, without a call per transition.
pub trait RowSink {
    /// Reports control `control` from every point `j` of the row.
    ///
    /// * `next_head` — next values of every continuous dimension but the
    ///   last, the same for all points of the row.
    /// * `next_discrete` — next discrete indices, the same for all points.
    /// * `next_last[j]` — next value of the last continuous dimension from
    ///   point `j`; one per point.
    /// * `cost[j]` — the stage cost from point `j`; a non-finite cost means
    ///   the control is not admissible there (nothing is pushed for `j`).
    fn push_row(
        &mut self,
        control: u32,
        next_head: &[f64],
        next_discrete: &[u32],
        next_last: &[f64],
        cost: &[f64],
    );

    /// Reports one transition from point `point` of the row, as
    /// [`TransitionSink::push`] does for one state.
    fn push_one(
        &mut self,
        point: usize,
        control: u32,
        next_continuous: &[f64],
        next_discrete: &[u32],
        cost: f64,
    );

    /// A [`TransitionSink`] for point `point` of the row, for code written
    /// state by state.
    fn point(&mut self, point: usize) -> PointSink<'_, Self>
    where
        Self: Sized,
    {
        PointSink { rows: self, point }
    }
}

/// One point of a [`RowSink`] as a [`TransitionSink`] ([`RowSink::point`]).
pub struct PointSink<'s, R: RowSink> {
    rows: &'s mut R,
    point: usize,
}

impl<R: RowSink> TransitionSink for PointSink<'_, R> {
    #[inline(always)]
    fn push(&mut self, control: u32, next_continuous: &[f64], next_discrete: &[u32], cost: f64) {
        self.rows
            .push_one(self.point, control, next_continuous, next_discrete, cost);
    }
}

/// A run of grid points of the backward pass that differ only in their
/// index along the last continuous dimension (consecutive flat indices):
/// what [`Problem::row_transitions`] enumerates from.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    pub(crate) head: &'a [f64],
    pub(crate) head_index: &'a [usize],
    pub(crate) discrete: &'a [u32],
    pub(crate) last: &'a [f64],
    pub(crate) last_first: usize,
}

impl<'a> Row<'a> {
    /// Values of every continuous dimension but the last (shared).
    pub fn head(&self) -> &'a [f64] {
        self.head
    }
    /// Grid indices of every continuous dimension but the last (shared).
    pub fn head_index(&self) -> &'a [usize] {
        self.head_index
    }
    /// Discrete indices (shared).
    pub fn discrete(&self) -> &'a [u32] {
        self.discrete
    }
    /// Values of the last continuous dimension, point by point.
    pub fn last_values(&self) -> &'a [f64] {
        self.last
    }
    /// Grid index along the last continuous dimension of point 0 (point `j`
    /// has index `first_last_index() + j`).
    pub fn first_last_index(&self) -> usize {
        self.last_first
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.last.len()
    }
    /// Whether the row has no points (never, when the solver asks).
    pub fn is_empty(&self) -> bool {
        self.last.is_empty()
    }
}

/// A discrete-time optimal-control problem
///
/// ```text
/// minimise   sum_{k=0}^{N-1} g_k(x_k, u_k)  +  phi(x_N)
/// subject to x_{k+1} = f_k(x_k, u_k),  u_k in U_k(x_k),  x_k in X (the grid box),
///            x_N in the final set (optional hard windows)
/// ```
///
/// The problem enumerates, for a stage `k` and a state `x`, its admissible
/// controls together with the next state and stage cost, by calling
/// [`TransitionSink::push`]. It should prune infeasible controls itself
/// (physical limits, impossible shifts): only what it pushes is considered.
/// The same method is called at grid points (backward recursion) and at
/// off-grid states (forward pass re-optimisation), from several threads.
///
/// Required: [`state_space`](Self::state_space), [`stages`](Self::stages),
/// [`transitions`](Self::transitions). Optional: per-stage preparation,
/// terminal cost, final-state windows, the control-id range.
pub trait Problem: Sync {
    /// Data prepared once per stage and shared (read-only) by all workers of
    /// that stage, e.g. stage-dependent tables indexed by control. Use `()`
    /// when there is nothing to prepare.
    type StageData: Sync + Default;

    /// The state space (grids of the continuous dims, sizes of the discrete
    /// dims). Must not change during a solve.
    fn state_space(&self) -> &StateSpace;

    /// Number of stages `N`; states are defined at `k = 0..=N`.
    fn stages(&self) -> usize;

    /// Called once per stage before any [`transitions`](Self::transitions)
    /// call of that stage (both passes). Default: `StageData::default()`.
    fn prepare_stage(&self, stage: usize) -> Self::StageData {
        let _ = stage;
        Self::StageData::default()
    }

    /// Called once per stage of the forward pass, which asks for the
    /// transitions of one state per stage (usually off the grid). Default:
    /// [`prepare_stage`](Self::prepare_stage). A problem whose stage data
    /// are mostly tables for grid points can leave them out here, as long
    /// as [`transitions`](Self::transitions) gives the same transitions
    /// with either.
    fn prepare_forward_stage(&self, stage: usize) -> Self::StageData {
        self.prepare_stage(stage)
    }

    /// Pushes every admissible transition from `state` at `stage` into `sink`.
    fn transitions<S: TransitionSink>(
        &self,
        stage: usize,
        data: &Self::StageData,
        state: &State<'_>,
        sink: &mut S,
    );

    /// Optional fast path of the backward pass: pushes the transitions of
    /// every point of `row` into `sink` and returns `true`, or returns
    /// `false` without pushing anything to be asked point by point through
    /// [`transitions`](Self::transitions) (the default).
    ///
    /// For each point `j` it must push exactly what `transitions` pushes
    /// from that grid point, in the same order (ties go to the first
    /// pushed), so the result is the same either way. Worth it when the
    /// transitions of a row share work — e.g. every next state but the last
    /// dimension is the same for a control, or tables run along it.
    fn row_transitions<S: RowSink>(
        &self,
        stage: usize,
        data: &Self::StageData,
        row: &Row<'_>,
        sink: &mut S,
    ) -> bool {
        let _ = (stage, data, row, sink);
        false
    }

    /// Terminal cost `phi(x_N)`; must be finite. Default 0.
    fn terminal_cost(&self, state: &State<'_>) -> f64 {
        let _ = state;
        0.0
    }

    /// Hard final-state windows. Default: unconstrained.
    fn final_set(&self) -> FinalSet {
        FinalSet::unconstrained()
    }

    /// Exclusive upper bound of the control ids this problem pushes. When it
    /// is at most 65 535 the policy is stored as `u16` (half the memory).
    /// Default `u32::MAX` (policy stored as `u32`).
    fn control_count(&self) -> u32 {
        u32::MAX
    }
}

/// A problem solved point by point: everything of `P` except its
/// [`Problem::row_transitions`] fast path. Solving both and comparing the
/// results checks a row implementation (they must be identical, bit for bit).
pub struct PointByPoint<'a, P: Problem>(pub &'a P);

impl<P: Problem> Problem for PointByPoint<'_, P> {
    type StageData = P::StageData;
    fn state_space(&self) -> &StateSpace {
        self.0.state_space()
    }
    fn stages(&self) -> usize {
        self.0.stages()
    }
    fn prepare_stage(&self, stage: usize) -> Self::StageData {
        self.0.prepare_stage(stage)
    }
    fn prepare_forward_stage(&self, stage: usize) -> Self::StageData {
        self.0.prepare_forward_stage(stage)
    }
    fn transitions<S: TransitionSink>(
        &self,
        stage: usize,
        data: &Self::StageData,
        state: &State<'_>,
        sink: &mut S,
    ) {
        self.0.transitions(stage, data, state, sink);
    }
    fn terminal_cost(&self, state: &State<'_>) -> f64 {
        self.0.terminal_cost(state)
    }
    fn final_set(&self) -> FinalSet {
        self.0.final_set()
    }
    fn control_count(&self) -> u32 {
        self.0.control_count()
    }
}
