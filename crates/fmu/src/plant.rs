//! [`FmuPlant`]: an FMI 2.0 co-simulation FMU behind the plant contract.
//!
//! * `reset(init)` → (`fmi2Reset` after the first time) + the `[parameters]`
//!   and `[initial]` values + default inputs (`v_dem = init.v_veh`) +
//!   `fmi2SetupExperiment(0)` + enter/exit initialisation mode, then the
//!   outputs are read (errors surface here);
//! * `set_inputs` → `fmi2SetReal/Integer/Boolean` of the mapped inputs whose
//!   value changed since the last call;
//! * `advance(dt)` → `fmi2DoStep(t, dt)` (split by `max_step_s`);
//! * `observe()` → one `fmi2GetReal` (+ `fmi2GetInteger`) of the mapped
//!   outputs when something changed since the last read, else the cached
//!   observation. A failed or contract-breaking read keeps the last good
//!   observation and is returned by the next `set_inputs`/`advance`.
//!
//! Instances of dropped plants go back to a pool in the factory and are reused
//! (after `fmi2Reset`): the map generator creates a plant per sweep line.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use capsimo_plant::{
    InitialState, Observation, Plant, PlantError, PlantFactory, PlantInfo, PlantInputs, Species,
    check_initial_state, check_inputs, check_observation,
};

use crate::error::FmuError;
use crate::host::protocol::Op;
use crate::loader::{Fmu, Instance, Unpacked, preload};
use crate::md::{ModelDescription, VarType};
use crate::schema::{DEFAULT_CALL_TIMEOUT_S, FmuPlantFile, Isolation, ParamValue, VarMap};

/// A mapped variable: contract value = `scale` × FMU value + `offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bound {
    ty: VarType,
    vr: u32,
    scale: f64,
    offset: f64,
}

/// Values to write, grouped by type.
#[derive(Clone, Default)]
struct Writes {
    real: (Vec<u32>, Vec<f64>),
    int: (Vec<u32>, Vec<i32>),
    bool: (Vec<u32>, Vec<bool>),
}

