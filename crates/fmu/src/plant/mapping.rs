//! The plant file's mapping of contract fields to FMU variables, resolved
//! against the model description, and the values it writes.

use std::path::Path;

use capsimo_plant::PlantInputs;

use crate::error::FmuError;
use crate::host::protocol::Op;
use crate::md::{ModelDescription, VarType};
use crate::schema::{FmuPlantFile, OutputMap, ParamValue, VarMap};

/// A mapped variable: contract value = `scale` × FMU value + `offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Bound {
    ty: VarType,
    vr: u32,
    /// Contract units per FMU unit.
    pub(super) scale: f64,
    /// Contract value at FMU value 0.
    pub(super) offset: f64,
}

/// Values to write, grouped by type.
#[derive(Clone, Default)]
pub(super) struct Writes {
    real: (Vec<u32>, Vec<f64>),
    int: (Vec<u32>, Vec<i32>),
    bool: (Vec<u32>, Vec<bool>),
}

impl Writes {
    /// Queues a contract value for `b`.
    pub(super) fn put(&mut self, b: &Bound, value: f64) {
        match b.ty {
            VarType::Real => {
                self.real.0.push(b.vr);
                self.real.1.push((value - b.offset) / b.scale);
            }
            VarType::Integer => {
                self.int.0.push(b.vr);
                self.int.1.push(value.round() as i32);
            }
            VarType::Boolean | VarType::String => {
                self.bool.0.push(b.vr);
                self.bool.1.push(value != 0.0);
            }
        }
    }

    /// The entries whose value differs from `previous` (same mapping, same order).
    pub(super) fn changed_since(&self, previous: &Writes) -> Writes {
        fn diff<T: Copy + PartialEq>(
            now: &(Vec<u32>, Vec<T>),
            before: &(Vec<u32>, Vec<T>),
            same: impl Fn(T, T) -> bool,
        ) -> (Vec<u32>, Vec<T>) {
            let mut out = (Vec::new(), Vec::new());
            for (k, (&vr, &v)) in now.0.iter().zip(&now.1).enumerate() {
                if before.0.get(k) != Some(&vr) || !before.1.get(k).is_some_and(|&b| same(b, v)) {
                    out.0.push(vr);
                    out.1.push(v);
                }
            }
            out
        }
        Writes {
            real: diff(&self.real, &previous.real, |a: f64, b: f64| {
                a.to_bits() == b.to_bits()
            }),
            int: diff(&self.int, &previous.int, |a, b| a == b),
            bool: diff(&self.bool, &previous.bool, |a, b| a == b),
        }
    }

    /// The set calls that write these values.
    pub(super) fn ops<'a>(&'a self, ops: &mut Vec<Op<'a>>) {
        if !self.real.0.is_empty() {
            ops.push(Op::SetReal(&self.real.0, &self.real.1));
        }
        if !self.int.0.is_empty() {
            ops.push(Op::SetInteger(&self.int.0, &self.int.1));
        }
        if !self.bool.0.is_empty() {
            ops.push(Op::SetBoolean(&self.bool.0, &self.bool.1));
        }
    }
}

/// Outputs read in one call: (value references, indices into `Mapping::outputs`).
pub(super) type ReadGroup = (Vec<u32>, Vec<usize>);

/// A split command: value and optional "set" flag.
type Command = (Option<Bound>, Option<Bound>);

/// The plant file's mapping, resolved against the model description.
pub(super) struct Mapping {
    enables: [Option<Bound>; 4],
    /// f_load, tau_load, soc_ext, coolant_ext, v_dem.
    reals: [Bound; 5],
    /// The road slope, if the FMU has it.
    pub(super) slope: Option<Bound>,
    gear_hold: Bound,
    /// ice_torque, em2_force, shaft_speed, engine_on.
    split: [Command; 4],
    /// soc, coolant_temp, v_veh of [`InitialState`](capsimo_plant::InitialState).
    pub(super) initial: [Bound; 3],
    /// In [`Observation::FIELDS`] order without `t`, then the mapped
    /// engine-out flows (see `engine_out`), then the battery power when
    /// mapped (see `battery_power`).
    pub(super) outputs: Vec<Bound>,
    /// For each [`Species`], its index in `outputs` when the FMU reports it.
    pub(super) engine_out: [Option<usize>; 3],
    /// The index in `outputs` of the battery power (W), when the FMU reports it.
    pub(super) battery_power: Option<usize>,
    /// The outputs grouped for one `fmi2GetReal` and one `fmi2GetInteger`:
    /// (value references, indices into `outputs`).
    pub(super) reads: (ReadGroup, ReadGroup),
    /// The `[parameters]` and their values.
    pub(super) parameters: Vec<(Bound, f64)>,
}

