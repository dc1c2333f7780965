//! Driving cycles: the reference `r(t) = [v_dem(t), slope(t)]` (paper eq. 1).
//!
//! The shipped cycles are compiled into the library (from the repository's
//! `cycles/` folder); user cycles are CSV files with columns time (s), speed
//! (m/s) and an optional grade (rise over run, 1). A header line and lines
//! starting with `#` are skipped.
//!
//! ```
//! use capsimo_plant::cycle::Cycle;
//! let nedc = Cycle::shipped("nedc").unwrap();
//! assert_eq!(nedc.duration_s(), 1180.0);
//! let at_half_second = nedc.resample(0.5).unwrap();
//! assert_eq!(at_half_second.len(), 2361);
//! ```

use std::path::{Path, PathBuf};

/// A driving-cycle error, naming the file (or cycle) and, where it applies, the line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CycleError {
    /// The file could not be read.
    #[error("{path}: cannot read cycle file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A line of the file is malformed or breaks a rule.
    #[error("{path}:{line}: {reason}")]
    Line {
        /// The file (or shipped cycle name).
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// The cycle as a whole is invalid.
    #[error("{path}: {reason}")]
    Invalid {
        /// The file (or shipped cycle name).
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Neither a shipped cycle name nor an existing file.
    #[error("unknown cycle `{name}`: not a shipped cycle ({known}) and no such file")]
    Unknown {
        /// What was asked for.
        name: String,
        /// The shipped names, comma-separated.
        known: String,
    },
    /// A resampling step that is not a positive finite number of seconds.
    #[error(
        "cycle resampling step h = {h_s} s: expected a finite step > 0 s, at most the cycle duration"
    )]
    BadStep {
        /// The step, s.
        h_s: f64,
    },
    /// The cycle is larger than capsimo reads ([`MAX_CYCLE_FILE_BYTES`],
    /// [`MAX_CYCLE_SAMPLES`]); refused before it is read in full.
    #[error("{path}: refused: {found}, over the limit of {limit} {unit} for a driving cycle")]
    TooLarge {
        /// The file (or shipped cycle name).
        path: PathBuf,
        /// What was found, e.g. `"1073741824 bytes"`.
        found: String,
        /// The limit, in `unit`.
        limit: u64,
        /// `"bytes"` (file size) or `"samples"` (data lines).
        unit: &'static str,
    },
}

/// Largest cycle file capsimo reads, bytes (64 MiB; a 1 Hz cycle of a
/// thousand hours is about 60 MB). Checked before the file is read.
pub const MAX_CYCLE_FILE_BYTES: u64 = 64 << 20;
/// Most samples (data lines) a cycle may have (one million: 278 h at 1 Hz).
pub const MAX_CYCLE_SAMPLES: usize = 1_000_000;

/// A driving cycle sampled at strictly increasing times.
#[derive(Clone, Debug, PartialEq)]
pub struct Cycle {
    name: String,
    t_s: Vec<f64>,
    v_mps: Vec<f64>,
    grade: Vec<f64>,
}

/// A shipped cycle: its name, a description and the CSV text.
struct ShippedCycle {
    name: &'static str,
    description: &'static str,
    csv: &'static str,
}

/// A [`ShippedCycle`] named `name` whose CSV is the repository's
/// `cycles/<name>.csv`.
macro_rules! shipped {
    ($name:literal, $description:literal) => {
        ShippedCycle {
            name: $name,
            description: $description,
            csv: include_str!(concat!("../../../cycles/", $name, ".csv")),
        }
    };
}

const SHIPPED: &[ShippedCycle] = &[
    shipped!(
        "nedc",
        "New European Driving Cycle (4 x ECE-15 + EUDC), UN ECE R83/R101"
    ),
    shipped!("wltc_3b", "WLTC class 3b (low, medium, high, extra high)"),
    shipped!("udds", "EPA Urban Dynamometer Driving Schedule (FTP-72)"),
    shipped!(
        "ftp75",
        "EPA FTP-75: UDDS followed by the hot 505 s repeat (the 10 min soak is not driven)"
    ),
    shipped!("hwfet", "EPA Highway Fuel Economy Test"),
    shipped!("us06", "EPA US06 supplemental FTP (aggressive)"),
    shipped!("jp_10_15", "Japanese 10-15 mode"),
];

