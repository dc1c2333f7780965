//! The optimal trajectory per sample, decoded from the DP's (switch, flow)
//! stages into states, controls and flows.

use capsimo_qsmodel::PowertrainMaps;

use crate::error::HevError;
use crate::problem::{HevProblem, SOC, TEMP};

/// The powertrain over the cycle, per interval `k = 0..N` (states at the
/// interval start; soc and coolant temperature also at the end, N + 1 values).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PowertrainTrajectory {
    /// Interval start times, s.
    pub t_s: Vec<f64>,
    /// Vehicle speed, m/s.
    pub v_mps: Vec<f64>,
    /// Traction force demand, N.
    pub f_veh_n: Vec<f64>,
    /// State of charge at the interval start, 1 (N + 1 values: includes the end).
    pub soc: Vec<f64>,
    /// Coolant temperature at the interval start, °C (N + 1 values).
    pub coolant_temp_c: Vec<f64>,
    /// Gear used in the interval, 0 = neutral.
    pub gear: Vec<u8>,
    /// Engine on in the interval.
    pub engine_on: Vec<bool>,
    /// Engine torque, N·m.
    pub tau_ice_nm: Vec<f64>,
    /// EM1 torque, N·m.
    pub tau_em1_nm: Vec<f64>,
    /// Shaft torque, N·m.
    pub tau_s_nm: Vec<f64>,
    /// Shaft speed, rad/s.
    pub omega_s_rad_s: Vec<f64>,
    /// EM2 force, N.
    pub f_em2_n: Vec<f64>,
    /// Transmission output force, N.
    pub f_trn_n: Vec<f64>,
    /// Friction brake force, N (≤ 0).
    pub f_brk_n: Vec<f64>,
    /// Fuel mass flow, kg/s.
    pub fuel_kg_s: Vec<f64>,
    /// Engine-out NOx flow, kg/s (0 where the plant reports none).
    pub nox_kg_s: Vec<f64>,
    /// Engine-out HC flow, kg/s (0 where the plant reports none).
    pub hc_kg_s: Vec<f64>,
    /// Engine-out CO flow, kg/s (0 where the plant reports none).
    pub co_kg_s: Vec<f64>,
}

impl PowertrainTrajectory {
    /// Engine starts (off → on transitions, the initial state counts as off).
    pub fn engine_starts(&self) -> usize {
        let mut previous = false;
        let mut starts = 0;
        for &on in &self.engine_on {
            starts += usize::from(on && !previous);
            previous = on;
        }
        starts
    }

    /// Gear changes between consecutive intervals (the initial gear is neutral).
    pub fn gear_shifts(&self) -> usize {
        let mut previous = 0;
        let mut shifts = 0;
        for &g in &self.gear {
            shifts += usize::from(g != previous);
            previous = g;
        }
        shifts
    }

    /// Fuel over the cycle, g, with step `h_s` (s).
    pub fn fuel_g(&self, h_s: f64) -> f64 {
        self.fuel_kg_s.iter().sum::<f64>() * h_s * 1000.0
    }

    /// Engine-out NOx, HC and CO over the cycle (`Species::ALL` order), g,
    /// with step `h_s` (s).
    pub fn engine_out_g(&self, h_s: f64) -> [f64; 3] {
        [&self.nox_kg_s, &self.hc_kg_s, &self.co_kg_s]
            .map(|flows| flows.iter().sum::<f64>() * h_s * 1000.0)
    }

    /// The real-valued series with the names results files and Python give
    /// them and their units: `t` (s), `v_veh` (m/s), `f_veh` (N), `soc` (1,
    /// N + 1 values), `coolant_temp` (°C, N + 1 values), `tau_ice`,
    /// `tau_em1`, `tau_s` (N·m), `omega_s` (rad/s), `f_em2`, `f_trn`, `f_brk`
    /// (N), `fuel_flow`, `nox_flow`, `hc_flow`, `co_flow` (kg/s). (`gear` and
    /// `engine_on` are the discrete ones.)
    pub fn real_series(&self) -> [(&'static str, &'static str, &[f64]); 16] {
        let [a, b, c, d, e, f, g, h, i, j, k, l, m, nox, hc, co] = Self::REAL_SERIES;
        [
            (a.0, a.1, &self.t_s),
            (b.0, b.1, &self.v_mps),
            (c.0, c.1, &self.f_veh_n),
            (d.0, d.1, &self.soc),
            (e.0, e.1, &self.coolant_temp_c),
            (f.0, f.1, &self.tau_ice_nm),
            (g.0, g.1, &self.tau_em1_nm),
            (h.0, h.1, &self.tau_s_nm),
            (i.0, i.1, &self.omega_s_rad_s),
            (j.0, j.1, &self.f_em2_n),
            (k.0, k.1, &self.f_trn_n),
            (l.0, l.1, &self.f_brk_n),
            (m.0, m.1, &self.fuel_kg_s),
            (nox.0, nox.1, &self.nox_kg_s),
            (hc.0, hc.1, &self.hc_kg_s),
            (co.0, co.1, &self.co_kg_s),
        ]
    }

