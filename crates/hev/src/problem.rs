//! The HEV problem on a QS model as a [`capsimo_dp::Problem`]: the state
//! space, the two stages per sample and the per-stage tables that make the
//! backward pass cheap.

use capsimo_dp::{
    ContinuousAxis, DiscreteAxis, FinalSet, Problem, Row, RowSink, State, StateSpace,
    TransitionSink,
};
use capsimo_qsmodel::battery::BatteryCurve;
use capsimo_qsmodel::{
    IcePart, PowertrainMaps, QsControl, QsModel, QsResult, QsState, SampleDemand,
};
use rayon::prelude::*;

use crate::criterion::{Criterion, StageWeights};

/// Fuel density assumed without plant facts, kg/m³ (gasoline).
const DEFAULT_FUEL_DENSITY_KG_PER_M3: f64 = 745.0;
use crate::demand::Demand;
use crate::options::{FlowOption, StageOptions, control_count, stage_options};
use crate::settings::DpSettings;

/// Continuous state dimensions.
pub(crate) const TEMP: usize = 0;
pub(crate) const SOC: usize = 1;

/// Which pass of the DP a flow stage is prepared for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Pass {
    /// The backward recursion: at grid points, from tables.
    Backward,
    /// The forward simulation: at off-grid states, evaluated directly.
    Forward,
}

/// Per flow-stage data: the options per (gear, on) and the state-separable
/// tables the backward pass reads at grid points.
#[derive(Default)]
pub struct FlowStage {
    /// `options[gear * 2 + on]`.
    options: Vec<Vec<FlowOption>>,
    /// What an option does at a temperature grid index, for grid points:
    /// list by list, temperature by temperature, option by option (the
    /// options of one state are contiguous), from `offsets[slot] * nT`.
    /// Empty in the forward pass.
    rows: Vec<OptionRow>,
    /// EM1 draws (soc rates 1/s, or W with `f_bat`: [`QsModel::soc_rate`])
    /// per soc index, in rows that [`OptionRow::em1_row`]
    /// points to (one per option for a running engine, one per option and
    /// temperature for a dragged one: its drag depends on T).
    em1: Vec<f64>,
    /// Offset of each options list in the flattened options.
    offsets: Vec<usize>,
    /// EM2 draw (1/s or W) per (EM2 force index, soc index).
    em2: Vec<f64>,
}

/// One option at one temperature grid index: the state-separable parts of
/// its transition.
#[derive(Clone, Copy, Debug)]
struct OptionRow {
    /// The flow part of the stage cost (fuel and weighted engine-out
    /// flows, [`StageWeights::flow_cost_per_s`]) times h; NaN when the
    /// engine cannot do it at this temperature.
    fuel_cost: f64,
    /// Next coolant temperature, °C (clamped to the grid).
    next_temp_c: f64,
    /// Draw of the auxiliary load (1/s or W).
    aux_draw: f64,
    /// Start of the EM1 row in [`FlowStage::em1`]; [`DIRECT`] for an option
    /// evaluated on the maps (a stopped engine: no EM1, aux from soc).
    em1_row: u32,
    /// Start of the EM2 row in [`FlowStage::em2`].
    em2_row: u32,
}

/// [`OptionRow::em1_row`] of options evaluated directly.
const DIRECT: u32 = u32::MAX;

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
    /// The criterion's hard soc bounds, 1 ([`Criterion::hard_soc_bounds`]).
    hard_soc: (f64, f64),
    /// The criterion's flow-linear weights for this plant.
    weights: StageWeights,
    /// Whether any weight is on the soc change (electricity, wear).
    soc_terms: bool,
    /// `f_bat` at each soc grid node, when the QS model adds electrical
    /// powers (empty: the draws are soc rates, eq. 4).
    battery_curves: Vec<BatteryCurve>,
    /// Whether the powertrain has a traction battery. Without one soc is
    /// no state: its axis has the solver's two points, nothing moves along
    /// it, and no soc term (window, terminal cost, final window) applies.
    battery: bool,
    /// Read the per-stage tables at grid points (the fast path); `false`
    /// evaluates the maps directly everywhere (to check the tables).
    pub(crate) use_tables: bool,
}

