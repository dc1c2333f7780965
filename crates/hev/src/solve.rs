//! Solving the HEV problem: the solver it is meant for, the backward pass
//! (shared by every initial state), the optimum from one initial state, and
//! the size and time estimate before any map exists.

use capsimo_dp::{Boundary, ForwardMode, MemoryEstimate, Observer, Point, Solver, ValueFunction};
use capsimo_qsmodel::PowertrainMaps;

use crate::error::HevError;
use crate::options::control_count;
use crate::problem::{HevProblem, state_space};
use crate::settings::DpSettings;
use crate::trajectory::PowertrainTrajectory;

/// The solver for the HEV problem: level-set boundary handling (the
/// feasibility edge of the soc grid), forward re-optimisation off the grid
/// (so no stored policy), and the settings' memory limit.
pub fn solver(settings: &DpSettings) -> Result<Solver, capsimo_dp::DpError> {
    Solver::builder()
        .boundary(Boundary::LevelSet)
        .forward(ForwardMode::Reoptimize)
        .store_policy(false)
        .memory_limit_bytes(settings.memory_limit_bytes())
        .build()
}

/// The optimum of one case from one initial state.
#[derive(Clone, Debug, PartialEq)]
pub struct Optimum {
    /// The optimal trajectory per sample.
    pub trajectory: PowertrainTrajectory,
    /// Total DP cost (criterion eq. 6 + terminal term).
    pub cost: f64,
    /// Marginal value of charge at the start, g of fuel per unit soc: the
    /// slope of the cost-to-go in soc at the initial state, divided by the
    /// fuel weight c1 (NaN when c1 = 0 or the slope is not finite). It prices
    /// a soc difference in fuel.
    pub soc_value_g: f64,
}

impl<M: PowertrainMaps> HevProblem<'_, M> {
    /// The backward pass with `solver` (see [`solver`]), reporting progress to
    /// `observer`. Its value function serves every initial state.
    pub fn backward(
        &self,
        solver: &Solver,
        observer: &mut dyn Observer,
    ) -> Result<ValueFunction, capsimo_dp::DpError> {
        solver.backward_observed(self, observer)
    }

    /// The optimum from coolant temperature `coolant_temp0_c` (°C) and the
    /// criterion's initial soc, neutral and engine off, on the value function
    /// of [`HevProblem::backward`].
    pub fn optimum(
        &self,
        value: &ValueFunction,
        coolant_temp0_c: f64,
    ) -> Result<Optimum, HevError> {
        self.optimum_from(value, coolant_temp0_c, self.criterion().soc0)
    }

    /// The optimum from coolant temperature `coolant_temp0_c` (°C) and
    /// `soc0` (1), neutral and engine off, on the value function of
    /// [`HevProblem::backward`] — of this problem or of one whose criterion
    /// has the [same backward pass](crate::Criterion::same_backward).
    pub fn optimum_from(
        &self,
        value: &ValueFunction,
        coolant_temp0_c: f64,
        soc0: f64,
    ) -> Result<Optimum, HevError> {
        let initial = Point::new(vec![coolant_temp0_c, soc0], vec![0, 0]);
        let dp = value.forward(self, &initial)?;
        Ok(Optimum {
            trajectory: self.trajectory(&dp)?,
            cost: dp.total_cost,
            soc_value_g: self.soc_value_g(value, coolant_temp0_c, soc0),
        })
    }

    /// The marginal value of charge at the initial state (see
    /// [`Optimum::soc_value_g`]): a central difference of the cost-to-go
    /// over one soc grid step, g of fuel per unit soc.
    fn soc_value_g(&self, value: &ValueFunction, coolant_temp0_c: f64, soc0: f64) -> f64 {
        let c = self.criterion();
        if c.c1_fuel_per_kg <= 0.0 {
            return f64::NAN;
        }
        let step = self.settings().soc_step();
        let at = |soc: f64| value.value_at(0, &Point::new(vec![coolant_temp0_c, soc], vec![0, 0]));
        match (at(soc0 - step), at(soc0 + step)) {
            (Some(lo), Some(hi)) => (lo - hi) / (2.0 * step) / c.c1_fuel_per_kg * 1000.0,
            _ => f64::NAN,
        }
    }
}

/// Sizes, memory and time of the HEV DP of one case, before any map exists.
#[derive(Clone, Debug, PartialEq)]
pub struct DpEstimate {
    /// Grid points per stage.
    pub states: usize,
    /// Stages (two per sample).
    pub stages: usize,
    /// The solver's memory for this problem (value function, policy,
    /// boundary), from [`Solver::estimate_memory_for`].
    pub memory: MemoryEstimate,
    /// State-control evaluations of the backward pass (an estimate).
    pub evaluations: f64,
    /// Wall time at [`EVALUATIONS_PER_SECOND`], s.
    pub seconds: f64,
}

/// Throughput assumed by [`estimate`], state-control evaluations per second
/// (measured on the reference study on 2 cores).
pub const EVALUATIONS_PER_SECOND: f64 = 1.0e8;

/// Estimates the DP of a powertrain with `gears` forward gears (and an EM2
/// or not) over `samples` intervals.
pub fn estimate(
    settings: &DpSettings,
    gears: u8,
    has_em2: bool,
    samples: usize,
) -> Result<DpEstimate, capsimo_dp::DpError> {
    // Sized with a battery: an upper bound for a plant without one.
    let space = state_space(settings, gears, true)?;
    let states = space.num_states().unwrap_or(usize::MAX);
    let stages = 2 * samples;
    let memory =
        solver(settings)?.estimate_memory_for(&space, stages, control_count(settings, gears));
    // Options per flow-stage state: running engine in gear (EM2 values x torques),
    // stopped engine, series mode; the switch stage tries up to 18 (gear, on) pairs.
    let d = settings;
    let em2 = if has_em2 { d.em2_force_points } else { 1 };
    let running = (em2 * d.ice_torque_points) as f64;
    let series = (d.series_speed_points * d.ice_torque_points) as f64 / (f64::from(gears) + 1.0);
    let per_state = 0.5 * (running + series) + 0.5 * em2 as f64 + 18.0 / 2.0;
    let evaluations = states as f64 * samples as f64 * per_state;
    Ok(DpEstimate {
        states,
        stages,
        memory,
        evaluations,
        seconds: evaluations / EVALUATIONS_PER_SECOND,
    })
}
