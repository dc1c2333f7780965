//! Parameter files of the reference plants (TOML, one per concept).
//!
//! Every key carries its unit in its name (`mass_kg`, `inertia_kg_m2`, …);
//! unknown and missing keys are errors, and [`PlantParams::validate`] checks
//! every range, naming the key (`engine.displacement_l = -1: expected > 0`).
//! The variant is chosen by `kind = "combined"` (needs an `[em2]` table) or
//! `kind = "mild"` (must have none). See `plants/compact-combined.toml` for a
//! commented example with the public source of every value.

use std::path::Path;

use serde::Deserialize;

use crate::error::PlantError;

/// Which powertrain a parameter file describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// Combined (series-parallel) HEV: ICE + EM1 on the front, EM2 on the rear axle.
    Combined,
    /// Mild parallel HEV: the same car without EM2.
    Mild,
}

/// A whole parameter file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantParams {
    /// `"combined"` or `"mild"`.
    pub kind: PlantKind,
    /// Human-readable name of the concept.
    pub name: String,
    /// Body, wheels and road load.
    pub vehicle: VehicleParams,
    /// Clutch, gearbox, final drive and half shafts.
    pub driveline: DrivelineParams,
    /// Gasoline engine.
    pub engine: EngineParams,
    /// Coolant circuit.
    pub thermal: ThermalParams,
    /// Starter-generator on the engine shaft.
    pub em1: MachineParams,
    /// Rear-axle machine (combined plant only).
    pub em2: Option<MachineParams>,
    /// Traction battery and auxiliary load.
    pub battery: BatteryParams,
    /// Driver (speed) controller.
    pub driver: DriverParams,
    /// Rule-based energy management, start/stop and shift logic.
    pub controller: ControllerParams,
    /// Integrator settings.
    pub solver: SolverParams,
}

/// Vehicle body and road load.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Test mass, kg.
    pub mass_kg: f64,
    /// Drag coefficient times frontal area, m².
    pub drag_area_m2: f64,
    /// Rolling resistance coefficient, 1.
    pub rolling_coefficient: f64,
    /// Dynamic wheel radius, m.
    pub wheel_radius_m: f64,
    /// Inertia of one wheel with brake disc, kg·m².
    pub wheel_inertia_kg_m2: f64,
    /// Air density, kg/m³.
    pub air_density_kg_per_m3: f64,
    /// Gravitational acceleration, m/s².
    pub gravity_m_per_s2: f64,
    /// Speed below which rolling resistance and brakes fade out smoothly
    /// (regularises standstill), m/s.
    pub standstill_speed_m_per_s: f64,
}

/// Clutch, 6-speed automated transmission and half shafts.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivelineParams {
    /// Overall ratios (gearbox × final drive) of gears 1.., 1.
    pub gear_ratios: Vec<f64>,
    /// Gearbox and final-drive efficiency, 1.
    pub efficiency: f64,
    /// Half-shaft torsional stiffness at the wheels, N·m/rad.
    pub stiffness_nm_per_rad: f64,
    /// Half-shaft damping at the wheels, N·m·s/rad.
    pub damping_nm_s_per_rad: f64,
    /// Clutch torque capacity, N·m.
    pub clutch_capacity_nm: f64,
    /// Shortest torque interruption of a gear shift, s.
    pub shift_time_s: f64,
    /// Longest speed synchronisation before the clutch closes slipping, s.
    pub sync_timeout_s: f64,
    /// Slip speed below which the clutch locks, rad/s.
    pub lock_slip_rad_s: f64,
}

