//! The HEV problem on a QS model as a [`capsimo_dp::Problem`]: the state
//! space, the two stages per sample and the per-stage tables that make the
//! backward pass cheap.

use capsimo_dp::{
    ContinuousAxis, DiscreteAxis, FinalSet, Problem, State, StateSpace, TransitionSink,
};
use capsimo_qsmodel::{IcePart, PowertrainMaps, QsControl, QsModel, QsResult, QsState};
use rayon::prelude::*;

use crate::criterion::Criterion;
use crate::demand::Demand;
use crate::options::{FlowOption, StageOptions, control_count, stage_options};
use crate::settings::DpSettings;

/// Continuous state dimensions.
pub(crate) const TEMP: usize = 0;
pub(crate) const SOC: usize = 1;

/// Per flow-stage data: the options per (gear, on) and the state-separable
/// tables the backward pass reads at grid points.
#[derive(Default)]
pub struct FlowStage {
    /// `options[gear * 2 + on]`.
    options: Vec<Vec<FlowOption>>,
    /// ICE part per option and temperature grid index (`ice[slot * nT + i]`);
    /// NaN fuel when infeasible. `slot` is the option's position across all lists.
    ice: Vec<IcePart>,
    /// EM1 soc rate blocks: per soc index for a running engine, per
    /// (temperature, soc) index for a dragged one (its drag depends on T).
    em: Vec<f64>,
    /// Start of each option's block in `em` (`u32::MAX`: stopped engine).
    em_index: Vec<u32>,
    /// Offset of each options list in the flattened tables.
    offsets: Vec<usize>,
    /// EM2 soc rate per (EM2 force index, soc index).
    em2: Vec<f64>,
}

/// The HEV energy-management problem of the paper (eqs. 5–10) for one case:
/// a QS model, the cycle's demand, the criterion and the DP settings.
///
/// States `x_q = [T, soc, γ, on]`: coolant temperature (°C) and state of
/// charge are continuous DP dimensions, gear (0 = neutral … G) and engine
/// on/off exact discrete ones. Every sample `k` is a *switch* stage `2k`
/// (choose gear and engine state, cost `(c3·|Δon| + c4·[Δγ ≠ 0])·h`) and a
/// *flow* stage `2k + 1` (the continuous controls with gear and engine state
/// fixed) — see the [crate docs](crate).
pub struct HevProblem<'m, M: PowertrainMaps> {
    qs: QsModel<'m, M>,
    demand: Demand,
    criterion: Criterion,
    settings: DpSettings,
    space: StateSpace,
    temps: Vec<f64>,
    socs: Vec<f64>,
    gears: u8,
    /// Read the per-stage tables at grid points (the fast path); `false`
    /// evaluates the maps directly everywhere (to check the tables).
    pub(crate) use_tables: bool,
}

/// The DP state space of the HEV problem for a powertrain with `gears` forward gears.
pub fn state_space(settings: &DpSettings, gears: u8) -> Result<StateSpace, capsimo_dp::DpError> {
    StateSpace::new(
        vec![
            ContinuousAxis::new(
                "coolant_temp_c",
                settings.coolant_min_c,
                settings.coolant_max_c,
                settings.coolant_points,
            )?,
            ContinuousAxis::new(
                "soc",
                settings.soc_min,
                settings.soc_max,
                settings.soc_points,
            )?,
        ],
        vec![
            DiscreteAxis::new("gear", usize::from(gears) + 1)?,
            DiscreteAxis::new("engine_on", 2)?,
        ],
    )
}

impl<'m, M: PowertrainMaps> HevProblem<'m, M> {
    /// The problem for one case: maps, demand per interval, criterion and settings.
    pub fn new(
        maps: &'m M,
        demand: Demand,
        criterion: Criterion,
        settings: DpSettings,
    ) -> Result<Self, capsimo_dp::DpError> {
        let gears = maps.gears();
        let space = state_space(&settings, gears)?;
        let temps = space.continuous()[TEMP].values();
        let socs = space.continuous()[SOC].values();
        Ok(HevProblem {
            qs: QsModel::new(maps),
            demand,
            criterion,
            settings,
            space,
            temps,
            socs,
            gears,
            use_tables: true,
        })
    }

    /// The demand the problem was built with.
    pub fn demand(&self) -> &Demand {
        &self.demand
    }

    /// The criterion of this problem.
    pub fn criterion(&self) -> &Criterion {
        &self.criterion
    }

    /// The DP settings of this problem.
    pub fn settings(&self) -> &DpSettings {
        &self.settings
    }

