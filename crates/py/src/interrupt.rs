//! `KeyboardInterrupt` during long runs: the work runs on a helper thread
//! with the GIL released while the calling (main) thread checks Python's
//! signals every 50 ms; a Ctrl-C raises the run's [`StopFlag`], waits for the
//! work to stop (at its next plant call or DP stage, writing nothing
//! partial) and raises the `KeyboardInterrupt` in the caller.

use std::sync::{Condvar, Mutex};
use std::time::Duration;

use capsimo_plant::StopFlag;
use pyo3::prelude::*;

/// How often the caller's thread looks for signals.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work(stop)` with the GIL released, stopping it (and raising the
/// pending exception, e.g. `KeyboardInterrupt`) when a signal handler
/// raises one in the caller.
pub fn detach_interruptible<T: Send>(
    py: Python<'_>,
    stop: &StopFlag,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let done = (Mutex::new(false), Condvar::new());
    let done = &done;
    std::thread::scope(|scope| {
        let worker = scope.spawn(move || {
            let out = work();
            *done.0.lock().unwrap_or_else(|p| p.into_inner()) = true;
            done.1.notify_all();
            out
        });
        let mut pending: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                let guard = done.0.lock().unwrap_or_else(|p| p.into_inner());
                let (guard, _) = done
                    .1
                    .wait_timeout_while(guard, POLL, |finished| !*finished)
                    .unwrap_or_else(|p| p.into_inner());
                *guard
            });
            if finished {
                break;
            }
            if pending.is_none()
                && let Err(e) = py.check_signals()
            {
                stop.raise();
                pending = Some(e);
            }
        }
        let out = py.detach(|| worker.join());
        match (pending, out) {
            (Some(e), _) => Err(e),
            (None, Ok(out)) => Ok(out),
            (None, Err(panic)) => std::panic::resume_unwind(panic),
        }
    })
}