impl Writes {
    /// Queues a contract value for `b`.
    fn put(&mut self, b: &Bound, value: f64) {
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
    fn changed_since(&self, previous: &Writes) -> Writes {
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
    fn ops<'a>(&'a self, ops: &mut Vec<Op<'a>>) {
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
type ReadGroup = (Vec<u32>, Vec<usize>);

/// A split command: value and optional "set" flag.
type Command = (Option<Bound>, Option<Bound>);

/// The plant file's mapping, resolved against the model description.
struct Mapping {
    enables: [Option<Bound>; 4],
    /// f_load, tau_load, soc_ext, coolant_ext, v_dem.
    reals: [Bound; 5],
    slope: Option<Bound>,
    gear_hold: Bound,
    /// ice_torque, em2_force, shaft_speed, engine_on.
    split: [Command; 4],
    initial: [Bound; 3],
    /// In [`Observation::FIELDS`] order without `t`, then the mapped
    /// engine-out flows (see `engine_out`).
    outputs: Vec<Bound>,
    /// For each [`Species`], its index in `outputs` when the FMU reports it.
    engine_out: [Option<usize>; 3],
    /// The outputs grouped for one `fmi2GetReal` and one `fmi2GetInteger`:
    /// (value references, indices into `outputs`).
    reads: (ReadGroup, ReadGroup),
    parameters: Vec<(Bound, f64)>,
}

/// Where the instances of a factory run.
enum Backend {
    /// In this process, sharing one loaded library.
    Local(Arc<Fmu>),
    /// Each in its own FMU host process ([`crate::host`]).
    #[cfg(unix)]
    Process {
        unpacked: Box<Unpacked>,
        preload: Vec<PathBuf>,
        /// `call_timeout_s`, s.
        timeout_s: f64,
    },
}

impl Backend {
    fn path(&self) -> &Path {
        match self {
            Backend::Local(fmu) => fmu.path(),
            #[cfg(unix)]
            Backend::Process { unpacked, .. } => unpacked.path(),
        }
    }

    fn model_description(&self) -> &ModelDescription {
        match self {
            Backend::Local(fmu) => fmu.model_description(),
            #[cfg(unix)]
            Backend::Process { unpacked, .. } => unpacked.model_description(),
        }
    }

    /// A new instance (`fmi2Instantiate`; in a new host process when isolated).
    fn instantiate(&self, name: &str) -> Result<Slave, FmuError> {
        match self {
            Backend::Local(fmu) => Instance::new(fmu, name).map(Slave::Local),
            #[cfg(unix)]
            Backend::Process {
                unpacked,
                preload,
                timeout_s,
            } => crate::host::Client::spawn(unpacked, preload, name, *timeout_s).map(Slave::Remote),
        }
    }
}

/// An instance in this process or in an FMU host.
enum Slave {
    Local(Instance),
    #[cfg(unix)]
    Remote(crate::host::Client),
}

impl Slave {
    /// Runs `ops` in order up to the first error (one round trip to a host).
    fn call(
        &mut self,
        ops: &[Op],
        reals: &mut Vec<f64>,
        ints: &mut Vec<i32>,
    ) -> Result<(), FmuError> {
        match self {
            Slave::Local(inst) => ops
                .iter()
                .try_for_each(|op| op.run(inst, reals, ints, |_| {})),
            #[cfg(unix)]
            Slave::Remote(client) => client.call(ops, reals, ints),
        }
    }

    fn is_remote(&self) -> bool {
        !matches!(self, Slave::Local(_))
    }
}

struct Shared {
    backend: Backend,
    map: Mapping,
    info: PlantInfo,
    max_step_s: Option<f64>,
    instances: AtomicUsize,
    /// Initialised instances of dropped plants, reused by `create` (the map
    /// generator creates a plant per sweep line; instantiating is costly).
    pool: Mutex<Vec<(String, Slave)>>,
}

/// Creates [`FmuPlant`]s of one FMU (one loaded library, one instance per plant).
pub struct FmuPlantFactory {
    shared: Arc<Shared>,
    file: PathBuf,
}

impl std::fmt::Debug for FmuPlantFactory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuPlantFactory")
            .field("file", &self.file)
            .field("fmu", &self.shared.backend.path())
            .finish_non_exhaustive()
    }
}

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

impl Mapping {
    fn resolve(fmu: (&Path, &ModelDescription), file: &FmuPlantFile) -> Result<Mapping, FmuError> {
        let i = &file.inputs;
        let o = &file.outputs;
        let r = |key: &str, m: &VarMap, c: &[&str], t: &[VarType]| resolve(fmu, key, m, c, t);
        let opt = |key: &str, m: &Option<VarMap>, t: &[VarType]| {
            m.as_ref().map(|m| r(key, m, INPUT, t)).transpose()
        };
        let mut parameters = Vec::new();
        for (name, value) in &file.parameters {
            let types = match value {
                ParamValue::Float(_) => REAL,
                _ => FLAG,
            };
            let b = r(
                &format!("parameters.{name}"),
                &VarMap::Name(name.clone()),
                START,
                types,
            )?;
            parameters.push((b, value.as_f64()));
        }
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
            outputs: vec![
                r("outputs.soc", &o.soc, OUTPUT, REAL)?,
                r("outputs.dsoc_dt", &o.dsoc_dt, OUTPUT, REAL)?,
                r("outputs.coolant_temp", &o.coolant_temp, OUTPUT, REAL)?,
                r("outputs.dcoolant_dt", &o.dcoolant_dt, OUTPUT, REAL)?,
                r("outputs.gear", &o.gear, OUTPUT, WHOLE)?,
                r("outputs.fuel_flow", &o.fuel_flow, OUTPUT, REAL)?,
                r("outputs.v_veh", &o.v_veh, OUTPUT, REAL)?,
                r("outputs.f_veh", &o.f_veh, OUTPUT, REAL)?,
                r("outputs.tau_s", &o.tau_s, OUTPUT, REAL)?,
                r("outputs.omega_s", &o.omega_s, OUTPUT, REAL)?,
            ],
            engine_out: [None; 3],
            parameters,
            reads: Default::default(),
        };
        let optional = [&o.nox_flow, &o.hc_flow, &o.co_flow];
        for (k, m) in optional.into_iter().enumerate() {
            if let Some(m) = m {
                let key = format!("outputs.{}", capsimo_plant::ENGINE_OUT_FIELDS[k]);
                map.outputs.push(r(&key, m, OUTPUT, REAL)?);
                map.engine_out[k] = Some(map.outputs.len() - 1);
            }
        }
        for (k, b) in map.outputs.iter().enumerate() {
            let group = if b.ty == VarType::Integer {
                &mut map.reads.1
            } else {
                &mut map.reads.0
            };
            group.0.push(b.vr);
            group.1.push(k);
        }
        Ok(map)
    }

