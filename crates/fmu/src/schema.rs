//! The plant file of an FMU plant (`kind = "fmu"`): which FMU, and which of
//! its variables stand for each input, initial value and observation of the
//! plant contract.
//!
//! Each mapping is a variable name, or a table `{ name, scale, offset }` with
//! **contract value = scale × FMU value + offset** (both directions: an input
//! is written as `(value − offset) / scale`). E.g. a coolant temperature in
//! kelvin: `coolant_temp = { name = "T_coolant", offset = -273.15 }`.
//! Boolean and Integer variables take 0/1 and whole numbers; their scale and
//! offset are ignored.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::FmuError;

/// An FMU variable standing for a contract quantity.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum VarMap {
    /// Just the name: scale 1, offset 0.
    Name(String),
    /// Name with a unit conversion.
    Scaled(ScaledVar),
}

/// `{ name, scale = 1.0, offset = 0.0 }`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScaledVar {
    /// FMU variable name.
    pub name: String,
    /// Contract value per FMU value.
    #[serde(default = "one")]
    pub scale: f64,
    /// Added after scaling, in contract units.
    #[serde(default)]
    pub offset: f64,
}

fn one() -> f64 {
    1.0
}

impl VarMap {
    /// `(name, scale, offset)`.
    pub fn parts(&self) -> (&str, f64, f64) {
        match self {
            VarMap::Name(n) => (n, 1.0, 0.0),
            VarMap::Scaled(s) => (&s.name, s.scale, s.offset),
        }
    }
}

/// The whole plant file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuPlantFile {
    /// Must be `"fmu"`.
    pub kind: String,
    /// Plant name in reports (default: the file stem).
    pub name: Option<String>,
    /// The `.fmu` file, relative to the plant file.
    pub fmu: PathBuf,
    /// Expected `guid` of the FMU; a different one is an error.
    pub guid: Option<String>,
    /// Shared libraries to load with `RTLD_GLOBAL` before the FMU (e.g.
    /// libpython for pythonfmu FMUs), relative to the plant file.
    #[serde(default)]
    pub preload: Vec<PathBuf>,
    /// Longest `fmi2DoStep`, s: longer `advance` calls are split (for FMUs
    /// with fixed internal steps). Default: one doStep per advance.
    pub max_step_s: Option<f64>,
    /// Where the FMU's code runs (default: [`Isolation::Process`] for FMUs
    /// capsimo did not export, [`Isolation::None`] for capsimo's own).
    pub isolation: Option<Isolation>,
    /// Longest time one call into an isolated FMU may take, s (default
    /// [`DEFAULT_CALL_TIMEOUT_S`]); a longer one kills its host process.
    pub call_timeout_s: Option<f64>,
    /// Facts about the plant that an FMU does not tell.
    pub info: InfoSection,
    /// Contract inputs → FMU inputs.
    pub inputs: InputMap,
    /// Initial values of `reset` → FMU parameters (or inputs).
    pub initial: InitialMap,
    /// Observations → FMU outputs.
    pub outputs: OutputMap,
    /// Other FMU parameters to set before each initialisation.
    #[serde(default)]
    pub parameters: BTreeMap<String, ParamValue>,
}

/// Default of `call_timeout_s`, s.
pub const DEFAULT_CALL_TIMEOUT_S: f64 = 60.0;

/// `isolation`: where the FMU's code runs.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Isolation {
    /// In a child process per instance (an FMU host): a crash, abort or
    /// endless call of the FMU becomes an error instead of ending capsimo.
    Process,
    /// In capsimo's own process (fastest; a crash of the FMU ends capsimo).
    None,
}

