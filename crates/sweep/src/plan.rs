//! A sweep bound to its output folder: the study, its `[sweep]`, and every
//! variant's folder written and checked.

use std::path::{Path, PathBuf};

use capsimo::{Study, StudyError};
use capsimo_plant::StopFlag;

use crate::error::SweepError;
use crate::record::VariantRecord;
use crate::spec::SweepSpec;
use crate::stop::{self, Point};
use crate::variant::{self, Variant, variant_dir};

/// A study's sweep with its variants, bound to an output folder.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The study as written (with its `[sweep]`).
    pub study: Study,
    /// Its `[sweep]`.
    pub spec: SweepSpec,
    /// Every variant, checked, in sweep order.
    pub variants: Vec<Variant>,
    /// The output folder (absolute).
    pub out_dir: PathBuf,
}

impl Sweep {
    /// Loads `study_path`, expands its `[sweep]` into variants and writes
    /// each variant's study and plant files under `out_dir/variants/ID/`;
    /// every value is checked by the study's and the plant files' own rules.
    /// Not stoppable: see [`Sweep::load_with_stop`].
    pub fn load(study_path: &Path, out_dir: &Path) -> Result<Sweep, SweepError> {
        Self::load_with_stop(study_path, out_dir, &StopFlag::new())
    }

    /// [`Sweep::load`] that ends once `stop` is raised (looked at before
    /// each variant) with [`capsimo::Error::Interrupted`]; the variant
    /// folders it created are then removed again (those of earlier runs
    /// stay).
    pub fn load_with_stop(
        study_path: &Path,
        out_dir: &Path,
        stop: &StopFlag,
    ) -> Result<Sweep, SweepError> {
        let study = Study::load(study_path)?;
        Self::new_with_stop(study, out_dir, stop)
    }

    /// [`Sweep::load`] of a loaded study.
    pub fn new(study: Study, out_dir: &Path) -> Result<Sweep, SweepError> {
        Self::new_with_stop(study, out_dir, &StopFlag::new())
    }

    /// [`Sweep::load_with_stop`] of a loaded study.
    pub fn new_with_stop(
        study: Study,
        out_dir: &Path,
        stop: &StopFlag,
    ) -> Result<Sweep, SweepError> {
        let spec = SweepSpec::of(&study)?.ok_or_else(|| {
            StudyError::key(&study.path, "sweep", "the study has no [sweep] table: give the keys that vary and their values (docs/sweeps.md)")
        })?;
        std::fs::create_dir_all(out_dir).map_err(|e| {
            SweepError::output(out_dir, format!("cannot create the output folder: {e}"))
        })?;
        // Absolute: the variants' study files name their plant files by it.
        let out_dir = std::fs::canonicalize(out_dir).map_err(|e| {
            SweepError::output(out_dir, format!("cannot resolve the output folder: {e}"))
        })?;
        let variants = variant::variants(&study, &spec, &out_dir, stop)?;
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

    /// The folder of variant `v`.
    pub fn dir_of(&self, v: &Variant) -> PathBuf {
        variant_dir(&self.out_dir, &v.id)
    }

    /// The finished record of `v`, if any.
    pub fn record_of(&self, v: &Variant) -> Option<VariantRecord> {
        VariantRecord::read(&self.dir_of(v), &v.id)
    }

    /// The records of every variant finished so far, in sweep order (an
    /// error when some variant is not finished).
    pub fn records(&self) -> Result<Vec<VariantRecord>, SweepError> {
        self.records_with_stop(&StopFlag::new())
    }

    /// [`Sweep::records`] that ends once `stop` is raised (looked at
    /// before each record is read) with [`capsimo::Error::Interrupted`].
    pub fn records_with_stop(&self, stop: &StopFlag) -> Result<Vec<VariantRecord>, SweepError> {
        self.variants
            .iter()
            .map(|v| {
                stop::check(stop, stop::TABLE, Point::Record)?;
                self.record_of(v).ok_or_else(|| {
                    SweepError::output(
                        &crate::record::record_path_in(&self.dir_of(v)),
                        "variant not finished (no complete result.json)",
                    )
                })
            })
            .collect()
    }
}