    /// Whether every split command the contract has is mapped.
    fn split_commands(&self, has_em2: bool) -> bool {
        let [ice, em2, shaft, on] = &self.split;
        ice.0.is_some() && shaft.0.is_some() && on.0.is_some() && (em2.0.is_some() || !has_em2)
    }

    fn write_inputs(&self, inputs: &PlantInputs, w: &mut Writes) {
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

/// The isolation a plant file asks for, or its default: a host process for
/// FMUs capsimo did not export (on Unix), in-process for capsimo's own.
fn isolation_of(file: &FmuPlantFile, md: &ModelDescription) -> Isolation {
    file.isolation.unwrap_or({
        if md.is_capsimo_export() || cfg!(not(unix)) {
            Isolation::None
        } else {
            Isolation::Process
        }
    })
}

impl FmuPlantFactory {
    /// Loads an FMU plant file (`kind = "fmu"`), its FMU, and checks that one
    /// instance can be created. With `isolation = "process"` (the default
    /// for FMUs capsimo did not export) the FMU is only unpacked here and
    /// each instance runs in an FMU host process ([`crate::host`]).
    pub fn from_file(path: &Path) -> Result<FmuPlantFactory, FmuError> {
        let file = FmuPlantFile::load(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let fmu_path = dir.join(&file.fmu);
        let libs: Vec<PathBuf> = file.preload.iter().map(|p| dir.join(p)).collect();
        let unpacked = Unpacked::open(&fmu_path)?;
        let md = unpacked.model_description();
        if let Some(expected) = &file.guid
            && *expected != md.guid
        {
            return Err(FmuError::Guid {
                path: fmu_path,
                expected: expected.clone(),
                found: md.guid.clone(),
            });
        }
        let map = Mapping::resolve((&fmu_path, md), &file)?;
        let backend = match isolation_of(&file, md) {
            Isolation::None => {
                preload(&fmu_path, &libs)?;
                Backend::Local(Fmu::load(unpacked)?)
            }
            #[cfg(unix)]
            Isolation::Process => Backend::Process {
                unpacked: Box::new(unpacked),
                preload: libs,
                timeout_s: file.call_timeout_s.unwrap_or(DEFAULT_CALL_TIMEOUT_S),
            },
            #[cfg(not(unix))]
            Isolation::Process => {
                return Err(FmuError::PlantFile {
                    path: path.to_path_buf(),
                    message: "isolation = \"process\": FMU host processes need a Unix system; expected isolation = \"none\"".into(),
                });
            }
        };
        let name = file.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map_or_else(|| "fmu".into(), |s| s.to_string_lossy().into_owned())
        });
        let i = &file.info;
        let info = PlantInfo {
            name,
            gears: i.gears,
            has_em2: i.has_em2,
            split_commands: map.split_commands(i.has_em2),
            mass_kg: i.mass_kg,
            fuel_lhv_j_per_kg: i.fuel_lhv_j_per_kg,
            fuel_density_kg_per_m3: i.fuel_density_kg_per_m3,
            battery: i.battery(),
            emissions: Species::ALL
                .into_iter()
                .filter(|s| map.engine_out[s.index()].is_some())
                .collect(),
        };
        let shared = Arc::new(Shared {
            backend,
            map,
            info,
            max_step_s: file.max_step_s,
            instances: AtomicUsize::new(0),
            pool: Mutex::new(Vec::new()),
        });
        let factory = FmuPlantFactory {
            shared,
            file: path.to_path_buf(),
        };
        // Fail here, with the FMU's own message, rather than in a worker.
        drop(factory.create_fmu()?);
        Ok(factory)
    }

    /// A concrete plant (instantiated, not yet reset): a pooled instance of
    /// a dropped plant if there is one (`initialised`: reset with `fmi2Reset`),
    /// else a new one.
    pub fn create_fmu(&self) -> Result<FmuPlant, FmuError> {
        let pooled = self.shared.pool.lock().ok().and_then(|mut pool| pool.pop());
        let (name, slave, initialised) = match pooled {
            Some((name, slave)) => (name, slave, true),
            None => {
                let n = self.shared.instances.fetch_add(1, Ordering::Relaxed);
                let name = format!("{}-{n}", self.shared.info.name);
                let slave = self.shared.backend.instantiate(&name)?;
                (name, slave, false)
            }
        };
        let live = Live {
            slave: Some(slave),
            obs: Observation::default(),
            t_s: 0.0,
            stale: false,
            error: None,
            written: None,
            desired: None,
        };
        Ok(FmuPlant {
            shared: Arc::clone(&self.shared),
            name,
            live: RefCell::new(live),
            initialised,
            ready: false,
        })
    }

    /// The plant facts every instance reports.
    pub fn info(&self) -> &PlantInfo {
        &self.shared.info
    }

    /// The FMU file.
    pub fn fmu_path(&self) -> &Path {
        self.shared.backend.path()
    }

    /// Its model description.
    pub fn model_description(&self) -> &ModelDescription {
        self.shared.backend.model_description()
    }

    /// The loaded FMU, when it runs in this process (`isolation = "none"`).
    pub fn fmu(&self) -> Option<&Fmu> {
        match &self.shared.backend {
            Backend::Local(fmu) => Some(fmu),
            #[cfg(unix)]
            Backend::Process { .. } => None,
        }
    }

    /// Where the instances run.
    pub fn isolation(&self) -> Isolation {
        match &self.shared.backend {
            Backend::Local(_) => Isolation::None,
            #[cfg(unix)]
            Backend::Process { .. } => Isolation::Process,
        }
    }

    /// The folder the FMU is unpacked in, when its instances run in host
    /// processes (removed when the factory and its plants are dropped).
    pub fn unpacked_dir(&self) -> Option<&Path> {
        match &self.shared.backend {
            Backend::Local(_) => None,
            #[cfg(unix)]
            Backend::Process { unpacked, .. } => Some(unpacked.dir()),
        }
    }
}

impl PlantFactory for FmuPlantFactory {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        Ok(Box::new(self.create_fmu()?))
    }

