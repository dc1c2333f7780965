//! A fault-injecting plant, for testing what the tool does when a model
//! misbehaves: it wraps a healthy plant and, from a given simulation time on,
//! panics, reports NaN or infinite observations, never settles, fails with
//! an error, or runs slowly. A plant file selects it:
//!
//! ```toml
//! kind = "faulty"
//! wraps = "compact-combined.toml"   # the healthy plant file it wraps, relative to this file
//!
//! [fault]
//! kind = "panic"                    # panic | nan | infinite | never-settles | error | slow | none
//! after_s = 30.0                    # simulation time since reset from which the fault acts, s
//! slow_s_per_call = 0.05            # "slow" only: wall time added to each advance call, s
//! when = "always"                   # always | gear-held: only while the inputs hold a gear
//! ```
//!
//! `when = "gear-held"` makes the fault act only while the inputs hold a gear
//! (`gear_hold` set): every map point holds one, a cycle simulation with the
//! plant's own controller does not, so the plant is healthy over the cycle
//! (the demand run) and fails inside map generation.
//!
//! "never-settles" adds an oscillation (amplitude 2e-3 1/s, period 4 s) to the
//! reported `dsoc_dt`, a signal every map watches, so no point reaches an
//! equilibrium; cycle simulations are unaffected by it.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::contract::{InitialState, Observation, Plant, PlantFactory, PlantInfo, PlantInputs};
use crate::error::{FileProblem, PlantError};

/// What the plant does wrong (from `after_s` on).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fault {
    /// Nothing: the wrapped plant as it is.
    None,
    /// `advance` panics.
    Panic,
    /// The fuel flow reads NaN.
    Nan,
    /// The fuel flow reads +infinity.
    Infinite,
    /// `dsoc_dt` oscillates forever (2e-3 1/s, 4 s period).
    NeverSettles,
    /// `advance` returns [`PlantError::StepFailed`].
    Error,
    /// Every `advance` call takes `slow_s_per_call` more wall time.
    Slow,
}

/// When the fault acts (besides `after_s`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Trigger {
    /// Whatever the inputs.
    #[default]
    Always,
    /// Only while the inputs hold a gear ([`PlantInputs::gear_hold`] set), as
    /// map points do and a cycle driven by the plant's own controller does not.
    GearHeld,
}

/// The `kind = "faulty"` plant file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultyFile {
    /// `"faulty"`: the caller picked this loader by it, so it is not read again.
    #[serde(rename = "kind")]
    _kind: String,
    wraps: PathBuf,
    fault: FaultSection,
}

/// Its `[fault]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultSection {
    kind: Fault,
    #[serde(default)]
    after_s: f64,
    #[serde(default = "default_slow_s")]
    slow_s_per_call: f64,
    #[serde(default)]
    when: Trigger,
}

fn default_slow_s() -> f64 {
    0.05
}

/// Creates [`FaultyPlant`]s around the plants of another factory.
pub struct FaultyPlantFactory {
    inner: Box<dyn PlantFactory>,
    fault: Fault,
    after_s: f64,
    slow_s_per_call: f64,
    when: Trigger,
}

impl FaultyPlantFactory {
    /// Plants of `inner` that show `fault` from `after_s` (s since reset) on.
    pub fn wrap(inner: Box<dyn PlantFactory>, fault: Fault, after_s: f64) -> Self {
        FaultyPlantFactory {
            inner,
            fault,
            after_s,
            slow_s_per_call: 0.05,
            when: Trigger::Always,
        }
    }

    /// Reads a `kind = "faulty"` plant file; `load` makes the factory of the
    /// healthy plant file it names (so that this crate need not know every
    /// kind of plant).
    pub fn from_file<E: From<PlantError>>(
        path: &Path,
        load: impl FnOnce(&Path) -> Result<Box<dyn PlantFactory>, E>,
    ) -> Result<Self, E> {
        let problem = |problem| PlantError::Parameters {
            path: path.to_path_buf(),
            problem: Box::new(problem),
        };
        let text = std::fs::read_to_string(path).map_err(|e| {
            problem(FileProblem::Unreadable {
                cause: e.to_string(),
            })
        })?;
        let file: FaultyFile = toml::from_str(&text).map_err(|e| {
            problem(FileProblem::Toml(Box::new(crate::error::TomlProblem::new(
                &text, &e,
            ))))
        })?;
        let invalid = |key: &str, value: f64, expected: &str| {
            problem(FileProblem::Invalid {
                key: key.into(),
                value: value.to_string(),
                expected: expected.into(),
            })
        };
        let fault = file.fault;
        if !(fault.after_s.is_finite() && fault.after_s >= 0.0) {
            return Err(invalid("fault.after_s", fault.after_s, "a time >= 0 s").into());
        }
        if !(0.0..=60.0).contains(&fault.slow_s_per_call) {
            return Err(invalid("fault.slow_s_per_call", fault.slow_s_per_call, "0..=60 s").into());
        }
        let base = path.parent().unwrap_or(Path::new("."));
        let inner = load(&base.join(&file.wraps))?;
        Ok(FaultyPlantFactory {
            inner,
            fault: fault.kind,
            after_s: fault.after_s,
            slow_s_per_call: fault.slow_s_per_call,
            when: fault.when,
        })
    }
}