    /// The QS model the problem is built on.
    pub fn qs(&self) -> &QsModel<'m, M> {
        &self.qs
    }

    /// Number of samples (intervals) of the cycle; the DP has twice as many stages.
    pub fn samples(&self) -> usize {
        self.demand.len()
    }

    /// Number of forward gears.
    pub fn gears(&self) -> u8 {
        self.gears
    }

    pub(crate) fn options(&self, k: usize) -> StageOptions {
        let d = self
            .demand
            .sample(k)
            .expect("sample index within the cycle");
        stage_options(&self.qs, &self.settings, &d)
    }

    /// The QS result of explicitly given controls in sample `k` at coolant
    /// temperature `coolant_temp_c` (°C) and `soc` — e.g. a rule-based
    /// controller's choice, not one of the DP's gridded options — through
    /// the same QS model ([`QsModel::evaluate`]) the DP's options use.
    /// `None` where the QS model says the controls are infeasible (or `k` is
    /// beyond the cycle).
    pub fn evaluate(
        &self,
        k: usize,
        coolant_temp_c: f64,
        soc: f64,
        control: &QsControl,
    ) -> Option<QsResult> {
        let d = self.demand.sample(k)?;
        self.qs.evaluate(
            &d,
            &QsState {
                coolant_temp_c,
                soc,
            },
            control,
        )
    }

    /// Decodes the flow-stage control `id` applied at (T, soc, γ, on) in
    /// sample `k`, evaluated directly on the maps.
    pub fn decode(&self, k: usize, state: &State<'_>, id: u32) -> Option<QsResult> {
        let options = self.options(k);
        let [gear, on] = [state.discrete()[0], state.discrete()[1]];
        let list = &options.lists[(gear * 2 + on) as usize];
        let o = list.iter().find(|o| o.id == id)?;
        let x = state.continuous();
        self.qs.result(
            &self.demand.sample(k)?,
            &o.point,
            &QsState {
                coolant_temp_c: x[TEMP],
                soc: x[SOC],
            },
        )
    }

    /// The control that a flow-stage option stands for (gear and engine
    /// state from the lists it is in), for evaluating it through the public
    /// QS API.
    #[cfg(test)]
    pub(crate) fn option_control(&self, gear: u8, on: bool, o: &FlowOption) -> QsControl {
        QsControl {
            gear,
            engine_on: on,
            tau_ice_nm: o.point.tau_ice_nm,
            f_em2_n: o.point.f_em2_n,
            omega_s_rad_s: o.point.omega_s_rad_s,
        }
    }

    /// The EM1 soc rate table block of one option.
    fn em1_block(&self, point: &capsimo_qsmodel::OperatingPoint, ice: &[IcePart]) -> Vec<f64> {
        let em1 = |tau_ice: f64, s: f64| {
            self.qs
                .em1_part(point, tau_ice, s)
                .map_or(f64::NAN, |r| r.soc_rate)
        };
        if point.engine_running() {
            // Running engine: τ_EM1 does not depend on T.
            self.socs
                .iter()
                .map(|&s| em1(point.tau_ice_nm, s))
                .collect()
        } else if point.omega_s_rad_s > 0.0 {
            // Dragged engine: τ_EM1 = τ_s − drag(ω, T) depends on T and soc.
            let mut block = Vec::with_capacity(self.temps.len() * self.socs.len());
            for row in ice {
                for &s in &self.socs {
                    block.push(if row.feasible() {
                        em1(row.tau_ice_nm, s)
                    } else {
                        f64::NAN
                    });
                }
            }
            block
        } else {
            Vec::new() // stopped engine: no EM1
        }
    }

    fn flow_stage(&self, k: usize) -> FlowStage {
        let StageOptions { lists, em2_forces } = self.options(k);
        let mut offsets = Vec::with_capacity(lists.len() + 1);
        let mut total = 0;
        for list in &lists {
            offsets.push(total);
            total += list.len();
        }
        offsets.push(total);
        let flat: Vec<&FlowOption> = lists.iter().flatten().collect();
        // The tables are independent per option: build them in parallel.
        let parts: Vec<(Vec<IcePart>, Vec<f64>)> = flat
            .par_iter()
            .map(|o| {
                let ice: Vec<IcePart> = self
                    .temps
                    .iter()
                    .map(|&t| self.qs.ice_part(&o.point, t))
                    .collect();
                let em = self.em1_block(&o.point, &ice);
                (ice, em)
            })
            .collect();
        let mut ice = Vec::with_capacity(total * self.temps.len());
        let mut em = Vec::new();
        let mut em_index = Vec::with_capacity(total);
        for (rows, block) in parts {
            ice.extend(rows);
            em_index.push(if block.is_empty() {
                u32::MAX
            } else {
                em.len() as u32
            });
            em.extend(block);
        }
        let v = self.demand.v_mps[k];
        let mut em2 = Vec::with_capacity(em2_forces.len() * self.socs.len());
        for &f in &em2_forces {
            for &s in &self.socs {
                em2.push(self.qs.em2_soc_rate(v, f, s).unwrap_or(f64::NAN));
            }
        }
        FlowStage {
            options: lists,
            ice,
            em,
            em_index,
            offsets,
            em2,
        }
    }

    /// Switch stage: choose the gear (at most 6 down, 2 up) and engine state
    /// used in this sample.
    fn switch_transitions<S: TransitionSink>(&self, state: &State<'_>, sink: &mut S) {
        let x = state.continuous();
        let (gear, on) = (state.discrete()[0], state.discrete()[1]);
        let c = &self.criterion;
        let h = self.demand.h_s;
        let lo = gear.saturating_sub(6);
        let hi = (gear + 2).min(u32::from(self.gears));
        for next_gear in lo..=hi {
            for next_on in 0..2_u32 {
                let cost = (c.c3_engine_switch * f64::from(next_on.abs_diff(on))
                    + c.c4_gear_shift * f64::from(u8::from(next_gear != gear)))
                    * h;
                sink.push(next_gear * 2 + next_on, x, &[next_gear, next_on], cost);
            }
        }
    }

    fn flow_transitions<S: TransitionSink>(
        &self,
        k: usize,
        data: &FlowStage,
        state: &State<'_>,
        sink: &mut S,
    ) {
        let x = state.continuous();
        let d = state.discrete();
        let slot = (d[0] * 2 + d[1]) as usize;
        let list = &data.options[slot];
        let (temp, soc) = (x[TEMP], x[SOC]);
        let h = self.demand.h_s;
        let c = &self.criterion;
        let penalty = c.soc_window_penalty(soc) * h;
        let grid = if self.use_tables {
            state.grid_index()
        } else {
            None
        };
        let sample = self.demand.sample(k);
        let qs_state = QsState {
            coolant_temp_c: temp,
            soc,
        };
        let mut next = [0.0; 2];
        for (n, o) in list.iter().enumerate() {
            let (fuel, coolant, soc_rate) = match grid {
                Some(idx) if o.point.omega_s_rad_s > 0.0 => {
                    let (i, j) = (idx[TEMP], idx[SOC]);
                    let flat = data.offsets[slot] + n;
                    let ice = data.ice[flat * self.temps.len() + i];
                    let start = data.em_index[flat] as usize;
                    let em1 = if o.point.engine_running() {
                        data.em[start + j]
                    } else {
                        data.em[start + i * self.socs.len() + j]
                    };
                    let em2 = data.em2[usize::from(o.em2_index) * self.socs.len() + j];
                    (
                        ice.fuel_kg_s,
                        ice.coolant_rate_k_s,
                        ice.aux_soc_rate + em1 + em2,
                    )
                }
                _ => match sample
                    .as_ref()
                    .and_then(|sd| self.qs.result(sd, &o.point, &qs_state))
                {
                    Some(f) => (f.fuel_kg_s, f.coolant_rate_k_s, f.soc_rate_per_s),
                    None => continue,
                },
            };
            if !(fuel.is_finite() && soc_rate.is_finite() && coolant.is_finite()) {
                continue;
            }
            // The coolant grid spans the temperatures that matter; beyond its ends
            // the thermostat (top) or the ambient (bottom) holds T, so clamp.
            next[TEMP] = (temp + coolant * h)
                .clamp(self.settings.coolant_min_c, self.settings.coolant_max_c);
            next[SOC] = soc + soc_rate * h;
            sink.push(o.id, &next, d, c.c1_fuel_per_kg * fuel * h + penalty);
        }
    }
}

impl<M: PowertrainMaps> Problem for HevProblem<'_, M> {
    type StageData = FlowStage;

    fn state_space(&self) -> &StateSpace {
        &self.space
    }

    fn stages(&self) -> usize {
        2 * self.samples()
    }

    fn prepare_stage(&self, stage: usize) -> FlowStage {
        if stage % 2 == 0 {
            return FlowStage::default();
        }
        self.flow_stage(stage / 2)
    }

    fn transitions<S: TransitionSink>(
        &self,
        stage: usize,
        data: &FlowStage,
        state: &State<'_>,
        sink: &mut S,
    ) {
        if stage % 2 == 0 {
            self.switch_transitions(state, sink);
        } else {
            self.flow_transitions(stage / 2, data, state, sink);
        }
    }

    fn control_count(&self) -> u32 {
        control_count(&self.settings, self.gears)
    }

    fn terminal_cost(&self, state: &State<'_>) -> f64 {
        self.criterion.terminal_cost(state.continuous()[SOC])
    }

    fn final_set(&self) -> FinalSet {
        let c = &self.criterion;
        FinalSet::unconstrained().with_window(
            SOC,
            c.soc_target() - c.final_soc_tolerance,
            c.soc_target() + c.final_soc_tolerance,
        )
    }
}