    /// One instance at a time for an in-process FMU that says
    /// `canBeInstantiatedOnlyOncePerProcess`; no limit when each instance
    /// has a process of its own.
    fn max_instances(&self) -> Option<usize> {
        let once = self.model_description().only_once_per_process;
        (once && self.isolation() == Isolation::None).then_some(1)
    }
}

/// The instance and what was last read from it; in a [`RefCell`] so that
/// [`Plant::observe`] (`&self`) can read outputs lazily after `set_inputs`.
struct Live {
    slave: Option<Slave>,
    obs: Observation,
    /// Simulation time since reset, s.
    t_s: f64,
    /// Inputs changed or time moved on since `obs` was read.
    stale: bool,
    /// A failed lazy read, returned by the next `set_inputs`/`advance`.
    error: Option<PlantError>,
    /// The input values last written (only changed ones are written again).
    written: Option<Writes>,
    /// The inputs of the last `set_inputs`, written with the next call into
    /// the FMU (a step or a read) so that a step is one round trip.
    desired: Option<Writes>,
}

/// Whether `e` is the failure of a read (the writes and steps before it went through).
fn is_read_error(e: &FmuError) -> bool {
    matches!(
        e,
        FmuError::Call {
            function: "fmi2GetReal" | "fmi2GetInteger",
            ..
        }
    )
}

impl Live {
    fn slave(&mut self, shared: &Shared, name: &str) -> Result<&mut Slave, FmuError> {
        let slave = match self.slave.take() {
            Some(slave) => slave,
            None => shared.backend.instantiate(name)?,
        };
        Ok(self.slave.insert(slave))
    }

    /// In one call into the FMU: writes the inputs set since the last write,
    /// takes `steps` (start s, step s, count), and with `read` reads the
    /// outputs into `obs`. A failed write or step is the outer error; a
    /// failed or contract-breaking read is the inner one (`obs` unchanged).
    fn exchange(
        &mut self,
        shared: &Shared,
        name: &str,
        steps: Option<(f64, f64, u32)>,
        read: bool,
    ) -> Result<Option<PlantError>, FmuError> {
        let pending = self.desired.as_ref().map(|d| match &self.written {
            Some(w) => d.changed_since(w),
            None => d.clone(),
        });
        let (real, int) = &shared.map.reads;
        let mut ops = Vec::with_capacity(6);
        if let Some(w) = &pending {
            w.ops(&mut ops);
        }
        if let Some((t, h, n)) = steps {
            ops.push(Op::DoSteps { t, h, n });
        }
        if read {
            ops.push(Op::GetReal(&real.0));
            if !int.0.is_empty() {
                ops.push(Op::GetInteger(&int.0));
            }
        }
        if ops.is_empty() {
            return Ok(None);
        }
        let (mut reals, mut ints) = (Vec::new(), Vec::new());
        let result = self.slave(shared, name)?.call(&ops, &mut reals, &mut ints);
        let read_error = match result {
            Ok(()) => None,
            Err(e) if read && is_read_error(&e) => Some(PlantError::from(e)),
            Err(e) => return Err(e),
        };
        if let Some(d) = self.desired.take() {
            self.written = Some(d);
        }
        if !read {
            return Ok(None);
        }
        self.stale = false;
        if read_error.is_some() {
            return Ok(read_error);
        }
        Ok(self.convert(shared, &reals, &ints).err())
    }

