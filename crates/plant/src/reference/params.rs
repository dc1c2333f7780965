//! Parameter files of the reference plants (TOML, one per concept).
//!
//! Every key carries its unit in its name (`mass_kg`, `inertia_kg_m2`, …);
//! unknown and missing keys are errors, and [`PlantParams::validate`] checks
//! every range, naming the key (`engine.displacement_l = -1: expected > 0`).
//! The variant is chosen by `kind = "combined"` (needs an `[em2]` table) or
//! `kind = "mild"` (must have none). See `plants/compact-combined.toml` for a
//! commented example with the public source of every value.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{FileProblem, PlantError, TomlProblem};

/// Which powertrain a parameter file describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// Combined (series-parallel) HEV: ICE + EM1 on the front, EM2 on the rear axle.
    Combined,
    /// Mild parallel HEV: the same car without EM2.
    Mild,
}

/// A whole parameter file.
#[derive(Clone, Debug, Deserialize, Serialize)]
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
    #[serde(skip_serializing_if = "Option::is_none")]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
    /// Engine-out emissions (optional `[engine.emissions]` table): with it
    /// the plant reports NOx, HC and CO flows, without it none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub emissions: Option<EmissionParams>,
}

/// Engine-out emissions as emission indices (pollutant mass per fuel mass)
/// of the hot engine, times a cold factor that falls linearly with coolant
/// temperature from `cold_temp_c` to 1 at `hot_temp_c` (ADVISOR's form of the
/// cold correction: cold and hot maps interpolated in coolant temperature).
/// Flows are the index times the fuel flow, so an unfuelled engine emits
/// nothing.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EmissionParams {
    /// Speed breakpoints of the NOx table, rad/s.
    pub speed_rad_s: Vec<f64>,
    /// Brake-torque breakpoints of the NOx table, N·m.
    pub torque_nm: Vec<f64>,
    /// NOx index, one row per speed breakpoint, one value per torque
    /// breakpoint, g per kg fuel (bilinear, clamped at the table's edges).
    pub nox_g_per_kg_fuel: Vec<Vec<f64>>,
    /// HC index of the hot engine, g per kg fuel.
    pub hc_g_per_kg_fuel: f64,
    /// CO index of the hot engine, g per kg fuel.
    pub co_g_per_kg_fuel: f64,
    /// Coolant temperature at which the cold factors hold, °C.
    pub cold_temp_c: f64,
    /// Coolant temperature from which the hot indices hold, °C.
    pub hot_temp_c: f64,
    /// NOx factor at `cold_temp_c`, 1.
    pub nox_cold_factor: f64,
    /// HC factor at `cold_temp_c`, 1.
    pub hc_cold_factor: f64,
    /// CO factor at `cold_temp_c`, 1.
    pub co_cold_factor: f64,
}

impl EmissionParams {
    fn check(&self, c: &mut Section) {
        let n = self.speed_rad_s.len();
        if self.nox_g_per_kg_fuel.len() != n {
            c.fail(
                "nox_g_per_kg_fuel",
                format!("{} rows", self.nox_g_per_kg_fuel.len()),
                &format!("{n} (one per `{}`)", c.key("speed_rad_s")),
            );
            return;
        }
        if !c.axis("speed_rad_s", &self.speed_rad_s) {
            return;
        }
        for (i, row) in self.nox_g_per_kg_fuel.iter().enumerate() {
            c.table(
                ("torque_nm", &self.torque_nm),
                (&format!("nox_g_per_kg_fuel[{i}]"), row),
                0.0,
                200.0,
            );
        }
        c.range("hc_g_per_kg_fuel", self.hc_g_per_kg_fuel, 0.0, 500.0);
        c.range("co_g_per_kg_fuel", self.co_g_per_kg_fuel, 0.0, 3000.0);
        c.range("cold_temp_c", self.cold_temp_c, -40.0, 60.0);
        c.range("hot_temp_c", self.hot_temp_c, self.cold_temp_c + 1.0, 130.0);
        for (key, f) in [
            ("nox_cold_factor", self.nox_cold_factor),
            ("hc_cold_factor", self.hc_cold_factor),
            ("co_cold_factor", self.co_cold_factor),
        ] {
            c.range(key, f, 0.0, 20.0);
        }
    }
}

/// Lumped coolant thermal model.
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    /// Whether the pack charges from the grid (a plug-in hybrid; default
    /// `false`): enables the electric-range test.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub plug_in: bool,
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
        problem: Box::new(FileProblem::Toml(Box::new(TomlProblem::new(text, e)))),
    }
}

