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
//! The crate sits above the study runner (`capsimo`): it knows studies,
//! plant files and results, and names no parameter of a reference plant
//! (component scalings are [`capsimo_plant::reference::sizing`]'s typed
//! operations). Records on disk are typed ([`VariantMeta`],
//! [`VariantRecord`]), and so are the table's rows ([`SweepRow`]).
//!
//! ```no_run
//! use capsimo_sweep::{QuietSweep, Sweep, SweepOptions, run_sweep};
//! # fn main() -> Result<(), capsimo_sweep::SweepError> {
//! let sweep = Sweep::load("studies/sizing.toml".as_ref(), "out/sizing".as_ref())?;
//! let outcome = run_sweep(&sweep, &SweepOptions { jobs: 2, ..Default::default() }, &QuietSweep)?;
//! println!("{} variants, {} skipped, {} failed", outcome.records.len(), outcome.skipped, outcome.failed);
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

mod error;
mod plan;
mod record;
mod run;
mod spec;
mod stop;
mod table;
mod variant;

pub use error::SweepError;
pub use plan::Sweep;
pub use record::{ParameterValue, Parameters, RECORD_VERSION, VariantMeta, VariantRecord};
pub use run::{QuietSweep, SweepObserver, SweepOptions, SweepOutcome, run_sweep, run_variant};
pub use spec::{Axis, MAX_VARIANTS, SweepMode, SweepSpec, Target};
pub use table::{
    Column, SweepRow, Values, columns, csv, rows, write_tables, write_tables_with_stop,
};
pub use variant::{Variant, variant_dir};
