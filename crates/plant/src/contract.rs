//! The black-box plant contract (paper Section 2.2).
//!
//! capsimo sees nothing of a vehicle model but this step interface. It is shaped
//! like an FMI 2.0 co-simulation slave: the tool sets [`PlantInputs`], calls
//! [`Plant::advance`] and reads an [`Observation`]. Everything else — the hidden
//! continuous states `x_cr`, discrete states `x_dr`, the equations and the
//! plant's own controller `f_ctrl` (driver and torque split) — stays inside.
//!
//! # Invariants every implementation must honour
//! These are what the map generator, the demand simulation and the verification
//! rely on; [`check_inputs`] and [`check_observation`] test the checkable ones.
//! 1. [`Plant::reset`] puts the plant at time 0 with the given kept states; a
//!    plant is usable only after it (otherwise [`PlantError::NotReset`]).
//! 2. Inputs are held constant (zero-order hold) over each `advance(dt)`.
//! 3. A disabled source (`enables.ice == false`, …) delivers no torque or force;
//!    a disabled brake gives no friction braking force.
//! 4. `gear_hold = Some(g)` keeps the transmission in gear `g` (0 = neutral).
//! 5. `f_load_n` and `tau_load_nm` add load (positive values oppose motion);
//!    `soc_ext_per_s` and `coolant_ext_k_per_s` are added to the derivatives of
//!    soc and coolant temperature, so that the tool can hold those states.
//! 6. `advance` moves time forward by exactly `dt_s` or returns an error; after
//!    an error the plant must be reset before it is used again.
//! 7. Observations are finite, `gear` is within `0..=PlantInfo::gears`.

use crate::error::PlantError;

/// Which power sources and brakes the tool allows the plant's controller to use
/// (paper eq. 2: `u_ICE, u_EM1, u_EM2, u_brk`). A `false` source gives no
/// torque/force at all; the plant's controller makes do with the others.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Enables {
    /// Internal combustion engine may deliver torque and burn fuel.
    pub ice: bool,
    /// Electric machine 1 (on the engine shaft) may motor or generate.
    pub em1: bool,
    /// Electric machine 2 (rear axle) may motor or generate.
    pub em2: bool,
    /// Friction brakes may brake.
    pub brake: bool,
}

impl Enables {
    /// Everything enabled: the plant runs as its own controller intends.
    pub const ALL: Enables = Enables {
        ice: true,
        em1: true,
        em2: true,
        brake: true,
    };
    /// Pattern `{1,0,0,1}` used to generate `f_ICE`.
    pub const ICE_MAP: Enables = Enables {
        ice: true,
        em1: false,
        em2: false,
        brake: true,
    };
    /// Pattern `{0,1,0,1}` used to generate `f_EM1`.
    pub const EM1_MAP: Enables = Enables {
        ice: false,
        em1: true,
        em2: false,
        brake: true,
    };
    /// Pattern `{1,1,0,1}` used to generate `f_trn`.
    pub const TRN_MAP: Enables = Enables {
        ice: true,
        em1: true,
        em2: false,
        brake: true,
    };
    /// Pattern `{0,0,1,0}` used to generate `f_EM2` (brakes off, so that the
    /// largest regenerative force of EM2 is found).
    pub const EM2_MAP: Enables = Enables {
        ice: false,
        em1: false,
        em2: true,
        brake: false,
    };
}

impl Default for Enables {
    fn default() -> Self {
        Enables::ALL
    }
}

/// Optional direct commands of the torque split, for plants that expose them
/// (paper Section 2.2: "the tool may use other control signals, such as
/// demanded torque from the power sources"). The verification step replays an
/// optimal control through these. `None` leaves the quantity to the plant's
/// own controller. Plants that do not support them report so in
/// [`PlantInfo::split_commands`] and reject a `Some`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SplitCommand {
    /// Engine brake torque to deliver, N·m (the plant limits it physically).
    pub ice_torque_nm: Option<f64>,
    /// Force of EM2 at the wheels, N (positive drives, negative regenerates).
    pub em2_force_n: Option<f64>,
    /// Shaft (engine/EM1) speed to hold while the clutch is open or in
    /// neutral (series mode), rad/s.
    pub shaft_speed_rad_s: Option<f64>,
    /// Engine on (`true`: running, fuelled as needed) or off (`false`: stopped,
    /// no fuel). `None`: the plant's start/stop logic decides.
    pub engine_on: Option<bool>,
}

