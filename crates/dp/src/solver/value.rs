//! The value function: cost-to-go, level set, boundary lines and the
//! policy of every stage, and their accessors.

use std::ops::Range;

use super::SolveStats;
use crate::engine::{Grid, LineNodes, Lookup};
use crate::{Boundary, FinalSet, NO_CONTROL, Point, Settings, StateSpace};

/// Compact storage of the optimal control id per (stage, grid point).
#[derive(Debug, Clone)]
pub(super) enum PolicyStore {
    U16(Vec<u16>),
    U32(Vec<u32>),
    /// Not kept ([`SolverBuilder::store_policy`](crate::SolverBuilder::store_policy)).
    None,
}

impl PolicyStore {
    pub(super) fn get(&self, i: usize) -> u32 {
        match self {
            PolicyStore::U16(v) => match v[i] {
                u16::MAX => NO_CONTROL,
                c => u32::from(c),
            },
            PolicyStore::U32(v) => v[i],
            PolicyStore::None => NO_CONTROL,
        }
    }
    pub(super) fn put(&mut self, offset: usize, ids: &[u32]) {
        match self {
            // Ids are < control_count <= u16::MAX (checked), NO_CONTROL maps to u16::MAX.
            PolicyStore::U16(v) => {
                for (dst, &c) in v[offset..offset + ids.len()].iter_mut().zip(ids) {
                    *dst = if c == NO_CONTROL { u16::MAX } else { c as u16 };
                }
            }
            PolicyStore::U32(v) => v[offset..offset + ids.len()].copy_from_slice(ids),
            PolicyStore::None => {}
        }
    }
}

/// Result of the backward recursion: the cost-to-go `V_k` on the grid at
/// every stage `k = 0..=N`, the level set or boundary lines when used, and
/// the optimal control id per (stage, grid point).
#[derive(Debug, Clone)]
pub struct ValueFunction {
    pub(super) settings: Settings,
    pub(super) space: StateSpace,
    pub(super) grid: Grid,
    pub(super) final_set: FinalSet,
    pub(super) stages: usize,
    pub(super) values: Vec<f64>,
    pub(super) level: Vec<f64>,
    pub(super) lines: Vec<LineNodes>,
    pub(super) policy: PolicyStore,
    pub(super) stats: SolveStats,
}

impl ValueFunction {
    /// Counters of the backward recursion.
    pub fn stats(&self) -> SolveStats {
        self.stats
    }
    /// Number of stages `N`.
    pub fn stages(&self) -> usize {
        self.stages
    }
    /// The state space solved over.
    pub fn state_space(&self) -> &StateSpace {
        &self.space
    }
    /// Cost-to-go `V_k` at every grid point of stage `k` (flat order of
    /// [`StateSpace`]); `None` for `k > N`.
    pub fn cost_to_go(&self, k: usize) -> Option<&[f64]> {
        self.values.get(self.stage_range(k))
    }
    /// Cost-to-go `V_k` at any state of the grid (interpolated like the
    /// backward pass reads it); `None` outside the grid (unless the solver
    /// clamps to it), for `k > N`, for a point of the wrong shape, or
    /// where the state cannot reach the final set (level-set mode).
    pub fn value_at(&self, k: usize, point: &Point) -> Option<f64> {
        let g = &self.grid;
        if k > self.stages || point.continuous.len() != g.dc || point.discrete.len() != g.dd {
            return None;
        }
        let mut w = vec![0.0; g.dc];
        let (level, value) =
            self.lookup(k)
                .eval(g, &point.continuous, &point.discrete, &mut w, false)?;
        (level <= 0.0 && value.is_finite()).then_some(value)
    }
    /// Level set `L_k` at every grid point (level-set mode only).
    pub fn level_set(&self, k: usize) -> Option<&[f64]> {
        self.level.get(self.stage_range(k))
    }
    /// Boundary lines `(lo_k, hi_k)` (line mode only).
    pub fn boundary_lines(&self, k: usize) -> Option<(f64, f64)> {
        self.lines.get(k).map(|l| (l.lo, l.hi))
    }
    /// Optimal control id at stage `k < N`, grid point `flat`
    /// ([`NO_CONTROL`] where none is admissible); `None` when the policy was
    /// not stored ([`SolverBuilder::store_policy`](crate::SolverBuilder::store_policy)).
    pub fn policy(&self, k: usize, flat: usize) -> Option<u32> {
        let stored = !matches!(self.policy, PolicyStore::None);
        (stored && k < self.stages && flat < self.grid.n_states)
            .then(|| self.policy.get(k * self.grid.n_states + flat))
    }

    /// Where stage `k` lies in the stage-major tables (values, level set).
    fn stage_range(&self, k: usize) -> Range<usize> {
        let s = self.grid.n_states;
        k * s..(k + 1) * s
    }

    /// The cost-to-go of stage `k` as the passes read it.
    /// The cost-to-go of stage `k` as a lookup.
    pub(super) fn lookup(&self, k: usize) -> Lookup<'_> {
        let v = &self.values[self.stage_range(k)];
        match self.settings.boundary {
            Boundary::Penalty { .. } => Lookup::Penalty { v },
            Boundary::LevelSet => Lookup::Level {
                v,
                l: &self.level[self.stage_range(k)],
            },
            Boundary::Line => Lookup::Line {
                v,
                nodes: self.lines[k],
            },
        }
    }
}