/// Normalises a cycle name for lookup: lower case, no `-`, `_` or spaces.
fn normalise(name: &str) -> String {
    name.chars()
        .filter(|c| !matches!(c, '-' | '_' | ' '))
        .flat_map(char::to_lowercase)
        .collect()
}

/// The shipped cycle of that name (normalised), if any.
fn find_shipped(name: &str) -> Option<&'static ShippedCycle> {
    let key = normalise(name);
    SHIPPED.iter().find(|c| normalise(c.name) == key)
}

/// The error for a name that is no shipped cycle (nor a file).
fn unknown(name: &str) -> CycleError {
    CycleError::Unknown {
        name: name.to_string(),
        known: Cycle::shipped_names().collect::<Vec<_>>().join(", "),
    }
}

impl Cycle {
    /// Builds a cycle from samples, validating them (see [`Cycle::from_csv_str`]
    /// for the rules). `grade` may be empty (flat road).
    pub fn new(
        name: &str,
        t_s: Vec<f64>,
        v_mps: Vec<f64>,
        grade: Vec<f64>,
    ) -> Result<Cycle, CycleError> {
        let path = PathBuf::from(name);
        let grade = if grade.is_empty() {
            vec![0.0; t_s.len()]
        } else {
            grade
        };
        if t_s.len() != v_mps.len() || t_s.len() != grade.len() {
            return Err(CycleError::Invalid {
                path,
                reason: format!(
                    "time, speed and grade have different lengths ({}, {}, {})",
                    t_s.len(),
                    v_mps.len(),
                    grade.len()
                ),
            });
        }
        for i in 0..t_s.len() {
            // Sample i stands for data line i+1 when there is no header.
            check_sample(
                &path,
                i + 1,
                t_s[i],
                v_mps[i],
                grade[i],
                (i > 0).then(|| t_s[i - 1]),
            )?;
        }
        Cycle::from_checked_samples(&path, name.to_string(), t_s, v_mps, grade)
    }