/// Everything the tool may set on a plant. Held constant over each
/// [`Plant::advance`] call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantInputs {
    /// Enabled power sources and brakes.
    pub enables: Enables,
    /// Extra load force at the wheels, N. Positive opposes forward motion.
    pub f_load_n: f64,
    /// Extra load torque on the shaft between EM1 and the transmission, N·m.
    /// Positive opposes the shaft's (forward) rotation.
    pub tau_load_nm: f64,
    /// External rate added to d soc/dt, 1/s (external charging > 0).
    pub soc_ext_per_s: f64,
    /// External rate added to the coolant temperature derivative, K/s.
    pub coolant_ext_k_per_s: f64,
    /// Hold this gear (0 = neutral, 1..=gears). `None`: the plant's shift logic.
    pub gear_hold: Option<u8>,
    /// Demanded vehicle speed of the reference `r = [v_dem, slope]`, m/s.
    pub v_dem_mps: f64,
    /// Road slope of the reference, rad (positive uphill).
    pub slope_rad: f64,
    /// Direct torque-split commands, if the plant supports them.
    pub split: SplitCommand,
}

impl Default for PlantInputs {
    fn default() -> Self {
        PlantInputs {
            enables: Enables::ALL,
            f_load_n: 0.0,
            tau_load_nm: 0.0,
            soc_ext_per_s: 0.0,
            coolant_ext_k_per_s: 0.0,
            gear_hold: None,
            v_dem_mps: 0.0,
            slope_rad: 0.0,
            split: SplitCommand::default(),
        }
    }
}

/// Initial values of the kept states (and of the vehicle speed) for
/// [`Plant::reset`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialState {
    /// Battery state of charge, fraction 0..1.
    pub soc: f64,
    /// Engine coolant temperature, °C.
    pub coolant_temp_c: f64,
    /// Vehicle speed, m/s (the plant starts its driveline consistently with it).
    pub v_veh_mps: f64,
}

impl Default for InitialState {
    fn default() -> Self {
        InitialState {
            soc: 0.5,
            coolant_temp_c: 20.0,
            v_veh_mps: 0.0,
        }
    }
}

/// What the tool may read from a plant (paper eq. 2 outputs plus the
/// derivatives of the kept states).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Observation {
    /// Simulation time since reset, s.
    pub t_s: f64,
    /// Battery state of charge, fraction 0..1.
    pub soc: f64,
    /// d soc/dt including the external rate, 1/s.
    pub dsoc_dt_per_s: f64,
    /// Engine coolant temperature, °C.
    pub coolant_temp_c: f64,
    /// d T/dt of the coolant including the external rate, K/s.
    pub dcoolant_dt_k_per_s: f64,
    /// Engaged gear, 0 = neutral.
    pub gear: u8,
    /// Fuel mass flow, kg/s.
    pub fuel_flow_kg_s: f64,
    /// Vehicle speed, m/s.
    pub v_veh_mps: f64,
    /// Traction force at the wheels, N: the force that, with the road load,
    /// accelerates the vehicle (the demand `F_veh` of the QS model).
    pub f_veh_n: f64,
    /// Torque on the shaft between EM1 and the transmission, N·m.
    pub tau_s_nm: f64,
    /// Speed of the shaft between EM1 and the transmission, rad/s.
    pub omega_s_rad_s: f64,
    /// Engine-out mass flows of the [`Species`] in [`Species::ALL`] order
    /// (NOx, HC, CO), kg/s: optional outputs, meaningful only for the
    /// species [`PlantInfo::emissions`] lists (0 for the others).
    pub engine_out_kg_s: [f64; 3],
    /// Electrical power out of the traction battery's terminals, W (> 0
    /// discharging, < 0 charging): an optional output, meaningful only when
    /// [`PlantInfo::reports_battery_power`] (0 otherwise). With it the QS
    /// model adds the parts' electrical powers and turns their sum into a
    /// soc rate through one battery map, instead of adding soc rates each
    /// measured with its part alone (paper eq. 4), which counts the
    /// battery's resistive loss once per part.
    pub battery_power_w: f64,
}

