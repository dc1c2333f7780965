//! [`PlotError`] and the checks that turn bad input into
//! [`PlotError::BadData`] before anything is drawn.

use std::path::PathBuf;

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// Creating the directory or writing/renaming a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// The plotting backend failed while drawing or encoding.
    #[error("{}: drawing failed: {message}", path.display())]
    Draw {
        /// The figure being written.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// The input data cannot be plotted (the message names the field and index).
    #[error("cannot plot: {what}")]
    BadData {
        /// What is wrong, e.g. `"cases[1] (mild — hot): soc has 10 samples, t_s has 12"`.
        what: String,
    },
}

/// A [`PlotError::BadData`] saying `what`.
pub(crate) fn bad(what: impl Into<String>) -> PlotError {
    PlotError::BadData { what: what.into() }
}

/// Checks that a grid is non-empty, finite and strictly increasing.
pub(crate) fn check_grid(name: &str, nodes: &[f64]) -> Result<(), PlotError> {
    if nodes.is_empty() {
        return Err(bad(format!("{name} is empty")));
    }
    check_finite(name, nodes)?;
    if let Some(i) = nodes.windows(2).position(|w| w[1] <= w[0]) {
        return Err(bad(format!(
            "{name} must be strictly increasing, but {name}[{}] = {} follows {}",
            i + 1,
            nodes[i + 1],
            nodes[i]
        )));
    }
    Ok(())
}

/// Checks that every value is finite.
pub(crate) fn check_finite(name: &str, values: &[f64]) -> Result<(), PlotError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(bad(format!("{name}[{i}] = {} is not finite", values[i]))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn what(r: Result<(), PlotError>) -> String {
        match r {
            Err(PlotError::BadData { what }) => what,
            other => panic!("expected BadData, got {other:?}"),
        }
    }

    #[test]
    fn checks_name_the_field_and_index() {
        assert_eq!(what(check_grid("x", &[])), "x is empty");
        assert_eq!(
            what(check_grid("x", &[0.0, f64::NAN])),
            "x[1] = NaN is not finite"
        );
        assert_eq!(
            what(check_grid("x", &[0.0, 2.0, 2.0])),
            "x must be strictly increasing, but x[2] = 2 follows 2"
        );
        check_grid("x", &[-1.0, 0.0, 3.0]).unwrap();
        assert_eq!(
            what(check_finite("v", &[1.0, f64::INFINITY])),
            "v[1] = inf is not finite"
        );
        check_finite("v", &[]).unwrap();
    }
}
