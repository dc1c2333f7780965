//! Parameter files of the reference plants (TOML, one per concept).
//!
//! Every key carries its unit in its name (`mass_kg`, `inertia_kg_m2`, …);
//! unknown and missing keys are errors, and [`PlantParams::validate`] checks
//! every range, naming the key (`engine.displacement_l = -1: expected > 0`).
//! The variant is chosen by `kind`, which fixes the tables a file must have
//! and must not have:
//!
//! | kind | `[driveline]` | `[em1]` | `[em2]` | `[battery]` | `[alternator]` | `[starter]` |
//! |---|---|---|---|---|---|---|
//! | `"combined"` | yes | yes | yes | yes | no | no |
//! | `"mild"` | yes | yes | no | yes | no | no |
//! | `"conventional"` | yes | no | no | no | yes | optional (stop/start) |
//! | `"series"` | no | yes | yes | yes | no | no |
//!
//! The `[controller]` keys of the energy management, the shift schedule and
//! the series thermostat are likewise required or forbidden by kind (see
//! [`ControllerParams`]). See `plants/compact-combined.toml` for a commented
//! example with the public source of every value.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{FileProblem, PlantError, TomlProblem};

mod validate;

/// Which powertrain a parameter file describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// Combined (series-parallel) HEV: ICE + EM1 on the front, EM2 on the rear axle.
    Combined,
    /// Mild parallel HEV: the same car without EM2.
    Mild,
    /// Conventional car: the same engine and gearbox, no electric machine and
    /// no traction battery; the engine carries the auxiliary load through an
    /// alternator (with a `[starter]` table: stop/start).
    Conventional,
    /// Series HEV: the engine drives EM1 as a generator only; EM2 drives the
    /// wheels through a fixed reduction; no clutch and no gearbox.
    Series,
}

impl PlantKind {
    /// The kind as written in a file (`"combined"`, …).
    pub fn key(self) -> &'static str {
        match self {
            PlantKind::Combined => "combined",
            PlantKind::Mild => "mild",
            PlantKind::Conventional => "conventional",
            PlantKind::Series => "series",
        }
    }
}

/// A whole parameter file.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlantParams {
    /// `"combined"`, `"mild"`, `"conventional"` or `"series"`.
    pub kind: PlantKind,
    /// Human-readable name of the concept.
    pub name: String,
    /// Body, wheels and road load.
    pub vehicle: VehicleParams,
    /// Clutch, gearbox, final drive and half shafts (none for a series car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driveline: Option<DrivelineParams>,
    /// Gasoline engine.
    pub engine: EngineParams,
    /// Coolant circuit.
    pub thermal: ThermalParams,
    /// Starter-generator on the engine shaft (the generator of a series car;
    /// none for a conventional one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub em1: Option<MachineParams>,
    /// Rear-axle machine (combined), traction machine (series).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub em2: Option<MachineParams>,
    /// Traction battery and auxiliary load (none for a conventional car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery: Option<BatteryParams>,
    /// Alternator carrying the auxiliary load (conventional car only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alternator: Option<AlternatorParams>,
    /// Starter of a stop/start conventional car (without it the engine runs
    /// throughout the trip).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub starter: Option<StarterParams>,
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

/// The alternator of a conventional car: the engine carries the auxiliary
/// electrical load as an extra torque `aux_power_w / (efficiency · ω)`
/// while it runs. While a stop/start engine stands, the 12 V battery carries
/// the load (and the starter's cranking); the alternator repays that charge
/// at `recharge_power_w` once the engine runs again, so the energy is booked
/// as engine load within the trip (the 12 V battery's net energy, what it
/// still owes at the end, is [`crate::reference::Ledger::battery_chemical_j`]).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AlternatorParams {
    /// Auxiliary electrical load, W.
    pub aux_power_w: f64,
    /// Alternator efficiency (electrical out / mechanical in), 1.
    pub efficiency: f64,
    /// Extra electrical power that recharges the 12 V battery after a stop, W.
    pub recharge_power_w: f64,
}

/// The starter of a stop/start conventional car: it cranks the stopped
/// engine to its lowest fuelled speed when the driver wants to move.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StarterParams {
    /// Torque the starter applies to the crankshaft while cranking, N·m.
    pub crank_torque_nm: f64,
    /// Electrical power the starter draws from the 12 V battery while
    /// cranking, W.
    pub crank_power_w: f64,
    /// Time at standstill (brake held, nothing demanded) before the engine
    /// stops, s.
    pub stop_delay_s: f64,
    /// Coolant temperature below which the engine is not stopped (warm-up), °C.
    pub min_coolant_temp_c: f64,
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

