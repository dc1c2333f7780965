//! Writing a figure: one drawing routine, two backends (`{stem}.png`,
//! `{stem}.svg`), each file written atomically by
//! [`capsimo_files::write_atomically`] and each drawing guarded against
//! backend panics.

use std::fs;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use capsimo_files::{WriteError, panic_message, write_atomically};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::axes::DrawResult;
use crate::error::{PlotError, bad};
use crate::style::register_fonts;

/// A validated figure that can draw itself on any backend.
pub(crate) trait Figure {
    /// Canvas size \[px\].
    fn size(&self) -> (u32, u32);
    /// Draws the whole figure on `root` (of [`Figure::size`]).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Writes `fig` as `{stem}.png` and `{stem}.svg` into `dir` (created if
/// missing) and returns both paths.
pub(crate) fn write_figure<F: Figure>(
    dir: &Path,
    stem: &str,
    fig: &F,
) -> Result<Vec<PathBuf>, PlotError> {
    if stem.is_empty() || stem.contains(['/', '\\']) || stem == "." || stem == ".." {
        return Err(bad(format!(
            "file stem {stem:?} must be a plain, non-empty file name"
        )));
    }
    register_fonts();
    fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let png = dir.join(format!("{stem}.png"));
    write_png(&png, fig)?;
    let svg = dir.join(format!("{stem}.svg"));
    write_svg(&svg, fig)?;
    Ok(vec![png, svg])
}

/// Draws `fig` straight into a temporary PNG beside `png` (its name keeps
/// the ".png" the bitmap encoder picks the format by), then moves it over `png`.
fn write_png<F: Figure>(png: &Path, fig: &F) -> Result<(), PlotError> {
    write_atomically(png, |tmp| {
        draw_guarded(png, || {
            let root = BitMapBackend::new(tmp, fig.size()).into_drawing_area();
            fig.draw(&root)
                .and_then(|()| root.present())
                .map_err(|e| e.to_string())
        })
    })
    .map_err(|e| plot_error(png, e))
}

/// Draws `fig` into a string first, then writes it atomically to `svg`.
fn write_svg<F: Figure>(svg: &Path, fig: &F) -> Result<(), PlotError> {
    let mut text = String::new();
    draw_guarded(svg, || {
        let root = SVGBackend::with_string(&mut text, fig.size()).into_drawing_area();
        fig.draw(&root)
            .and_then(|()| root.present())
            .map_err(|e| e.to_string())
    })?;
    write_atomically(svg, |tmp| fs::write(tmp, &text))
        .map_err(|e| {
            e.map(|source| PlotError::Io {
                path: svg.to_path_buf(),
                source,
            })
        })
        .map_err(|e| plot_error(svg, e))
}

/// The [`PlotError`] of a failed atomic write of `path`: the writer's own
/// error as it is, a failed move into place as [`PlotError::Io`], anything
/// else (a panic outside the guarded drawing) as [`PlotError::Draw`]; each
/// naming the target file.
fn plot_error(path: &Path, e: WriteError<PlotError>) -> PlotError {
    match e {
        WriteError::Write(e) => e,
        WriteError::Persist { path, source } => PlotError::Io { path, source },
        other => PlotError::Draw {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    }
}

/// Runs a drawing closure, turning a backend error — or a panic deep inside
/// plotters, which the validation should already rule out — into [`PlotError::Draw`].
fn draw_guarded(path: &Path, f: impl FnOnce() -> Result<(), String>) -> Result<(), PlotError> {
    let message = match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => return Ok(()),
        Ok(Err(message)) => message,
        Err(panic) => format!(
            "plotting backend panicked: {}",
            panic_message(panic.as_ref())
        ),
    };
    Err(PlotError::Draw {
        path: path.to_path_buf(),
        message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot_heatmaps;
    use crate::testdata::{entries, heatmap};

    /// A figure whose drawing fails half-way: with a backend error, or a panic.
    struct Failing {
        panic: bool,
    }

    impl Figure for Failing {
        fn size(&self) -> (u32, u32) {
            (64, 48)
        }

        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
            root.fill(&WHITE)?;
            if self.panic {
                panic!("boom");
            }
            Err(DrawingAreaErrorKind::LayoutError)
        }
    }

    #[test]
    fn existing_files_are_replaced_and_unwritable_dir_is_an_io_error() {
        let dir = tempfile::tempdir().unwrap();
        let maps = [heatmap("m", 4, 4)];
        fs::write(dir.path().join("m.png"), b"old").unwrap();
        let files = plot_heatmaps(dir.path(), "m", &maps).unwrap();
        assert!(fs::metadata(&files[0]).unwrap().len() > 100);
        // A file where the directory should be.
        let blocker = dir.path().join("blocker");
        fs::write(&blocker, b"").unwrap();
        match plot_heatmaps(&blocker.join("sub"), "m", &maps) {
            Err(PlotError::Io { path, .. }) => assert_eq!(path, blocker.join("sub")),
            other => panic!("expected Io, got {other:?}"),
        }
        assert_eq!(entries(dir.path()), ["blocker", "m.png", "m.svg"]);
    }

    #[test]
    fn a_failed_move_into_place_leaves_no_temporary_file() {
        let maps = [heatmap("m", 4, 4)];
        for (blocked, written) in [("m.png", vec!["m.png"]), ("m.svg", vec!["m.png", "m.svg"])] {
            let dir = tempfile::tempdir().unwrap();
            // A non-empty folder where the figure should go: the rename fails.
            let target = dir.path().join(blocked);
            fs::create_dir(&target).unwrap();
            fs::write(target.join("keep"), b"").unwrap();
            match plot_heatmaps(dir.path(), "m", &maps) {
                Err(PlotError::Io { path, .. }) => assert_eq!(path, target),
                other => panic!("expected Io naming {blocked}, got {other:?}"),
            }
            assert_eq!(entries(dir.path()), written, "blocked {blocked}");
            assert_eq!(entries(&target), ["keep"]);
        }
    }

    #[test]
    fn a_failing_or_panicking_drawing_is_a_draw_error_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        for (panic, needle) in [(false, "layout"), (true, "plotting backend panicked: boom")] {
            match write_figure(dir.path(), "f", &Failing { panic }) {
                Err(PlotError::Draw { path, message }) => {
                    assert_eq!(path, dir.path().join("f.png"));
                    assert!(message.to_lowercase().contains(needle), "{message:?}");
                }
                other => panic!("expected Draw, got {other:?}"),
            }
        }
        assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));
    }

    #[test]
    fn write_errors_name_the_target_file() {
        let target = Path::new("out/fig.png");
        let persist = WriteError::Persist {
            path: target.to_path_buf(),
            source: std::io::Error::other("busy"),
        };
        assert!(
            matches!(plot_error(target, persist), PlotError::Io { path, .. } if path == target)
        );
        let panicked = WriteError::Panicked {
            message: "boom".into(),
        };
        match plot_error(target, panicked) {
            PlotError::Draw { path, message } => {
                assert_eq!(path, target);
                assert!(message.contains("boom"), "{message:?}");
            }
            other => panic!("expected Draw, got {other:?}"),
        }
    }
}