/// An engine-out pollutant a plant may report (an optional output of the
/// contract).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Species {
    /// Nitrogen oxides (as NO2 mass).
    Nox,
    /// Unburned hydrocarbons.
    Hc,
    /// Carbon monoxide.
    Co,
}

impl Species {
    /// Every species, in the order of [`Observation::engine_out_kg_s`].
    pub const ALL: [Species; 3] = [Species::Nox, Species::Hc, Species::Co];

    /// Lower-case key used in file keys and metric names (`nox`, `hc`, `co`).
    pub fn key(self) -> &'static str {
        match self {
            Species::Nox => "nox",
            Species::Hc => "hc",
            Species::Co => "co",
        }
    }

    /// Chemical label (`NOx`, `HC`, `CO`).
    pub fn label(self) -> &'static str {
        match self {
            Species::Nox => "NOx",
            Species::Hc => "HC",
            Species::Co => "CO",
        }
    }

    /// Index in [`Species::ALL`] and [`Observation::engine_out_kg_s`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The species with key `key` (`nox`, `hc`, `co`).
    pub fn from_key(key: &str) -> Option<Species> {
        Species::ALL.into_iter().find(|s| s.key() == key)
    }
}

impl Observation {
    /// Names of the fields in the order of [`Observation::values`], with units.
    pub const FIELDS: [(&'static str, &'static str); 11] = [
        ("t", "s"),
        ("soc", "1"),
        ("dsoc_dt", "1/s"),
        ("coolant_temp", "degC"),
        ("dcoolant_dt", "K/s"),
        ("gear", "1"),
        ("fuel_flow", "kg/s"),
        ("v_veh", "m/s"),
        ("f_veh", "N"),
        ("tau_s", "N*m"),
        ("omega_s", "rad/s"),
    ];

    /// The fields as numbers, in the order of [`Observation::FIELDS`].
    pub fn values(&self) -> [f64; 11] {
        [
            self.t_s,
            self.soc,
            self.dsoc_dt_per_s,
            self.coolant_temp_c,
            self.dcoolant_dt_k_per_s,
            f64::from(self.gear),
            self.fuel_flow_kg_s,
            self.v_veh_mps,
            self.f_veh_n,
            self.tau_s_nm,
            self.omega_s_rad_s,
        ]
    }
}

/// Static facts a plant tells about itself (not its internals).
#[derive(Clone, Debug, PartialEq)]
pub struct PlantInfo {
    /// Human-readable name, e.g. the parameter file's name.
    pub name: String,
    /// Forward gears (gear values `0..=gears`, 0 = neutral); 0: a fixed reduction.
    pub gears: u8,
    /// The parts besides the engine (EM1, EM2, battery, stop/start: [`crate::topology`]).
    pub parts: crate::Parts,
    /// Whether [`SplitCommand`] fields are honoured.
    pub split_commands: bool,
    /// Vehicle test mass, kg (used only to report and to scale tolerances).
    pub mass_kg: f64,
    /// Fuel lower heating value, J/kg.
    pub fuel_lhv_j_per_kg: f64,
    /// Fuel density, kg/m³ (to report L/100 km).
    pub fuel_density_kg_per_m3: f64,
    /// The traction battery's capacity and nominal voltage, if the plant
    /// tells them (charge throughput, A·h, and net electricity, kWh, are
    /// reported only then).
    pub battery: Option<BatteryFacts>,
    /// The engine-out emission flows the plant reports in
    /// [`Observation::engine_out_kg_s`] (empty: none), in [`Species::ALL`] order.
    pub emissions: Vec<Species>,
    /// Component sizes (peak powers, displacement) for requirements and
    /// cost ([`crate::ratings`]).
    pub ratings: crate::Ratings,
    /// Whether the traction battery charges from the grid (a plug-in
    /// hybrid): the electric-range test applies only then.
    pub plug_in: bool,
    /// Whether [`Observation::battery_power_w`] is reported (an optional
    /// output; only with a traction battery).
    pub reports_battery_power: bool,
}

