//! Design-space sweeps: a study's `[sweep]` table turns one study into many
//! concept variants (plant keys, component scalings, cycles, criterion
//! weights), each run like a study of its own — demand, maps (cached per
//! distinct plant, so cycle and criterion variants reuse them), DP per case
//! and replay — and tabulated in `DIR/sweep.csv` and `DIR/sweep.h5`.
//!
//! Resumable: every variant has an id (a hash of everything that defines
//! it) and its own folder `DIR/variants/ID/` with its study and plant files
//! and, once finished, `result.json` (written atomically). A re-run skips
//! finished variants. The Python binding runs the same variants on any
//! executor (e.g. a Dask cluster) through [`run_variant`].
//!
//! ```no_run
//! use capsimo::sweep::{QuietSweep, Sweep, SweepOptions, run_sweep};
//! # fn main() -> Result<(), capsimo::Error> {
//! let sweep = Sweep::load("studies/sizing.toml".as_ref(), "out/sizing".as_ref())?;
//! let outcome = run_sweep(&sweep, &SweepOptions { jobs: 2, ..Default::default() }, &QuietSweep)?;
//! println!("{} variants, {} skipped, {} failed", outcome.records.len(), outcome.skipped, outcome.failed);
//! # Ok(()) }
//! ```

mod run;
pub mod scale;
mod spec;
mod table;
mod variant;

use std::path::{Path, PathBuf};

use serde_json::Value;

pub use run::{
    QuietSweep, SweepObserver, SweepOptions, SweepOutcome, parameters_json, read_record,
    record_path, run_sweep, run_variant,
};
pub use spec::{Axis, SweepMode, SweepSpec, Target};
pub use table::{Column, Values, csv, rows, table};
pub use variant::{Variant, variant_dir};

use crate::error::{Error, StudyError};
use crate::study::Study;

/// A study's sweep with its variants, bound to an output folder.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The study as written (with its `[sweep]`).
    pub study: Study,
    /// Its `[sweep]`.
    pub spec: SweepSpec,
    /// Every variant, checked, in sweep order.
    pub variants: Vec<Variant>,
    /// The output folder.
    pub out_dir: PathBuf,
}

impl Sweep {
    /// Loads `study_path`, expands its `[sweep]` into variants and writes
    /// each variant's study and plant files under `out_dir/variants/ID/`;
    /// every value is checked by the study's and the plant files' own rules.
    pub fn load(study_path: &Path, out_dir: &Path) -> Result<Sweep, Error> {
        let study = Study::load(study_path)?;
        Self::new(study, out_dir)
    }

    /// [`Sweep::load`] of a loaded study.
    pub fn new(study: Study, out_dir: &Path) -> Result<Sweep, Error> {
        let spec = SweepSpec::of(&study)?.ok_or_else(|| {
            StudyError::key(&study.path, "sweep", "the study has no [sweep] table: give the keys that vary and their values (README, Sweeps)")
        })?;
        std::fs::create_dir_all(out_dir)
            .map_err(|e| Error::output(out_dir, format!("cannot create the output folder: {e}")))?;
        // Absolute: the variants' study files name their plant files by it.
        let out_dir = std::fs::canonicalize(out_dir).map_err(|e| {
            Error::output(out_dir, format!("cannot resolve the output folder: {e}"))
        })?;
        let variants = variant::variants(&study, &spec, &out_dir)?;
        Ok(Sweep {
            study,
            spec,
            variants,
            out_dir,
        })
    }

    /// The variant of id `id`.
    pub fn variant(&self, id: &str) -> Option<&Variant> {
        self.variants.iter().find(|v| v.id == id)
    }

    /// The records of every variant finished so far, in sweep order (an
    /// error when some variant is not finished).
    pub fn records(&self) -> Result<Vec<Value>, Error> {
        self.variants
            .iter()
            .map(|v| {
                read_record(&self.out_dir, &v.id).ok_or_else(|| {
                    Error::output(
                        &record_path(&self.out_dir, &v.id),
                        "variant not finished (no complete result.json)",
                    )
                })
            })
            .collect()
    }

    /// Writes `DIR/sweep.csv` and `DIR/sweep.h5` from the finished records.
    pub fn write_tables(&self) -> Result<Vec<Value>, Error> {
        let records = self.records()?;
        table::write_tables(self, &records)?;
        Ok(records)
    }
}