/// The variable `m` maps key `key` to, checked to have one of `causalities`
/// and of `types`.
fn resolve(
    (path, md): (&Path, &ModelDescription),
    key: &str,
    m: &VarMap,
    causalities: &[&str],
    types: &[VarType],
) -> Result<Bound, FmuError> {
    let (name, scale, offset) = m.parts();
    let problem = |problem: String| FmuError::Variable {
        path: path.to_path_buf(),
        key: key.to_string(),
        variable: name.to_string(),
        problem,
    };
    let v = md
        .variable(name)
        .ok_or_else(|| problem("no such variable in modelDescription.xml".into()))?;
    if !causalities.contains(&v.causality.as_str()) {
        return Err(problem(format!(
            "causality \"{}\", expected {}",
            v.causality,
            causalities.join(" or ")
        )));
    }
    if !types.contains(&v.ty) {
        return Err(problem(format!("type {:?}, expected {types:?}", v.ty)));
    }
    Ok(Bound {
        ty: v.ty,
        vr: v.vr,
        scale,
        offset,
    })
}

const INPUT: &[&str] = &["input"];
const START: &[&str] = &["parameter", "input"];
const OUTPUT: &[&str] = &["output", "local"];
const REAL: &[VarType] = &[VarType::Real];
const FLAG: &[VarType] = &[VarType::Boolean, VarType::Integer, VarType::Real];
const WHOLE: &[VarType] = &[VarType::Integer, VarType::Real];

/// The `[parameters]` of `file` and their values.
fn parameters(
    fmu: (&Path, &ModelDescription),
    file: &FmuPlantFile,
) -> Result<Vec<(Bound, f64)>, FmuError> {
    let mut parameters = Vec::new();
    for (name, value) in &file.parameters {
        let types = match value {
            ParamValue::Float(_) => REAL,
            _ => FLAG,
        };
        let key = format!("parameters.{name}");
        let b = resolve(fmu, &key, &VarMap::Name(name.clone()), START, types)?;
        parameters.push((b, value.as_f64()));
    }
    Ok(parameters)
}

/// The resolved `[outputs]`: see [`Mapping::outputs`], [`Mapping::engine_out`]
/// and [`Mapping::battery_power`].
type Outputs = (Vec<Bound>, [Option<usize>; 3], Option<usize>);

/// The `[outputs]` in [`Observation::FIELDS`](capsimo_plant::Observation::FIELDS)
/// order without `t`, then the mapped engine-out flows, then the mapped
/// battery power; for each [`Species`](capsimo_plant::Species) its index
/// among them when mapped, and the battery power's.
fn outputs(fmu: (&Path, &ModelDescription), o: &OutputMap) -> Result<Outputs, FmuError> {
    let r = |key: &str, m: &VarMap, t: &[VarType]| resolve(fmu, key, m, OUTPUT, t);
    let mut outputs = vec![
        r("outputs.soc", &o.soc, REAL)?,
        r("outputs.dsoc_dt", &o.dsoc_dt, REAL)?,
        r("outputs.coolant_temp", &o.coolant_temp, REAL)?,
        r("outputs.dcoolant_dt", &o.dcoolant_dt, REAL)?,
        r("outputs.gear", &o.gear, WHOLE)?,
        r("outputs.fuel_flow", &o.fuel_flow, REAL)?,
        r("outputs.v_veh", &o.v_veh, REAL)?,
        r("outputs.f_veh", &o.f_veh, REAL)?,
        r("outputs.tau_s", &o.tau_s, REAL)?,
        r("outputs.omega_s", &o.omega_s, REAL)?,
    ];
    let mut engine_out = [None; 3];
    let optional = [&o.nox_flow, &o.hc_flow, &o.co_flow];
    for (k, m) in optional.into_iter().enumerate() {
        if let Some(m) = m {
            let key = format!("outputs.{}", capsimo_plant::ENGINE_OUT_FIELDS[k]);
            outputs.push(r(&key, m, REAL)?);
            engine_out[k] = Some(outputs.len() - 1);
        }
    }
    let mut battery_power = None;
    if let Some(m) = &o.battery_power {
        let key = format!("outputs.{}", capsimo_plant::BATTERY_POWER_FIELD);
        outputs.push(r(&key, m, REAL)?);
        battery_power = Some(outputs.len() - 1);
    }
    Ok((outputs, engine_out, battery_power))
}

/// `outputs` grouped for one `fmi2GetReal` and one `fmi2GetInteger`.
fn read_groups(outputs: &[Bound]) -> (ReadGroup, ReadGroup) {
    let mut reads: (ReadGroup, ReadGroup) = Default::default();
    for (k, b) in outputs.iter().enumerate() {
        let group = if b.ty == VarType::Integer {
            &mut reads.1
        } else {
            &mut reads.0
        };
        group.0.push(b.vr);
        group.1.push(k);
    }
    reads
}