/// The DP state space of the HEV problem for a powertrain with `gears`
/// forward gears (0: a fixed reduction, one gear value), with or without a
/// traction `battery` (without: a soc axis of two points on which nothing
/// moves, the fewest the solver's axes take).
pub fn state_space(
    settings: &DpSettings,
    gears: u8,
    battery: bool,
) -> Result<StateSpace, capsimo_dp::DpError> {
    let soc_points = if battery { settings.soc_points } else { 2 };
    StateSpace::new(
        vec![
            ContinuousAxis::new(
                "coolant_temp_c",
                settings.coolant_min_c,
                settings.coolant_max_c,
                settings.coolant_points,
            )?,
            ContinuousAxis::new("soc", settings.soc_min, settings.soc_max, soc_points)?,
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
        let parts = maps.parts();
        parts
            .topology(gears)
            .map_err(|reason| capsimo_dp::DpError::InvalidProblem { reason })?;
        let space = state_space(&settings, gears, parts.battery)?;
        let temps = space.continuous()[TEMP].values();
        let socs = space.continuous()[SOC].values();
        let battery_curves = match maps.battery() {
            Some(b) => socs.iter().map(|&s| b.curve(s)).collect(),
            None => Vec::new(),
        };
        Ok(HevProblem {
            battery_curves,
            qs: QsModel::new(maps),
            demand,
            criterion,
            settings,
            space,
            temps,
            socs,
            gears,
            // Without a battery soc never moves, and no bound applies.
            hard_soc: if parts.battery {
                criterion.hard_soc_bounds()
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            },
            weights: criterion.stage_weights(DEFAULT_FUEL_DENSITY_KG_PER_M3, None),
            soc_terms: false,
            battery: parts.battery,
            use_tables: true,
        })
    }

    /// The problem for a plant of fuel density `fuel_density_kg_per_m3`
    /// (kg/m³) and battery `battery`: the criterion's fuel-cost, CO2,
    /// energy-cost and wear terms are weighed with them. (Without it, a
    /// fuel density of 745 kg/m³ and no battery are assumed.)
    pub fn with_plant_facts(
        mut self,
        fuel_density_kg_per_m3: f64,
        battery: Option<capsimo_plant::BatteryFacts>,
    ) -> Self {
        self.weights = self
            .criterion
            .stage_weights(fuel_density_kg_per_m3, battery);
        self.soc_terms = self.battery && self.weights.has_soc_terms();
        self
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

    /// The EM1 draw table block of one option.
    fn em1_block(&self, point: &capsimo_qsmodel::OperatingPoint, ice: &[IcePart]) -> Vec<f64> {
        if point.engine_running() {
            // Running engine: τ_EM1 does not depend on T.
            self.qs.em1_draws(point, point.tau_ice_nm, &self.socs)
        } else if point.omega_s_rad_s > 0.0 {
            // Dragged engine: τ_EM1 = τ_s − drag(ω, T) depends on T and soc.
            let mut block = Vec::with_capacity(self.temps.len() * self.socs.len());
            for row in ice {
                if row.feasible() {
                    block.extend(self.qs.em1_draws(point, row.tau_ice_nm, &self.socs));
                } else {
                    block.extend(self.socs.iter().map(|_| f64::NAN));
                }
            }
            block
        } else {
            Vec::new() // stopped engine: no EM1
        }
    }

    /// The data of flow stage `k` for `pass`: its options, and for the
    /// backward pass the per-option tables for grid points (the forward pass
    /// evaluates its off-grid states directly).
    fn flow_stage(&self, k: usize, pass: Pass) -> FlowStage {
        let StageOptions { lists, em2_forces } = self.options(k);
        if pass == Pass::Forward {
            return FlowStage {
                options: lists,
                ..FlowStage::default()
            };
        }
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
        let (n_temps, n_socs) = (self.temps.len(), self.socs.len());
        let h = self.demand.h_s;
        let mut em1 = Vec::new();
        let mut em1_start = Vec::with_capacity(total);
        for (_, block) in &parts {
            em1_start.push(em1.len());
            em1.extend_from_slice(block);
        }
        let mut rows = Vec::with_capacity(total * n_temps);
        for (slot, list) in lists.iter().enumerate() {
            for (i, &temp) in self.temps.iter().enumerate() {
                for (n, o) in list.iter().enumerate() {
                    let flat = offsets[slot] + n;
                    let ice = &parts[flat].0[i];
                    let em1_row = if o.point.omega_s_rad_s <= 0.0 {
                        DIRECT
                    } else if o.point.engine_running() {
                        em1_start[flat] as u32
                    } else {
                        (em1_start[flat] + i * n_socs) as u32
                    };
                    let usable = ice.fuel_kg_s.is_finite() && ice.coolant_rate_k_s.is_finite();
                    rows.push(OptionRow {
                        fuel_cost: if usable {
                            self.weights
                                .flow_cost_per_s(ice.fuel_kg_s, &ice.engine_out_kg_s)
                                * h
                        } else {
                            f64::NAN
                        },
                        next_temp_c: self.next_temp_c(temp, ice.coolant_rate_k_s),
                        aux_draw: ice.aux_draw,
                        em1_row,
                        em2_row: (usize::from(o.em2_index) * n_socs) as u32,
                    });
                }
            }
        }
        let v = self.demand.v_mps[k];
        let mut em2 = Vec::with_capacity(em2_forces.len() * n_socs);
        for &f in &em2_forces {
            for &s in &self.socs {
                em2.push(self.qs.em2_draw(v, f, s).unwrap_or(f64::NAN));
            }
        }
        FlowStage {
            options: lists,
            rows,
            em1,
            offsets,
            em2,
        }
    }

    /// The next coolant temperature (°C) from `temp_c` at `rate_k_s` (K/s).
    /// The coolant grid spans the temperatures that matter; beyond its ends
    /// the thermostat (top) or the ambient (bottom) holds T, so clamp.
    fn next_temp_c(&self, temp_c: f64, rate_k_s: f64) -> f64 {
        (temp_c + rate_k_s * self.demand.h_s)
            .clamp(self.settings.coolant_min_c, self.settings.coolant_max_c)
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
        let Some(sample) = self.demand.sample(k) else {
            return;
        };
        let h = self.demand.h_s;
        let from = FlowFrom {
            sample,
            state: QsState {
                coolant_temp_c: x[TEMP],
                soc: x[SOC],
            },
            penalty: self.soc_window_penalty(x[SOC]) * h,
            discrete: d,
        };
        match state.grid_index() {
            Some(idx) if self.use_tables && !data.rows.is_empty() => {
                // A grid point: the stage's tables.
                let (i, j) = (idx[TEMP], idx[SOC]);
                let start = data.offsets[slot] * self.temps.len() + i * list.len();
                let rows = &data.rows[start..start + list.len()];
                for (o, row) in list.iter().zip(rows) {
                    if row.em1_row == DIRECT {
                        self.direct_transition(&from, o, sink);
                        continue;
                    }
                    let soc_rate = self.soc_rate_at(
                        j,
                        row.aux_draw
                            + data.em1[row.em1_row as usize + j]
                            + data.em2[row.em2_row as usize + j],
                    );
                    let next = [row.next_temp_c, from.state.soc + soc_rate * h];
                    if !(row.fuel_cost.is_finite()
                        && soc_rate.is_finite()
                        && self.within_hard_bounds(next[SOC]))
                    {
                        continue;
                    }
                    let mut cost = row.fuel_cost + from.penalty;
                    if self.soc_terms {
                        cost += self.weights.soc_cost(from.state.soc, soc_rate * h);
                    }
                    sink.push(o.id, &next, d, cost);
                }
            }
            _ => {
                for o in list {
                    self.direct_transition(&from, o, sink);
                }
            }
        }
    }

    /// The transition of option `o` from `from`, evaluated on the maps (off
    /// the grid, or an option without tables).
    fn direct_transition<S: TransitionSink>(
        &self,
        from: &FlowFrom<'_>,
        o: &FlowOption,
        sink: &mut S,
    ) {
        let Some(f) = self.qs.result(&from.sample, &o.point, &from.state) else {
            return;
        };
        let (fuel, coolant, soc_rate) = (f.fuel_kg_s, f.coolant_rate_k_s, f.soc_rate_per_s);
        if !(fuel.is_finite() && soc_rate.is_finite() && coolant.is_finite()) {
            return;
        }
        let h = self.demand.h_s;
        let next = [
            self.next_temp_c(from.state.coolant_temp_c, coolant),
            from.state.soc + soc_rate * h,
        ];
        if !self.within_hard_bounds(next[SOC]) {
            return;
        }
        let mut cost = self.weights.flow_cost_per_s(fuel, &f.engine_out_kg_s) * h + from.penalty;
        if self.soc_terms {
            cost += self.weights.soc_cost(from.state.soc, soc_rate * h);
        }
        sink.push(o.id, &next, from.discrete, cost);
    }

    /// The criterion's soc-window penalty rate at `soc` (1), per second; 0
    /// without a battery.
    fn soc_window_penalty(&self, soc: f64) -> f64 {
        if self.battery {
            self.criterion.soc_window_penalty(soc)
        } else {
            0.0
        }
    }

    /// The soc rate (1/s) of the draws `draw` at soc grid node `j` (see
    /// [`QsModel::soc_rate`]).
    #[inline]
    fn soc_rate_at(&self, j: usize, draw: f64) -> f64 {
        if self.battery_curves.is_empty() {
            draw
        } else {
            self.battery_curves[j].soc_rate(draw)
        }
    }

    /// Whether a next soc keeps the criterion's hard soc bounds.
    #[inline]
    fn within_hard_bounds(&self, soc: f64) -> bool {
        let (lo, hi) = self.hard_soc;
        soc >= lo && soc <= hi
    }
}

impl<M: PowertrainMaps> HevProblem<'_, M> {
    /// [`HevProblem::switch_transitions`] for a row of socs: the next state
    /// is the point itself, the cost depends only on the shared gear and
    /// engine state.
    fn switch_rows<S: RowSink>(&self, row: &Row<'_>, sink: &mut S) {
        let (gear, on) = (row.discrete()[0], row.discrete()[1]);
        let c = &self.criterion;
        let h = self.demand.h_s;
        let lo = gear.saturating_sub(6);
        let hi = (gear + 2).min(u32::from(self.gears));
        let mut cost = vec![0.0; row.len()];
        for next_gear in lo..=hi {
            for next_on in 0..2_u32 {
                cost.fill(
                    (c.c3_engine_switch * f64::from(next_on.abs_diff(on))
                        + c.c4_gear_shift * f64::from(u8::from(next_gear != gear)))
                        * h,
                );
                sink.push_row(
                    next_gear * 2 + next_on,
                    row.head(),
                    &[next_gear, next_on],
                    row.last_values(),
                    &cost,
                );
            }
        }
    }

    /// [`HevProblem::flow_transitions`] for a row of socs at one coolant
    /// temperature grid index, from the stage's tables: option by option,
    /// the next socs and costs of every point in one loop (the same
    /// arithmetic as the point-by-point path).
    fn flow_rows<S: RowSink>(&self, k: usize, data: &FlowStage, row: &Row<'_>, sink: &mut S) {
        let d = row.discrete();
        let slot = (d[0] * 2 + d[1]) as usize;
        let list = &data.options[slot];
        let Some(sample) = self.demand.sample(k) else {
            return;
        };
        let h = self.demand.h_s;
        let (i, temp_c) = (row.head_index()[TEMP], row.head()[TEMP]);
        let (socs, j0, n) = (row.last_values(), row.first_last_index(), row.len());
        let penalty: Vec<f64> = socs
            .iter()
            .map(|&soc| self.soc_window_penalty(soc) * h)
            .collect();
        let start = data.offsets[slot] * self.temps.len() + i * list.len();
        let rows = &data.rows[start..start + list.len()];
        let (mut next, mut cost) = (vec![0.0; n], vec![0.0; n]);
        for (o, r) in list.iter().zip(rows) {
            if r.em1_row == DIRECT {
                for (jj, (&soc, &penalty)) in socs.iter().zip(&penalty).enumerate() {
                    let from = FlowFrom {
                        sample,
                        state: QsState {
                            coolant_temp_c: temp_c,
                            soc,
                        },
                        penalty,
                        discrete: d,
                    };
                    self.direct_transition(&from, o, &mut sink.point(jj));
                }
                continue;
            }
            if !r.fuel_cost.is_finite() {
                continue;
            }
            let em1 = &data.em1[r.em1_row as usize + j0..][..n];
            let em2 = &data.em2[r.em2_row as usize + j0..][..n];
            let from = RowFrom {
                socs,
                penalty: &penalty,
                em1,
                em2,
            };
            let out = (&mut next[..], &mut cost[..]);
            let step = (r.aux_draw, r.fuel_cost, h);
            if self.battery_curves.is_empty() {
                next_socs_and_costs(&from, |_, d| d, step, self.hard_soc, out);
            } else {
                let c = &self.battery_curves[j0..j0 + n];
                next_socs_and_costs(&from, |j, d| c[j].soc_rate(d), step, self.hard_soc, out);
            }
            if self.soc_terms {
                for j in 0..n {
                    let soc_rate = self.soc_rate_at(j0 + j, r.aux_draw + em1[j] + em2[j]);
                    cost[j] += self.weights.soc_cost(socs[j], soc_rate * h);
                }
            }
            sink.push_row(o.id, &[r.next_temp_c], d, &next, &cost);
        }
    }
}

/// A row's points for [`next_socs_and_costs`]: socs (1), soc-window
/// penalties and the EM1 and EM2 draws (1/s or W) of one option.
struct RowFrom<'a> {
    socs: &'a [f64],
    penalty: &'a [f64],
    em1: &'a [f64],
    em2: &'a [f64],
}

