//! Clean interrupts: SIGINT (Ctrl-C) and SIGTERM raise the library's
//! [`StopFlag`] instead of killing the process, so that the work in flight
//! stops at its next plant call or DP stage, writes nothing partial (every
//! output and cache file is written atomically, and only when complete), and
//! the program exits with 130 (SIGINT) or 143 (SIGTERM), as a shell reports a
//! process killed by the signal. A second signal ends the process at once.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

use capsimo_plant::StopFlag;

/// The stop flag the signal handlers raise, and which signal came.
pub struct Interrupts {
    stop: StopFlag,
    signal: Arc<AtomicUsize>,
}

impl Interrupts {
    /// Installs the handlers of SIGINT and SIGTERM. When they cannot be
    /// installed (never on Linux), the signals keep their default action.
    pub fn install() -> Interrupts {
        let raised = Arc::new(AtomicBool::new(false));
        let signal = Arc::new(AtomicUsize::new(0));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            // Order matters: the conditional default acts only on a signal
            // that finds the flag already raised (the second one).
            let _ = signal_hook::flag::register_conditional_default(sig, Arc::clone(&raised));
            let _ = signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize);
            let _ = signal_hook::flag::register(sig, Arc::clone(&raised));
        }
        Interrupts {
            stop: StopFlag::from_atomic(raised),
            signal,
        }
    }

    /// The flag to hand to the library.
    pub fn stop(&self) -> &StopFlag {
        &self.stop
    }

    /// The exit code for the signal that came (130 SIGINT, 143 SIGTERM),
    /// if one did.
    pub fn exit_code(&self) -> Option<ExitCode> {
        if !self.stop.is_raised() {
            return None;
        }
        let sig = self.signal.load(Ordering::SeqCst);
        let sig = if sig == 0 {
            signal_hook::consts::SIGINT as usize
        } else {
            sig
        };
        Some(ExitCode::from(128 + sig as u8))
    }

    /// The name of the signal that came.
    pub fn signal_name(&self) -> &'static str {
        if self.signal.load(Ordering::SeqCst) == signal_hook::consts::SIGTERM as usize {
            "SIGTERM"
        } else {
            "SIGINT"
        }
    }
}

static INTERRUPTS: OnceLock<Interrupts> = OnceLock::new();

/// The process's interrupts, installed on first use.
pub fn interrupts() -> &'static Interrupts {
    INTERRUPTS.get_or_init(Interrupts::install)
}

/// The stop flag of the process (see [`Interrupts::stop`]).
pub fn stop() -> StopFlag {
    interrupts().stop().clone()
}
