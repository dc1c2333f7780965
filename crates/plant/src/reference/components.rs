//! Component laws of the reference plants: engine (full load, Willans fuel,
//! viscosity-dependent friction), electric machines (torque curve and
//! parametric loss), battery (OCV/R tables, current and power limits),
//! coolant (thermostat, radiator) and road load. Pure functions of the
//! parameters and the operating point, shared by the dynamics and the ECU.

use super::params::{
    BatteryParams, DrivelineParams, EmissionParams, EngineParams, MachineParams, ThermalParams,
    VehicleParams,
};

/// Linear interpolation in a table with increasing `xs`, clamped at the ends.
#[inline]
pub(crate) fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    // Tables are short (≤ 13 points): a linear scan beats a binary search.
    let mut i = 1;
    while xs[i] < x {
        i += 1;
    }
    let w = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
    ys[i - 1] + w * (ys[i] - ys[i - 1])
}

/// Smooth sign `tanh(x / scale)`, used to regularise Coulomb-type forces at rest.
pub(crate) fn smooth_sign(x: f64, scale: f64) -> f64 {
    (x / scale).tanh()
}

impl EngineParams {
    /// Friction factor relative to the hot engine, `(ν(T)/ν(T_ref))^n`, ≥ 1 below
    /// the reference temperature (Vogel viscosity law of the oil, coolant
    /// temperature as its proxy), 1.
    pub fn friction_factor(&self, coolant_temp_c: f64) -> f64 {
        let t = coolant_temp_c.min(self.friction_reference_temp_c);
        let ln_ratio = self.oil_viscosity_b_k
            * (1.0 / (t + self.oil_viscosity_c_k)
                - 1.0 / (self.friction_reference_temp_c + self.oil_viscosity_c_k));
        (ln_ratio * self.friction_viscosity_exponent).exp()
    }

    /// Friction torque magnitude at speed `omega` (rad/s) and coolant
    /// temperature (°C), N·m; fades to zero at standstill.
    pub fn friction_nm(&self, omega: f64, coolant_temp_c: f64) -> f64 {
        self.friction_with_factor_nm(omega, self.friction_factor(coolant_temp_c))
    }

    /// [`EngineParams::friction_nm`] for a known [`EngineParams::friction_factor`].
    #[inline]
    pub fn friction_with_factor_nm(&self, omega: f64, factor: f64) -> f64 {
        interp(
            &self.willans_speed_rad_s,
            &self.friction_torque_hot_nm,
            omega.abs(),
        ) * factor
            * smooth_sign(omega, 5.0).abs()
    }

    /// Largest brake torque: hot full load less the extra friction of a cold engine, N·m.
    pub fn max_brake_torque_nm(&self, omega: f64, coolant_temp_c: f64) -> f64 {
        self.max_brake_torque_with_factor_nm(omega, self.friction_factor(coolant_temp_c))
    }

    /// [`EngineParams::max_brake_torque_nm`] for a known friction factor.
    #[inline]
    pub fn max_brake_torque_with_factor_nm(&self, omega: f64, factor: f64) -> f64 {
        let hot = interp(
            &self.willans_speed_rad_s,
            &self.friction_torque_hot_nm,
            omega.abs(),
        );
        (interp(
            &self.full_load_speed_rad_s,
            &self.full_load_torque_nm,
            omega,
        ) - hot * (factor - 1.0))
            .max(0.0)
    }

    /// Willans efficiency e(ω) (scaled), 1.
    pub fn willans_e(&self, omega: f64) -> f64 {
        interp(&self.willans_speed_rad_s, &self.willans_efficiency, omega)
            * self.willans_efficiency_scale
    }

    /// Fuel power of a fuelled engine delivering brake torque `tau` (already
    /// within `[-friction, max]`), W: `(τ + τ_f)·ω / e(ω)`.
    pub fn fuel_power_w(&self, tau: f64, friction: f64, omega: f64) -> f64 {
        ((tau + friction) * omega).max(0.0) / self.willans_e(omega)
    }
}

impl EmissionParams {
    /// Engine-out flows of NOx, HC and CO (kg/s, in `Species::ALL` order)
    /// of an engine at `omega` (rad/s) delivering brake torque `tau` (N·m)
    /// on a fuel flow `fuel_kg_s` (kg/s) at `coolant_temp_c` (°C).
    pub fn engine_out_kg_s(
        &self,
        omega: f64,
        tau: f64,
        fuel_kg_s: f64,
        coolant_temp_c: f64,
    ) -> [f64; 3] {
        // 1 at (and below) the cold temperature, 0 from the hot one on.
        let cold = ((self.hot_temp_c - coolant_temp_c) / (self.hot_temp_c - self.cold_temp_c))
            .clamp(0.0, 1.0);
        let factor = |f: f64| 1.0 + (f - 1.0) * cold;
        let indices = [
            self.nox_index(omega, tau) * factor(self.nox_cold_factor),
            self.hc_g_per_kg_fuel * factor(self.hc_cold_factor),
            self.co_g_per_kg_fuel * factor(self.co_cold_factor),
        ];
        indices.map(|g_per_kg| g_per_kg * 1e-3 * fuel_kg_s.max(0.0))
    }