    /// Turns the values read (`GetReal`, then `GetInteger`) into `obs`.
    fn convert(&mut self, shared: &Shared, reals: &[f64], ints: &[i32]) -> Result<(), PlantError> {
        let t_s = self.t_s;
        // The ten outputs of the contract, then up to three engine-out flows.
        let mut values = [0.0; 13];
        let (real, int) = &shared.map.reads;
        for (&k, v) in real.1.iter().zip(reals) {
            values[k] = *v;
        }
        for (&k, v) in int.1.iter().zip(ints) {
            values[k] = f64::from(*v);
        }
        for (v, b) in values.iter_mut().zip(&shared.map.outputs) {
            *v = b.scale * *v + b.offset;
        }
        let gear = values[4].round();
        if !(0.0..=255.0).contains(&gear) {
            return Err(PlantError::BadObservation {
                t_s,
                field: "gear",
                value: values[4],
                expected: "a gear 0..=255".into(),
            });
        }
        let engine_out_kg_s = shared.map.engine_out.map(|k| k.map_or(0.0, |k| values[k]));
        let [soc, dsoc, temp, dtemp, _, fuel, v, f, tau, omega, ..] = values;
        let obs = Observation {
            t_s,
            soc,
            dsoc_dt_per_s: dsoc,
            coolant_temp_c: temp,
            dcoolant_dt_k_per_s: dtemp,
            gear: gear as u8,
            fuel_flow_kg_s: fuel,
            v_veh_mps: v,
            f_veh_n: f,
            tau_s_nm: tau,
            omega_s_rad_s: omega,
            engine_out_kg_s,
        };
        check_observation(&obs, &shared.info)?;
        self.obs = obs;
        Ok(())
    }
}

/// One FMU instance behind the [`Plant`] contract.
pub struct FmuPlant {
    shared: Arc<Shared>,
    name: String,
    live: RefCell<Live>,
    /// Initialised at least once (the next reset calls `fmi2Reset`).
    initialised: bool,
    ready: bool,
}

impl FmuPlant {
    /// The process id of the FMU host running this instance, if it runs in one.
    pub fn host_pid(&self) -> Option<u32> {
        match self.live.borrow().slave.as_ref()? {
            Slave::Local(_) => None,
            #[cfg(unix)]
            Slave::Remote(client) => Some(client.pid()),
        }
    }

    /// After an error: not ready; a fatal error also drops the dead instance
    /// (and reaps its host), so that the next reset makes a new one.
    fn failed(&mut self, e: &FmuError) {
        self.ready = false;
        if Instance::is_fatal(e) {
            self.live.get_mut().slave = None;
            self.initialised = false;
        }
    }

    fn try_reset(&mut self, init: &InitialState) -> Result<(), FmuError> {
        let shared = Arc::clone(&self.shared);
        let map = &shared.map;
        let live = self.live.get_mut();
        if live.slave.is_none() {
            self.initialised = false;
        }
        let mut w = Writes::default();
        for (b, v) in &map.parameters {
            w.put(b, *v);
        }
        for (b, v) in map
            .initial
            .iter()
            .zip([init.soc, init.coolant_temp_c, init.v_veh_mps])
        {
            w.put(b, v);
        }
        let mut inputs = Writes::default();
        map.write_inputs(
            &PlantInputs {
                v_dem_mps: init.v_veh_mps,
                ..PlantInputs::default()
            },
            &mut inputs,
        );
        let mut ops = Vec::with_capacity(12);
        if self.initialised {
            ops.push(Op::Reset);
        }
        w.ops(&mut ops);
        inputs.ops(&mut ops);
        ops.extend([Op::SetupExperiment(0.0), Op::EnterInit, Op::ExitInit]);
        live.slave(&shared, &self.name)?
            .call(&ops, &mut Vec::new(), &mut Vec::new())?;
        live.written = Some(inputs);
        live.desired = None;
        self.initialised = true;
        Ok(())
    }

