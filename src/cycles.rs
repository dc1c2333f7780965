//! The cycles of a study: the study's `cycle` and each case's own, each
//! loaded and resampled once.

use capsimo_plant::Cycle;

use crate::error::{Error, StudyError};
use crate::study::Study;

/// Every cycle of a study, resampled at its step, and which one each case
/// runs on.
#[derive(Clone, Debug)]
pub struct StudyCycles {
    /// The study's cycle first, then each other cycle a case names, in case
    /// order; names are unique.
    pub cycles: Vec<Cycle>,
    /// Index into `cycles` of each case's cycle, in study order.
    pub of_case: Vec<usize>,
}

impl StudyCycles {
    /// Loads the study's cycle and every case's own (each distinct one
    /// once); a case's cycle that cannot be loaded is an error naming its
    /// key, and so is one whose name is another cycle's with other samples.
    pub fn load(study: &Study) -> Result<StudyCycles, Error> {
        let h_s = study.file.step_s;
        let mut cycles = vec![Cycle::load(&study.cycle_arg())?.resample(h_s)?];
        let mut args = vec![study.cycle_arg()];
        let mut of_case = Vec::with_capacity(study.file.cases.len());
        for (c, case) in study.file.cases.iter().enumerate() {
            let arg = study.case_cycle_arg(c);
            if case.cycle.is_none() || args.contains(&arg) {
                of_case.push(args.iter().position(|a| *a == arg).unwrap_or(0));
                continue;
            }
            let bad = |e: &dyn std::fmt::Display| study.bad_case_cycle(c, &e.to_string());
            let cycle = Cycle::load(&arg)
                .and_then(|cycle| cycle.resample(h_s))
                .map_err(|e| bad(&e))?;
            let index = match cycles.iter().position(|k| k.name() == cycle.name()) {
                // The same cycle under another spelling (`HWFET`, `hwfet`).
                Some(k) if same_samples(&cycles[k], &cycle) => k,
                Some(_) => return Err(same_name(study, c, cycle.name()).into()),
                None => {
                    cycles.push(cycle);
                    cycles.len() - 1
                }
            };
            args.push(arg);
            of_case.push(index);
        }
        Ok(StudyCycles { cycles, of_case })
    }

    /// The indices of the cycles some case runs on, in order.
    pub fn used(&self) -> Vec<usize> {
        (0..self.cycles.len())
            .filter(|k| self.of_case.contains(k))
            .collect()
    }

    /// The cycle of case `case` (index).
    pub fn of(&self, case: usize) -> &Cycle {
        &self.cycles[self.of_case[case]]
    }

    /// The cycle name of each case, in study order.
    pub fn case_names(&self) -> Vec<String> {
        (0..self.of_case.len())
            .map(|c| self.of(c).name().to_string())
            .collect()
    }

    /// The longest cycle some case runs on, as samples − 1 (the DP's
    /// intervals).
    pub fn longest_intervals(&self) -> usize {
        self.used()
            .iter()
            .map(|&k| self.cycles[k].len() - 1)
            .max()
            .unwrap_or(0)
    }
}

/// Whether two cycles have the same samples.
fn same_samples(a: &Cycle, b: &Cycle) -> bool {
    a.time_s() == b.time_s() && a.speed_mps() == b.speed_mps() && a.grade() == b.grade()
}

/// The error of case `case` whose cycle's name is another cycle's.
fn same_name(study: &Study, case: usize, name: &str) -> StudyError {
    let c = &study.file.cases[case];
    StudyError::invalid(
        &study.path,
        format!("case \"{}\" cycle", c.name),
        format!("\"{}\"", c.cycle.as_deref().unwrap_or_default()),
        format!(
            "a cycle whose name differs from the study's other cycles (it is named {name}, like another cycle with other samples; results name cycles by their name, a CSV file by its stem)"
        ),
    )
}