    /// NOx index of the hot engine, bilinear in speed and torque, clamped at
    /// the table's edges, g per kg fuel.
    fn nox_index(&self, omega: f64, tau: f64) -> f64 {
        let (xs, rows) = (&self.speed_rad_s, &self.nox_g_per_kg_fuel);
        let at = |i: usize| interp(&self.torque_nm, &rows[i], tau);
        let n = xs.len();
        if omega <= xs[0] {
            return at(0);
        }
        if omega >= xs[n - 1] {
            return at(n - 1);
        }
        let i = xs.iter().position(|&x| x >= omega).unwrap_or(n - 1).max(1);
        let w = (omega - xs[i - 1]) / (xs[i] - xs[i - 1]);
        at(i - 1) + w * (at(i) - at(i - 1))
    }
}

impl MachineParams {
    /// A machine that is not there: no torque, no inertia, no loss (the EM1
    /// of a conventional car, never enabled).
    pub(crate) fn none() -> MachineParams {
        MachineParams {
            inertia_kg_m2: 0.0,
            max_torque_speed_rad_s: vec![0.0, 1.0],
            max_torque_nm: vec![0.0, 0.0],
            max_regen_torque_nm: 0.0,
            loss_copper_w_per_nm2: 0.0,
            loss_iron_w_s_per_rad: 0.0,
            loss_windage_w_s3_per_rad3: 0.0,
            loss_constant_w: 0.0,
            gate_torque_nm: 1.0,
            reduction_ratio: 1.0,
        }
    }

    /// Largest motoring torque at machine speed `omega`, N·m.
    pub fn max_torque_nm(&self, omega: f64) -> f64 {
        interp(
            &self.max_torque_speed_rad_s,
            &self.max_torque_nm,
            omega.abs(),
        )
    }

    /// Largest generating torque (magnitude) at `omega`, N·m.
    pub fn max_regen_nm(&self, omega: f64) -> f64 {
        self.max_torque_nm(omega).min(self.max_regen_torque_nm)
    }

    /// Speed-dependent loss with the inverter active `k_i|ω| + k_w|ω|³ + C`, W.
    fn speed_loss_w(&self, omega: f64) -> f64 {
        let w = omega.abs();
        self.loss_iron_w_s_per_rad * w
            + self.loss_windage_w_s3_per_rad3 * w * w * w
            + self.loss_constant_w
    }

    /// Electrical loss at torque `tau` and speed `omega`, W:
    /// `k_c τ² + (k_i|ω| + k_w|ω|³ + C)·min(1, |τ|/τ_gate)`.
    pub fn loss_w(&self, tau: f64, omega: f64) -> f64 {
        let gate = (tau.abs() / self.gate_torque_nm).min(1.0);
        self.loss_copper_w_per_nm2 * tau * tau + self.speed_loss_w(omega) * gate
    }

    /// Largest torque for which the electrical input stays within `p_el_w`
    /// (positive: motoring budget, returns a torque ≥ 0; negative: charging
    /// budget, returns a torque ≤ 0), N·m. Solves the loss model exactly (the
    /// gated part is taken as fully active).
    pub fn torque_for_power_nm(&self, p_el_w: f64, omega: f64) -> f64 {
        let w = omega.abs().max(1.0);
        let kc = self.loss_copper_w_per_nm2.max(1e-9);
        let p0 = self.speed_loss_w(omega);
        if p_el_w >= 0.0 {
            // kc τ² + w τ + p0 - P = 0, τ ≥ 0
            let disc = w * w + 4.0 * kc * (p_el_w - p0).max(0.0);
            (disc.sqrt() - w) / (2.0 * kc)
        } else {
            // kc τ² + w τ + p0 + |P| = 0 with τ < 0: the root nearer to zero.
            let disc = w * w - 4.0 * kc * (p0 - p_el_w);
            if disc <= 0.0 {
                -w / (2.0 * kc)
            } else {
                (-w + disc.sqrt()) / (2.0 * kc)
            }
        }
    }
}

impl BatteryParams {
    /// Pack open-circuit voltage, V.
    pub fn ocv_v(&self, soc: f64) -> f64 {
        interp(&self.soc_breakpoints, &self.cell_ocv_v, soc) * f64::from(self.cells_in_series)
    }

    /// Pack ohmic resistance for discharging (`p_w > 0`) or charging, Ω.
    pub fn resistance_ohm(&self, soc: f64, p_w: f64) -> f64 {
        let table = if p_w > 0.0 {
            &self.cell_resistance_discharge_ohm
        } else {
            &self.cell_resistance_charge_ohm
        };
        interp(&self.soc_breakpoints, table, soc) * f64::from(self.cells_in_series)
    }

    /// Pack polarisation resistance, Ω.
    pub fn polarization_resistance_ohm(&self) -> f64 {
        self.cell_polarization_resistance_ohm * f64::from(self.cells_in_series)
    }