    /// The real-valued series by name, to fill (see [`Self::real_series`]).
    pub fn real_series_mut(&mut self) -> [(&'static str, &mut Vec<f64>); 16] {
        let n = Self::REAL_SERIES.map(|(name, _)| name);
        [
            (n[0], &mut self.t_s),
            (n[1], &mut self.v_mps),
            (n[2], &mut self.f_veh_n),
            (n[3], &mut self.soc),
            (n[4], &mut self.coolant_temp_c),
            (n[5], &mut self.tau_ice_nm),
            (n[6], &mut self.tau_em1_nm),
            (n[7], &mut self.tau_s_nm),
            (n[8], &mut self.omega_s_rad_s),
            (n[9], &mut self.f_em2_n),
            (n[10], &mut self.f_trn_n),
            (n[11], &mut self.f_brk_n),
            (n[12], &mut self.fuel_kg_s),
            (n[13], &mut self.nox_kg_s),
            (n[14], &mut self.hc_kg_s),
            (n[15], &mut self.co_kg_s),
        ]
    }

    /// Names and units of [`Self::real_series`], in its order.
    pub const REAL_SERIES: [(&'static str, &'static str); 16] = [
        ("t", "s"),
        ("v_veh", "m/s"),
        ("f_veh", "N"),
        ("soc", "1"),
        ("coolant_temp", "degC"),
        ("tau_ice", "N*m"),
        ("tau_em1", "N*m"),
        ("tau_s", "N*m"),
        ("omega_s", "rad/s"),
        ("f_em2", "N"),
        ("f_trn", "N"),
        ("f_brk", "N"),
        ("fuel_flow", "kg/s"),
        ("nox_flow", "kg/s"),
        ("hc_flow", "kg/s"),
        ("co_flow", "kg/s"),
    ];

    /// Number of intervals N.
    pub fn len(&self) -> usize {
        self.gear.len()
    }

    /// Whether there is no interval.
    pub fn is_empty(&self) -> bool {
        self.gear.is_empty()
    }
}

impl<M: PowertrainMaps> HevProblem<'_, M> {
    /// The trajectory per sample of a DP trajectory of this problem.
    pub fn trajectory(
        &self,
        dp: &capsimo_dp::Trajectory,
    ) -> Result<PowertrainTrajectory, HevError> {
        let n = self.samples();
        let d = self.demand();
        let mut out = PowertrainTrajectory::default();
        for k in 0..n {
            let state = &dp.states[2 * k + 1]; // after the switch stage: gear and on of interval k
            let flow = self
                .decode(k, &state.as_state(), dp.controls[2 * k + 1])
                .ok_or(HevError::Undecodable { sample: k })?;
            let x = &dp.states[2 * k].continuous;
            out.t_s.push(k as f64 * d.h_s);
            out.v_mps.push(d.v_mps[k]);
            out.f_veh_n.push(d.f_n[k]);
            out.coolant_temp_c.push(x[TEMP]);
            out.soc.push(x[SOC]);
            out.gear.push(state.discrete[0] as u8);
            out.engine_on.push(state.discrete[1] == 1);
            out.tau_ice_nm.push(flow.tau_ice_nm);
            out.tau_em1_nm.push(flow.tau_em1_nm);
            out.tau_s_nm.push(flow.tau_s_nm);
            out.omega_s_rad_s.push(flow.omega_s_rad_s);
            out.f_em2_n.push(flow.f_em2_n);
            out.f_trn_n.push(flow.f_trn_n);
            out.f_brk_n.push(flow.f_brk_n);
            out.fuel_kg_s.push(flow.fuel_kg_s);
            let [nox, hc, co] = flow.engine_out_kg_s;
            out.nox_kg_s.push(nox);
            out.hc_kg_s.push(hc);
            out.co_kg_s.push(co);
        }
        let last = &dp.states[2 * n].continuous;
        out.coolant_temp_c.push(last[TEMP]);
        out.soc.push(last[SOC]);
        Ok(out)
    }
}