    /// The names of the shipped cycles.
    pub fn shipped_names() -> impl Iterator<Item = &'static str> {
        SHIPPED.iter().map(|c| c.name)
    }

    /// A one-line description of a shipped cycle.
    pub fn shipped_description(name: &str) -> Option<&'static str> {
        find_shipped(name).map(|c| c.description)
    }

    /// A shipped cycle by name (case, `-` and `_` do not matter: `WLTC-3b`,
    /// `wltc3b` and `wltc_3b` are the same).
    pub fn shipped(name: &str) -> Result<Cycle, CycleError> {
        let shipped = find_shipped(name).ok_or_else(|| unknown(name))?;
        let mut cycle = Cycle::from_csv_str(shipped.csv, Path::new(shipped.name))?;
        cycle.name = shipped.name.to_string();
        Ok(cycle)
    }

    /// A shipped cycle name, or else a CSV file path.
    pub fn load(name_or_path: &str) -> Result<Cycle, CycleError> {
        if Self::shipped_description(name_or_path).is_some() {
            return Self::shipped(name_or_path);
        }
        let path = Path::new(name_or_path);
        if path.exists() {
            return Self::from_csv_file(path);
        }
        Err(unknown(name_or_path))
    }

    /// Reads a CSV cycle file (see [`Cycle::from_csv_str`]).
    /// Files over [`MAX_CYCLE_FILE_BYTES`] are refused before they are read.
    pub fn from_csv_file(path: &Path) -> Result<Cycle, CycleError> {
        let io = |source| CycleError::Io {
            path: path.to_path_buf(),
            source,
        };
        let too_large = |found: String| CycleError::TooLarge {
            path: path.to_path_buf(),
            found,
            limit: MAX_CYCLE_FILE_BYTES,
            unit: "bytes",
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let size = file.metadata().map_err(io)?.len();
        if size > MAX_CYCLE_FILE_BYTES {
            return Err(too_large(format!("{size} bytes")));
        }
        // The size can change after the check (or be unknown, for a pipe): read at most one byte more.
        let mut text = String::new();
        std::io::Read::read_to_string(
            &mut std::io::Read::take(file, MAX_CYCLE_FILE_BYTES + 1),
            &mut text,
        )
        .map_err(io)?;
        if text.len() as u64 > MAX_CYCLE_FILE_BYTES {
            return Err(too_large(format!("more than {MAX_CYCLE_FILE_BYTES} bytes")));
        }
        let mut cycle = Self::from_csv_str(&text, path)?;
        cycle.name = path.file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into(),
        );
        Ok(cycle)
    }

    /// Parses CSV text: columns time (s), speed (m/s) and optionally grade
    /// (rise/run). The first line may be a header; empty lines and lines
    /// starting with `#` are skipped. Rules: finite numbers, strictly
    /// increasing time, speed ≥ 0, |grade| < 1, at least two samples, at most
    /// [`MAX_CYCLE_SAMPLES`]. `path` names the source in errors.
    pub fn from_csv_str(text: &str, path: &Path) -> Result<Cycle, CycleError> {
        let (mut t_s, mut v_mps, mut grade) = (Vec::new(), Vec::new(), Vec::new());
        let mut seen_data = false;
        for (index, raw) in text.lines().enumerate() {
            let line = index + 1;
            let trimmed = raw.trim();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
            let first_is_number = fields[0].parse::<f64>().is_ok();
            if !seen_data && !first_is_number {
                // A header line (only before the first data line).
                seen_data = true;
                continue;
            }
            seen_data = true;
            if t_s.len() == MAX_CYCLE_SAMPLES {
                return Err(CycleError::TooLarge {
                    path: path.to_path_buf(),
                    found: format!("more than {MAX_CYCLE_SAMPLES} samples (line {line})"),
                    limit: MAX_CYCLE_SAMPLES as u64,
                    unit: "samples",
                });
            }
            let bad = |reason: String| CycleError::Line {
                path: path.to_path_buf(),
                line,
                reason,
            };
            if !(2..=3).contains(&fields.len()) {
                return Err(bad(format!(
                    "{} columns: expected 2 or 3 (time s, speed m/s, optional grade)",
                    fields.len()
                )));
            }
            let mut numbers = [0.0_f64; 3];
            for (k, field) in fields.iter().enumerate() {
                numbers[k] = field.parse::<f64>().map_err(|_| {
                    let column = ["time", "speed", "grade"][k];
                    bad(format!("{column} `{field}` is not a number"))
                })?;
            }
            check_sample(
                path,
                line,
                numbers[0],
                numbers[1],
                numbers[2],
                t_s.last().copied(),
            )?;
            t_s.push(numbers[0]);
            v_mps.push(numbers[1]);
            grade.push(numbers[2]);
        }
        Cycle::from_checked_samples(path, path.display().to_string(), t_s, v_mps, grade)
    }

    /// A cycle from samples that passed [`check_sample`] one by one, if there
    /// are at least two of them; `path` names the source in the error.
    fn from_checked_samples(
        path: &Path,
        name: String,
        t_s: Vec<f64>,
        v_mps: Vec<f64>,
        grade: Vec<f64>,
    ) -> Result<Cycle, CycleError> {
        if t_s.len() < 2 {
            return Err(CycleError::Invalid {
                path: path.to_path_buf(),
                reason: format!("{} sample(s): expected at least two", t_s.len()),
            });
        }
        Ok(Cycle {
            name,
            t_s,
            v_mps,
            grade,
        })
    }

    /// The cycle's name (shipped name, or the file stem).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Sample times, s.
    pub fn time_s(&self) -> &[f64] {
        &self.t_s
    }

    /// Demanded speeds at the sample times, m/s.
    pub fn speed_mps(&self) -> &[f64] {
        &self.v_mps
    }

    /// Road grade (rise over run) at the sample times, 1.
    pub fn grade(&self) -> &[f64] {
        &self.grade
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Always false: a valid cycle has at least two samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Duration from the first to the last sample, s.
    pub fn duration_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1] - self.t_s[0]
    }

    /// Distance driven, m (trapezoidal integral of the speed).
    pub fn distance_m(&self) -> f64 {
        self.t_s
            .windows(2)
            .zip(self.v_mps.windows(2))
            .map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0]))
            .sum()
    }

    /// Highest demanded speed, m/s.
    pub fn max_speed_mps(&self) -> f64 {
        self.v_mps.iter().copied().fold(0.0, f64::max)
    }

    /// Mean speed over the duration, m/s.
    pub fn mean_speed_mps(&self) -> f64 {
        self.distance_m() / self.duration_s()
    }

    /// Linear interpolation of (speed m/s, grade 1) at time `t` s, clamped to
    /// the first/last sample outside the cycle.
    pub fn at(&self, t_s: f64) -> (f64, f64) {
        let n = self.t_s.len();
        if t_s <= self.t_s[0] {
            return (self.v_mps[0], self.grade[0]);
        }
        if t_s >= self.t_s[n - 1] {
            return (self.v_mps[n - 1], self.grade[n - 1]);
        }
        // First index with time > t; the interval is [i-1, i].
        let i = self.t_s.partition_point(|&x| x <= t_s);
        let w = (t_s - self.t_s[i - 1]) / (self.t_s[i] - self.t_s[i - 1]);
        let lerp = |a: f64, b: f64| a + w * (b - a);
        (
            lerp(self.v_mps[i - 1], self.v_mps[i]),
            lerp(self.grade[i - 1], self.grade[i]),
        )
    }

    /// The cycle resampled at constant step `h_s` s from its first time, by
    /// linear interpolation: samples at `t0 + k·h` for every such time not after
    /// the last sample (within 1e-9 s). At most [`MAX_CYCLE_SAMPLES`] samples
    /// (more is [`CycleError::TooLarge`]).
    pub fn resample(&self, h_s: f64) -> Result<Cycle, CycleError> {
        if !(h_s.is_finite() && h_s > 0.0 && h_s <= self.duration_s()) {
            return Err(CycleError::BadStep { h_s });
        }
        let t0 = self.t_s[0];
        let steps = ((self.duration_s() + 1e-9) / h_s).floor();
        // A short file can span an absurd time (`0,0` then `1e12,0`): bound the
        // resampled length before allocating it.
        if steps >= MAX_CYCLE_SAMPLES as f64 {
            return Err(CycleError::TooLarge {
                path: PathBuf::from(&self.name),
                found: format!(
                    "{} s resampled at h = {h_s} s would be {steps:.0} samples",
                    self.duration_s()
                ),
                limit: MAX_CYCLE_SAMPLES as u64,
                unit: "samples",
            });
        }
        let steps = steps as usize;
        let mut out = Cycle {
            name: self.name.clone(),
            t_s: Vec::with_capacity(steps + 1),
            v_mps: Vec::with_capacity(steps + 1),
            grade: Vec::with_capacity(steps + 1),
        };
        for k in 0..=steps {
            let t = t0 + k as f64 * h_s;
            let (v, g) = self.at(t);
            out.t_s.push(t);
            out.v_mps.push(v);
            out.grade.push(g);
        }
        Ok(out)
    }
}

