//! Progress of long calls: stage lines on `sys.stderr` (like the CLI's) or
//! calls to a Python function.

use std::time::Instant;

use pyo3::prelude::*;

use capsimo::RunObserver;
use capsimo::qsmodel::{GenerationObserver, MapKind, MapStats};

/// Stage lines on `sys.stderr` (like the CLI's) or calls to a function.
pub struct Progress {
    start: Instant,
    target: Option<Py<PyAny>>,
    to_stderr: bool,
}

impl Progress {
    pub fn new(progress: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let (target, to_stderr) = match progress {
            None => (None, false),
            Some(p) if p.is_callable() => (Some(p.clone().unbind()), false),
            Some(p) => (None, p.is_truthy()?),
        };
        Ok(Progress {
            start: Instant::now(),
            target,
            to_stderr,
        })
    }

    fn emit(&self, stage: &str, what: &str) {
        if self.target.is_none() && !self.to_stderr {
            return;
        }
        Python::attach(|py| {
            let result = match &self.target {
                Some(f) => f.call1(py, (stage, what)).map(|_| ()),
                None => py.import("sys").and_then(|sys| {
                    let line = format!(
                        "[{:>7.1} s] {stage:<6} {what}\n",
                        self.start.elapsed().as_secs_f64()
                    );
                    sys.getattr("stderr")?
                        .call_method1("write", (line,))
                        .map(|_| ())
                }),
            };
            if let Err(e) = result {
                e.write_unraisable(py, None);
            }
        });
    }
}

impl RunObserver for Progress {
    fn stage(&self, stage: &str, what: &str) {
        self.emit(stage, what);
    }
    fn maps(&self) -> &dyn GenerationObserver {
        self
    }
}

impl GenerationObserver for Progress {
    fn map_started(&self, map: MapKind, lines: usize) {
        self.emit("map", &format!("{}: {lines} sweep lines", map.name()));
    }
    fn map_done(&self, map: MapKind, stats: &MapStats) {
        self.emit(
            "map",
            &format!(
                "{} done: {} points ({} settled, {} infeasible, {} unsettled), {:.0} s simulated in {:.2} s",
                map.name(),
                stats.points,
                stats.settled,
                stats.infeasible,
                stats.unsettled,
                stats.simulated_s,
                stats.wall_s
            ),
        );
    }
}
