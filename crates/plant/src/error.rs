//! The typed errors of the plant crate.

use std::path::PathBuf;

/// Everything that can go wrong with a plant, its parameters or a cycle.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlantError {
    /// An input (or initial state) outside what the contract allows.
    #[error("invalid plant input `{name}` = {value}: expected {expected}")]
    InvalidInput {
        /// Field name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What was expected.
        expected: String,
    },
    /// The plant was used before [`crate::Plant::reset`] or after a failure.
    #[error("plant used before reset (call reset after creating it or after an error)")]
    NotReset,
    /// The integration or the plant's internals failed at a time.
    #[error("plant step failed at t = {t_s:.3} s: {reason}")]
    StepFailed {
        /// Simulation time of the failure, s.
        t_s: f64,
        /// What happened.
        reason: String,
    },
    /// A plant returned an observation that breaks the contract.
    #[error("plant observation `{field}` = {value} at t = {t_s:.3} s: expected {expected}")]
    BadObservation {
        /// Simulation time, s.
        t_s: f64,
        /// Observation field.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// What was expected.
        expected: String,
    },
    /// A parameter file could not be read or is invalid.
    #[error("{}: {problem}", path.display())]
    Parameters {
        /// File the parameters came from.
        path: PathBuf,
        /// What is wrong, and where (the key, or the line and column); boxed
        /// to keep `PlantError` (inside every plant call's `Result`) small.
        problem: Box<FileProblem>,
    },
    /// A driving-cycle file or name is invalid.
    #[error(transparent)]
    Cycle(#[from] crate::cycle::CycleError),
    /// The plant panicked inside a call (caught by [`crate::guard`]; the
    /// plant instance is failed for good).
    #[error("the plant panicked in `{call}` at t = {t_s:.3} s: {message}")]
    Panicked {
        /// The contract call (`create`, `reset`, `set_inputs`, `advance`, `observe`).
        call: &'static str,
        /// Simulation time of the last good observation, s.
        t_s: f64,
        /// The panic's message.
        message: String,
    },
    /// A call took longer than the plant's wall-time limit
    /// ([`crate::GuardedFactory::with_call_limit`], the study's
    /// `call_timeout_s`); it returned, but too late.
    #[error(
        "the plant took {took_s:.3} s in `{call}` at t = {t_s:.3} s, over its limit of {limit_s} s per call (`call_timeout_s`)"
    )]
    CallTimeout {
        /// The call (`reset`, `advance`).
        call: &'static str,
        /// Simulation time at the call's start, s.
        t_s: f64,
        /// Wall time the call took, s.
        took_s: f64,
        /// The limit, s.
        limit_s: f64,
    },
    /// A stop was asked for ([`crate::guard::StopFlag`], e.g. Ctrl-C): the
    /// simulation ended at the next plant call.
    #[error("interrupted at t = {t_s:.3} s")]
    Interrupted {
        /// Simulation time when the stop was seen, s.
        t_s: f64,
    },
    /// A requirement or a cost needs a rating the plant does not tell
    /// ([`crate::PlantInfo::require_rating`]).
    #[error("plant {plant:?} does not tell its rating `{rating}` ({unit}), which {needed_by} needs", unit = crate::Rating::from_key(rating).map_or("", crate::Rating::unit))]
    MissingRating {
        /// The plant's name.
        plant: String,
        /// The rating's key ([`crate::Rating::key`]).
        rating: &'static str,
        /// What needs it, e.g. `"[cost]"`.
        needed_by: String,
    },
    /// A plant declares parts that make no topology capsimo optimises
    /// ([`crate::Parts::topology`]).
    #[error("plant `{plant}` declares a topology capsimo cannot optimise: {problem}")]
    UnsupportedTopology {
        /// The plant's name.
        plant: String,
        /// What is missing or inconsistent, naming the keys.
        problem: String,
    },
    /// An external plant backend (FMU, Python) failed.
    #[error("{backend} plant: {message}")]
    Backend {
        /// Which kind of plant (e.g. "FMU model.fmu", "Python").
        backend: String,
        /// What failed.
        message: String,
        /// The backend's own handle of the error it caught (e.g. which Python
        /// exception), so that a binding can chain the original; `None` when
        /// there is none.
        cause: Option<u64>,
    },
}