impl PlantParams {
    /// The parts this parameter file describes ([`crate::PlantInfo::parts`]).
    pub fn parts(&self) -> crate::Parts {
        crate::Parts {
            em2: self.em2.is_some(),
            ..crate::Parts::HYBRID
        }
    }

    /// Reads, parses and validates a parameter file.
    pub fn load(path: &Path) -> Result<PlantParams, PlantError> {
        let text = std::fs::read_to_string(path).map_err(|e| PlantError::Parameters {
            path: path.to_path_buf(),
            problem: Box::new(FileProblem::Unreadable {
                cause: e.to_string(),
            }),
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses and validates parameter text; `path` names it in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<PlantParams, PlantError> {
        let params: PlantParams = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        params.check(path)?;
        Ok(params)
    }

    /// [`PlantParams::validate`] as a [`PlantError::Parameters`] naming `path`.
    pub(crate) fn check(&self, path: &Path) -> Result<(), PlantError> {
        self.validate().map_err(|problem| PlantError::Parameters {
            path: path.to_path_buf(),
            problem: Box::new(problem),
        })
    }

    /// Checks every range; the error names the key, its value and what was expected.
    ///
    /// Only the first failure is reported, so the sections are checked in the
    /// order of the file.
    pub fn validate(&self) -> Result<(), FileProblem> {
        let mut c = Check::default();
        self.vehicle.check(&mut c.section("vehicle"));
        self.driveline.check(&mut c.section("driveline"));
        self.engine.check(&mut c.section("engine"));
        self.thermal.check(&mut c.section("thermal"));
        self.em1.check(&mut c.section("em1"));
        match (self.kind, &self.em2) {
            (PlantKind::Combined, Some(m)) => m.check(&mut c.section("em2")),
            (PlantKind::Combined, None) => c.fail(
                "em2",
                "missing",
                "an [em2] table: kind = \"combined\" needs one",
            ),
            (PlantKind::Mild, Some(_)) => c.fail(
                "em2",
                "present",
                "no [em2] table: kind = \"mild\" has no EM2 (remove [em2] or set kind = \"combined\")",
            ),
            (PlantKind::Mild, None) => {}
        }
        self.battery.check(&mut c.section("battery"));
        self.driver.check(&mut c.section("driver"));
        self.controller
            .check(&mut c.section("controller"), &self.engine, &self.battery);
        self.solver.check(&mut c.section("solver"));
        c.finish()
    }
}

impl VehicleParams {
    fn check(&self, c: &mut Section) {
        c.range("mass_kg", self.mass_kg, 300.0, 5000.0);
        c.range("drag_area_m2", self.drag_area_m2, 0.1, 3.0);
        c.range("rolling_coefficient", self.rolling_coefficient, 0.0, 0.05);
        c.range("wheel_radius_m", self.wheel_radius_m, 0.15, 0.6);
        c.range("wheel_inertia_kg_m2", self.wheel_inertia_kg_m2, 0.0, 5.0);
        c.range(
            "air_density_kg_per_m3",
            self.air_density_kg_per_m3,
            0.5,
            1.5,
        );
        c.range("gravity_m_per_s2", self.gravity_m_per_s2, 9.7, 9.9);
        c.range(
            "standstill_speed_m_per_s",
            self.standstill_speed_m_per_s,
            0.01,
            1.0,
        );
    }
}

impl DrivelineParams {
    fn check(&self, c: &mut Section) {
        let ratios = &self.gear_ratios;
        if ratios.is_empty() || ratios.len() > 12 {
            c.fail("gear_ratios", format!("{} ratios", ratios.len()), "1..=12");
        }
        for (i, &r) in ratios.iter().enumerate() {
            c.range(&format!("gear_ratios[{i}]"), r, 0.5, 40.0);
            if i > 0 && r >= ratios[i - 1] {
                c.fail(
                    &format!("gear_ratios[{i}]"),
                    r,
                    "below the ratio of the gear before",
                );
            }
        }
        c.range("efficiency", self.efficiency, 0.5, 1.0);
        c.positive("stiffness_nm_per_rad", self.stiffness_nm_per_rad);
        c.positive("damping_nm_s_per_rad", self.damping_nm_s_per_rad);
        c.positive("clutch_capacity_nm", self.clutch_capacity_nm);
        c.range("shift_time_s", self.shift_time_s, 0.0, 2.0);
        c.range("sync_timeout_s", self.sync_timeout_s, 0.05, 5.0);
        c.range("lock_slip_rad_s", self.lock_slip_rad_s, 0.1, 50.0);
    }
}

impl EngineParams {
    fn check(&self, c: &mut Section) {
        let idle = self.idle_speed_rad_s;
        c.range("displacement_l", self.displacement_l, 0.3, 8.0);
        c.positive("inertia_kg_m2", self.inertia_kg_m2);
        c.range("idle_speed_rad_s", idle, 40.0, 200.0);
        c.range(
            "min_fuel_speed_rad_s",
            self.min_fuel_speed_rad_s,
            20.0,
            idle,
        );
        c.range("max_speed_rad_s", self.max_speed_rad_s, idle * 2.0, 1500.0);
        c.table(
            ("full_load_speed_rad_s", &self.full_load_speed_rad_s),
            ("full_load_torque_nm", &self.full_load_torque_nm),
            0.0,
            2000.0,
        );
        c.table(
            ("willans_speed_rad_s", &self.willans_speed_rad_s),
            ("willans_efficiency", &self.willans_efficiency),
            0.05,
            0.6,
        );
        c.table(
            ("willans_speed_rad_s", &self.willans_speed_rad_s),
            ("friction_torque_hot_nm", &self.friction_torque_hot_nm),
            0.0,
            500.0,
        );
        c.range(
            "willans_efficiency_scale",
            self.willans_efficiency_scale,
            0.5,
            1.2,
        );
        c.range(
            "friction_reference_temp_c",
            self.friction_reference_temp_c,
            40.0,
            130.0,
        );
        c.positive("oil_viscosity_b_k", self.oil_viscosity_b_k);
        c.range("oil_viscosity_c_k", self.oil_viscosity_c_k, 50.0, 400.0);
        c.range(
            "friction_viscosity_exponent",
            self.friction_viscosity_exponent,
            0.0,
            1.0,
        );
        c.range("fuel_lhv_j_per_kg", self.fuel_lhv_j_per_kg, 1e7, 1.3e8);
        c.range(
            "fuel_density_kg_per_m3",
            self.fuel_density_kg_per_m3,
            400.0,
            1100.0,
        );
        if let Some(e) = &self.emissions {
            e.check(&mut c.sub("emissions"));
        }
    }
}

impl ThermalParams {
    fn check(&self, c: &mut Section) {
        let open = self.thermostat_open_c;
        c.range("capacity_j_per_k", self.capacity_j_per_k, 5e3, 1e6);
        c.range(
            "coolant_heat_fraction",
            self.coolant_heat_fraction,
            0.0,
            0.6,
        );
        c.range("ambient_temp_c", self.ambient_temp_c, -40.0, 50.0);
        c.range("thermostat_open_c", open, 50.0, 120.0);
        c.range(
            "thermostat_full_c",
            self.thermostat_full_c,
            open + 1.0,
            130.0,
        );
        c.positive(
            "radiator_conductance_w_per_k",
            self.radiator_conductance_w_per_k,
        );
        c.positive(
            "convection_conductance_w_per_k",
            self.convection_conductance_w_per_k,
        );
    }
}

impl MachineParams {
    /// The same checks for EM1 and EM2 (the section names the machine).
    fn check(&self, c: &mut Section) {
        c.positive("inertia_kg_m2", self.inertia_kg_m2);
        c.table(
            ("max_torque_speed_rad_s", &self.max_torque_speed_rad_s),
            ("max_torque_nm", &self.max_torque_nm),
            0.0,
            5000.0,
        );
        c.range("max_regen_torque_nm", self.max_regen_torque_nm, 0.0, 5000.0);
        c.range(
            "loss_copper_w_per_nm2",
            self.loss_copper_w_per_nm2,
            0.0,
            100.0,
        );
        c.range(
            "loss_iron_w_s_per_rad",
            self.loss_iron_w_s_per_rad,
            0.0,
            100.0,
        );
        c.range(
            "loss_windage_w_s3_per_rad3",
            self.loss_windage_w_s3_per_rad3,
            0.0,
            1.0,
        );
        c.range("loss_constant_w", self.loss_constant_w, 0.0, 1e4);
        c.range("gate_torque_nm", self.gate_torque_nm, 1e-3, 100.0);
        c.range("reduction_ratio", self.reduction_ratio, 0.1, 30.0);
    }
}

impl BatteryParams {
    fn check(&self, c: &mut Section) {
        let cells = self.cells_in_series;
        if cells == 0 || cells > 1000 {
            c.fail("cells_in_series", cells, "1..=1000");
        }
        c.range("capacity_ah", self.capacity_ah, 0.1, 500.0);
        let soc = ("soc_breakpoints", self.soc_breakpoints.as_slice());
        c.table(soc, ("cell_ocv_v", &self.cell_ocv_v), 0.5, 5.0);
        c.table(
            soc,
            (
                "cell_resistance_discharge_ohm",
                &self.cell_resistance_discharge_ohm,
            ),
            1e-5,
            1.0,
        );
        c.table(
            soc,
            (
                "cell_resistance_charge_ohm",
                &self.cell_resistance_charge_ohm,
            ),
            1e-5,
            1.0,
        );
        if self.soc_breakpoints.first().is_some_and(|&s| s > 0.0)
            || self.soc_breakpoints.last().is_some_and(|&s| s < 1.0)
        {
            c.fail(
                "soc_breakpoints",
                format!("{:?}", self.soc_breakpoints),
                "breakpoints spanning 0..=1",
            );
        }
        c.range(
            "cell_polarization_resistance_ohm",
            self.cell_polarization_resistance_ohm,
            1e-6,
            1.0,
        );
        c.range(
            "polarization_time_constant_s",
            self.polarization_time_constant_s,
            0.1,
            1000.0,
        );
        c.range("coulombic_efficiency", self.coulombic_efficiency, 0.8, 1.0);
        c.positive("max_discharge_current_a", self.max_discharge_current_a);
        c.positive("max_charge_current_a", self.max_charge_current_a);
        c.range("soc_min", self.soc_min, 0.0, 0.9);
        c.range("soc_max", self.soc_max, self.soc_min + 0.05, 1.0);
        c.range("aux_power_w", self.aux_power_w, 0.0, 1e4);
    }
}

impl DriverParams {
    fn check(&self, c: &mut Section) {
        c.range("kp_per_s", self.kp_per_s, 0.01, 20.0);
        c.range("ki_per_s2", self.ki_per_s2, 0.0, 20.0);
        c.range("integrator_limit_n", self.integrator_limit_n, 0.0, 1e5);
        c.range("feedforward_filter_s", self.feedforward_filter_s, 0.0, 5.0);
        c.range("hold_force_n", self.hold_force_n, 0.0, 2e4);
    }
}

impl ControllerParams {
    /// Several bounds come from the engine speeds and the battery's soc window.
    fn check(&self, c: &mut Section, e: &EngineParams, b: &BatteryParams) {
        c.range("tick_s", self.tick_s, 0.001, 0.2);
        c.range("soc_target", self.soc_target, b.soc_min, b.soc_max);
        c.range("soc_low", self.soc_low, b.soc_min, self.soc_target);
        c.range("soc_hysteresis", self.soc_hysteresis, 0.0, 0.2);
        c.range("ev_max_power_w", self.ev_max_power_w, 0.0, 2e5);
        c.range("ev_max_speed_mps", self.ev_max_speed_mps, 0.0, 60.0);
        c.range("threshold_hysteresis", self.threshold_hysteresis, 0.0, 0.9);
        c.range("engine_min_on_s", self.engine_min_on_s, 0.0, 60.0);
        c.range("engine_min_off_s", self.engine_min_off_s, 0.0, 60.0);
        c.range("series_max_speed_mps", self.series_max_speed_mps, 0.0, 60.0);
        let (idle, max) = (e.idle_speed_rad_s, e.max_speed_rad_s);
        c.range("series_speed_rad_s", self.series_speed_rad_s, idle, max);
        c.range(
            "series_charge_power_w",
            self.series_charge_power_w,
            0.0,
            1e5,
        );
        c.range(
            "lps_torque_per_soc_nm",
            self.lps_torque_per_soc_nm,
            0.0,
            1e4,
        );
        c.range("lps_max_torque_nm", self.lps_max_torque_nm, 0.0, 500.0);
        c.range(
            "lps_min_load_fraction",
            self.lps_min_load_fraction,
            0.0,
            0.9,
        );
        c.range(
            "lps_floor_max_soc",
            self.lps_floor_max_soc,
            self.soc_target,
            b.soc_max,
        );
        c.range("regen_min_speed_mps", self.regen_min_speed_mps, 0.0, 10.0);
        // A correction held for one tick overshoots once bandwidth · tick nears 1.
        c.range(
            "speed_control_bandwidth_per_s",
            self.speed_control_bandwidth_per_s,
            0.1,
            0.9 / self.tick_s.max(1e-3),
        );
        let low = self.shift_low_speed_rad_s;
        c.range("shift_low_speed_rad_s", low, e.min_fuel_speed_rad_s, max);
        let high = self.shift_high_speed_rad_s;
        c.range("shift_high_speed_rad_s", high, low, max);
        c.positive("shift_reference_power_w", self.shift_reference_power_w);
        c.range(
            "shift_max_speed_rad_s",
            self.shift_max_speed_rad_s,
            high,
            max,
        );
        c.range(
            "shift_hysteresis_rad_s",
            self.shift_hysteresis_rad_s,
            0.0,
            200.0,
        );
        c.range("shift_torque_reserve", self.shift_torque_reserve, 0.1, 1.0);
        c.range("shift_min_dwell_s", self.shift_min_dwell_s, 0.0, 20.0);
    }
}

impl SolverParams {
    fn check(&self, c: &mut Section) {
        c.range("rtol", self.rtol, 1e-10, 1e-2);
        c.range("atol_speed_mps", self.atol_speed_mps, 1e-10, 1.0);
        c.range("max_step_s", self.max_step_s, 1e-4, 10.0);
    }
}

/// Collects the first validation failure.
#[derive(Default)]
struct Check {
    error: Option<FileProblem>,
}

impl Check {
    /// Records `key = value: expected …` unless an earlier check failed.
    fn fail(&mut self, key: &str, value: impl std::fmt::Display, expected: &str) {
        if self.error.is_none() {
            self.error = Some(FileProblem::Invalid {
                key: key.to_string(),
                value: value.to_string(),
                expected: expected.to_string(),
            });
        }
    }

    /// The checks of one TOML table, whose keys are named `table.key`.
    fn section<'a>(&'a mut self, table: &'a str) -> Section<'a> {
        Section {
            check: self,
            table: table.into(),
        }
    }

    fn finish(self) -> Result<(), FileProblem> {
        self.error.map_or(Ok(()), Err)
    }
}

/// The checks of one TOML table; every key is prefixed with the table's name.
struct Section<'a> {
    check: &'a mut Check,
    table: std::borrow::Cow<'a, str>,
}

impl Section<'_> {
    fn key(&self, key: &str) -> String {
        format!("{}.{key}", self.table)
    }

    /// The checks of a table nested in this one (`engine.emissions`).
    fn sub(&mut self, table: &str) -> Section<'_> {
        Section {
            table: format!("{}.{table}", self.table).into(),
            check: &mut *self.check,
        }
    }