/// Gasoline engine: full-load curve, Willans fuel model, friction.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineParams {
    /// Displacement, L.
    pub displacement_l: f64,
    /// Crank, flywheel and clutch inertia, kg·m².
    pub inertia_kg_m2: f64,
    /// Idle speed, rad/s.
    pub idle_speed_rad_s: f64,
    /// Lowest speed at which the engine can be fuelled, rad/s.
    pub min_fuel_speed_rad_s: f64,
    /// Rev limiter (fuel cut above), rad/s.
    pub max_speed_rad_s: f64,
    /// Speeds of the full-load curve, rad/s.
    pub full_load_speed_rad_s: Vec<f64>,
    /// Full-load brake torque of the hot engine, N·m.
    pub full_load_torque_nm: Vec<f64>,
    /// Speeds of the Willans and friction tables, rad/s.
    pub willans_speed_rad_s: Vec<f64>,
    /// Willans thermodynamic efficiency e(ω), 1.
    pub willans_efficiency: Vec<f64>,
    /// Factor applied to `willans_efficiency`, 1.
    pub willans_efficiency_scale: f64,
    /// Friction (drag) torque of the hot engine, N·m.
    pub friction_torque_hot_nm: Vec<f64>,
    /// Coolant temperature at which `friction_torque_hot_nm` holds, °C.
    pub friction_reference_temp_c: f64,
    /// Oil viscosity law `ln ν = A + B/(T + C)`: B, K.
    pub oil_viscosity_b_k: f64,
    /// Oil viscosity law: C (offset added to T in °C), K.
    pub oil_viscosity_c_k: f64,
    /// Exponent of the viscosity ratio in the friction factor, 1.
    pub friction_viscosity_exponent: f64,
    /// Fuel lower heating value, J/kg.
    pub fuel_lhv_j_per_kg: f64,
    /// Fuel density, kg/m³.
    pub fuel_density_kg_per_m3: f64,
}

/// Lumped coolant thermal model.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThermalParams {
    /// Thermal capacity of engine and coolant, J/K.
    pub capacity_j_per_k: f64,
    /// Share of fuel power that heats the coolant, 1.
    pub coolant_heat_fraction: f64,
    /// Ambient temperature, °C.
    pub ambient_temp_c: f64,
    /// Thermostat starts to open, °C.
    pub thermostat_open_c: f64,
    /// Thermostat fully open, °C.
    pub thermostat_full_c: f64,
    /// Radiator conductance with the thermostat fully open, W/K.
    pub radiator_conductance_w_per_k: f64,
    /// Convective loss of the engine block to ambient, W/K.
    pub convection_conductance_w_per_k: f64,
}

/// An electric machine with its inverter.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachineParams {
    /// Rotor inertia, kg·m².
    pub inertia_kg_m2: f64,
    /// Speeds of the torque curve, rad/s.
    pub max_torque_speed_rad_s: Vec<f64>,
    /// Largest motoring torque, N·m.
    pub max_torque_nm: Vec<f64>,
    /// Largest generating torque (magnitude), N·m.
    pub max_regen_torque_nm: f64,
    /// Copper loss coefficient k_c in `P_loss = k_c T² + k_i ω + k_w ω³ + C`, W/(N·m)².
    pub loss_copper_w_per_nm2: f64,
    /// Iron loss coefficient k_i, W·s/rad.
    pub loss_iron_w_s_per_rad: f64,
    /// Windage loss coefficient k_w, W·s³/rad³.
    pub loss_windage_w_s3_per_rad3: f64,
    /// Constant (inverter) loss C, W.
    pub loss_constant_w: f64,
    /// Torque below which the inverter gates off and the speed losses fade
    /// out linearly, N·m.
    pub gate_torque_nm: f64,
    /// Ratio of the fixed reduction to the axle (EM2), 1; 1 for EM1.
    pub reduction_ratio: f64,
}

/// Battery pack (equivalent circuit with one RC branch) and auxiliary load.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    /// Cells in series, 1.
    pub cells_in_series: u32,
    /// Cell capacity, A·h.
    pub capacity_ah: f64,
    /// State-of-charge breakpoints, 1.
    pub soc_breakpoints: Vec<f64>,
    /// Cell open-circuit voltage, V.
    pub cell_ocv_v: Vec<f64>,
    /// Cell ohmic resistance when discharging, Ω.
    pub cell_resistance_discharge_ohm: Vec<f64>,
    /// Cell ohmic resistance when charging, Ω.
    pub cell_resistance_charge_ohm: Vec<f64>,
    /// Cell polarisation resistance of the RC branch, Ω.
    pub cell_polarization_resistance_ohm: f64,
    /// Time constant of the RC branch, s.
    pub polarization_time_constant_s: f64,
    /// Coulombic efficiency when charging, 1.
    pub coulombic_efficiency: f64,
    /// Largest discharge current, A.
    pub max_discharge_current_a: f64,
    /// Largest charge current (magnitude), A.
    pub max_charge_current_a: f64,
    /// Lowest state of charge the controller discharges to, 1.
    pub soc_min: f64,
    /// Highest state of charge the controller charges to, 1.
    pub soc_max: f64,
    /// Auxiliary electrical load, W.
    pub aux_power_w: f64,
}

