//! The sweep lines of each map: what a line holds, which load it sweeps
//! over which nodes, and how the lines of a map are laid out.

use capsimo_plant::Enables;

use super::MapGenerator;
use super::signals::TAU_S;
use crate::grid::Axis;
use crate::maps::MapKind;

/// Which load input a line sweeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Load {
    /// `tau_load` on the shaft; key `τ_s − key_offset`.
    Shaft,
    /// `F_load` at the wheels; key `F_veh`.
    Wheel,
}

/// The operating condition a line holds while it sweeps its load.
#[derive(Clone, Copy, Debug)]
pub(super) struct Hold {
    /// Gear held (0: neutral).
    pub gear: u8,
    /// Demanded vehicle speed, m/s.
    pub v_dem: f64,
    /// Held state of charge.
    pub soc: f64,
    /// Held coolant temperature, °C.
    pub temp_c: f64,
    /// Shaft speed held through `split.shaft_speed_rad_s` with the vehicle
    /// standing, rad/s: the lines of `f_ICE` and `f_EM1` of a plant without
    /// a gearbox, whose shaft no gear ties to the wheels. `None`: the speed
    /// is the vehicle's, `v_dem`.
    pub shaft_rad_s: Option<f64>,
}

impl Hold {
    /// The held speed as measured in `obs` and its target: the shaft's
    /// (rad/s) for a shaft-held line, else the vehicle's (m/s).
    pub fn speed(&self, obs: &capsimo_plant::Observation) -> (f64, f64) {
        match self.shaft_rad_s {
            Some(w) => (obs.omega_s_rad_s, w),
            None => (obs.v_veh_mps, self.v_dem),
        }
    }
}

/// One sweep line.
#[derive(Clone, Debug)]
pub(super) struct LineSpec {
    pub map: MapKind,
    pub index: usize,
    pub label: String,
    pub enables: Enables,
    pub hold: Hold,
    pub load: Load,
    /// Subtracted from the measured `τ_s` to form the key (the ICE drag for f_EM1).
    pub key_offset: f64,
    /// Load-axis nodes (ascending); empty: only the zero-load point.
    pub nodes: Vec<f64>,
    /// A signal other than the key that must keep following the load
    /// (`τ_s` of `f_trn`: when it stops, the brakes took over).
    pub response: Option<usize>,
    /// `false`: skip the line (no gear realises the speed, no drag known).
    pub runnable: bool,
    /// The first point may move away from zero load when the plant cannot
    /// hold the speed there (see `Worker::first_point`): lines of one
    /// electric machine holding the speed alone (`f_EM1`, `f_EM2`), whose
    /// zero-load point fails where the machine cannot carry the road load
    /// (and, for EM1, the engine's drag) although smaller torques are within
    /// its reach. Not `f_trn`, whose zero-load failures are shaft speeds
    /// beyond the engine's (fuel cut), nor `f_ICE`.
    pub move_start: bool,
}

impl LineSpec {
    /// A runnable line keyed by the load's own measure (no offset, no
    /// response signal) that starts at zero load.
    fn new(
        map: MapKind,
        index: usize,
        label: String,
        enables: Enables,
        hold: Hold,
        load: Load,
        nodes: Vec<f64>,
    ) -> Self {
        LineSpec {
            map,
            index,
            label,
            enables,
            hold,
            load,
            key_offset: 0.0,
            nodes,
            response: None,
            runnable: true,
            move_start: false,
        }
    }

    /// The line's label with the load of one point.
    pub fn point_label(&self, load: f64) -> String {
        let unit = if self.load == Load::Shaft {
            "tau_load = {load} N*m"
        } else {
            "F_load = {load} N"
        };
        format!(
            "{}, {}",
            self.label,
            unit.replace("{load}", &format!("{load:.4}"))
        )
    }
}

/// One line per node pair of `outer` × `inner` (inner fastest), numbered in
/// that order.
fn lines_over(
    outer: &Axis,
    inner: &Axis,
    mut line: impl FnMut(usize, f64, f64) -> LineSpec,
) -> Vec<LineSpec> {
    let mut lines = Vec::with_capacity(outer.len() * inner.len());
    for a in outer.nodes() {
        for b in inner.nodes() {
            lines.push(line(lines.len(), a, b));
        }
    }
    lines
}