impl PlantFactory for FaultyPlantFactory {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        Ok(Box::new(FaultyPlant {
            inner: self.inner.create()?,
            fault: self.fault,
            after_s: self.after_s,
            slow_s_per_call: self.slow_s_per_call,
            when: self.when,
            gear_held: false,
        }))
    }

    fn max_instances(&self) -> Option<usize> {
        self.inner.max_instances()
    }
}

/// A plant that misbehaves as its factory was told.
pub struct FaultyPlant {
    inner: Box<dyn Plant>,
    fault: Fault,
    after_s: f64,
    slow_s_per_call: f64,
    when: Trigger,
    /// Whether the last inputs held a gear.
    gear_held: bool,
}

impl FaultyPlant {
    fn acting(&self) -> bool {
        let triggered = match self.when {
            Trigger::Always => true,
            Trigger::GearHeld => self.gear_held,
        };
        triggered && self.inner.observe().t_s >= self.after_s
    }
}

impl Plant for FaultyPlant {
    fn info(&self) -> PlantInfo {
        self.inner.info()
    }

    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError> {
        self.inner.reset(init)
    }

    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError> {
        self.gear_held = inputs.gear_hold.is_some();
        self.inner.set_inputs(inputs)
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        self.inner.advance(dt_s)?;
        if !self.acting() {
            return Ok(());
        }
        let t_s = self.inner.observe().t_s;
        match self.fault {
            Fault::Panic => panic!("injected fault: panic at t = {t_s:.3} s"),
            Fault::Error => Err(PlantError::StepFailed {
                t_s,
                reason: "injected fault".into(),
            }),
            Fault::Slow => {
                std::thread::sleep(std::time::Duration::from_secs_f64(self.slow_s_per_call));
                Ok(())
            }
            _ => Ok(()),
        }
    }

    fn observe(&self) -> Observation {
        let mut obs = self.inner.observe();
        if self.acting() {
            match self.fault {
                Fault::Nan => obs.fuel_flow_kg_s = f64::NAN,
                Fault::Infinite => obs.fuel_flow_kg_s = f64::INFINITY,
                Fault::NeverSettles => {
                    let phase = std::f64::consts::TAU * obs.t_s / 4.0;
                    obs.dsoc_dt_per_s += 2e-3 * phase.sin();
                }
                _ => {}
            }
        }
        obs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(text: &str) -> Result<FaultyPlantFactory, PlantError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("faulty.toml");
        std::fs::write(&path, text).unwrap();
        FaultyPlantFactory::from_file(
            &path,
            |p: &Path| -> Result<Box<dyn PlantFactory>, PlantError> {
                Ok(Box::new(crate::ReferencePlantFactory::from_file(p)?))
            },
        )
    }

    #[test]
    fn bad_fault_files_name_the_key() {
        let healthy =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plants/compact-combined.toml");
        let file = |fault: &str| {
            format!(
                "kind = \"faulty\"\nwraps = \"{}\"\n[fault]\n{fault}\n",
                healthy.display()
            )
        };
        for (fault, says) in [
            (
                "kind = \"panic\"\nafter_s = -1.0",
                "fault.after_s = -1: expected a time >= 0 s",
            ),
            (
                "kind = \"slow\"\nslow_s_per_call = 100.0",
                "fault.slow_s_per_call = 100: expected 0..=60 s",
            ),
            ("kind = \"melt\"", "unknown variant `melt`"),
            (
                "kind = \"nan\"\nafterwards = 1.0",
                "unknown field `afterwards`",
            ),
        ] {
            let err = load(&file(fault)).err().expect(fault).to_string();
            assert!(
                err.contains(says) && err.contains("faulty.toml"),
                "{fault}: {err}"
            );
        }
        let missing =
            load("kind = \"faulty\"\nwraps = \"nowhere.toml\"\n[fault]\nkind = \"nan\"\n");
        assert!(missing.err().unwrap().to_string().contains("nowhere.toml"));
        assert!(load(&file("kind = \"none\"")).is_ok());
    }

    #[test]
    fn a_gear_held_fault_acts_only_while_a_gear_is_held() {
        let healthy =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plants/compact-combined.toml");
        let factory = load(&format!(
            "kind = \"faulty\"\nwraps = \"{}\"\n[fault]\nkind = \"nan\"\nwhen = \"gear-held\"\n",
            healthy.display()
        ))
        .unwrap();
        let mut plant = factory.create().unwrap();
        plant.reset(&InitialState::default()).unwrap();
        let free = PlantInputs {
            v_dem_mps: 5.0,
            ..PlantInputs::default()
        };
        plant.set_inputs(&free).unwrap();
        plant.advance(0.1).unwrap();
        assert!(plant.observe().fuel_flow_kg_s.is_finite());
        plant
            .set_inputs(&PlantInputs {
                gear_hold: Some(1),
                ..free
            })
            .unwrap();
        plant.advance(0.1).unwrap();
        assert!(plant.observe().fuel_flow_kg_s.is_nan());
        plant.set_inputs(&free).unwrap();
        assert!(plant.observe().fuel_flow_kg_s.is_finite());
    }
}