    /// Pack polarisation capacitance, F.
    pub fn polarization_capacitance_f(&self) -> f64 {
        self.polarization_time_constant_s / self.polarization_resistance_ohm()
    }

    /// Current for terminal power `p_w` (positive discharging) with source
    /// voltage `v0 = OCV − u_rc` and resistance `r`, A. Beyond the largest
    /// power the current of the maximum-power point is returned.
    pub fn current_a(v0: f64, r: f64, p_w: f64) -> f64 {
        let disc = (v0 * v0 - 4.0 * r * p_w).max(0.0);
        (v0 - disc.sqrt()) / (2.0 * r)
    }

    /// Largest discharge and charge terminal powers (both ≥ 0) allowed by the
    /// current limits and the soc window, W.
    pub fn power_limits_w(&self, soc: f64, u_rc: f64) -> (f64, f64) {
        let v0 = self.ocv_v(soc) - u_rc;
        let rd = self.resistance_ohm(soc, 1.0);
        let rc = self.resistance_ohm(soc, -1.0);
        let id = self.max_discharge_current_a.min(v0 / (2.0 * rd));
        let ic = self.max_charge_current_a;
        let mut p_dis = id * (v0 - rd * id);
        let mut p_chg = ic * (v0 + rc * ic);
        // Fade the budget out over the last 2 % of the window.
        p_dis *= ((soc - self.soc_min) / 0.02).clamp(0.0, 1.0);
        p_chg *= ((self.soc_max - soc) / 0.02).clamp(0.0, 1.0);
        (p_dis, p_chg)
    }

    /// Charge that 1 of soc stands for, C.
    pub fn capacity_c(&self) -> f64 {
        self.capacity_ah * 3600.0
    }
}

impl DrivelineParams {
    /// The driveline of a series car: no gears, so the clutch never closes
    /// and the shaft drives nothing but EM1.
    pub(crate) fn none() -> DrivelineParams {
        DrivelineParams {
            gear_ratios: Vec::new(),
            efficiency: 1.0,
            stiffness_nm_per_rad: 1.0,
            damping_nm_s_per_rad: 0.0,
            clutch_capacity_nm: 0.0,
            shift_time_s: 0.0,
            sync_timeout_s: 1.0,
            lock_slip_rad_s: 1.0,
        }
    }
}

impl ThermalParams {
    /// Heat conductance to ambient (radiator through the thermostat plus
    /// convection), W/K. The thermostat opening is a smoothstep between the
    /// opening and the fully-open temperature; the radiator flow scales with
    /// `pump` (0..1, the crank-driven pump's speed relative to idle), so a
    /// stopped engine cools by convection only.
    pub fn conductance_w_per_k(&self, coolant_temp_c: f64, pump: f64) -> f64 {
        let x = ((coolant_temp_c - self.thermostat_open_c)
            / (self.thermostat_full_c - self.thermostat_open_c))
            .clamp(0.0, 1.0);
        let opening = x * x * (3.0 - 2.0 * x);
        self.radiator_conductance_w_per_k * opening * pump.clamp(0.0, 1.0)
            + self.convection_conductance_w_per_k
    }
}

impl VehicleParams {
    /// Rolling resistance force (opposing forward motion) at speed `v` and slope, N.
    pub fn rolling_n(&self, v: f64, slope_rad: f64) -> f64 {
        self.rolling_coefficient
            * self.mass_kg
            * self.gravity_m_per_s2
            * slope_rad.cos()
            * smooth_sign(v, self.standstill_speed_m_per_s)
    }

    /// Aerodynamic drag at speed `v` (still air), N.
    pub fn aero_n(&self, v: f64) -> f64 {
        0.5 * self.air_density_kg_per_m3 * self.drag_area_m2 * v * v.abs()
    }

    /// Grade force `m g sin(slope)`, N.
    pub fn grade_n(&self, slope_rad: f64) -> f64 {
        self.mass_kg * self.gravity_m_per_s2 * slope_rad.sin()
    }

    /// Road load (rolling + aero + grade), N.
    pub fn road_load_n(&self, v: f64, slope_rad: f64) -> f64 {
        self.rolling_n(v, slope_rad) + self.aero_n(v) + self.grade_n(slope_rad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interp_clamps_and_interpolates() {
        let xs = [0.0, 1.0, 3.0];
        let ys = [0.0, 10.0, 30.0];
        assert_eq!(interp(&xs, &ys, -1.0), 0.0);
        assert_eq!(interp(&xs, &ys, 0.5), 5.0);
        assert_eq!(interp(&xs, &ys, 2.0), 20.0);
        assert_eq!(interp(&xs, &ys, 9.0), 30.0);
    }

    #[test]
    fn battery_current_solves_power() {
        let (v0, r) = (270.0, 0.375);
        for p in [-20e3, -1e3, 0.0, 5e3, 30e3] {
            let i = BatteryParams::current_a(v0, r, p);
            assert!(
                ((v0 - r * i) * i - p).abs() < 1e-6 * p.abs().max(1.0),
                "p {p}"
            );
        }
    }
}
