//! Every shipped study file is valid; the layers of a study reach the
//! stages that use them.

use std::path::Path;
use std::sync::{Arc, Mutex};

use capsimo::plant::{
    InitialState, Observation, Plant, PlantError, PlantFactory, PlantInfo, PlantInputs, StopFlag,
};
use capsimo::study::StudyPlant;
use capsimo::{
    FileResolver, PlantResolver, PlantSource, RunObserver, RunOptions, Study, run_study_with,
};

#[test]
fn shipped_studies_load_and_validate() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let study = Study::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(!study.file.cases.is_empty());
            study.baseline().unwrap();
            n += 1;
        }
    }
    assert!(n >= 3, "table1, wltc, downsized");
}

/// Resets of the plant instances, with the pipeline stage they came in.
type Resets = Arc<Mutex<Vec<(String, f64)>>>;

/// A plant that records the initial soc of every reset.
struct Recording {
    inner: Box<dyn Plant>,
    stage: Arc<Mutex<String>>,
    resets: Resets,
}

impl Plant for Recording {
    fn info(&self) -> PlantInfo {
        self.inner.info()
    }
    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError> {
        let stage = self.stage.lock().unwrap().clone();
        self.resets.lock().unwrap().push((stage, init.soc));
        self.inner.reset(init)
    }
    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError> {
        self.inner.set_inputs(inputs)
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        self.inner.advance(dt_s)
    }
    fn observe(&self) -> Observation {
        self.inner.observe()
    }
}

struct RecordingFactory {
    inner: Box<dyn PlantFactory>,
    stage: Arc<Mutex<String>>,
    resets: Resets,
}

impl PlantFactory for RecordingFactory {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        Ok(Box::new(Recording {
            inner: self.inner.create()?,
            stage: self.stage.clone(),
            resets: self.resets.clone(),
        }))
    }
}

/// The study's plants from their files, each behind a [`RecordingFactory`];
/// also the run's observer: it names the stage, and stops the run when the
/// maps begin (this test is about the demand run).
struct Recorder {
    stage: Arc<Mutex<String>>,
    resets: Resets,
    stop: StopFlag,
}

impl PlantResolver for Recorder {
    fn resolve(&self, study: &Study, plant: &StudyPlant) -> Result<PlantSource, capsimo::Error> {
        let source = FileResolver.resolve(study, plant)?;
        Ok(PlantSource {
            factory: Box::new(RecordingFactory {
                inner: source.factory,
                stage: self.stage.clone(),
                resets: self.resets.clone(),
            }),
            ..source
        })
    }
}

impl RunObserver for Recorder {
    fn stage(&self, stage: &str, what: &str) {
        *self.stage.lock().unwrap() = format!("{stage} {what}");
        if stage == "maps" {
            self.stop.raise();
        }
    }
}

#[test]
fn the_demand_run_starts_at_the_plants_own_soc0() {
    // The study, the plant and the case each set another soc0; the demand
    // (one per plant, shared by its cases) starts at the plant's.
    let dir = tempfile::tempdir().unwrap();
    let plants = Path::new(env!("CARGO_MANIFEST_DIR")).join("plants");
    let path = dir.path().join("study.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"soc0\"\ncycle = \"nedc\"\n\n[criterion]\nsoc0 = 0.55\n\n\
             [[plant]]\nname = \"own\"\nfile = \"{}/compact-combined.toml\"\n\
             criterion = {{ soc0 = 0.45 }}\n\n\
             [[case]]\nname = \"warm\"\nt0_c = 60.0\nsoc0 = 0.6\n",
            plants.display()
        ),
    )
    .unwrap();
    let study = Study::load(&path).unwrap();
    let recorder = Recorder {
        stage: Arc::default(),
        resets: Arc::default(),
        stop: StopFlag::new(),
    };
    let options = RunOptions {
        cache_dir: Some(dir.path().join("cache")),
        stop: recorder.stop.clone(),
        ..Default::default()
    };
    let run = run_study_with(&study, &options, &recorder, &recorder);
    assert!(
        matches!(run, Err(capsimo::Error::Interrupted { .. })),
        "stopped at the maps: {:?}",
        run.err()
    );
    let resets = recorder.resets.lock().unwrap().clone();
    let demand: Vec<f64> = resets
        .iter()
        .filter(|(stage, _)| stage == "demand own")
        .map(|&(_, soc)| soc)
        .collect();
    assert_eq!(demand, [0.45], "{resets:?}");
}