/// `[info]`: what [`capsimo_plant::PlantInfo`] needs.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InfoSection {
    /// Number of forward gears (0: a fixed reduction, no gearbox).
    pub gears: u8,
    /// Whether the plant has EM2.
    pub has_em2: bool,
    /// Whether the plant has EM1 on the engine shaft (default true).
    #[serde(default = "yes")]
    pub has_em1: bool,
    /// Whether the plant has a traction battery (default true).
    #[serde(default = "yes")]
    pub has_battery: bool,
    /// Whether the engine may stop and restart during a trip (default true).
    #[serde(default = "yes")]
    pub stop_start: bool,
    /// Vehicle test mass, kg.
    pub mass_kg: f64,
    /// Fuel lower heating value, J/kg (default 42.6e6, gasoline).
    #[serde(default = "lhv")]
    pub fuel_lhv_j_per_kg: f64,
    /// Fuel density, kg/m³ (default 745, gasoline).
    #[serde(default = "density")]
    pub fuel_density_kg_per_m3: f64,
    /// Traction battery capacity, A·h (optional; with the voltage it
    /// enables the battery metrics).
    #[serde(default)]
    pub battery_capacity_ah: Option<f64>,
    /// Traction battery nominal voltage, V (optional).
    #[serde(default)]
    pub battery_nominal_voltage_v: Option<f64>,
    /// Engine peak power, kW (optional; needed by `[cost]` and reported).
    #[serde(default)]
    pub engine_kw: Option<f64>,
    /// Engine displacement, L (optional).
    #[serde(default)]
    pub engine_displacement_l: Option<f64>,
    /// EM1 peak power, kW (optional).
    #[serde(default)]
    pub em1_kw: Option<f64>,
    /// EM2 peak power, kW (optional).
    #[serde(default)]
    pub em2_kw: Option<f64>,
    /// Whether the battery charges from the grid (default `false`).
    #[serde(default)]
    pub plug_in: bool,
}

fn yes() -> bool {
    true
}

fn lhv() -> f64 {
    42.6e6
}
fn density() -> f64 {
    745.0
}

/// `[inputs]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputMap {
    /// `u_ICE` (Boolean, or 0/1).
    pub ice_enable: VarMap,
    /// `u_EM1`.
    pub em1_enable: VarMap,
    /// `u_EM2` (omit for a plant without EM2).
    pub em2_enable: Option<VarMap>,
    /// `u_brk`.
    pub brake_enable: VarMap,
    /// Extra wheel load force, N.
    pub f_load: VarMap,
    /// Extra shaft load torque, N·m.
    pub tau_load: VarMap,
    /// External soc rate, 1/s.
    pub soc_ext: VarMap,
    /// External coolant rate, K/s.
    pub coolant_ext: VarMap,
    /// Gear to hold, −1 = none (Integer or Real).
    pub gear_hold: VarMap,
    /// Demanded speed, m/s.
    pub v_dem: VarMap,
    /// Road slope, rad (omit: only a flat road is allowed).
    pub slope: Option<VarMap>,
    /// Engine torque command, N·m.
    pub ice_torque: Option<VarMap>,
    /// Boolean flag "use `ice_torque`" (omit: NaN means no command).
    pub ice_torque_set: Option<VarMap>,
    /// EM2 force command, N.
    pub em2_force: Option<VarMap>,
    /// Flag for `em2_force`.
    pub em2_force_set: Option<VarMap>,
    /// Series-mode shaft speed command, rad/s.
    pub shaft_speed: Option<VarMap>,
    /// Flag for `shaft_speed`.
    pub shaft_speed_set: Option<VarMap>,
    /// Engine on/off command (Boolean).
    pub engine_on: Option<VarMap>,
    /// Flag for `engine_on` (required with it).
    pub engine_on_set: Option<VarMap>,
}

/// `[initial]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialMap {
    /// Initial soc, 1.
    pub soc: VarMap,
    /// Initial coolant temperature, °C.
    pub coolant_temp: VarMap,
    /// Initial vehicle speed, m/s.
    pub v_veh: VarMap,
}

