//! The variables of an exported FMU: one table shared by the slave (which
//! serves them) and the exporter (which writes them to `modelDescription.xml`).

/// The FMI 2.0 base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `fmi2Real` (f64).
    Real,
    /// `fmi2Integer` (i32).
    Integer,
    /// `fmi2Boolean` (an int, 0 or 1).
    Boolean,
}

/// The causality of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Set by the host before each step.
    Input,
    /// Set before initialisation (an initial value of a kept state).
    Parameter,
    /// Read after each step.
    Output,
}

/// One scalar variable of the exported FMU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Var {
    /// FMI name.
    pub name: &'static str,
    /// Base type.
    pub kind: Kind,
    /// Value reference (unique per base type).
    pub vr: u32,
    /// Causality.
    pub causality: Causality,
    /// SI unit (FMI unit name), `""` for none.
    pub unit: &'static str,
    /// Start value (inputs and parameters).
    pub start: f64,
    /// What it is.
    pub description: &'static str,
}

const fn var(
    name: &'static str,
    kind: Kind,
    vr: u32,
    causality: Causality,
    unit: &'static str,
    start: f64,
    description: &'static str,
) -> Var {
    Var {
        name,
        kind,
        vr,
        causality,
        unit,
        start,
        description,
    }
}

use Causality::{Input, Output, Parameter};
use Kind::{Boolean, Integer, Real};

/// Real input: extra load force at the wheels, N.
pub const F_LOAD: u32 = 0;
/// Real input: extra load torque on the EM1–transmission shaft, N·m.
pub const TAU_LOAD: u32 = 1;
/// Real input: external rate added to d soc/dt, 1/s.
pub const SOC_EXT: u32 = 2;
/// Real input: external rate added to dT/dt of the coolant, K/s.
pub const T_EXT: u32 = 3;
/// Real input: demanded vehicle speed, m/s.
pub const V_DEM: u32 = 4;
/// Real input: road slope, rad.
pub const SLOPE: u32 = 5;
/// Real input: engine torque command, N·m (used when `ice_torque_set`).
pub const ICE_TORQUE_CMD: u32 = 6;
/// Real input: EM2 wheel-force command, N (used when `em2_force_set`).
pub const EM2_FORCE_CMD: u32 = 7;
/// Real input: series-mode shaft-speed command, rad/s (used when `shaft_speed_set`).
pub const SHAFT_SPEED_CMD: u32 = 8;
/// Real parameter: initial soc, 1.
pub const SOC0: u32 = 10;
/// Real parameter: initial coolant temperature, °C.
pub const T0: u32 = 11;
/// Real parameter: initial vehicle speed, m/s.
pub const V0: u32 = 12;
/// First Real output (`soc`); the outputs follow in [`OUTPUT_REALS`] order.
pub const FIRST_OUTPUT: u32 = 20;
/// Integer input: gear to hold, −1 = the plant's shift logic.
pub const GEAR_HOLD: u32 = 0;
/// Integer output: engaged gear, 0 = neutral.
pub const GEAR: u32 = 20;
/// Boolean inputs 0..=3: enables of ICE, EM1, EM2, brakes.
pub const ENABLES: [u32; 4] = [0, 1, 2, 3];
/// Boolean input: use `ice_torque_cmd`.
pub const ICE_TORQUE_SET: u32 = 4;
/// Boolean input: use `em2_force_cmd`.
pub const EM2_FORCE_SET: u32 = 5;
/// Boolean input: use `shaft_speed_cmd`.
pub const SHAFT_SPEED_SET: u32 = 6;
/// Boolean input: use `engine_on_cmd`.
pub const ENGINE_ON_SET: u32 = 7;
/// Boolean input: engine on (true) or off, when `engine_on_set`.
pub const ENGINE_ON_CMD: u32 = 8;

/// Names of the Real outputs from [`FIRST_OUTPUT`] on.
pub const OUTPUT_REALS: [&str; 13] = [
    "soc",
    "dsoc_dt",
    "T",
    "dT_dt",
    "fuel_flow",
    "v_veh",
    "F_veh",
    "tau_s",
    "omega_s",
    "nox_flow",
    "hc_flow",
    "co_flow",
    "battery_power",
];