/// Checks one sample; `previous_t` is the time of the sample before, if any.
fn check_sample(
    path: &Path,
    line: usize,
    t: f64,
    v: f64,
    grade: f64,
    previous_t: Option<f64>,
) -> Result<(), CycleError> {
    let bad = |reason: String| CycleError::Line {
        path: path.to_path_buf(),
        line,
        reason,
    };
    for (column, value) in [("time", t), ("speed", v), ("grade", grade)] {
        if !value.is_finite() {
            return Err(bad(format!(
                "{column} {value} is not finite: expected a finite number"
            )));
        }
    }
    if let Some(previous) = previous_t
        && t <= previous
    {
        return Err(bad(format!(
            "time {t} s is not after the previous sample's {previous} s: expected strictly increasing time"
        )));
    }
    if v < 0.0 {
        return Err(bad(format!(
            "speed {v} m/s is negative: expected a speed >= 0 m/s"
        )));
    }
    if grade.abs() >= 1.0 {
        return Err(bad(format!(
            "grade {grade} is out of range: expected rise/run with |grade| < 1"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Cycle, CycleError> {
        Cycle::from_csv_str(text, Path::new("user.csv"))
    }

    fn line_error(text: &str) -> (usize, String) {
        match parse(text) {
            Err(CycleError::Line { line, reason, path }) => {
                assert_eq!(path, Path::new("user.csv"));
                (line, reason)
            }
            other => panic!("expected a line error, got {other:?}"),
        }
    }

    #[test]
    fn header_comments_and_optional_grade() {
        let c = parse("# my cycle\ntime,speed\n0,0\n\n1,2.5\n2,5\n").unwrap();
        assert_eq!(c.time_s(), &[0.0, 1.0, 2.0]);
        assert_eq!(c.speed_mps(), &[0.0, 2.5, 5.0]);
        assert_eq!(c.grade(), &[0.0, 0.0, 0.0]);
        assert!((c.distance_m() - 5.0).abs() < 1e-12); // trapezoids 1.25 + 3.75 m
    }

    #[test]
    fn every_loader_error_names_the_line_and_reason() {
        for (text, line, fragment) in [
            ("t,v\n0,0\n1,1\n1,2\n", 4, "strictly increasing"),
            ("0,0\n2,1\n1,2\n", 3, "strictly increasing"),
            ("0,0\n1,NaN\n", 2, "not finite"),
            ("0,0\n1,inf\n", 2, "not finite"),
            ("0,0\n1,-0.5\n", 2, "negative"),
            ("0,0\n1,abc\n", 2, "speed `abc` is not a number"),
            ("0,0\n1,1,0,7\n", 2, "4 columns"),
            ("0,0,0\n1,1,1.5\n", 2, "grade"),
        ] {
            let (at, reason) = line_error(text);
            assert_eq!(at, line, "{text:?}");
            assert!(reason.contains(fragment), "{reason}");
        }
        // A non-numeric line after data is not a header.
        let (line, _) = line_error("0,0\nfoo,bar\n");
        assert_eq!(line, 2);
    }

    #[test]
    fn too_few_samples() {
        for text in ["", "time,speed\n", "0,0\n"] {
            match parse(text) {
                Err(CycleError::Invalid { reason, .. }) => {
                    assert!(reason.contains("at least two"), "{reason}")
                }
                other => panic!("expected Invalid, got {other:?}"),
            }
        }
    }

    #[test]
    fn missing_file_and_unknown_name() {
        let err = Cycle::load("/nonexistent/cycle.csv").unwrap_err();
        assert!(matches!(err, CycleError::Unknown { .. }));
        assert!(err.to_string().contains("nedc"), "{err}");
        let err = Cycle::from_csv_file(Path::new("/nonexistent/cycle.csv")).unwrap_err();
        assert!(matches!(err, CycleError::Io { .. }));
        assert!(err.to_string().contains("/nonexistent/cycle.csv"));
    }

    #[test]
    fn new_validates_like_the_parser() {
        assert!(Cycle::new("x", vec![0.0, 1.0], vec![0.0, 1.0], vec![]).is_ok());
        assert!(Cycle::new("x", vec![0.0, 1.0], vec![0.0], vec![]).is_err());
        assert!(Cycle::new("x", vec![0.0, 0.0], vec![0.0, 1.0], vec![]).is_err());
        assert!(Cycle::new("x", vec![0.0], vec![0.0], vec![]).is_err());
    }

    #[test]
    fn resampling_interpolates_and_keeps_the_end() {
        let c = parse("0,0\n1,2\n3,2\n").unwrap();
        let r = c.resample(0.5).unwrap();
        assert_eq!(r.time_s(), &[0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]);
        assert_eq!(r.speed_mps(), &[0.0, 1.0, 2.0, 2.0, 2.0, 2.0, 2.0]);
        // A step that does not divide the duration stops before the end.
        let r = c.resample(2.0).unwrap();
        assert_eq!(r.time_s(), &[0.0, 2.0]);
        for bad in [0.0, -1.0, f64::NAN, 10.0] {
            assert!(matches!(c.resample(bad), Err(CycleError::BadStep { .. })));
        }
        // Resampling at the native step is the identity.
        let nedc = Cycle::shipped("nedc").unwrap();
        assert_eq!(nedc.resample(1.0).unwrap(), nedc);
    }

    #[test]
    fn resampling_preserves_distance_of_piecewise_linear_speed() {
        let nedc = Cycle::shipped("nedc").unwrap();
        let fine = nedc.resample(0.25).unwrap();
        assert!((fine.distance_m() - nedc.distance_m()).abs() < 1e-6);
    }

    #[test]
    fn names_are_forgiving() {
        assert_eq!(Cycle::shipped("WLTC-3b").unwrap().name(), "wltc_3b");
        assert_eq!(Cycle::load("FTP75").unwrap().name(), "ftp75");
    }
}
