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

mod backend;
mod mapping;

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use capsimo_plant::{
    InitialState, Observation, Plant, PlantError, PlantFactory, PlantInfo, PlantInputs, Species,
    check_initial_state, check_inputs, check_observation,
};

use backend::{Backend, Slave};
use mapping::{Mapping, Writes};

use crate::error::FmuError;
use crate::host::protocol::Op;
use crate::loader::{Fmu, Instance, Unpacked, preload};
use crate::md::ModelDescription;
use crate::schema::{DEFAULT_CALL_TIMEOUT_S, FmuPlantFile, Isolation};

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
            reports_battery_power: map.battery_power.is_some(),
            name,
            gears: i.gears,
            parts: capsimo_plant::Parts::from_flags([
                i.has_em1,
                i.has_em2,
                i.has_battery,
                i.stop_start,
            ]),
            split_commands: map.split_commands(i.has_em2),
            mass_kg: i.mass_kg,
            fuel_lhv_j_per_kg: i.fuel_lhv_j_per_kg,
            fuel_density_kg_per_m3: i.fuel_density_kg_per_m3,
            battery: i.battery(),
            ratings: i.ratings(),
            plug_in: i.plug_in,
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

/// Whether an exchange with the FMU reads the outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outputs {
    /// In the same call (one round trip to a host).
    Read,
    /// Not now: when observed.
    Later,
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
    /// takes `steps` (start s, step s, count), and with [`Outputs::Read`]
    /// reads the outputs into `obs`. A failed write or step is the outer error; a
    /// failed or contract-breaking read is the inner one (`obs` unchanged).
    fn exchange(
        &mut self,
        shared: &Shared,
        name: &str,
        steps: Option<(f64, f64, u32)>,
        outputs: Outputs,
    ) -> Result<Option<PlantError>, FmuError> {
        let read = outputs == Outputs::Read;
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
        // The ten outputs of the contract, then up to three engine-out flows
        // and the battery power.
        let mut values = [0.0; 14];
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
        let battery_power_w = shared.map.battery_power.map_or(0.0, |k| values[k]);
        let [soc, dsoc, temp, dtemp, _, fuel, v, f, tau, omega, ..] = values;
        let obs = Observation {
            battery_power_w,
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
        match live.exchange(&shared, &self.name, None, Outputs::Read) {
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
        let outputs = if live.slave.as_ref().is_some_and(Slave::is_remote) {
            Outputs::Read
        } else {
            Outputs::Later
        };
        let steps = (t0, h, steps.min(f64::from(u32::MAX)) as u32);
        live.t_s = t0 + dt_s;
        live.stale = true;
        match live.exchange(&shared, &self.name, Some(steps), outputs) {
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
            match live.exchange(&self.shared, &self.name, None, Outputs::Read) {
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