/// Static facts about a plant's traction battery.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryFacts {
    /// Charge capacity, A·h (soc 0 → 1).
    pub capacity_ah: f64,
    /// Nominal (open-circuit) voltage, V: with the capacity, the energy of
    /// one unit of soc is `capacity_ah · 3600 · nominal_voltage_v` J.
    pub nominal_voltage_v: f64,
}

impl BatteryFacts {
    /// Energy of a soc change `dsoc` (1), kWh.
    pub fn energy_kwh(&self, dsoc: f64) -> f64 {
        dsoc * self.capacity_ah * self.nominal_voltage_v / 1000.0
    }

    /// Charge of a soc change `dsoc` (1), A·h.
    pub fn charge_ah(&self, dsoc: f64) -> f64 {
        dsoc * self.capacity_ah
    }
}

/// A dynamic vehicle model behind the black-box contract.
///
/// Object-safe: plants are usually handled as `Box<dyn Plant>`, created by a
/// [`PlantFactory`] so that each parallel worker owns its own instance. See the
/// [module docs](self) for the invariants.
pub trait Plant: Send {
    /// Static facts about the plant.
    fn info(&self) -> PlantInfo;

    /// Restart at time 0 s with the given kept states; inputs return to
    /// [`PlantInputs::default`] with `v_dem_mps = init.v_veh_mps`.
    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError>;

    /// Set the inputs held over the following `advance` calls.
    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError>;

    /// Integrate the hidden dynamics and run the hidden controller for `dt_s`
    /// seconds (`dt_s > 0`).
    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError>;

    /// The current observation.
    fn observe(&self) -> Observation;
}

/// Creates independent plant instances (one per worker thread).
pub trait PlantFactory: Send + Sync {
    /// A fresh plant; call [`Plant::reset`] before use.
    fn create(&self) -> Result<Box<dyn Plant>, PlantError>;

    /// How many instances may exist at once (`None`: any number). An FMU that
    /// can be instantiated only once per process returns `Some(1)`.
    fn max_instances(&self) -> Option<usize> {
        None
    }
}

/// Checks inputs against the contract before they reach a plant.
///
/// Returns [`PlantError::InvalidInput`] naming the first bad field.
pub fn check_inputs(inputs: &PlantInputs, info: &PlantInfo) -> Result<(), PlantError> {
    let finite = [
        ("f_load_n", inputs.f_load_n),
        ("tau_load_nm", inputs.tau_load_nm),
        ("soc_ext_per_s", inputs.soc_ext_per_s),
        ("coolant_ext_k_per_s", inputs.coolant_ext_k_per_s),
        ("v_dem_mps", inputs.v_dem_mps),
        ("slope_rad", inputs.slope_rad),
    ];
    for (name, value) in finite {
        if !value.is_finite() {
            return Err(PlantError::invalid_input(name, value, "a finite number"));
        }
    }
    if inputs.v_dem_mps < 0.0 {
        return Err(PlantError::invalid_input(
            "v_dem_mps",
            inputs.v_dem_mps,
            "a speed >= 0 m/s",
        ));
    }
    if inputs.slope_rad.abs() >= std::f64::consts::FRAC_PI_4 {
        return Err(PlantError::invalid_input(
            "slope_rad",
            inputs.slope_rad,
            "|slope| < pi/4 rad",
        ));
    }
    if let Some(g) = inputs.gear_hold
        && g > info.gears
    {
        return Err(PlantError::invalid_input(
            "gear_hold",
            f64::from(g),
            &format!("a gear in 0..={}", info.gears),
        ));
    }
    if inputs.enables.em2 && !info.parts.em2 && inputs.split.em2_force_n.is_some_and(|f| f != 0.0) {
        return Err(PlantError::invalid_input(
            "split.em2_force_n",
            inputs.split.em2_force_n.unwrap_or(0.0),
            "no EM2 force: this plant has no EM2",
        ));
    }
    let split = [
        ("split.ice_torque_nm", inputs.split.ice_torque_nm),
        ("split.em2_force_n", inputs.split.em2_force_n),
        ("split.shaft_speed_rad_s", inputs.split.shaft_speed_rad_s),
    ];
    for (name, value) in split {
        if let Some(v) = value {
            if !info.split_commands {
                return Err(PlantError::invalid_input(
                    name,
                    v,
                    "None: this plant takes no split commands",
                ));
            }
            if !v.is_finite() {
                return Err(PlantError::invalid_input(name, v, "a finite number"));
            }
        }
    }
    if inputs.split.engine_on.is_some() && !info.split_commands {
        return Err(PlantError::invalid_input(
            "split.engine_on",
            f64::NAN,
            "None: this plant takes no split commands",
        ));
    }
    Ok(())
}