    fn fail(&mut self, key: &str, value: impl std::fmt::Display, expected: &str) {
        let key = self.key(key);
        self.check.fail(&key, value, expected);
    }

    /// A finite value within `lo..=hi`.
    fn range(&mut self, key: &str, value: f64, lo: f64, hi: f64) {
        if !(value.is_finite() && value >= lo && value <= hi) {
            self.fail(key, value, &format!("{lo}..={hi}"));
        }
    }

    /// A finite value > 0.
    fn positive(&mut self, key: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(key, value, "> 0");
        }
    }

    /// A lookup table: at least two finite, increasing breakpoints `x`, and
    /// one value `y` per breakpoint within `ylo..=yhi`. Each is `(key, values)`.
    fn table(&mut self, x: (&str, &[f64]), y: (&str, &[f64]), ylo: f64, yhi: f64) {
        let ((xkey, xs), (ykey, ys)) = (x, y);
        if !self.axis(xkey, xs) {
            return;
        }
        if xs.len() != ys.len() {
            let expected = format!("{} (one per `{}`)", xs.len(), self.key(xkey));
            self.fail(ykey, format!("{} values", ys.len()), &expected);
            return;
        }
        for (i, &y) in ys.iter().enumerate() {
            self.range(&format!("{ykey}[{i}]"), y, ylo, yhi);
        }
    }

    /// Breakpoints: at least two, finite and increasing; whether they are.
    fn axis(&mut self, key: &str, xs: &[f64]) -> bool {
        if xs.len() < 2 {
            self.fail(key, format!("{} breakpoints", xs.len()), "at least 2");
            return false;
        }
        for i in 0..xs.len() {
            if !xs[i].is_finite() || (i > 0 && xs[i] <= xs[i - 1]) {
                self.fail(&format!("{key}[{i}]"), xs[i], "finite and increasing");
                return false;
            }
        }
        true
    }
}
