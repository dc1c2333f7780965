//! Progress hooks of a study run (the bars themselves live in the CLI).

use capsimo_qsmodel::GenerationObserver;

/// Progress hooks of a study run; every hook does nothing by default.
pub trait RunObserver: Sync {
    /// A stage of the pipeline starts (`"demand"`, `"maps"`, `"dp"`, `"verify"`)
    /// for the plant (and case) named.
    fn stage(&self, _stage: &str, _what: &str) {}
    /// The map generator's observer.
    fn maps(&self) -> &dyn GenerationObserver {
        &capsimo_qsmodel::NoObserver
    }
    /// Progress of one case's DP backward pass: `done` of `total` stages.
    /// Cases run in parallel, so this is called from worker threads.
    fn dp_progress(&self, _plant: &str, _case: &str, _done: usize, _total: usize) {}
    /// One case's DP finished after `seconds`.
    fn dp_done(&self, _plant: &str, _case: &str, _seconds: f64) {}
}

/// An observer that does nothing.
pub struct QuietRun;

impl RunObserver for QuietRun {}

/// Forwards the solver's stage counts to [`RunObserver::dp_progress`],
/// about every 1 % of the stages.
pub(crate) struct DpProgress<'a> {
    pub observer: &'a dyn RunObserver,
    pub plant: &'a str,
    pub case: &'a str,
    pub every: usize,
    /// Ends the backward pass after the current stage once raised.
    pub stop: &'a capsimo_plant::StopFlag,
}

impl capsimo_dp::Observer for DpProgress<'_> {
    fn backward_started(&mut self, stages: usize, _states: usize) {
        self.every = (stages / 100).max(1);
        self.observer.dp_progress(self.plant, self.case, 0, stages);
    }
    fn stage_done(&mut self, _stage: usize, done: usize, total: usize) {
        if done % self.every == 0 || done == total {
            self.observer
                .dp_progress(self.plant, self.case, done, total);
        }
    }
    fn should_stop(&mut self) -> bool {
        self.stop.is_raised()
    }
}