/// Checks an initial state against the contract.
pub fn check_initial_state(init: &InitialState) -> Result<(), PlantError> {
    if !(init.soc.is_finite() && (0.0..=1.0).contains(&init.soc)) {
        return Err(PlantError::invalid_input(
            "soc",
            init.soc,
            "a state of charge in 0..=1",
        ));
    }
    if !(init.coolant_temp_c.is_finite() && (-40.0..=130.0).contains(&init.coolant_temp_c)) {
        return Err(PlantError::invalid_input(
            "coolant_temp_c",
            init.coolant_temp_c,
            "a coolant temperature in -40..=130 degC",
        ));
    }
    if !(init.v_veh_mps.is_finite() && init.v_veh_mps >= 0.0) {
        return Err(PlantError::invalid_input(
            "v_veh_mps",
            init.v_veh_mps,
            "a speed >= 0 m/s",
        ));
    }
    Ok(())
}

/// Name of the optional battery-power output, W ([`Observation::battery_power_w`]).
pub const BATTERY_POWER_FIELD: &str = "battery_power";

/// Names of the optional engine-out flows, kg/s, in [`Species::ALL`] order.
pub const ENGINE_OUT_FIELDS: [&str; 3] = ["nox_flow", "hc_flow", "co_flow"];

/// Checks that an observation honours the contract (finite values, gear in
/// range). Used by drivers of untrusted plants (FMUs, Python).
pub fn check_observation(obs: &Observation, info: &PlantInfo) -> Result<(), PlantError> {
    for ((name, _unit), value) in Observation::FIELDS.iter().zip(obs.values()) {
        if !value.is_finite() {
            return Err(PlantError::BadObservation {
                t_s: obs.t_s,
                field: name,
                value,
                expected: "a finite number".into(),
            });
        }
    }
    for s in &info.emissions {
        let value = obs.engine_out_kg_s[s.index()];
        if !(value.is_finite() && value >= 0.0) {
            return Err(PlantError::BadObservation {
                t_s: obs.t_s,
                field: ENGINE_OUT_FIELDS[s.index()],
                value,
                expected: "a finite flow >= 0 kg/s".into(),
            });
        }
    }
    if info.reports_battery_power && !obs.battery_power_w.is_finite() {
        return Err(PlantError::BadObservation {
            t_s: obs.t_s,
            field: BATTERY_POWER_FIELD,
            value: obs.battery_power_w,
            expected: "a finite power, W".into(),
        });
    }
    if obs.gear > info.gears {
        return Err(PlantError::BadObservation {
            t_s: obs.t_s,
            field: "gear",
            value: f64::from(obs.gear),
            expected: format!("a gear in 0..={}", info.gears),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests;
