//! The contract enforced around any plant: whatever a plant does inside (a
//! panic, a NaN, a call that never comes back), the tool around it gets an
//! error naming the call and the simulation time, never a dead process.
//!
//! [`GuardedFactory`] wraps a [`PlantFactory`]; each plant it creates
//! - turns a panic inside any call into [`PlantError::Panicked`] (the plant is
//!   then failed for good: its state after a panic is unknown; create a new
//!   one), also on a rayon worker, so a faulty plant never aborts the process;
//! - checks every observation against the contract ([`check_observation`]):
//!   NaN or infinite values become [`PlantError::BadObservation`] naming the
//!   signal and the time, whatever the plant's own checks;
//! - honours a [`StopFlag`]: once it is raised, the next call returns
//!   [`PlantError::Interrupted`], so a long map generation or cycle
//!   simulation ends within one plant step of a Ctrl-C.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::contract::{
    InitialState, Observation, Plant, PlantFactory, PlantInfo, PlantInputs, check_observation,
};
use crate::error::PlantError;

/// A request to stop, shared by whoever asks (a signal handler, a Python
/// binding polling for `KeyboardInterrupt`) and the long loops that honour
/// it (guarded plants, the DP's stages, a sweep's queue). Clones share one flag.
#[derive(Clone, Debug, Default)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// A flag that is not raised.
    pub fn new() -> Self {
        StopFlag::default()
    }

    /// A flag around an existing atomic (e.g. one a signal handler sets).
    pub fn from_atomic(flag: Arc<AtomicBool>) -> Self {
        StopFlag(flag)
    }

    /// Asks every holder to stop.
    pub fn raise(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was asked for.
    pub fn is_raised(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Creates [`GuardedPlant`]s around the plants of another factory.
pub struct GuardedFactory {
    inner: Box<dyn PlantFactory>,
    stop: StopFlag,
    call_limit_s: Option<f64>,
}

impl GuardedFactory {
    /// Guards the plants `inner` creates; they stop once `stop` is raised.
    pub fn new(inner: Box<dyn PlantFactory>, stop: StopFlag) -> Self {
        GuardedFactory {
            inner,
            stop,
            call_limit_s: None,
        }
    }

    /// Limits the wall time of each `reset` and `advance` call to
    /// `limit_s`, s (`None`: no limit): a call that took longer is an error
    /// ([`PlantError::CallTimeout`]) once it returns. An in-process call
    /// cannot be interrupted; a call that never returns needs an isolated
    /// FMU's `call_timeout_s`, which kills its host process.
    pub fn with_call_limit(mut self, limit_s: Option<f64>) -> Self {
        self.call_limit_s = limit_s;
        self
    }
}

impl PlantFactory for GuardedFactory {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        if self.stop.is_raised() {
            return Err(PlantError::Interrupted { t_s: 0.0 });
        }
        let inner = match catch_unwind(AssertUnwindSafe(|| self.inner.create())) {
            Ok(plant) => plant?,
            Err(payload) => {
                return Err(PlantError::Panicked {
                    call: "create",
                    t_s: 0.0,
                    message: capsimo_files::panic_message(payload.as_ref()),
                });
            }
        };
        let info = guarded("info", 0.0, || Ok(inner.info()))?;
        Ok(Box::new(GuardedPlant {
            inner,
            info,
            obs: Observation::default(),
            stop: self.stop.clone(),
            call_limit_s: self.call_limit_s,
            failed: None,
        }))
    }

    fn max_instances(&self) -> Option<usize> {
        self.inner.max_instances()
    }
}

thread_local! {
    /// Whether this thread is inside a guarded plant call (see [`in_guarded_call`]).
    static GUARDED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether the current thread is inside a guarded plant call, whose panic
/// becomes an error: a program's panic hook may stay quiet then, since the
/// error will say what happened.
pub fn in_guarded_call() -> bool {
    GUARDED.with(|g| g.get())
}

/// Runs one call of a plant, turning a panic into [`PlantError::Panicked`].
fn guarded<T>(
    call: &'static str,
    t_s: f64,
    f: impl FnOnce() -> Result<T, PlantError>,
) -> Result<T, PlantError> {
    let outer = GUARDED.with(|g| g.replace(true));
    let outcome = catch_unwind(AssertUnwindSafe(f));
    GUARDED.with(|g| g.set(outer));
    outcome.unwrap_or_else(|payload| {
        Err(PlantError::Panicked {
            call,
            t_s,
            message: capsimo_files::panic_message(payload.as_ref()),
        })
    })
}

/// A plant behind the guard (see the [module docs](self)).
pub struct GuardedPlant {
    inner: Box<dyn Plant>,
    info: PlantInfo,
    /// The last checked observation.
    obs: Observation,
    stop: StopFlag,
    /// Wall-time limit of one call, s.
    call_limit_s: Option<f64>,
    /// The message of the panic that failed the plant for good, if one did.
    failed: Option<String>,
}

impl GuardedPlant {
    /// Runs `call` on the inner plant unless stopped or failed; a panic
    /// fails the plant for good.
    fn call(
        &mut self,
        name: &'static str,
        f: impl FnOnce(&mut dyn Plant) -> Result<(), PlantError>,
    ) -> Result<(), PlantError> {
        let t_s = self.obs.t_s;
        if let Some(message) = &self.failed {
            return Err(PlantError::Panicked {
                call: name,
                t_s,
                message: format!("the plant panicked before and cannot be used: {message}"),
            });
        }
        if self.stop.is_raised() {
            return Err(PlantError::Interrupted { t_s });
        }
        let inner = self.inner.as_mut();
        let start = std::time::Instant::now();
        let result = guarded(name, t_s, || f(inner));
        if let Err(PlantError::Panicked { message, .. }) = &result {
            self.failed = Some(message.clone());
        }
        let took_s = start.elapsed().as_secs_f64();
        match self.call_limit_s {
            Some(limit_s) if result.is_ok() && took_s > limit_s => Err(PlantError::CallTimeout {
                call: name,
                t_s,
                took_s,
                limit_s,
            }),
            _ => result,
        }
    }

    /// Reads and checks the inner plant's observation after a call.
    fn refresh(&mut self, call: &'static str) -> Result<(), PlantError> {
        let t_s = self.obs.t_s;
        let inner = &self.inner;
        let obs = guarded(call, t_s, || Ok(inner.observe()));
        if let Err(PlantError::Panicked { message, .. }) = &obs {
            self.failed = Some(message.clone());
        }
        let obs = obs?;
        check_observation(&obs, &self.info)?;
        self.obs = obs;
        Ok(())
    }
}

impl Plant for GuardedPlant {
    fn info(&self) -> PlantInfo {
        self.info.clone()
    }

    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError> {
        self.call("reset", |p| p.reset(init))?;
        self.obs.t_s = 0.0;
        self.refresh("observe")
    }

    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError> {
        self.call("set_inputs", |p| p.set_inputs(inputs))
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        self.call("advance", |p| p.advance(dt_s))?;
        self.refresh("observe")
    }

    fn observe(&self) -> Observation {
        self.obs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faulty::{Fault, FaultyPlantFactory};
    use crate::{Enables, ReferencePlantFactory};

    fn faulty(fault: Fault, after_s: f64) -> (GuardedFactory, StopFlag) {
        let params = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../plants/compact-combined.toml");
        let inner = ReferencePlantFactory::from_file(&params).unwrap();
        let stop = StopFlag::new();
        let factory = FaultyPlantFactory::wrap(Box::new(inner), fault, after_s);
        (GuardedFactory::new(Box::new(factory), stop.clone()), stop)
    }

    fn drive(plant: &mut dyn Plant, seconds: f64) -> Result<(), PlantError> {
        plant.reset(&InitialState {
            soc: 0.5,
            coolant_temp_c: 90.0,
            v_veh_mps: 0.0,
        })?;
        plant.set_inputs(&PlantInputs {
            v_dem_mps: 10.0,
            enables: Enables::ALL,
            ..Default::default()
        })?;
        for _ in 0..(seconds / 0.1).round() as usize {
            plant.advance(0.1)?;
        }
        Ok(())
    }

    #[test]
    fn a_panic_inside_a_plant_is_an_error_naming_the_call_and_time_and_fails_it_for_good() {
        let (factory, _) = faulty(Fault::Panic, 2.0);
        let mut plant = factory.create().unwrap();
        let err = drive(plant.as_mut(), 5.0).unwrap_err();
        let PlantError::Panicked { call, t_s, message } = &err else {
            panic!("{err}")
        };
        assert_eq!(*call, "advance");
        assert!((1.8..2.2).contains(t_s), "{t_s}");
        assert!(message.contains("injected fault"), "{message}");
        // The plant is failed for good, even after a reset.
        let again = drive(plant.as_mut(), 0.1).unwrap_err();
        assert!(again.to_string().contains("panicked before"), "{again}");
        // A new plant from the same factory works until its own fault.
        assert!(drive(factory.create().unwrap().as_mut(), 1.0).is_ok());
    }

    #[test]
    fn a_call_over_the_wall_time_limit_is_an_error_naming_call_time_and_limit() {
        let (factory, _) = faulty(Fault::Slow, 0.5);
        let factory = factory.with_call_limit(Some(0.02));
        let mut plant = factory.create().unwrap();
        // Healthy (fast) calls until 0.5 s, then 50 ms a call.
        let err = drive(plant.as_mut(), 2.0).unwrap_err();
        let PlantError::CallTimeout {
            call,
            t_s,
            took_s,
            limit_s,
        } = &err
        else {
            panic!("{err}")
        };
        assert_eq!((*call, *limit_s), ("advance", 0.02));
        assert!((0.4..0.7).contains(t_s) && *took_s >= 0.05, "{err}");
        let text = err.to_string();
        assert!(text.contains("over its limit of 0.02 s per call"), "{text}");
        // Without the limit the same plant is only slow.
        let (slow, _) = faulty(Fault::Slow, 1.5);
        assert!(drive(slow.create().unwrap().as_mut(), 1.6).is_ok());
    }

    #[test]
    fn a_panic_on_a_rayon_worker_does_not_reach_the_pool() {
        use rayon::prelude::*;
        let (factory, _) = faulty(Fault::Panic, 0.5);
        let errors: Vec<String> = (0..4)
            .into_par_iter()
            .map(|_| {
                let mut plant = factory.create().unwrap();
                drive(plant.as_mut(), 1.0).unwrap_err().to_string()
            })
            .collect();
        assert!(errors.iter().all(|e| e.contains("panicked")), "{errors:?}");
    }

    #[test]
    fn nan_and_infinite_observations_name_the_signal_and_time() {
        for (fault, value) in [(Fault::Nan, "NaN"), (Fault::Infinite, "inf")] {
            let (factory, _) = faulty(fault, 1.0);
            let err = drive(factory.create().unwrap().as_mut(), 3.0).unwrap_err();
            let PlantError::BadObservation {
                field,
                t_s,
                value: v,
                ..
            } = &err
            else {
                panic!("{err}")
            };
            assert_eq!(*field, "fuel_flow", "{err}");
            assert!((1.0..1.2).contains(t_s), "{t_s}");
            assert!(v.to_string().contains(value), "{err}");
        }
    }

    #[test]
    fn a_raised_stop_ends_the_next_call() {
        let (factory, stop) = faulty(Fault::None, 0.0);
        let mut plant = factory.create().unwrap();
        assert!(drive(plant.as_mut(), 1.0).is_ok());
        stop.raise();
        let err = plant.advance(0.1).unwrap_err();
        assert!(matches!(err, PlantError::Interrupted { .. }), "{err}");
        assert!(matches!(
            factory.create().err(),
            Some(PlantError::Interrupted { .. })
        ));
    }
}
