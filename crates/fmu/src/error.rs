//! The typed errors of the FMU crate: each names the FMU (or plant file) and
//! the cause.

use std::path::PathBuf;

use capsimo_plant::PlantError;

/// Everything that can go wrong loading, mapping, running or exporting an FMU.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FmuError {
    /// A file could not be read or written.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done ("cannot read", …).
        action: &'static str,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The FMU is not a zip archive (or a broken one).
    #[error("FMU {path}: not a zip archive: {message}")]
    NotZip {
        /// The FMU.
        path: PathBuf,
        /// The zip reader's complaint.
        message: String,
    },
    /// The archive has no `modelDescription.xml` at its root.
    #[error("FMU {path}: no modelDescription.xml in the archive")]
    NoModelDescription {
        /// The FMU.
        path: PathBuf,
    },
    /// `modelDescription.xml` is not valid XML or misses a required part.
    #[error("FMU {path}: modelDescription.xml: {message}")]
    ModelDescription {
        /// The FMU.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The FMU is for another FMI version than 2.0.
    #[error("FMU {path}: fmiVersion \"{version}\" is not supported (only FMI 2.0 co-simulation)")]
    Version {
        /// The FMU.
        path: PathBuf,
        /// The `fmiVersion` attribute.
        version: String,
    },
    /// The FMU has no `<CoSimulation>` element.
    #[error("FMU {path}: no CoSimulation interface (a model-exchange-only FMU cannot be stepped)")]
    NoCoSimulation {
        /// The FMU.
        path: PathBuf,
    },
    /// No binary for this platform in the archive.
    #[error("FMU {path}: no binary for this platform: {expected} is missing{available}")]
    NoBinary {
        /// The FMU.
        path: PathBuf,
        /// The path inside the archive that was looked for.
        expected: String,
        /// Binaries that are there (`", it has: …"`), if any.
        available: String,
    },
    /// The shared library could not be loaded or lacks an fmi2 function.
    #[error("FMU {path}: cannot load {library}: {message}")]
    Load {
        /// The FMU.
        path: PathBuf,
        /// The library file or symbol.
        library: String,
        /// The loader's message.
        message: String,
    },
    /// A variable named by the plant file is not in the FMU (or has the wrong causality or type).
    #[error("FMU {path}: `{key}` maps to variable \"{variable}\": {problem}")]
    Variable {
        /// The FMU.
        path: PathBuf,
        /// The plant-file key, e.g. `outputs.soc`.
        key: String,
        /// The FMU variable name.
        variable: String,
        /// What is wrong ("no such variable", …).
        problem: String,
    },
    /// The GUID pinned in the plant file differs from the FMU's.
    #[error("FMU {path}: GUID mismatch: the plant file expects {expected}, the FMU has {found}")]
    Guid {
        /// The FMU.
        path: PathBuf,
        /// The plant file's `guid`.
        expected: String,
        /// The model description's `guid`.
        found: String,
    },
    /// An fmi2 function returned an error status.
    #[error("FMU {path}: {function} returned {status}{at}{messages}")]
    Call {
        /// The FMU.
        path: PathBuf,
        /// The fmi2 function.
        function: &'static str,
        /// `fmi2Error`, `fmi2Fatal`, …
        status: &'static str,
        /// `" at t = … s"` for steps.
        at: String,
        /// Simulation time of a failed step, s.
        t_s: Option<f64>,
        /// The FMU's log messages (`": …"`), if it logged any.
        messages: String,
    },
    /// The FMU host process (`isolation = "process"`) ended during a call:
    /// the FMU crashed, aborted or exited.
    #[error("FMU {path}: the FMU host process {how} during {function}{at}", at = at(*.t_s))]
    HostDied {
        /// The FMU.
        path: PathBuf,
        /// The fmi2 function that was running, as the host reported it (when
        /// it could not, the request's step or first function).
        function: &'static str,
        /// Simulation time of the call, s (the start of the step; `None`
        /// before the experiment is set up).
        t_s: Option<f64>,
        /// How the process ended.
        how: HostExit,
    },
    /// A call into an isolated FMU took longer than `call_timeout_s`; its
    /// host process was killed.
    #[error(
        "FMU {path}: {function}{at} did not return within call_timeout_s = {timeout_s} s; the FMU host process was killed",
        at = at(*.t_s)
    )]
    HostTimeout {
        /// The FMU.
        path: PathBuf,
        /// The fmi2 function that was running (as for [`FmuError::HostDied`]).
        function: &'static str,
        /// Simulation time of the call, s.
        t_s: Option<f64>,
        /// The plant file's `call_timeout_s`, s.
        timeout_s: f64,
    },
    /// The FMU host process could not be found, started or understood.
    #[error("FMU {path}: FMU host {program}: {message}")]
    Host {
        /// The FMU.
        path: PathBuf,
        /// The host command (program and arguments).
        program: String,
        /// What went wrong.
        message: String,
    },
    /// The plant file is invalid (its key and line named).
    #[error("{path}: {message}")]
    PlantFile {
        /// The plant file.
        path: PathBuf,
        /// What is wrong, with `line L:C` where known.
        message: String,
    },
    /// Exporting failed (besides I/O).
    #[error("export to {path}: {message}")]
    Export {
        /// The FMU being written.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The archive (or its `modelDescription.xml`) exceeds a size limit of
    /// [`crate::unzip`], checked on the bytes actually decompressed.
    #[error(
        "FMU {path}: refused: {}over the limit of {value} {limit}",
        entry_goes(entry)
    )]
    ArchiveLimit {
        /// The FMU.
        path: PathBuf,
        /// Which limit, as its unit: `"entries"`, `"bytes per entry"`,
        /// `"bytes in total"`, `"bytes of modelDescription.xml"`, `"variables"`.
        limit: &'static str,
        /// The limit's value (in that unit).
        value: u64,
        /// The entry where it was exceeded (empty for the entry count).
        entry: String,
    },
}

/// How an FMU host process ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HostExit {
    /// Killed by a signal (`name` like `"SIGSEGV"`, or `"signal N"`).
    Signal {
        /// The signal number.
        number: i32,
        /// Its name.
        name: &'static str,
    },
    /// Exited with this status code.
    Exited {
        /// The exit status.
        code: i32,
    },
    /// Ended in a way the platform does not tell.
    Unknown,
}

impl std::fmt::Display for HostExit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HostExit::Signal { number, name } => {
                write!(f, "was killed by {name} (signal {number})")
            }
            HostExit::Exited { code } => write!(f, "exited with status {code}"),
            HostExit::Unknown => f.write_str("ended"),
        }
    }
}

/// `" at t = … s"`, or nothing without a time.
fn at(t_s: Option<f64>) -> String {
    t_s.map(|t| format!(" at t = {t:.3} s")).unwrap_or_default()
}

impl From<FmuError> for PlantError {
    fn from(e: FmuError) -> PlantError {
        match e {
            FmuError::PlantFile { path, message } => PlantError::Parameters {
                path,
                problem: Box::new(capsimo_plant::error::FileProblem::Other { message }),
            },
            other => PlantError::Backend {
                backend: "FMU".into(),
                message: other.to_string(),
                cause: None,
            },
        }
    }
}

fn entry_goes(entry: &str) -> String {
    if entry.is_empty() {
        String::new()
    } else {
        format!("`{entry}` goes ")
    }
}