/// One option's next socs and stage costs over a row: the soc rate is
/// `soc_rate(j, draw)` of the auxiliaries' draw `aux` plus EM1's and EM2's
/// at the row's point `j`, over the step `h` (s); the cost `fuel` (the
/// option's flow cost) plus the point's penalty, NaN where the rate is not
/// finite or the next soc leaves the hard bounds `(lo, hi)`. On slices of
/// one length (no bounds checks in the loop).
#[inline]
fn next_socs_and_costs(
    from: &RowFrom<'_>,
    soc_rate: impl Fn(usize, f64) -> f64,
    (aux, fuel, h): (f64, f64, f64),
    (lo, hi): (f64, f64),
    (next, cost): (&mut [f64], &mut [f64]),
) {
    let n = next.len().min(cost.len());
    let (next, cost) = (&mut next[..n], &mut cost[..n]);
    let (socs, penalty) = (&from.socs[..n], &from.penalty[..n]);
    let (em1, em2) = (&from.em1[..n], &from.em2[..n]);
    for j in 0..n {
        let soc_rate = soc_rate(j, aux + em1[j] + em2[j]);
        let x = socs[j] + soc_rate * h;
        next[j] = x;
        let admissible = soc_rate.is_finite() & (x >= lo) & (x <= hi);
        cost[j] = if admissible {
            fuel + penalty[j]
        } else {
            f64::NAN
        };
    }
}

