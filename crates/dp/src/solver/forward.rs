//! The forward pass: the optimal trajectory from one initial state, by
//! re-optimising each stage or replaying the stored policy.

use super::{Stage, ValueFunction, cap_of, unreachable_reason};
use crate::engine::ReplaySink;
use crate::space::SNAP;
use crate::{
    Boundary, DpError, FinalViolation, ForwardMode, Infeasibility, NO_CONTROL, Point, Problem,
};

/// The optimal trajectory from one initial state.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Trajectory {
    /// States `x_0 ..= x_N` (`N + 1` entries).
    pub states: Vec<Point>,
    /// Control id applied at each stage (`N` entries).
    pub controls: Vec<u32>,
    /// Stage cost `g_k` of each stage as returned by the problem.
    pub stage_costs: Vec<f64>,
    /// Terminal cost `phi(x_N)`.
    pub terminal_cost: f64,
    /// Sum of the stage costs plus the terminal cost.
    pub total_cost: f64,
    /// Interpolated cost-to-go `V_0(x_0)` (what the backward pass predicted;
    /// includes penalties in [`Boundary::Penalty`] mode).
    pub predicted_cost: f64,
    /// Final windows the trajectory misses (empty when all are met).
    pub final_violations: Vec<FinalViolation>,
    /// Stages at which no control was feasible by the level set and the
    /// least-violating one was applied.
    pub level_infeasible_stages: Vec<usize>,
    /// Stages at which [`ForwardMode::Policy`] fell back to re-optimisation.
    pub policy_fallbacks: usize,
}

impl ValueFunction {
    /// Forward pass from `initial` with the solver's [`ForwardMode`]. The
    /// problem must be the one (or an identical one) that was solved.
    ///
    /// Errors: [`DpError::InvalidProblem`] for an initial state of the wrong
    /// shape or outside the grid, [`DpError::Infeasible`] when the final set
    /// cannot be reached from `initial` or no control is admissible at some
    /// stage.
    pub fn forward<P: Problem>(&self, problem: &P, initial: &Point) -> Result<Trajectory, DpError> {
        let g = &self.grid;
        if problem.stages() != self.stages || problem.state_space() != &self.space {
            return Err(DpError::InvalidProblem {
                reason: "forward pass with a problem other than the one solved".into(),
            });
        }
        if initial.continuous.len() != g.dc || initial.discrete.len() != g.dd {
            return Err(DpError::InvalidProblem {
                reason: format!(
                    "initial state has {} continuous and {} discrete values, the state space {}",
                    initial.continuous.len(),
                    initial.discrete.len(),
                    self.space.describe()
                ),
            });
        }
        let mut w = vec![0.0; g.dc];
        let Some(base) = g.locate(&initial.continuous, &initial.discrete, &mut w) else {
            return Err(DpError::InvalidProblem {
                reason: format!(
                    "initial state {initial:?} lies outside the grid of {}",
                    self.space.describe()
                ),
            });
        };
        self.check_initial(base, &w, initial)?;

        let n = self.stages;
        let mut tr = Trajectory {
            states: Vec::with_capacity(n + 1),
            controls: Vec::with_capacity(n),
            stage_costs: Vec::with_capacity(n),
            terminal_cost: 0.0,
            total_cost: 0.0,
            predicted_cost: g.interp(base, &w, &self.values[..g.n_states]),
            final_violations: Vec::new(),
            level_infeasible_stages: Vec::new(),
            policy_fallbacks: 0,
        };
        let mut cur = initial.clone();
        for k in 0..n {
            let data = problem.prepare_forward_stage(k);
            let state = cur.as_state();
            let replay = match self.settings.forward {
                ForwardMode::Policy => self.replay(problem, k, &data, &cur, &mut w),
                ForwardMode::Reoptimize => None,
            };
            let (id, next, cost) = match replay {
                Some(r) => r,
                None => {
                    tr.policy_fallbacks +=
                        usize::from(self.settings.forward == ForwardMode::Policy);
                    let st = Stage {
                        problem,
                        grid: g,
                        k,
                        data: &data,
                        lookup: self.lookup(k + 1),
                        cap: cap_of(self.settings.boundary),
                    };
                    let sink = st.best::<true>(&mut w, &state);
                    if sink.best.id == NO_CONTROL {
                        return Err(DpError::Infeasible {
                            stage: k,
                            constraint: Infeasibility::NoAdmissibleControl,
                            reason: format!("no admissible control at state {cur:?}"),
                        });
                    }
                    if !sink.best.feasible {
                        tr.level_infeasible_stages.push(k);
                    }
                    (
                        sink.best.id,
                        Point::new(sink.next_x, sink.next_d),
                        sink.stage_cost,
                    )
                }
            };
            tr.controls.push(id);
            tr.stage_costs.push(cost);
            tr.states.push(std::mem::replace(&mut cur, next));
        }
        tr.terminal_cost = problem.terminal_cost(&cur.as_state());
        tr.final_violations = self.final_set.violations(&self.space, &cur.continuous);
        tr.total_cost = tr.stage_costs.iter().sum::<f64>() + tr.terminal_cost;
        tr.states.push(cur);
        Ok(tr)
    }

    /// The stored policy of the nearest grid point, applied at `cur`; `None`
    /// when it is not admissible there (or leads off the grid).
    fn replay<P: Problem>(
        &self,
        problem: &P,
        k: usize,
        data: &P::StageData,
        cur: &Point,
        w: &mut [f64],
    ) -> Option<(u32, Point, f64)> {
        let g = &self.grid;
        let id = self.policy(k, g.nearest(&cur.continuous, &cur.discrete, w)?)?;
        if id == NO_CONTROL {
            return None;
        }
        let mut sink = ReplaySink {
            target: id,
            found: None,
        };
        problem.transitions(k, data, &cur.as_state(), &mut sink);
        let (x, d, c) = sink.found?;
        self.lookup(k + 1).eval(g, &x, &d, w, false)?;
        Some((id, Point::new(x, d), c))
    }

    fn check_initial(&self, base: usize, w: &[f64], x0: &Point) -> Result<(), DpError> {
        let g = &self.grid;
        let failed = match self.settings.boundary {
            Boundary::Penalty { big } => {
                let v = g.interp(base, w, &self.values[..g.n_states]);
                (v >= big).then(|| (Infeasibility::Penalty, format!("every trajectory from the initial state {x0:?} meets the penalty {big} (a constraint or the final window is violated)")))
            }
            Boundary::LevelSet => {
                let l = g.interp(base, w, &self.level[..g.n_states]);
                (l.is_nan() || l > 0.0).then(|| {
                    (
                        Infeasibility::FinalSet,
                        format!(
                            "{} from the initial state {x0:?} (level set {l:.3} > 0)",
                            unreachable_reason(&self.space, &self.final_set)
                                .replace(" from any grid state", "")
                        ),
                    )
                })
            }
            Boundary::Line => {
                let nd = self.lines[0];
                let x = x0.continuous[0];
                let tol = SNAP * self.space.continuous()[0].step();
                (!(x >= nd.lo - tol && x <= nd.hi + tol)).then(|| {
                    (Infeasibility::FinalSet, format!("initial {} = {x} is outside the band [{}, {}] from which the final window can be reached", self.space.continuous()[0].name(), nd.lo, nd.hi))
                })
            }
        };
        match failed {
            Some((constraint, reason)) => Err(DpError::Infeasible {
                stage: 0,
                constraint,
                reason,
            }),
            None => Ok(()),
        }
    }
}