/// Driver model: PI speed controller with feedforward.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriverParams {
    /// Proportional gain per unit of equivalent mass, 1/s.
    pub kp_per_s: f64,
    /// Integral gain per unit of equivalent mass, 1/s².
    pub ki_per_s2: f64,
    /// Integrator clamp, N.
    pub integrator_limit_n: f64,
    /// Filter time constant of the feedforward acceleration, s.
    pub feedforward_filter_s: f64,
    /// Brake force that holds the car at standstill, N.
    pub hold_force_n: f64,
}

/// Rule-based energy management and transmission control (the ECU).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// ECU sampling period, s.
    pub tick_s: f64,
    /// Target state of charge, 1.
    pub soc_target: f64,
    /// Below this soc the engine runs (and the combined plant drives in series
    /// mode at low speed), 1.
    pub soc_low: f64,
    /// Hysteresis of the soc thresholds, 1.
    pub soc_hysteresis: f64,
    /// Largest wheel power of electric driving, W.
    pub ev_max_power_w: f64,
    /// Largest speed of electric driving, m/s.
    pub ev_max_speed_mps: f64,
    /// Hysteresis of the power and speed thresholds (fraction), 1.
    pub threshold_hysteresis: f64,
    /// Shortest engine-on time, s.
    pub engine_min_on_s: f64,
    /// Shortest engine-off time, s.
    pub engine_min_off_s: f64,
    /// Largest speed of series mode (combined), m/s.
    pub series_max_speed_mps: f64,
    /// Engine speed in series mode and standstill charging, rad/s.
    pub series_speed_rad_s: f64,
    /// Largest extra charging power in series mode, W.
    pub series_charge_power_w: f64,
    /// Load-point shift: charging torque per unit of soc below target, N·m.
    pub lps_torque_per_soc_nm: f64,
    /// Load-point shift: largest charging torque, N·m.
    pub lps_max_torque_nm: f64,
    /// Load-point shift: lowest engine torque when driving, as a fraction of
    /// full load, 1.
    pub lps_min_load_fraction: f64,
    /// Load-point shift: the torque floor fades out below this soc, 1.
    pub lps_floor_max_soc: f64,
    /// Speed below which regenerative braking fades out, m/s.
    pub regen_min_speed_mps: f64,
    /// Bandwidth of the shaft speed controller (sync, idle, series), 1/s.
    pub speed_control_bandwidth_per_s: f64,
    /// Lowest engine speed the shift schedule aims for at no load, rad/s.
    pub shift_low_speed_rad_s: f64,
    /// Lowest engine speed the shift schedule aims for at `shift_reference_power_w`, rad/s.
    pub shift_high_speed_rad_s: f64,
    /// Wheel power at which the schedule aims for `shift_high_speed_rad_s`, W.
    pub shift_reference_power_w: f64,
    /// Highest engine speed before an upshift is forced, rad/s.
    pub shift_max_speed_rad_s: f64,
    /// Speed hysteresis between up- and downshift, rad/s.
    pub shift_hysteresis_rad_s: f64,
    /// Share of the available shaft torque a gear may need, 1.
    pub shift_torque_reserve: f64,
    /// Shortest time between two shifts, s.
    pub shift_min_dwell_s: f64,
}

/// Settings of the adaptive Dormand–Prince integrator.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverParams {
    /// Relative tolerance, 1.
    pub rtol: f64,
    /// Absolute tolerance of the vehicle speed, m/s (other states scaled alike).
    pub atol_speed_mps: f64,
    /// Largest step, s.
    pub max_step_s: f64,
}