/// The state a flow stage's transitions start from: the sample's demand,
/// the continuous states, the soc-window part of the stage cost and the
/// (unchanged) discrete state.
struct FlowFrom<'a> {
    sample: SampleDemand,
    state: QsState,
    penalty: f64,
    discrete: &'a [u32],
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
        self.flow_stage(stage / 2, Pass::Backward)
    }

    fn prepare_forward_stage(&self, stage: usize) -> FlowStage {
        if stage % 2 == 0 {
            return FlowStage::default();
        }
        self.flow_stage(stage / 2, Pass::Forward)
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

    fn row_transitions<S: RowSink>(
        &self,
        stage: usize,
        data: &FlowStage,
        row: &Row<'_>,
        sink: &mut S,
    ) -> bool {
        if stage % 2 == 0 {
            self.switch_rows(row, sink);
            true
        } else if self.use_tables && !data.rows.is_empty() {
            self.flow_rows(stage / 2, data, row, sink);
            true
        } else {
            false
        }
    }

    fn control_count(&self) -> u32 {
        control_count(&self.settings, self.gears)
    }

    fn terminal_cost(&self, state: &State<'_>) -> f64 {
        if !self.battery {
            return 0.0;
        }
        self.criterion.terminal_cost(state.continuous()[SOC])
    }

    fn final_set(&self) -> FinalSet {
        if !self.battery {
            return FinalSet::unconstrained();
        }
        let (lo, hi) = self.criterion.final_window();
        FinalSet::unconstrained().with_window(SOC, lo, hi)
    }
}