/// What is wrong with an input file of capsimo's (a study, a plant
/// parameter file, an FMU plant file), and where: the one vocabulary of file
/// errors, so that every binding builds its messages from the same fields.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FileProblem {
    /// The file cannot be read.
    #[error("cannot read: {cause}")]
    Unreadable {
        /// The operating system's message.
        cause: String,
    },
    /// The TOML does not parse or does not fit the schema (unknown or
    /// missing keys, wrong types): where, and the parser's message.
    #[error(transparent)]
    Toml(Box<TomlProblem>),
    /// A value out of range: `key = value: expected …`.
    #[error("{key} = {value}: expected {expected}")]
    Invalid {
        /// The key with its table, e.g. `engine.max_power_w`,
        /// `gear_ratios[2]` or `case "cold" t0_c`.
        key: String,
        /// The value as written (or a summary such as `3 breakpoints`).
        value: String,
        /// What was expected.
        expected: String,
    },
    /// Something else about one key or entry (a plant without a file, a file
    /// a key names that cannot be read, …).
    #[error("{key}: {message}")]
    Key {
        /// The key (or entry) concerned, e.g. `plant "mild"`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// What another loader (e.g. of FMU plant files) says, naming the key
    /// where known.
    #[error("{message}")]
    Other {
        /// What is wrong.
        message: String,
    },
}

impl PlantError {
    /// Shorthand for [`PlantError::InvalidInput`].
    pub fn invalid_input(name: &'static str, value: f64, expected: &str) -> Self {
        PlantError::InvalidInput {
            name,
            value,
            expected: expected.to_string(),
        }
    }
}

/// What is wrong with a TOML document (plant, FMU plant or study file), and
/// where: the one rendering every capsimo file uses, `line L, column C:
/// message`, so that messages name the place.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct TomlProblem {
    /// 1-based line of the offending span, if the parser gave one.
    pub line: Option<usize>,
    /// 1-based column (in bytes) of the span's start.
    pub column: Option<usize>,
    /// The table the span lies in, e.g. `criterion` or `case[1]` (the n-th
    /// `[[case]]`, 0-based), if any.
    pub table: Option<String>,
    /// The key on the offending line, if the span is a `key = value` line.
    pub key: Option<String>,
    /// The parser's message, e.g. ``unknown field `c9`, expected one of …``.
    pub message: String,
}

impl std::fmt::Display for TomlProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let (Some(line), Some(column)) = (self.line, self.column) {
            write!(f, "line {line}, column {column}: ")?;
        }
        // The key the parser's message is about, where the span names one.
        match (&self.table, &self.key) {
            (Some(table), Some(key)) => write!(f, "{table}.{key}: ")?,
            (None, Some(key)) => write!(f, "{key}: ")?,
            _ => {}
        }
        f.write_str(&self.message)
    }
}

impl TomlProblem {
    /// The problem of a deserialisation error of `text`.
    pub fn new(text: &str, error: &toml::de::Error) -> Self {
        let message = error.message().trim().to_string();
        let Some(span) = error.span() else {
            return TomlProblem {
                line: None,
                column: None,
                table: None,
                key: None,
                message,
            };
        };
        let before = &text[..span.start.min(text.len())];
        let line = before.matches('\n').count() + 1;
        let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
        let (table, key) = table_and_key_at(text, line);
        TomlProblem {
            line: Some(line),
            column: Some(column),
            table,
            key,
            message,
        }
    }

    /// The dotted path of the offending key (`table.key`, the table or the
    /// key alone), if known.
    pub fn key_path(&self) -> Option<String> {
        match (&self.table, &self.key) {
            (Some(t), Some(k)) => Some(format!("{t}.{k}")),
            (Some(t), None) => Some(t.clone()),
            (None, Some(k)) => Some(k.clone()),
            (None, None) => None,
        }
    }
}

/// The table (`name`, or `name[n]` for the n-th `[[name]]`) a 1-based `line`
/// of a TOML text lies in, and the key defined on that line.
fn table_and_key_at(text: &str, line: usize) -> (Option<String>, Option<String>) {
    let mut table = None;
    let mut key = None;
    let mut counts: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for (i, l) in text.lines().enumerate().take(line) {
        let l = l.trim();
        if let Some(name) = l.strip_prefix("[[").and_then(|s| s.strip_suffix("]]")) {
            let n = counts.entry(name.to_string()).or_insert(0);
            table = Some(format!("{name}[{n}]"));
            *n += 1;
            key = None;
        } else if let Some(name) = l.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
            table = Some(name.to_string());
            key = None;
        } else if i + 1 == line
            && let Some((k, _)) = l.split_once('=')
        {
            key = Some(k.trim().trim_matches('"').to_string());
        }
    }
    (table, key)
}

/// A TOML error as `line L, column C: message` (see [`TomlProblem`]).
pub fn toml_error_message(text: &str, error: &toml::de::Error) -> String {
    TomlProblem::new(text, error).to_string()
}