impl Mapping {
    /// The mapping of `file`, checked against the FMU's model description.
    pub(super) fn resolve(
        fmu: (&Path, &ModelDescription),
        file: &FmuPlantFile,
    ) -> Result<Mapping, FmuError> {
        // In the order of the plant file's tables: the first bad key is named.
        let parameters = parameters(fmu, file)?;
        let i = &file.inputs;
        let r = |key: &str, m: &VarMap, c: &[&str], t: &[VarType]| resolve(fmu, key, m, c, t);
        let opt = |key: &str, m: &Option<VarMap>, t: &[VarType]| {
            m.as_ref().map(|m| r(key, m, INPUT, t)).transpose()
        };
        let mut map = Mapping {
            enables: [
                Some(r("inputs.ice_enable", &i.ice_enable, INPUT, FLAG)?),
                Some(r("inputs.em1_enable", &i.em1_enable, INPUT, FLAG)?),
                opt("inputs.em2_enable", &i.em2_enable, FLAG)?,
                Some(r("inputs.brake_enable", &i.brake_enable, INPUT, FLAG)?),
            ],
            reals: [
                r("inputs.f_load", &i.f_load, INPUT, REAL)?,
                r("inputs.tau_load", &i.tau_load, INPUT, REAL)?,
                r("inputs.soc_ext", &i.soc_ext, INPUT, REAL)?,
                r("inputs.coolant_ext", &i.coolant_ext, INPUT, REAL)?,
                r("inputs.v_dem", &i.v_dem, INPUT, REAL)?,
            ],
            slope: opt("inputs.slope", &i.slope, REAL)?,
            gear_hold: r("inputs.gear_hold", &i.gear_hold, INPUT, WHOLE)?,
            split: [
                (
                    opt("inputs.ice_torque", &i.ice_torque, REAL)?,
                    opt("inputs.ice_torque_set", &i.ice_torque_set, FLAG)?,
                ),
                (
                    opt("inputs.em2_force", &i.em2_force, REAL)?,
                    opt("inputs.em2_force_set", &i.em2_force_set, FLAG)?,
                ),
                (
                    opt("inputs.shaft_speed", &i.shaft_speed, REAL)?,
                    opt("inputs.shaft_speed_set", &i.shaft_speed_set, FLAG)?,
                ),
                (
                    opt("inputs.engine_on", &i.engine_on, FLAG)?,
                    opt("inputs.engine_on_set", &i.engine_on_set, FLAG)?,
                ),
            ],
            initial: [
                r("initial.soc", &file.initial.soc, START, REAL)?,
                r(
                    "initial.coolant_temp",
                    &file.initial.coolant_temp,
                    START,
                    REAL,
                )?,
                r("initial.v_veh", &file.initial.v_veh, START, REAL)?,
            ],
            outputs: Vec::new(),
            engine_out: [None; 3],
            battery_power: None,
            parameters,
            reads: Default::default(),
        };
        (map.outputs, map.engine_out, map.battery_power) = outputs(fmu, &file.outputs)?;
        map.reads = read_groups(&map.outputs);
        Ok(map)
    }

    /// Whether every split command the contract has is mapped.
    pub(super) fn split_commands(&self, has_em2: bool) -> bool {
        let [ice, em2, shaft, on] = &self.split;
        ice.0.is_some() && shaft.0.is_some() && on.0.is_some() && (em2.0.is_some() || !has_em2)
    }

    /// Queues the values of `inputs` for the mapped variables.
    pub(super) fn write_inputs(&self, inputs: &PlantInputs, w: &mut Writes) {
        let e = inputs.enables;
        for (b, on) in self.enables.iter().zip([e.ice, e.em1, e.em2, e.brake]) {
            if let Some(b) = b {
                w.put(b, f64::from(u8::from(on)));
            }
        }
        let values = [
            inputs.f_load_n,
            inputs.tau_load_nm,
            inputs.soc_ext_per_s,
            inputs.coolant_ext_k_per_s,
            inputs.v_dem_mps,
        ];
        for (b, v) in self.reals.iter().zip(values) {
            w.put(b, v);
        }
        if let Some(b) = &self.slope {
            w.put(b, inputs.slope_rad);
        }
        w.put(&self.gear_hold, inputs.gear_hold.map_or(-1.0, f64::from));
        let s = inputs.split;
        let commands = [
            s.ice_torque_nm,
            s.em2_force_n,
            s.shaft_speed_rad_s,
            s.engine_on.map(|on| f64::from(u8::from(on))),
        ];
        for ((value, flag), command) in self.split.iter().zip(commands) {
            if let Some(value) = value {
                match flag {
                    Some(flag) => {
                        w.put(flag, f64::from(u8::from(command.is_some())));
                        w.put(value, command.unwrap_or(0.0));
                    }
                    None => w.put(value, command.unwrap_or(f64::NAN)),
                }
            }
        }
    }
}