/// `[outputs]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputMap {
    /// soc, 1.
    pub soc: VarMap,
    /// d soc/dt, 1/s.
    pub dsoc_dt: VarMap,
    /// Coolant temperature, °C.
    pub coolant_temp: VarMap,
    /// Coolant dT/dt, K/s.
    pub dcoolant_dt: VarMap,
    /// Engaged gear (Integer or Real).
    pub gear: VarMap,
    /// Fuel flow, kg/s.
    pub fuel_flow: VarMap,
    /// Vehicle speed, m/s.
    pub v_veh: VarMap,
    /// Traction force at the wheels, N.
    pub f_veh: VarMap,
    /// Shaft torque, N·m.
    pub tau_s: VarMap,
    /// Shaft speed, rad/s.
    pub omega_s: VarMap,
    /// Engine-out NOx flow, kg/s (optional output: mapped, it is reported
    /// and a NOx criterion term may be used).
    #[serde(default)]
    pub nox_flow: Option<VarMap>,
    /// Engine-out HC flow, kg/s (optional output).
    #[serde(default)]
    pub hc_flow: Option<VarMap>,
    /// Engine-out CO flow, kg/s (optional output).
    #[serde(default)]
    pub co_flow: Option<VarMap>,
    /// Electrical power out of the traction battery's terminals, W (> 0
    /// discharging, < 0 charging; optional output: mapped, it is reported as
    /// [`Observation::battery_power_w`](capsimo_plant::Observation::battery_power_w);
    /// only with `info.has_battery`).
    #[serde(default)]
    pub battery_power: Option<VarMap>,
}

/// A value of `[parameters]`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ParamValue {
    /// true/false.
    Bool(bool),
    /// A whole number.
    Int(i64),
    /// A number.
    Float(f64),
}

impl ParamValue {
    /// As a number (true = 1).
    pub fn as_f64(self) -> f64 {
        match self {
            ParamValue::Bool(b) => f64::from(u8::from(b)),
            ParamValue::Int(i) => i as f64,
            ParamValue::Float(f) => f,
        }
    }
}

/// A toml error naming line and column.
fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> FmuError {
    FmuError::PlantFile {
        path: path.to_path_buf(),
        message: capsimo_plant::error::toml_error_message(text, e),
    }
}