impl MapGenerator<'_> {
    /// Engine-off lines: all sources off, standing still, one point each;
    /// first over the temperatures at the held soc, then over the socs at
    /// the held temperature.
    pub(super) fn engine_off_lines(&self, temps: &Axis, socs: &Axis) -> Vec<LineSpec> {
        let h = &self.grids.hold;
        let at = |index, temp_c, soc| {
            let label = format!("temp = {temp_c} degC, soc = {soc}");
            let enables = Enables {
                ice: false,
                em1: false,
                em2: false,
                brake: true,
            };
            let hold = Hold {
                gear: 0,
                v_dem: 0.0,
                soc,
                temp_c,
                shaft_rad_s: None,
            };
            LineSpec::new(
                MapKind::EngineOff,
                index,
                label,
                enables,
                hold,
                Load::Wheel,
                Vec::new(),
            )
        };
        let by_temp = temps.nodes().into_iter().map(|t| (t, h.soc));
        let by_soc = socs.nodes().into_iter().map(|s| (h.temp_c, s));
        by_temp
            .chain(by_soc)
            .enumerate()
            .map(|(i, (t, s))| at(i, t, s))
            .collect()
    }

    /// `f_trn`: every forward gear × speed, sweeping `F_load`; `τ_s` must
    /// follow the load (when it stops, the brakes took over).
    pub(super) fn trn_lines(&self, gears: &Axis, speeds: &Axis, forces: &Axis) -> Vec<LineSpec> {
        let h = &self.grids.hold;
        // The gear axis' nodes are the gear numbers 1, 2, … (exact in f64).
        lines_over(gears, speeds, |index, gear, v| {
            let gear = gear as u8;
            let hold = Hold {
                gear,
                v_dem: v,
                soc: h.soc,
                temp_c: h.temp_c,
                shaft_rad_s: None,
            };
            LineSpec {
                response: Some(TAU_S),
                ..LineSpec::new(
                    MapKind::Trn,
                    index,
                    format!("gear = {gear}, v_veh = {v} m/s"),
                    Enables::TRN_MAP,
                    hold,
                    Load::Wheel,
                    forces.nodes(),
                )
            }
        })
    }

    /// `f_ICE`: shaft speed × temperature, sweeping `tau_load`.
    pub(super) fn ice_lines(&self, axes: &[Axis; 3], ratios: &[f64]) -> Vec<LineSpec> {
        let soc = self.grids.hold.soc;
        lines_over(&axes[0], &axes[1], |index, w, t| {
            let at = ShaftPoint {
                omega: w,
                temp_c: t,
                soc,
            };
            self.shaft_line(MapKind::Ice, index, at, ratios, axes[2].nodes())
        })
    }

    /// `f_EM1`: shaft speed × soc, sweeping `tau_load`, keyed by
    /// `τ_s − drag(ω_s)` (a line without a known drag is not run).
    pub(super) fn em1_lines(
        &self,
        axes: &[Axis; 3],
        ratios: &[f64],
        drag: impl Fn(f64) -> f64,
    ) -> Vec<LineSpec> {
        let temp_c = self.grids.hold.temp_c;
        lines_over(&axes[0], &axes[1], |index, w, s| {
            let drag = drag(w);
            let at = ShaftPoint {
                omega: w,
                temp_c,
                soc: s,
            };
            let l = self.shaft_line(MapKind::Em1, index, at, ratios, axes[2].nodes());
            LineSpec {
                key_offset: drag,
                runnable: l.runnable && drag.is_finite(),
                ..l
            }
        })
    }

    /// `f_EM2`: speed × soc, sweeping `F_load`, neutral, brakes off.
    pub(super) fn em2_lines(&self, axes: &[Axis; 3]) -> Vec<LineSpec> {
        let temp_c = self.grids.hold.temp_c;
        lines_over(&axes[0], &axes[1], |index, v, soc| {
            let hold = Hold {
                gear: 0,
                v_dem: v,
                soc,
                temp_c,
                shaft_rad_s: None,
            };
            LineSpec {
                move_start: true,
                ..LineSpec::new(
                    MapKind::Em2,
                    index,
                    format!("v_veh = {v} m/s, soc = {soc}"),
                    Enables::EM2_MAP,
                    hold,
                    Load::Wheel,
                    axes[2].nodes(),
                )
            }
        })
    }

    /// A line of `f_ICE` or `f_EM1` at shaft speed `at.omega`: the gear whose
    /// vehicle speed is closest to the preferred one (not runnable when no
    /// gear realises the speed within the allowed range); without a gearbox,
    /// the shaft speed held by command at standstill.
    fn shaft_line(
        &self,
        map: MapKind,
        index: usize,
        at: ShaftPoint,
        ratios: &[f64],
        nodes: Vec<f64>,
    ) -> LineSpec {
        let ShaftPoint { omega, temp_c, soc } = at;
        let (second, enables) = if map == MapKind::Ice {
            (format!("temp = {temp_c} degC"), Enables::ICE_MAP)
        } else {
            (format!("soc = {soc}"), Enables::EM1_MAP)
        };
        if self.info.gears == 0 {
            let label = format!("omega_s = {omega} rad/s, {second} (standstill, shaft held)");
            let hold = Hold {
                gear: 0,
                v_dem: 0.0,
                soc,
                temp_c,
                shaft_rad_s: Some(omega),
            };
            return LineSpec {
                move_start: map == MapKind::Em1,
                ..LineSpec::new(map, index, label, enables, hold, Load::Shaft, nodes)
            };
        }
        let s = &self.grids.shaft_speed;
        let choice = ratios
            .iter()
            .enumerate()
            .filter(|(_, r)| r.is_finite() && **r > 0.0)
            .map(|(i, r)| ((i + 1) as u8, omega / r))
            .filter(|(_, v)| (s.v_min_mps..=s.v_max_mps).contains(v))
            .min_by(|a, b| {
                (a.1 - s.v_pref_mps)
                    .abs()
                    .total_cmp(&(b.1 - s.v_pref_mps).abs())
            });
        let (gear, v) = choice.unwrap_or((1, 0.0));
        let label = format!("omega_s = {omega} rad/s, {second} (gear {gear}, v_dem = {v:.3} m/s)");
        let hold = Hold {
            gear,
            v_dem: v,
            soc,
            temp_c,
            shaft_rad_s: None,
        };
        LineSpec {
            runnable: choice.is_some(),
            move_start: map == MapKind::Em1,
            ..LineSpec::new(map, index, label, enables, hold, Load::Shaft, nodes)
        }
    }
}

/// Where a line of `f_ICE` or `f_EM1` is held.
#[derive(Clone, Copy, Debug)]
struct ShaftPoint {
    /// Shaft speed, rad/s.
    omega: f64,
    /// Coolant temperature, °C.
    temp_c: f64,
    /// State of charge, 1.
    soc: f64,
}