/// Every variable, in `modelDescription.xml` order.
pub const VARIABLES: [Var; 36] = [
    var(
        "u_ice",
        Boolean,
        0,
        Input,
        "",
        1.0,
        "enable the engine (u_ICE)",
    ),
    var("u_em1", Boolean, 1, Input, "", 1.0, "enable EM1 (u_EM1)"),
    var("u_em2", Boolean, 2, Input, "", 1.0, "enable EM2 (u_EM2)"),
    var(
        "u_brk",
        Boolean,
        3,
        Input,
        "",
        1.0,
        "enable the friction brakes (u_brk)",
    ),
    var(
        "F_load",
        Real,
        F_LOAD,
        Input,
        "N",
        0.0,
        "extra load force at the wheels, positive opposes motion",
    ),
    var(
        "tau_load",
        Real,
        TAU_LOAD,
        Input,
        "N.m",
        0.0,
        "extra load torque on the shaft EM1-transmission",
    ),
    var(
        "soc_ext",
        Real,
        SOC_EXT,
        Input,
        "1/s",
        0.0,
        "external rate added to d soc/dt",
    ),
    var(
        "T_ext",
        Real,
        T_EXT,
        Input,
        "K/s",
        0.0,
        "external rate added to the coolant dT/dt",
    ),
    var(
        "gear_hold",
        Integer,
        GEAR_HOLD,
        Input,
        "",
        -1.0,
        "hold this gear (0 = neutral), -1 = own shift logic",
    ),
    var(
        "v_dem",
        Real,
        V_DEM,
        Input,
        "m/s",
        0.0,
        "demanded vehicle speed",
    ),
    var(
        "slope",
        Real,
        SLOPE,
        Input,
        "rad",
        0.0,
        "road slope, positive uphill",
    ),
    var(
        "ice_torque_set",
        Boolean,
        ICE_TORQUE_SET,
        Input,
        "",
        0.0,
        "command the engine torque",
    ),
    var(
        "ice_torque_cmd",
        Real,
        ICE_TORQUE_CMD,
        Input,
        "N.m",
        0.0,
        "engine torque command",
    ),
    var(
        "em2_force_set",
        Boolean,
        EM2_FORCE_SET,
        Input,
        "",
        0.0,
        "command the EM2 force",
    ),
    var(
        "em2_force_cmd",
        Real,
        EM2_FORCE_CMD,
        Input,
        "N",
        0.0,
        "EM2 wheel force command",
    ),
    var(
        "shaft_speed_set",
        Boolean,
        SHAFT_SPEED_SET,
        Input,
        "",
        0.0,
        "command the series-mode shaft speed",
    ),
    var(
        "shaft_speed_cmd",
        Real,
        SHAFT_SPEED_CMD,
        Input,
        "rad/s",
        0.0,
        "series-mode shaft speed command",
    ),
    var(
        "engine_on_set",
        Boolean,
        ENGINE_ON_SET,
        Input,
        "",
        0.0,
        "command engine on/off",
    ),
    var(
        "engine_on_cmd",
        Boolean,
        ENGINE_ON_CMD,
        Input,
        "",
        0.0,
        "engine on (true) or off",
    ),
    var(
        "soc0",
        Real,
        SOC0,
        Parameter,
        "1",
        0.5,
        "initial state of charge",
    ),
    var(
        "T0",
        Real,
        T0,
        Parameter,
        "degC",
        20.0,
        "initial coolant temperature",
    ),
    var(
        "v0",
        Real,
        V0,
        Parameter,
        "m/s",
        0.0,
        "initial vehicle speed",
    ),
    var(
        "soc",
        Real,
        FIRST_OUTPUT,
        Output,
        "1",
        0.0,
        "battery state of charge",
    ),
    var(
        "dsoc_dt",
        Real,
        FIRST_OUTPUT + 1,
        Output,
        "1/s",
        0.0,
        "d soc/dt including soc_ext",
    ),
    var(
        "T",
        Real,
        FIRST_OUTPUT + 2,
        Output,
        "degC",
        0.0,
        "coolant temperature",
    ),
    var(
        "dT_dt",
        Real,
        FIRST_OUTPUT + 3,
        Output,
        "K/s",
        0.0,
        "coolant dT/dt including T_ext",
    ),
    var(
        "gear",
        Integer,
        GEAR,
        Output,
        "",
        0.0,
        "engaged gear, 0 = neutral",
    ),
    var(
        "fuel_flow",
        Real,
        FIRST_OUTPUT + 4,
        Output,
        "kg/s",
        0.0,
        "fuel mass flow",
    ),
    var(
        "v_veh",
        Real,
        FIRST_OUTPUT + 5,
        Output,
        "m/s",
        0.0,
        "vehicle speed",
    ),
    var(
        "F_veh",
        Real,
        FIRST_OUTPUT + 6,
        Output,
        "N",
        0.0,
        "traction force at the wheels (F_trn + F_EM2 + F_brk)",
    ),
    var(
        "tau_s",
        Real,
        FIRST_OUTPUT + 7,
        Output,
        "N.m",
        0.0,
        "torque of the shaft EM1-transmission",
    ),
    var(
        "omega_s",
        Real,
        FIRST_OUTPUT + 8,
        Output,
        "rad/s",
        0.0,
        "speed of the shaft EM1-transmission",
    ),
    var(
        "nox_flow",
        Real,
        FIRST_OUTPUT + 9,
        Output,
        "kg/s",
        0.0,
        "engine-out NOx mass flow (0 when the plant file has no [engine.emissions])",
    ),
    var(
        "hc_flow",
        Real,
        FIRST_OUTPUT + 10,
        Output,
        "kg/s",
        0.0,
        "engine-out HC mass flow (0 when the plant file has no [engine.emissions])",
    ),
    var(
        "co_flow",
        Real,
        FIRST_OUTPUT + 11,
        Output,
        "kg/s",
        0.0,
        "engine-out CO mass flow (0 when the plant file has no [engine.emissions])",
    ),
    var(
        "battery_power",
        Real,
        FIRST_OUTPUT + 12,
        Output,
        "W",
        0.0,
        "electrical power out of the traction battery's terminals, > 0 discharging (0 without a [battery])",
    ),
];

/// The `modelIdentifier` of exported FMUs (the binary is `<it>.so`).
pub const MODEL_IDENTIFIER: &str = "capsimo_fmu_slave";

/// The GUID of an FMU exporting this plant-parameter text: a stable 128-bit
/// FNV-1a hash of the text, formatted as `{8-4-4-4-12}` hex digits. The slave
/// recomputes it from `resources/plant.toml` and refuses a mismatch.
pub fn guid(plant_toml: &str) -> String {
    let mut h: u128 = 0x6c62272e07bb014262b821756295c58d;
    for b in plant_toml.bytes() {
        h ^= u128::from(b);
        h = h.wrapping_mul(0x0000000001000000000000000000013B);
    }
    let x = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[0..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    )
}

/// Finds a variable by base type and value reference.
pub fn find(kind: Kind, vr: u32) -> Option<&'static Var> {
    VARIABLES.iter().find(|v| v.kind == kind && v.vr == vr)
}