impl FmuPlantFile {
    /// Reads and checks a plant file.
    pub fn load(path: &Path) -> Result<FmuPlantFile, FmuError> {
        let text = std::fs::read_to_string(path).map_err(|source| FmuError::Io {
            path: path.to_path_buf(),
            action: "cannot read the plant file",
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses and checks plant-file text (`path` for messages).
    pub fn from_toml_str(text: &str, path: &Path) -> Result<FmuPlantFile, FmuError> {
        let file: FmuPlantFile = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        let bad = |message: String| {
            Err(FmuError::PlantFile {
                path: path.to_path_buf(),
                message,
            })
        };
        if file.kind != "fmu" {
            return bad(format!("kind = \"{}\": expected \"fmu\"", file.kind));
        }
        if let Some(h) = file.max_step_s
            && !(h.is_finite() && h > 0.0)
        {
            return bad(format!("max_step_s = {h}: expected a step > 0 s"));
        }
        if let Some(t) = file.call_timeout_s
            && !(t.is_finite() && t > 0.0)
        {
            return bad(format!(
                "call_timeout_s = {t}: expected a finite timeout > 0 s"
            ));
        }
        let i = &file.info;
        if !(i.mass_kg.is_finite() && i.mass_kg > 0.0) {
            return bad(format!(
                "info.mass_kg = {}: expected a mass > 0 kg",
                i.mass_kg
            ));
        }
        if !(i.fuel_lhv_j_per_kg > 0.0 && i.fuel_density_kg_per_m3 > 0.0) {
            return bad(
                "info.fuel_lhv_j_per_kg and info.fuel_density_kg_per_m3 must be > 0".into(),
            );
        }
        for (key, v, unit) in [
            ("battery_capacity_ah", i.battery_capacity_ah, "A*h"),
            (
                "battery_nominal_voltage_v",
                i.battery_nominal_voltage_v,
                "V",
            ),
            ("engine_kw", i.engine_kw, "kW"),
            ("engine_displacement_l", i.engine_displacement_l, "L"),
            ("em1_kw", i.em1_kw, "kW"),
            ("em2_kw", i.em2_kw, "kW"),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return bad(format!("info.{key} = {v}: expected a value > 0 {unit}"));
            }
        }
        if i.battery_capacity_ah.is_some() != i.battery_nominal_voltage_v.is_some() {
            return bad(
                "info.battery_capacity_ah and info.battery_nominal_voltage_v: expected both or neither"
                    .into(),
            );
        }
        if file.outputs.battery_power.is_some() && !i.has_battery {
            return bad(format!(
                "outputs.{}: a battery-power output needs a traction battery; expected info.has_battery = true or no outputs.{0}",
                capsimo_plant::BATTERY_POWER_FIELD
            ));
        }
        if file.inputs.engine_on.is_some() && file.inputs.engine_on_set.is_none() {
            return bad(
                "inputs.engine_on needs inputs.engine_on_set (a Boolean has no 'none' value)"
                    .into(),
            );
        }
        let scaled = file.all_maps().into_iter().find(|(_, m)| {
            let (_, scale, offset) = m.parts();
            !(scale.is_finite() && scale != 0.0 && offset.is_finite())
        });
        if let Some((key, m)) = scaled {
            let (_, scale, offset) = m.parts();
            return bad(format!(
                "{key}: scale = {scale}, offset = {offset}: expected a finite, non-zero scale and a finite offset"
            ));
        }
        Ok(file)
    }

    /// Every mapping with its key (`inputs.f_load`, …).
    pub fn all_maps(&self) -> Vec<(String, &VarMap)> {
        let i = &self.inputs;
        let o = &self.outputs;
        let n = &self.initial;
        let mut all: Vec<(&str, Option<&VarMap>)> = vec![
            ("inputs.ice_enable", Some(&i.ice_enable)),
            ("inputs.em1_enable", Some(&i.em1_enable)),
            ("inputs.em2_enable", i.em2_enable.as_ref()),
            ("inputs.brake_enable", Some(&i.brake_enable)),
            ("inputs.f_load", Some(&i.f_load)),
            ("inputs.tau_load", Some(&i.tau_load)),
            ("inputs.soc_ext", Some(&i.soc_ext)),
            ("inputs.coolant_ext", Some(&i.coolant_ext)),
            ("inputs.gear_hold", Some(&i.gear_hold)),
            ("inputs.v_dem", Some(&i.v_dem)),
            ("inputs.slope", i.slope.as_ref()),
            ("inputs.ice_torque", i.ice_torque.as_ref()),
            ("inputs.ice_torque_set", i.ice_torque_set.as_ref()),
            ("inputs.em2_force", i.em2_force.as_ref()),
            ("inputs.em2_force_set", i.em2_force_set.as_ref()),
            ("inputs.shaft_speed", i.shaft_speed.as_ref()),
            ("inputs.shaft_speed_set", i.shaft_speed_set.as_ref()),
            ("inputs.engine_on", i.engine_on.as_ref()),
            ("inputs.engine_on_set", i.engine_on_set.as_ref()),
            ("initial.soc", Some(&n.soc)),
            ("initial.coolant_temp", Some(&n.coolant_temp)),
            ("initial.v_veh", Some(&n.v_veh)),
        ];
        all.extend([
            ("outputs.soc", Some(&o.soc)),
            ("outputs.dsoc_dt", Some(&o.dsoc_dt)),
            ("outputs.coolant_temp", Some(&o.coolant_temp)),
            ("outputs.dcoolant_dt", Some(&o.dcoolant_dt)),
            ("outputs.gear", Some(&o.gear)),
            ("outputs.fuel_flow", Some(&o.fuel_flow)),
            ("outputs.v_veh", Some(&o.v_veh)),
            ("outputs.f_veh", Some(&o.f_veh)),
            ("outputs.tau_s", Some(&o.tau_s)),
            ("outputs.omega_s", Some(&o.omega_s)),
            ("outputs.nox_flow", o.nox_flow.as_ref()),
            ("outputs.hc_flow", o.hc_flow.as_ref()),
            ("outputs.co_flow", o.co_flow.as_ref()),
            ("outputs.battery_power", o.battery_power.as_ref()),
        ]);
        all.into_iter()
            .filter_map(|(k, m)| m.map(|m| (k.to_string(), m)))
            .collect()
    }
}

/// The `kind` of a plant file (`None` if it has none or is not TOML), to
/// choose between the reference plants and FMU plants.
pub fn peek_kind(text: &str) -> Option<String> {
    let table: toml::Table = toml::from_str(text).ok()?;
    table.get("kind")?.as_str().map(str::to_string)
}

impl InfoSection {
    /// The ratings the file declares.
    pub fn ratings(&self) -> capsimo_plant::Ratings {
        capsimo_plant::Ratings {
            engine_kw: self.engine_kw,
            engine_displacement_l: self.engine_displacement_l,
            em1_kw: self.em1_kw,
            em2_kw: self.em2_kw,
        }
    }

    /// The battery facts, when both keys are given.
    pub fn battery(&self) -> Option<capsimo_plant::BatteryFacts> {
        Some(capsimo_plant::BatteryFacts {
            capacity_ah: self.battery_capacity_ah?,
            nominal_voltage_v: self.battery_nominal_voltage_v?,
        })
    }
}

#[cfg(test)]
mod battery_tests {
    use super::*;

    /// The shipped example plant file with `extra` added to its `[info]`.
    fn with_info(extra: &str) -> Result<FmuPlantFile, FmuError> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plants/example-fmu.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        let text = text.replacen("[info]", &format!("[info]\n{extra}"), 1);
        FmuPlantFile::from_toml_str(&text, &path)
    }

    #[test]
    fn battery_facts_are_optional_come_in_pairs_and_must_be_positive() {
        assert_eq!(with_info("").unwrap().info.battery(), None);
        let both =
            with_info("battery_capacity_ah = 6.5\nbattery_nominal_voltage_v = 200.0").unwrap();
        assert_eq!(
            both.info.battery(),
            Some(capsimo_plant::BatteryFacts {
                capacity_ah: 6.5,
                nominal_voltage_v: 200.0
            })
        );
        let one = with_info("battery_capacity_ah = 6.5")
            .unwrap_err()
            .to_string();
        assert!(one.contains("expected both or neither"), "{one}");
        let negative = with_info("battery_capacity_ah = -1.0\nbattery_nominal_voltage_v = 200.0")
            .unwrap_err()
            .to_string();
        assert!(
            negative.contains("info.battery_capacity_ah = -1: expected a value > 0 A*h"),
            "{negative}"
        );
    }

    #[test]
    fn ratings_are_read_from_info_and_a_bad_one_is_named() {
        // The shipped example declares the reference combined car's ratings.
        let r = with_info("").unwrap().info.ratings();
        assert_eq!(r.engine_kw, Some(94.9));
        assert_eq!(r.em2_kw, Some(49.0));
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plants/example-fmu.toml"),
        )
        .unwrap();
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plants/example-fmu.toml");
        let bad =
            FmuPlantFile::from_toml_str(&text.replace("em1_kw = 24.5", "em1_kw = -2.0"), &path)
                .unwrap_err()
                .to_string();
        assert!(
            bad.contains("info.em1_kw = -2: expected a value > 0 kW"),
            "{bad}"
        );
        assert!(!with_info("").unwrap().info.plug_in);
    }
}