/// Maps a toml error to a [`PlantError::Parameters`] naming line and column.
fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> PlantError {
    PlantError::Parameters {
        path: path.to_path_buf(),
        message: crate::error::toml_error_message(text, e),
    }
}

impl PlantParams {
    /// Reads, parses and validates a parameter file.
    pub fn load(path: &Path) -> Result<PlantParams, PlantError> {
        let text = std::fs::read_to_string(path).map_err(|e| PlantError::Parameters {
            path: path.to_path_buf(),
            message: format!("cannot read parameter file: {e}"),
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses and validates parameter text; `path` names it in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<PlantParams, PlantError> {
        let params: PlantParams = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        params
            .validate()
            .map_err(|message| PlantError::Parameters {
                path: path.to_path_buf(),
                message,
            })?;
        Ok(params)
    }

    /// Checks every range; the error names the key, its value and what was expected.
    pub fn validate(&self) -> Result<(), String> {
        let mut c = Check::default();
        let v = &self.vehicle;
        c.range("vehicle.mass_kg", v.mass_kg, 300.0, 5000.0);
        c.range("vehicle.drag_area_m2", v.drag_area_m2, 0.1, 3.0);
        c.range(
            "vehicle.rolling_coefficient",
            v.rolling_coefficient,
            0.0,
            0.05,
        );
        c.range("vehicle.wheel_radius_m", v.wheel_radius_m, 0.15, 0.6);
        c.range(
            "vehicle.wheel_inertia_kg_m2",
            v.wheel_inertia_kg_m2,
            0.0,
            5.0,
        );
        c.range(
            "vehicle.air_density_kg_per_m3",
            v.air_density_kg_per_m3,
            0.5,
            1.5,
        );
        c.range("vehicle.gravity_m_per_s2", v.gravity_m_per_s2, 9.7, 9.9);
        c.range(
            "vehicle.standstill_speed_m_per_s",
            v.standstill_speed_m_per_s,
            0.01,
            1.0,
        );
        let d = &self.driveline;
        if d.gear_ratios.is_empty() || d.gear_ratios.len() > 12 {
            c.fail(
                "driveline.gear_ratios",
                &format!("{} ratios: expected 1..=12", d.gear_ratios.len()),
            );
        }
        for (i, &r) in d.gear_ratios.iter().enumerate() {
            c.range(&format!("driveline.gear_ratios[{i}]"), r, 0.5, 40.0);
            if i > 0 && r >= d.gear_ratios[i - 1] {
                c.fail(
                    &format!("driveline.gear_ratios[{i}]"),
                    &format!("{r}: expected below the ratio of the gear before"),
                );
            }
        }
        c.range("driveline.efficiency", d.efficiency, 0.5, 1.0);
        c.positive("driveline.stiffness_nm_per_rad", d.stiffness_nm_per_rad);
        c.positive("driveline.damping_nm_s_per_rad", d.damping_nm_s_per_rad);
        c.positive("driveline.clutch_capacity_nm", d.clutch_capacity_nm);
        c.range("driveline.shift_time_s", d.shift_time_s, 0.0, 2.0);
        c.range("driveline.sync_timeout_s", d.sync_timeout_s, 0.05, 5.0);
        c.range("driveline.lock_slip_rad_s", d.lock_slip_rad_s, 0.1, 50.0);
        let e = &self.engine;
        c.range("engine.displacement_l", e.displacement_l, 0.3, 8.0);
        c.positive("engine.inertia_kg_m2", e.inertia_kg_m2);
        c.range("engine.idle_speed_rad_s", e.idle_speed_rad_s, 40.0, 200.0);
        c.range(
            "engine.min_fuel_speed_rad_s",
            e.min_fuel_speed_rad_s,
            20.0,
            e.idle_speed_rad_s,
        );
        c.range(
            "engine.max_speed_rad_s",
            e.max_speed_rad_s,
            e.idle_speed_rad_s * 2.0,
            1500.0,
        );
        c.table(
            "engine.full_load_speed_rad_s",
            &e.full_load_speed_rad_s,
            "engine.full_load_torque_nm",
            &e.full_load_torque_nm,
            0.0,
            2000.0,
        );
        c.table(
            "engine.willans_speed_rad_s",
            &e.willans_speed_rad_s,
            "engine.willans_efficiency",
            &e.willans_efficiency,
            0.05,
            0.6,
        );
        c.table(
            "engine.willans_speed_rad_s",
            &e.willans_speed_rad_s,
            "engine.friction_torque_hot_nm",
            &e.friction_torque_hot_nm,
            0.0,
            500.0,
        );
        c.range(
            "engine.willans_efficiency_scale",
            e.willans_efficiency_scale,
            0.5,
            1.2,
        );
        c.range(
            "engine.friction_reference_temp_c",
            e.friction_reference_temp_c,
            40.0,
            130.0,
        );
        c.positive("engine.oil_viscosity_b_k", e.oil_viscosity_b_k);
        c.range("engine.oil_viscosity_c_k", e.oil_viscosity_c_k, 50.0, 400.0);
        c.range(
            "engine.friction_viscosity_exponent",
            e.friction_viscosity_exponent,
            0.0,
            1.0,
        );
        c.range("engine.fuel_lhv_j_per_kg", e.fuel_lhv_j_per_kg, 1e7, 1.3e8);
        c.range(
            "engine.fuel_density_kg_per_m3",
            e.fuel_density_kg_per_m3,
            400.0,
            1100.0,
        );
        let t = &self.thermal;
        c.range("thermal.capacity_j_per_k", t.capacity_j_per_k, 5e3, 1e6);
        c.range(
            "thermal.coolant_heat_fraction",
            t.coolant_heat_fraction,
            0.0,
            0.6,
        );
        c.range("thermal.ambient_temp_c", t.ambient_temp_c, -40.0, 50.0);
        c.range(
            "thermal.thermostat_open_c",
            t.thermostat_open_c,
            50.0,
            120.0,
        );
        c.range(
            "thermal.thermostat_full_c",
            t.thermostat_full_c,
            t.thermostat_open_c + 1.0,
            130.0,
        );
        c.positive(
            "thermal.radiator_conductance_w_per_k",
            t.radiator_conductance_w_per_k,
        );
        c.positive(
            "thermal.convection_conductance_w_per_k",
            t.convection_conductance_w_per_k,
        );
        c.machine("em1", &self.em1);
        match (self.kind, &self.em2) {
            (PlantKind::Combined, Some(m)) => c.machine("em2", m),
            (PlantKind::Combined, None) => {
                c.fail("em2", "missing: kind = \"combined\" needs an [em2] table")
            }
            (PlantKind::Mild, Some(_)) => c.fail(
                "em2",
                "present: kind = \"mild\" has no EM2 (remove [em2] or set kind = \"combined\")",
            ),
            (PlantKind::Mild, None) => {}
        }
        let b = &self.battery;
        if b.cells_in_series == 0 || b.cells_in_series > 1000 {
            c.fail(
                "battery.cells_in_series",
                &format!("{}: expected 1..=1000", b.cells_in_series),
            );
        }
        c.range("battery.capacity_ah", b.capacity_ah, 0.1, 500.0);
        c.table(
            "battery.soc_breakpoints",
            &b.soc_breakpoints,
            "battery.cell_ocv_v",
            &b.cell_ocv_v,
            0.5,
            5.0,
        );
        c.table(
            "battery.soc_breakpoints",
            &b.soc_breakpoints,
            "battery.cell_resistance_discharge_ohm",
            &b.cell_resistance_discharge_ohm,
            1e-5,
            1.0,
        );
        c.table(
            "battery.soc_breakpoints",
            &b.soc_breakpoints,
            "battery.cell_resistance_charge_ohm",
            &b.cell_resistance_charge_ohm,
            1e-5,
            1.0,
        );
        if b.soc_breakpoints.first().is_some_and(|&s| s > 0.0)
            || b.soc_breakpoints.last().is_some_and(|&s| s < 1.0)
        {
            c.fail("battery.soc_breakpoints", "expected to span 0..=1");
        }
        c.range(
            "battery.cell_polarization_resistance_ohm",
            b.cell_polarization_resistance_ohm,
            1e-6,
            1.0,
        );
        c.range(
            "battery.polarization_time_constant_s",
            b.polarization_time_constant_s,
            0.1,
            1000.0,
        );
        c.range(
            "battery.coulombic_efficiency",
            b.coulombic_efficiency,
            0.8,
            1.0,
        );
        c.positive("battery.max_discharge_current_a", b.max_discharge_current_a);
        c.positive("battery.max_charge_current_a", b.max_charge_current_a);
        c.range("battery.soc_min", b.soc_min, 0.0, 0.9);
        c.range("battery.soc_max", b.soc_max, b.soc_min + 0.05, 1.0);
        c.range("battery.aux_power_w", b.aux_power_w, 0.0, 1e4);
        let dr = &self.driver;
        c.range("driver.kp_per_s", dr.kp_per_s, 0.01, 20.0);
        c.range("driver.ki_per_s2", dr.ki_per_s2, 0.0, 20.0);
        c.range("driver.integrator_limit_n", dr.integrator_limit_n, 0.0, 1e5);
        c.range(
            "driver.feedforward_filter_s",
            dr.feedforward_filter_s,
            0.0,
            5.0,
        );
        c.range("driver.hold_force_n", dr.hold_force_n, 0.0, 2e4);
        let k = &self.controller;
        c.range("controller.tick_s", k.tick_s, 0.001, 0.2);
        c.range("controller.soc_target", k.soc_target, b.soc_min, b.soc_max);
        c.range("controller.soc_low", k.soc_low, b.soc_min, k.soc_target);
        c.range("controller.soc_hysteresis", k.soc_hysteresis, 0.0, 0.2);
        c.range("controller.ev_max_power_w", k.ev_max_power_w, 0.0, 2e5);
        c.range("controller.ev_max_speed_mps", k.ev_max_speed_mps, 0.0, 60.0);
        c.range(
            "controller.threshold_hysteresis",
            k.threshold_hysteresis,
            0.0,
            0.9,
        );
        c.range("controller.engine_min_on_s", k.engine_min_on_s, 0.0, 60.0);
        c.range("controller.engine_min_off_s", k.engine_min_off_s, 0.0, 60.0);
        c.range(
            "controller.series_max_speed_mps",
            k.series_max_speed_mps,
            0.0,
            60.0,
        );
        c.range(
            "controller.series_speed_rad_s",
            k.series_speed_rad_s,
            e.idle_speed_rad_s,
            e.max_speed_rad_s,
        );
        c.range(
            "controller.series_charge_power_w",
            k.series_charge_power_w,
            0.0,
            1e5,
        );
        c.range(
            "controller.lps_torque_per_soc_nm",
            k.lps_torque_per_soc_nm,
            0.0,
            1e4,
        );
        c.range(
            "controller.lps_max_torque_nm",
            k.lps_max_torque_nm,
            0.0,
            500.0,
        );
        c.range(
            "controller.lps_min_load_fraction",
            k.lps_min_load_fraction,
            0.0,
            0.9,
        );
        c.range(
            "controller.lps_floor_max_soc",
            k.lps_floor_max_soc,
            k.soc_target,
            b.soc_max,
        );
        c.range(
            "controller.regen_min_speed_mps",
            k.regen_min_speed_mps,
            0.0,
            10.0,
        );
        c.range(
            "controller.speed_control_bandwidth_per_s",
            k.speed_control_bandwidth_per_s,
            0.1,
            0.9 / k.tick_s.max(1e-3),
        );
        c.range(
            "controller.shift_low_speed_rad_s",
            k.shift_low_speed_rad_s,
            e.min_fuel_speed_rad_s,
            e.max_speed_rad_s,
        );
        c.range(
            "controller.shift_high_speed_rad_s",
            k.shift_high_speed_rad_s,
            k.shift_low_speed_rad_s,
            e.max_speed_rad_s,
        );
        c.positive(
            "controller.shift_reference_power_w",
            k.shift_reference_power_w,
        );
        c.range(
            "controller.shift_max_speed_rad_s",
            k.shift_max_speed_rad_s,
            k.shift_high_speed_rad_s,
            e.max_speed_rad_s,
        );
        c.range(
            "controller.shift_hysteresis_rad_s",
            k.shift_hysteresis_rad_s,
            0.0,
            200.0,
        );
        c.range(
            "controller.shift_torque_reserve",
            k.shift_torque_reserve,
            0.1,
            1.0,
        );
        c.range(
            "controller.shift_min_dwell_s",
            k.shift_min_dwell_s,
            0.0,
            20.0,
        );
        let s = &self.solver;
        c.range("solver.rtol", s.rtol, 1e-10, 1e-2);
        c.range("solver.atol_speed_mps", s.atol_speed_mps, 1e-10, 1.0);
        c.range("solver.max_step_s", s.max_step_s, 1e-4, 10.0);
        c.finish()
    }
}

/// Collects the first validation failure.
#[derive(Default)]
struct Check {
    error: Option<String>,
}

impl Check {
    fn fail(&mut self, key: &str, what: &str) {
        if self.error.is_none() {
            self.error = Some(format!("{key} = {what}"));
        }
    }

    fn range(&mut self, key: &str, value: f64, lo: f64, hi: f64) {
        if !(value.is_finite() && value >= lo && value <= hi) {
            self.fail(key, &format!("{value}: expected {lo}..={hi}"));
        }
    }

    fn positive(&mut self, key: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(key, &format!("{value}: expected > 0"));
        }
    }

    fn table(&mut self, xkey: &str, xs: &[f64], ykey: &str, ys: &[f64], ylo: f64, yhi: f64) {
        if xs.len() < 2 {
            self.fail(
                xkey,
                &format!("{} breakpoints: expected at least 2", xs.len()),
            );
            return;
        }
        if xs.len() != ys.len() {
            self.fail(
                ykey,
                &format!(
                    "{} values: expected {} (one per `{xkey}`)",
                    ys.len(),
                    xs.len()
                ),
            );
            return;
        }
        for i in 0..xs.len() {
            if !xs[i].is_finite() || (i > 0 && xs[i] <= xs[i - 1]) {
                self.fail(
                    &format!("{xkey}[{i}]"),
                    &format!("{}: expected finite and increasing", xs[i]),
                );
            }
            self.range(&format!("{ykey}[{i}]"), ys[i], ylo, yhi);
        }
    }

    fn machine(&mut self, name: &str, m: &MachineParams) {
        self.positive(&format!("{name}.inertia_kg_m2"), m.inertia_kg_m2);
        self.table(
            &format!("{name}.max_torque_speed_rad_s"),
            &m.max_torque_speed_rad_s,
            &format!("{name}.max_torque_nm"),
            &m.max_torque_nm,
            0.0,
            5000.0,
        );
        self.range(
            &format!("{name}.max_regen_torque_nm"),
            m.max_regen_torque_nm,
            0.0,
            5000.0,
        );
        self.range(
            &format!("{name}.loss_copper_w_per_nm2"),
            m.loss_copper_w_per_nm2,
            0.0,
            100.0,
        );
        self.range(
            &format!("{name}.loss_iron_w_s_per_rad"),
            m.loss_iron_w_s_per_rad,
            0.0,
            100.0,
        );
        self.range(
            &format!("{name}.loss_windage_w_s3_per_rad3"),
            m.loss_windage_w_s3_per_rad3,
            0.0,
            1.0,
        );
        self.range(
            &format!("{name}.loss_constant_w"),
            m.loss_constant_w,
            0.0,
            1e4,
        );
        self.range(
            &format!("{name}.gate_torque_nm"),
            m.gate_torque_nm,
            1e-3,
            100.0,
        );
        self.range(
            &format!("{name}.reduction_ratio"),
            m.reduction_ratio,
            0.1,
            30.0,
        );
    }

    fn finish(self) -> Result<(), String> {
        self.error.map_or(Ok(()), Err)
    }
}
