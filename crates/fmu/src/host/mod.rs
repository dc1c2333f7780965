//! Crash-isolated FMUs: an FMU plant with `isolation = "process"` runs each
//! instance in a child process, the *FMU host*, so that a segfault, an
//! `abort()` or an endless call of foreign code ends that process only and
//! becomes an [`FmuError::HostDied`] or [`FmuError::HostTimeout`].
//!
//! The parent unpacks the FMU and reads its model description (no foreign
//! code runs there); the host loads the library, instantiates it and answers
//! batches of fmi2 calls over its stdin/stdout ([`protocol`]): one `advance`
//! of a plant is one round trip (input writes, doSteps, output reads).
//!
//! The host program is `capsimo fmu-host` by default ([`host_command`]); a
//! program embedding capsimo names its own with [`set_host_command`] (the
//! Python package runs `python -m capsimo._fmu_host`), which must call
//! [`serve_stdio`].

#[cfg(unix)]
pub mod client;
pub mod protocol;
pub mod server;

use std::path::{Path, PathBuf};
use std::sync::Mutex;

#[cfg(unix)]
pub use client::Client;
pub use server::serve;
#[cfg(unix)]
pub use server::serve_stdio;

/// The environment variable naming the FMU host program (called with the
/// single argument `fmu-host`).
pub const HOST_ENV: &str = "CAPSIMO_FMU_HOST";

/// A program and arguments that start an FMU host serving on stdin/stdout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HostCommand {
    /// The executable.
    pub program: PathBuf,
    /// Its arguments.
    pub args: Vec<String>,
}

impl std::fmt::Display for HostCommand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.program.display())?;
        self.args.iter().try_for_each(|a| write!(f, " {a}"))
    }
}

static COMMAND: Mutex<Option<HostCommand>> = Mutex::new(None);

/// Sets the command that starts FMU hosts (for this process, from now on);
/// it overrides the default of [`host_command`].
pub fn set_host_command<S: Into<String>>(
    program: impl Into<PathBuf>,
    args: impl IntoIterator<Item = S>,
) {
    let command = HostCommand {
        program: program.into(),
        args: args.into_iter().map(Into::into).collect(),
    };
    if let Ok(mut c) = COMMAND.lock() {
        *c = Some(command);
    }
}

/// The command that starts an FMU host: the one set by [`set_host_command`];
/// else `$CAPSIMO_FMU_HOST fmu-host`; else `<this executable> fmu-host` when
/// it is the capsimo CLI; else `capsimo fmu-host` with the `capsimo` beside
/// this executable (or one folder up, as cargo lays out test binaries) or on
/// `PATH`. The error says what was looked for.
pub fn host_command() -> Result<HostCommand, String> {
    if let Some(c) = COMMAND.lock().ok().and_then(|c| c.clone()) {
        return Ok(c);
    }
    let command = |program: PathBuf| HostCommand {
        program,
        args: vec!["fmu-host".into()],
    };
    if let Some(p) = std::env::var_os(HOST_ENV).filter(|p| !p.is_empty()) {
        return Ok(command(p.into()));
    }
    let name = format!("capsimo{}", std::env::consts::EXE_SUFFIX);
    let exe = std::env::current_exe().ok();
    if let Some(exe) = &exe
        && exe.file_stem().is_some_and(|s| s == "capsimo")
    {
        return Ok(command(exe.clone()));
    }
    let mut looked: Vec<PathBuf> = Vec::new();
    if let Some(dir) = exe.as_deref().and_then(Path::parent) {
        looked.push(dir.join(&name));
        if let Some(up) = dir.parent() {
            looked.push(up.join(&name));
        }
    }
    let path_dirs: Vec<PathBuf> = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).collect())
        .unwrap_or_default();
    let on_path = path_dirs.iter().map(|d| d.join(&name));
    if let Some(found) = looked
        .clone()
        .into_iter()
        .chain(on_path)
        .find(|p| p.is_file())
    {
        return Ok(command(found));
    }
    let this = exe.map_or_else(|| "unknown".into(), |e| e.display().to_string());
    let beside: Vec<String> = looked.iter().map(|p| p.display().to_string()).collect();
    Err(format!(
        "no FMU host program: {HOST_ENV} is not set, this program ({this}) is not capsimo, \
         and there is no {name} beside it ({}) or on PATH; set {HOST_ENV} to a capsimo \
         executable, or use isolation = \"none\" in the plant file",
        beside.join(", ")
    ))
}

/// The name of signal `n` (`"SIGSEGV"`, …; `"an unnamed signal"` otherwise).
#[cfg(unix)]
pub fn signal_name(n: i32) -> &'static str {
    const NAMES: [(i32, &str); 16] = [
        (libc::SIGSEGV, "SIGSEGV"),
        (libc::SIGABRT, "SIGABRT"),
        (libc::SIGBUS, "SIGBUS"),
        (libc::SIGFPE, "SIGFPE"),
        (libc::SIGILL, "SIGILL"),
        (libc::SIGKILL, "SIGKILL"),
        (libc::SIGTERM, "SIGTERM"),
        (libc::SIGINT, "SIGINT"),
        (libc::SIGHUP, "SIGHUP"),
        (libc::SIGQUIT, "SIGQUIT"),
        (libc::SIGPIPE, "SIGPIPE"),
        (libc::SIGTRAP, "SIGTRAP"),
        (libc::SIGSYS, "SIGSYS"),
        (libc::SIGUSR1, "SIGUSR1"),
        (libc::SIGUSR2, "SIGUSR2"),
        (libc::SIGXCPU, "SIGXCPU"),
    ];
    NAMES
        .iter()
        .find(|(k, _)| *k == n)
        .map_or("an unnamed signal", |(_, name)| name)
}
