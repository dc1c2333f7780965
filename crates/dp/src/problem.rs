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
