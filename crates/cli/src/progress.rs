//! Progress on stderr: bars on a terminal (one per map generation and per
//! case's DP), plain stage lines otherwise (logs, CI, pipes).

use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

use capsimo::RunObserver;
use capsimo_qsmodel::{GenerationObserver, MapKind};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ")
}

/// A progress bar over the sweep lines of all maps of one plant, shown
/// from the first map that runs (none when the maps come from the cache).
pub struct MapBar {
    multi: Option<MultiProgress>,
    label: Mutex<String>,
    bar: Mutex<Option<ProgressBar>>,
    total: Mutex<u64>,
}

impl MapBar {
    /// A bar drawn on `multi` (nothing without one).
    pub fn new(multi: Option<&MultiProgress>, label: &str) -> MapBar {
        MapBar {
            multi: multi.cloned(),
            label: Mutex::new(label.into()),
            bar: Mutex::new(None),
            total: Mutex::new(0),
        }
    }

    /// The label of the next bar (e.g. the plant).
    pub fn relabel(&self, label: &str) {
        if let Ok(mut l) = self.label.lock() {
            *l = label.into();
        }
    }

    /// Removes the bar; the next map starts a new one.
    pub fn finish(&self) {
        if let Ok(mut bar) = self.bar.lock() {
            if let Some(b) = bar.take() {
                b.finish_and_clear();
            }
        }
        if let Ok(mut t) = self.total.lock() {
            *t = 0;
        }
    }

    fn with_bar(&self, f: impl FnOnce(&ProgressBar)) {
        let Some(multi) = &self.multi else { return };
        let Ok(mut bar) = self.bar.lock() else { return };
        let b = bar.get_or_insert_with(|| {
            let b = multi.add(ProgressBar::new(0));
            b.set_style(style(
                "{prefix:>18} {msg:>10} [{bar:36}] {pos}/{len} lines, {elapsed}",
            ));
            b.set_prefix(self.label.lock().map(|l| l.clone()).unwrap_or_default());
            b
        });
        f(b);
    }
}

impl GenerationObserver for MapBar {
    fn map_started(&self, map: MapKind, lines: usize) {
        let total = self.total.lock().map(|mut t| {
            *t += lines as u64;
            *t
        });
        self.with_bar(|b| {
            if let Ok(t) = total {
                b.set_length(t);
            }
            b.set_message(map.name());
        });
    }
    fn line_done(&self, _map: MapKind, _points: usize) {
        self.with_bar(|b| b.inc(1));
    }
}

/// A terminal's bars, or `None` when stderr is not a terminal or `quiet`.
pub fn terminal_bars(quiet: bool) -> Option<MultiProgress> {
    (!quiet && std::io::stderr().is_terminal())
        .then(|| MultiProgress::with_draw_target(ProgressDrawTarget::stderr()))
}

/// `capsimo run`'s observer: stage lines, a map bar, a DP bar per case.
pub struct RunProgress {
    quiet: bool,
    start: Instant,
    multi: Option<MultiProgress>,
    maps: MapBar,
    cases: Mutex<HashMap<String, ProgressBar>>,
}

impl RunProgress {
    /// Bars on a terminal, lines otherwise, nothing when `quiet`.
    pub fn new(quiet: bool) -> RunProgress {
        let multi = terminal_bars(quiet);
        let maps = MapBar::new(multi.as_ref(), "maps");
        RunProgress {
            quiet,
            start: Instant::now(),
            multi,
            maps,
            cases: Mutex::new(HashMap::new()),
        }
    }

    fn line(&self, text: &str) {
        let line = format!("[{:>7.1} s] {text}", self.start.elapsed().as_secs_f64());
        match &self.multi {
            Some(m) => {
                let _ = m.println(line);
            }
            None => eprintln!("{line}"),
        }
    }

    fn case_bar(&self, plant: &str, case: &str) -> Option<ProgressBar> {
        let multi = self.multi.as_ref()?;
        let mut bars = self.cases.lock().ok()?;
        let key = format!("{plant} / {case}");
        let bar = bars.entry(key.clone()).or_insert_with(|| {
            let bar = multi.add(ProgressBar::new(0));
            bar.set_style(style(
                "{prefix:>18} dp [{bar:40}] {pos}/{len} stages, {elapsed}",
            ));
            bar.set_prefix(key);
            bar
        });
        Some(bar.clone())
    }

    /// Clears every bar (before the tables are printed).
    pub fn finish(&self) {
        self.maps.finish();
        if let Ok(bars) = self.cases.lock() {
            for bar in bars.values() {
                bar.finish_and_clear();
            }
        }
    }
}

impl RunObserver for RunProgress {
    fn stage(&self, stage: &str, what: &str) {
        // On a terminal the DP bars say which cases run.
        if self.quiet || (self.multi.is_some() && stage == "dp") {
            return;
        }
        // A new stage ends the previous plant's map bar.
        self.maps.finish();
        if stage == "maps" {
            self.maps.relabel(&format!("maps {what}"));
        }
        self.line(&format!("{stage:<6} {what}"));
    }
    fn maps(&self) -> &dyn GenerationObserver {
        &self.maps
    }
    fn dp_progress(&self, plant: &str, case: &str, done: usize, total: usize) {
        if let Some(bar) = self.case_bar(plant, case) {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    }
    fn dp_done(&self, plant: &str, case: &str, seconds: f64) {
        if let Some(bar) = self.case_bar(plant, case) {
            bar.finish_and_clear();
            self.line(&format!("dp     {plant} / {case}: {seconds:.1} s"));
        }
    }
}
