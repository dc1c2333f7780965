//! What a study's keys refer to by name: its cycles (the study's and each
//! case's, resolved against the study's folder) and its baselines.

use std::path::Path;

use super::Study;
use crate::error::StudyError;

impl Study {
    /// The cycle argument resolved: a shipped name stays as it is, a path is
    /// made relative to the study's folder.
    pub fn cycle_arg(&self) -> String {
        self.resolve_cycle(&self.file.cycle)
    }

    /// The cycle argument of case `case` (index) resolved as
    /// [`Study::cycle_arg`]: its own `cycle`, else the study's.
    pub fn case_cycle_arg(&self, case: usize) -> String {
        self.file.cases[case]
            .cycle
            .as_deref()
            .map_or_else(|| self.cycle_arg(), |c| self.resolve_cycle(c))
    }

    /// A cycle name or path as [`Study::cycle_arg`] resolves it.
    fn resolve_cycle(&self, cycle: &str) -> String {
        if capsimo_plant::Cycle::shipped_description(cycle).is_some() {
            return cycle.to_string();
        }
        let p = Path::new(cycle);
        if p.is_absolute() {
            cycle.to_string()
        } else {
            self.base_dir().join(p).display().to_string()
        }
    }

    /// The error of case `case` (index) whose `cycle` cannot be loaded,
    /// naming the key, the value and what is expected (`problem`: what went
    /// wrong, e.g. the file looked for).
    pub fn bad_case_cycle(&self, case: usize, problem: &str) -> StudyError {
        let c = &self.file.cases[case];
        StudyError::invalid(
            &self.path,
            format!("case \"{}\" cycle", c.name),
            format!("\"{}\"", c.cycle.as_deref().unwrap_or(&self.file.cycle)),
            format!(
                "a shipped cycle name ({}) or a CSV cycle file ({problem})",
                capsimo_plant::Cycle::shipped_names()
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    }

    /// Checks that every case's own `cycle` is a shipped name or an
    /// existing file (its content is checked when the run loads it).
    pub fn check_case_cycles(&self) -> Result<(), StudyError> {
        for (c, case) in self.file.cases.iter().enumerate() {
            let Some(cycle) = &case.cycle else {
                continue;
            };
            let arg = self.resolve_cycle(cycle);
            if capsimo_plant::Cycle::shipped_description(&arg).is_none()
                && !Path::new(&arg).is_file()
            {
                return Err(self.bad_case_cycle(c, &format!("looked for {arg}")));
            }
        }
        Ok(())
    }

    /// The baseline as (plant index, case index).
    pub fn baseline(&self) -> Result<(usize, usize), StudyError> {
        match &self.file.baseline {
            Some(spec) => self.parse_baseline("baseline", spec),
            None => Ok((0, 0)),
        }
    }

    /// Case `case`'s own `baseline` (index) as (plant index, case index),
    /// `None` when it names none.
    pub fn case_baseline(&self, case: usize) -> Result<Option<(usize, usize)>, StudyError> {
        let c = &self.file.cases[case];
        c.baseline
            .as_deref()
            .map(|spec| self.parse_baseline(&format!("case \"{}\" baseline", c.name), spec))
            .transpose()
    }

    /// A `"plant/case"` of key `key` as (plant index, case index).
    fn parse_baseline(&self, key: &str, spec: &str) -> Result<(usize, usize), StudyError> {
        let names = |it: &mut dyn Iterator<Item = &str>| it.collect::<Vec<_>>().join(", ");
        let bad = || {
            StudyError::invalid(
                &self.path,
                key,
                format!("\"{spec}\""),
                format!(
                    "\"plant/case\" naming one of the plants ({}) and cases ({})",
                    names(&mut self.file.plants.iter().map(|p| p.name.as_str())),
                    names(&mut self.file.cases.iter().map(|c| c.name.as_str())),
                ),
            )
        };
        let (plant, case) = spec.split_once('/').ok_or_else(bad)?;
        let p = self
            .file
            .plants
            .iter()
            .position(|x| x.name == plant)
            .ok_or_else(bad)?;
        let c = self
            .file
            .cases
            .iter()
            .position(|x| x.name == case)
            .ok_or_else(bad)?;
        Ok((p, c))
    }
}