    /// Fails with a lazy read's error, if one happened.
    fn deferred_error(&mut self) -> Result<(), PlantError> {
        match self.live.get_mut().error.take() {
            Some(e) => {
                self.ready = false;
                Err(e)
            }
            None => Ok(()),
        }
    }
}

impl Drop for FmuPlant {
    /// A healthy instance goes back to the factory's pool (a fatal error has
    /// already dropped a broken one; the next user resets it with
    /// `fmi2Reset`). The pool's hosts shut down with the factory.
    fn drop(&mut self) {
        if !self.initialised {
            return;
        }
        if let Some(slave) = self.live.get_mut().slave.take()
            && let Ok(mut pool) = self.shared.pool.lock()
        {
            pool.push((std::mem::take(&mut self.name), slave));
        }
    }
}

impl Plant for FmuPlant {
    fn info(&self) -> PlantInfo {
        self.shared.info.clone()
    }

    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError> {
        check_initial_state(init)?;
        self.ready = false;
        self.live.get_mut().error = None;
        if let Err(e) = self.try_reset(init) {
            self.failed(&e);
            return Err(e.into());
        }
        let shared = Arc::clone(&self.shared);
        let live = self.live.get_mut();
        live.t_s = 0.0;
        match live.exchange(&shared, &self.name, None, true) {
            Ok(None) => {}
            Ok(Some(e)) => return Err(e),
            Err(e) => {
                self.failed(&e);
                return Err(e.into());
            }
        }
        self.ready = true;
        Ok(())
    }

    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError> {
        if !self.ready {
            return Err(PlantError::NotReset);
        }
        self.deferred_error()?;
        check_inputs(inputs, &self.shared.info)?;
        if self.shared.map.slope.is_none() && inputs.slope_rad != 0.0 {
            return Err(PlantError::invalid_input(
                "slope_rad",
                inputs.slope_rad,
                "0: the FMU plant file maps no slope input",
            ));
        }
        let mut w = Writes::default();
        self.shared.map.write_inputs(inputs, &mut w);
        let live = self.live.get_mut();
        live.desired = Some(w);
        live.stale = true;
        Ok(())
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        if !self.ready {
            return Err(PlantError::NotReset);
        }
        self.deferred_error()?;
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::invalid_input(
                "dt_s",
                dt_s,
                "a finite step > 0 s",
            ));
        }
        let steps = self
            .shared
            .max_step_s
            .map_or(1.0, |h| (dt_s / h).ceil().max(1.0));
        let h = dt_s / steps;
        let shared = Arc::clone(&self.shared);
        let live = self.live.get_mut();
        let t0 = live.t_s;
        // In-process outputs are read when observed (a step costs one
        // fmi2DoStep); a host reads them in the same round trip.
        let read = live.slave.as_ref().is_some_and(Slave::is_remote);
        let steps = (t0, h, steps.min(f64::from(u32::MAX)) as u32);
        live.t_s = t0 + dt_s;
        live.stale = true;
        match live.exchange(&shared, &self.name, Some(steps), read) {
            Ok(read_error) => {
                // Reported by the next set_inputs/advance, as a lazy read's.
                live.error = read_error;
                Ok(())
            }
            Err(e) => {
                let t_s = match &e {
                    FmuError::Call { t_s: Some(t), .. }
                    | FmuError::HostDied { t_s: Some(t), .. }
                    | FmuError::HostTimeout { t_s: Some(t), .. } => *t,
                    _ => t0,
                };
                self.live.get_mut().t_s = t0;
                self.failed(&e);
                Err(PlantError::StepFailed {
                    t_s,
                    reason: e.to_string(),
                })
            }
        }
    }

    fn observe(&self) -> Observation {
        let mut live = self.live.borrow_mut();
        if live.stale && live.error.is_none() {
            // Errors are reported by the next set_inputs/advance; the last good observation stands.
            match live.exchange(&self.shared, &self.name, None, true) {
                Ok(read_error) => live.error = read_error,
                Err(e) => {
                    if Instance::is_fatal(&e) {
                        live.slave = None;
                    }
                    live.error = Some(e.into());
                }
            }
        }
        live.obs
    }
}