/// The value of a `[controller]` key the file does not have (NaN).
fn absent() -> f64 {
    f64::NAN
}

/// Whether a `[controller]` key is absent ([`absent`]).
fn is_absent(v: &f64) -> bool {
    v.is_nan()
}

/// Rule-based energy management and transmission control (the ECU).
///
/// Which keys a file has depends on its kind (see
/// [`ControllerParams::keys`]): the energy management (`soc_*`, `ev_*`,
/// `series_*`, `lps_*`, `engine_min_*`, `regen_min_speed_mps`) belongs to the
/// hybrids, the shift schedule (`shift_*`) to every car with a gearbox, the
/// thermostat (`thermostat_*`, with `engine_min_*`, `series_charge_power_w`
/// and `regen_min_speed_mps`) to the series car. An absent key reads as NaN
/// and is never used.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// ECU sampling period, s.
    pub tick_s: f64,
    /// Target state of charge, 1.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub soc_target: f64,
    /// Below this soc the engine runs (and the combined plant drives in series
    /// mode at low speed), 1.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub soc_low: f64,
    /// Hysteresis of the soc thresholds, 1.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub soc_hysteresis: f64,
    /// Largest wheel power of electric driving, W.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub ev_max_power_w: f64,
    /// Largest speed of electric driving, m/s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub ev_max_speed_mps: f64,
    /// Hysteresis of the power and speed thresholds (fraction), 1.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub threshold_hysteresis: f64,
    /// Shortest engine-on time, s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub engine_min_on_s: f64,
    /// Shortest engine-off time, s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub engine_min_off_s: f64,
    /// Largest speed of series mode (combined), m/s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub series_max_speed_mps: f64,
    /// Engine speed in series mode and standstill charging, rad/s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub series_speed_rad_s: f64,
    /// Largest extra charging power in series mode, W.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub series_charge_power_w: f64,
    /// Load-point shift: charging torque per unit of soc below target, N·m.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub lps_torque_per_soc_nm: f64,
    /// Load-point shift: largest charging torque, N·m.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub lps_max_torque_nm: f64,
    /// Load-point shift: lowest engine torque when driving, as a fraction of
    /// full load, 1.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub lps_min_load_fraction: f64,
    /// Load-point shift: the torque floor fades out below this soc, 1.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub lps_floor_max_soc: f64,
    /// Speed below which regenerative braking fades out, m/s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub regen_min_speed_mps: f64,
    /// Bandwidth of the shaft speed controller (sync, idle, series), 1/s.
    pub speed_control_bandwidth_per_s: f64,
    /// Lowest engine speed the shift schedule aims for at no load, rad/s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub shift_low_speed_rad_s: f64,
    /// Lowest engine speed the shift schedule aims for at `shift_reference_power_w`, rad/s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub shift_high_speed_rad_s: f64,
    /// Wheel power at which the schedule aims for `shift_high_speed_rad_s`, W.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub shift_reference_power_w: f64,
    /// Highest engine speed before an upshift is forced, rad/s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub shift_max_speed_rad_s: f64,
    /// Speed hysteresis between up- and downshift, rad/s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub shift_hysteresis_rad_s: f64,
    /// Share of the available shaft torque a gear may need, 1.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub shift_torque_reserve: f64,
    /// Shortest time between two shifts, s.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub shift_min_dwell_s: f64,
    /// Series thermostat: the engine starts below this soc, 1.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub thermostat_soc_on: f64,
    /// Series thermostat: the engine stops above this soc, 1.
    #[serde(default = "absent", skip_serializing_if = "is_absent")]
    pub thermostat_soc_off: f64,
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
        match self.kind {
            PlantKind::Conventional => crate::Parts::conventional(self.starter.is_some()),
            _ => crate::Parts {
                em1: self.em1.is_some(),
                em2: self.em2.is_some(),
                battery: self.battery.is_some(),
                stop_start: true,
            },
        }
    }

    /// The auxiliary electrical load, W: the battery's, or the alternator's
    /// for a conventional car.
    pub fn aux_power_w(&self) -> f64 {
        match (&self.battery, &self.alternator) {
            (Some(b), _) => b.aux_power_w,
            (None, Some(a)) => a.aux_power_w,
            (None, None) => 0.0,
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
}
