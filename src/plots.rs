//! Report figures: optimal trajectories, ICE operating points and map slices.
//!
//! Data in, files out: each function takes plain slices (SI units unless a
//! field says otherwise), validates them, and writes one figure twice into a
//! directory — `{stem}.png` (bitmap, 1400 px wide) and `{stem}.svg` — returning
//! both paths. Nothing here knows the rest of the pipeline.
//!
//! - [`plot_trajectories`] — like Fig. 3 of the paper: one column per plant,
//!   one row per case, each cell five strips over time (speed, soc, coolant
//!   temperature, gear, engine on).
//! - [`plot_ice_operating_points`] — like Fig. 4: the ICE efficiency field
//!   with its full-load curve and the operating points of one or more runs,
//!   and below it the occurrence (2-D histogram) of each run's points.
//! - [`plot_heatmaps`] — a grid of generic 2-D map slices with colour bars,
//!   infeasible (NaN) cells in grey.
//!
//! Files are written atomically: the figure is drawn into a hidden temporary
//! file in the same directory and renamed over the target, so a reader never
//! sees half a picture. Text uses the DejaVu Sans font compiled into the
//! binary, so no system fonts are needed.
//!
//! ```no_run
//! use capsimo::plots::{plot_heatmaps, Heatmap};
//! let map = Heatmap {
//!     title: "Fuel power".into(),
//!     x_label: "ω [rad/s]".into(),
//!     y_label: "τ [N·m]".into(),
//!     value_label: "P_f [kW]".into(),
//!     x: vec![100.0, 200.0, 300.0],
//!     y: vec![0.0, 50.0],
//!     values: vec![2.0, 9.0, 4.0, 20.0, f64::NAN, 31.0],
//! };
//! let files = plot_heatmaps("out".as_ref(), "fuel_power", &[map])?;
//! assert_eq!(files.len(), 2); // out/fuel_power.png, out/fuel_power.svg
//! # Ok::<(), capsimo::plots::PlotError>(())
//! ```

use std::fs;
use std::ops::Range;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, Pos, VPos};

// ---------------------------------------------------------------------------
// Public data types
// ---------------------------------------------------------------------------

/// One optimal trajectory of a (plant, case): equally long per-sample series.
#[derive(Debug, Clone, Copy)]
pub struct CaseTrajectory<'a> {
    /// Plant name (one figure column per distinct name, in order of first appearance).
    pub plant: &'a str,
    /// Case name (one figure row per distinct name, in order of first appearance).
    pub case: &'a str,
    /// Sample times \[s\], finite and non-decreasing.
    pub t_s: &'a [f64],
    /// Vehicle speed \[m/s\] (plotted in km/h).
    pub v_mps: &'a [f64],
    /// Battery state of charge \[-\] (0..1).
    pub soc: &'a [f64],
    /// Engine coolant temperature \[°C\].
    pub coolant_c: &'a [f64],
    /// Engaged gear \[-\] (0 = neutral).
    pub gear: &'a [u8],
    /// Whether the ICE runs.
    pub engine_on: &'a [bool],
}

/// The ICE efficiency field for the operating-point figure (Fig. 4).
#[derive(Debug, Clone, PartialEq)]
pub struct IceEfficiency {
    /// Engine speed grid \[rad/s\], finite and strictly increasing.
    pub omega_rad_s: Vec<f64>,
    /// Engine torque grid \[N·m\], finite and strictly increasing.
    pub torque_nm: Vec<f64>,
    /// Efficiency \[-\] (fraction 0..1, not percent), row-major
    /// `[i_omega * n_torque + j_torque]`; NaN where infeasible.
    pub efficiency: Vec<f64>,
    /// Full-load curve as (ω \[rad/s\], τ \[N·m\]) pairs; may be empty.
    pub full_load: Vec<(f64, f64)>,
    /// Coolant temperature the field was computed at \[°C\] (shown in the title).
    pub coolant_c: f64,
}

/// ICE operating points of one (plant, case), one per sample where the engine runs.
#[derive(Debug, Clone, Copy)]
pub struct OperatingPoints<'a> {
    /// Legend label, e.g. `"combined — cold, no penalty"`.
    pub label: &'a str,
    /// Engine speed \[rad/s\] per point, finite.
    pub omega_rad_s: &'a [f64],
    /// Engine torque \[N·m\] per point, finite; as long as `omega_rad_s`.
    pub torque_nm: &'a [f64],
}

/// A generic 2-D map slice: values on the grid x × y, NaN = infeasible.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// Panel title.
    pub title: String,
    /// x-axis label with unit, e.g. `"ω [rad/s]"`.
    pub x_label: String,
    /// y-axis label with unit, e.g. `"τ [N·m]"`.
    pub y_label: String,
    /// Colour-bar label with unit, e.g. `"P_f [kW]"`.
    pub value_label: String,
    /// x grid (in the unit of `x_label`), finite and strictly increasing.
    pub x: Vec<f64>,
    /// y grid (in the unit of `y_label`), finite and strictly increasing.
    pub y: Vec<f64>,
    /// Values (in the unit of `value_label`), row-major `[ix * ny + iy]`;
    /// NaN marks an infeasible cell, ±∞ is rejected.
    pub values: Vec<f64>,
}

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

fn bad(what: impl Into<String>) -> PlotError {
    PlotError::BadData { what: what.into() }
}

// ---------------------------------------------------------------------------
// Style
// ---------------------------------------------------------------------------

/// Font family every text element uses (registered from the `dejavu` crate).
const FONT: &str = "sans-serif";
/// Width of every figure \[px\].
const WIDTH: u32 = 1400;
const TITLE_PX: u32 = 26;
const PANEL_TITLE_PX: u32 = 21;
const DESC_PX: u32 = 17;
const LABEL_PX: u32 = 15;
/// The soc window of the paper's study, drawn dashed in the soc strip \[-\].
const SOC_WINDOW: (f64, f64) = (0.4, 0.6);
/// Grey for infeasible (NaN) cells.
const INFEASIBLE: RGBColor = RGBColor(205, 205, 205);
/// Marker colours for operating-point sets (distinct on the viridis field).
const SET_COLORS: [RGBColor; 6] = [
    RGBColor(230, 25, 45),
    RGBColor(255, 255, 255),
    RGBColor(255, 140, 0),
    RGBColor(240, 50, 230),
    RGBColor(0, 200, 255),
    RGBColor(0, 0, 0),
];
/// Colour ramp for occurrence counts (light yellow → dark red).
const COUNT_RAMP: [RGBColor; 4] = [
    RGBColor(255, 237, 160),
    RGBColor(254, 178, 76),
    RGBColor(240, 59, 32),
    RGBColor(128, 0, 38),
];

fn register_fonts() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // A bundled, valid TTF: registration cannot fail in practice, and if it
        // did the text would only fall back to plotters' error at draw time.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

fn title_font() -> TextStyle<'static> {
    (FONT, TITLE_PX, FontStyle::Bold).into_text_style(&(WIDTH, 1))
}
fn panel_font() -> TextStyle<'static> {
    (FONT, PANEL_TITLE_PX).into_text_style(&(WIDTH, 1))
}

// ---------------------------------------------------------------------------
// Public functions
// ---------------------------------------------------------------------------

/// Plots optimal state trajectories like Fig. 3 of the paper.
///
/// One column per plant and one row per case (both in order of first
/// appearance in `cases`); each cell, titled "plant — case", stacks five strips
/// over the shared time axis `t [s]`: speed `v [km/h]`, `soc [-]` (with the
/// 0.4/0.6 window dashed), coolant `T [°C]`, `gear [-]` and `on [-]` (steps;
/// engine-on intervals shaded). The value axes are shared across all cells so
/// cells compare at a glance. A (plant, case) pair missing from `cases` leaves
/// its cell marked "no data".
///
/// Writes `{stem}.png` and `{stem}.svg` into `dir` (created if missing) and
/// returns their paths.
///
/// # Errors
/// [`PlotError::BadData`] if `cases` is empty, a series is empty, the series
/// of one case differ in length, a value is not finite, time decreases, or a
/// (plant, case) pair appears twice; [`PlotError::Io`] / [`PlotError::Draw`]
/// if writing fails.
pub fn plot_trajectories(
    dir: &Path,
    stem: &str,
    cases: &[CaseTrajectory<'_>],
) -> Result<Vec<PathBuf>, PlotError> {
    let fig = TrajectoryFigure::new(cases)?;
    write_figure(dir, stem, &fig)
}

/// Plots ICE operating points on the efficiency field, like Fig. 4 of the paper.
///
/// Top: the efficiency `η [%]` as a heat map with iso-efficiency contours and a
/// colour bar over `ω [rad/s]` × `τ [N·m]`, titled "ICE efficiency at T =
/// {coolant_c} °C", the full-load curve as a black line, and each
/// [`OperatingPoints`] set as markers of its own colour and shape (legend).
/// Below: for each set, side by side (up to three per row), the number of
/// occurrences of its operating points as a 2-D histogram on the same axes.
/// `points` may be empty (then only the field is drawn), and so may a set.
///
/// Writes `{stem}.png` and `{stem}.svg` into `dir` (created if missing).
///
/// # Errors
/// [`PlotError::BadData`] if a grid is empty, not finite or not strictly
/// increasing, `efficiency` has the wrong length or a value outside 0..1
/// (other than NaN), the full-load curve or a point is not finite, or a set's
/// slices differ in length; [`PlotError::Io`] / [`PlotError::Draw`] if writing
/// fails.
pub fn plot_ice_operating_points(
    dir: &Path,
    stem: &str,
    map: &IceEfficiency,
    points: &[OperatingPoints<'_>],
) -> Result<Vec<PathBuf>, PlotError> {
    let fig = IceFigure::new(map, points)?;
    write_figure(dir, stem, &fig)
}

/// Plots a grid of heat maps (1, 2 or 3 columns depending on the count).
///
/// Each panel shows its title, axis labels and a colour bar labelled
/// `value_label`; each grid node is a cell reaching half-way to its
/// neighbours, NaN cells are grey (infeasible, marked "n/a" under the colour
/// bar). Constant or single-node maps still plot.
///
/// Writes `{stem}.png` and `{stem}.svg` into `dir` (created if missing).
///
/// # Errors
/// [`PlotError::BadData`] if `maps` is empty, a grid is empty, not finite or
/// not strictly increasing, `values` has the wrong length or holds ±∞;
/// [`PlotError::Io`] / [`PlotError::Draw`] if writing fails.
pub fn plot_heatmaps(dir: &Path, stem: &str, maps: &[Heatmap]) -> Result<Vec<PathBuf>, PlotError> {
    let fig = HeatmapFigure::new(maps)?;
    write_figure(dir, stem, &fig)
}

// ---------------------------------------------------------------------------
// Writing: one drawing routine, two backends, atomic rename
// ---------------------------------------------------------------------------

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A validated figure that can draw itself on any backend.
trait Figure {
    /// Canvas size \[px\].
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

fn write_figure<F: Figure>(dir: &Path, stem: &str, fig: &F) -> Result<Vec<PathBuf>, PlotError> {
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
    // The bitmap encoder picks the format from the extension: keep ".png" last.
    let png_tmp = dir.join(format!(".{stem}.tmp.png"));
    with_cleanup(&png_tmp, || {
        draw_guarded(&png, || {
            let root = BitMapBackend::new(&png_tmp, fig.size()).into_drawing_area();
            fig.draw(&root)
                .and_then(|()| root.present())
                .map_err(|e| e.to_string())
        })?;
        rename(&png_tmp, &png)
    })?;

    let svg = dir.join(format!("{stem}.svg"));
    let svg_tmp = dir.join(format!(".{stem}.svg.tmp"));
    with_cleanup(&svg_tmp, || {
        let mut text = String::new();
        draw_guarded(&svg, || {
            let root = SVGBackend::with_string(&mut text, fig.size()).into_drawing_area();
            fig.draw(&root)
                .and_then(|()| root.present())
                .map_err(|e| e.to_string())
        })?;
        fs::write(&svg_tmp, text).map_err(|source| PlotError::Io {
            path: svg_tmp.clone(),
            source,
        })?;
        rename(&svg_tmp, &svg)
    })?;

    Ok(vec![png, svg])
}

/// Runs `f`; on error removes the temporary file `tmp` (if it was created).
fn with_cleanup(tmp: &Path, f: impl FnOnce() -> Result<(), PlotError>) -> Result<(), PlotError> {
    let result = f();
    if result.is_err() {
        let _ = fs::remove_file(tmp);
    }
    result
}

/// Runs a drawing closure, turning a backend error — or a panic deep inside
/// plotters, which the validation should already rule out — into [`PlotError::Draw`].
fn draw_guarded(path: &Path, f: impl FnOnce() -> Result<(), String>) -> Result<(), PlotError> {
    let message = match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => return Ok(()),
        Ok(Err(message)) => message,
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            format!("plotting backend panicked: {what}")
        }
    };
    Err(PlotError::Draw {
        path: path.to_path_buf(),
        message,
    })
}

fn rename(from: &Path, to: &Path) -> Result<(), PlotError> {
    fs::rename(from, to).map_err(|source| PlotError::Io {
        path: to.to_path_buf(),
        source,
    })
}

// ---------------------------------------------------------------------------
// Numeric helpers
// ---------------------------------------------------------------------------

/// Min and max of the finite values, if any.
fn finite_bounds(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

fn union(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    match (a, b) {
        (Some((a0, a1)), Some((b0, b1))) => Some((a0.min(b0), a1.max(b1))),
        (x, None) | (None, x) => x,
    }
}

/// A drawable axis range: `[lo, hi]` padded by `pad` of its width on each side,
/// widened around its centre to at least `min_width` (so constant data plots)
/// and never empty, infinite or NaN.
fn axis_range(bounds: Option<(f64, f64)>, pad: f64, min_width: f64) -> Range<f64> {
    // Keep every span finite: plotters computes hi - lo and its logarithm.
    const LIMIT: f64 = 1e300;
    let (lo, hi) = bounds.unwrap_or((0.0, 1.0));
    let (mut lo, mut hi) = (lo.clamp(-LIMIT, LIMIT), hi.clamp(-LIMIT, LIMIT));
    let width = hi - lo;
    lo -= pad * width;
    hi += pad * width;
    let min_width = min_width.max(1e-9 * lo.abs().max(hi.abs()));
    if hi - lo < min_width {
        let mid = 0.5 * (lo + hi);
        lo = mid - 0.5 * min_width;
        hi = mid + 0.5 * min_width;
    }
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return 0.0..1.0;
    }
    lo..hi
}

/// Cell edges of grid nodes: half-way between neighbours, the outer cells
/// mirrored; a single node gets a cell of width `max(1, |x|/10)`.
fn cell_edges(nodes: &[f64]) -> Vec<f64> {
    match nodes {
        [] => vec![],
        [x] => {
            let h = 0.5 * (x.abs() * 0.1).max(1.0);
            vec![x - h, x + h]
        }
        _ => {
            let n = nodes.len();
            let mut edges = Vec::with_capacity(n + 1);
            edges.push(nodes[0] - 0.5 * (nodes[1] - nodes[0]));
            edges.extend(nodes.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            edges.push(nodes[n - 1] + 0.5 * (nodes[n - 1] - nodes[n - 2]));
            edges
        }
    }
}

/// The extent of a field on its grid: first to last node, or the single
/// node's cell (see [`cell_edges`]).
fn field_extent(nodes: &[f64]) -> (f64, f64) {
    match nodes {
        [] => (0.0, 1.0),
        [_] => {
            let e = cell_edges(nodes);
            (e[0], e[1])
        }
        [first, .., last] => (*first, *last),
    }
}

/// The points of a curve sorted by x (stable for equal x).
fn sorted_curve(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut v = points.to_vec();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// Linear interpolation on a curve sorted by x; `None` outside its x range.
fn interpolate(curve: &[(f64, f64)], x: f64) -> Option<f64> {
    let (first, last) = (curve.first()?, curve.last()?);
    if x < first.0 || x > last.0 {
        return None;
    }
    let k = curve.partition_point(|p| p.0 < x);
    if k == 0 {
        return Some(first.1);
    }
    let (a, b) = (curve[k - 1], curve[k]);
    if b.0 > a.0 {
        Some(a.1 + (x - a.0) / (b.0 - a.0) * (b.1 - a.1))
    } else {
        Some(b.1)
    }
}

/// Vertices of an upward triangle of circumradius `r` around (0, 0) \[px\].
fn triangle(r: i32) -> Vec<(i32, i32)> {
    [-90.0f64, 150.0, 30.0]
        .iter()
        .map(|deg| {
            let a = deg.to_radians();
            (
                (a.cos() * f64::from(r)).round() as i32,
                (a.sin() * f64::from(r)).round() as i32,
            )
        })
        .collect()
}

/// A "nice" step (1, 2, 2.5 or 5 × 10^k) giving about `target` intervals over `span`.
fn nice_step(span: f64, target: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / target;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm < 1.5 {
        1.0
    } else if norm < 2.25 {
        2.0
    } else if norm < 3.5 {
        2.5
    } else if norm < 7.5 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// The tick step plotters chooses for `range` and at most `max_points` ticks:
/// the finest 1-2-5 × 10^k step whose multiples inside the range stay within the limit.
fn tick_step(range: &Range<f64>, max_points: usize) -> f64 {
    let span = range.end - range.start;
    if !(span.is_finite() && span > 0.0) || max_points < 2 {
        return 1.0;
    }
    let fits = |step: f64| {
        let first = (range.start / step).ceil();
        let last = (range.end / step).floor();
        1.0 + (last - first) <= max_points as f64
    };
    let mut scale = 10f64.powf(span.log10().floor());
    if !fits(scale) {
        scale *= 10.0;
    }
    // Plotters tries scale/2, scale/5, scale/10 within one decade, then moves down a decade.
    let mut step = scale;
    loop {
        for div in [2.0, 5.0, 10.0] {
            if !fits(scale / div) {
                return step;
            }
            step = scale / div;
        }
        scale /= 10.0;
        if scale < span * 1e-9 {
            return step;
        }
    }
}

/// A tick-label formatter for `range` with at most `max_points` labels:
/// every label with the decimals the tick step needs (0.45, 0.50, 0.55).
fn ticks(range: &Range<f64>, max_points: usize) -> impl Fn(&f64) -> String + use<> {
    let step = tick_step(range, max_points);
    move |v: &f64| tick_label(*v, step)
}

/// Formats `v` with the fewest decimals that represent `step` exactly
/// (step 0.25 → 2 decimals, 5 → none); never prints "-0".
fn tick_label(v: f64, step: f64) -> String {
    // The fewest decimals that represent the step exactly (0.25 → 2, 5 → 0).
    let decimals = (0..6).find(|&d| {
        let scaled = step * 10f64.powi(d);
        (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
    });
    let decimals = decimals.unwrap_or(6) as usize;
    let s = format!("{v:.decimals$}");
    // Avoid "-0".
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

fn check_grid(name: &str, nodes: &[f64]) -> Result<(), PlotError> {
    if nodes.is_empty() {
        return Err(bad(format!("{name} is empty")));
    }
    if let Some(i) = nodes.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!("{name}[{i}] = {} is not finite", nodes[i])));
    }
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

fn check_finite(name: &str, values: &[f64]) -> Result<(), PlotError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(bad(format!("{name}[{i}] = {} is not finite", values[i]))),
        None => Ok(()),
    }
}

// ---------------------------------------------------------------------------
// Shared drawing pieces
// ---------------------------------------------------------------------------

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Layout of one chart panel \[px\].
#[derive(Clone, Copy)]
struct Frame {
    /// Height of the x-label area (0 = no x labels).
    x_labels: u32,
    /// Width of the y-label area.
    y_labels: u32,
    top: u32,
    right: u32,
}

fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    frame: Frame,
    x: Range<f64>,
    y: Range<f64>,
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    ChartBuilder::on(area)
        .margin_top(frame.top)
        .margin_right(frame.right)
        .margin_left(6)
        .margin_bottom(4)
        .x_label_area_size(frame.x_labels)
        .y_label_area_size(frame.y_labels)
        .build_cartesian_2d(x, y)
}

/// Draws a vertical colour bar for `range` (drawn with `color`) in `area`,
/// aligned with a neighbouring chart that uses the same `frame.top` and
/// `frame.x_labels`. With `infeasible_swatch`, adds a grey "n/a" box beneath.
fn draw_colorbar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    frame: Frame,
    range: Range<f64>,
    label: &str,
    color: &dyn Fn(f64) -> RGBColor,
    infeasible_swatch: bool,
) -> DrawResult<DB> {
    let mut chart = ChartBuilder::on(area)
        .margin_top(frame.top)
        .margin_bottom(4)
        .margin_left(4)
        .margin_right(4)
        .x_label_area_size(frame.x_labels)
        .right_y_label_area_size(78)
        .build_cartesian_2d(0.0..1.0, range.clone())?;
    let span = range.end - range.start;
    let fmt = ticks(&range, 7);
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(7)
        .y_label_formatter(&fmt)
        .label_style((FONT, LABEL_PX))
        .axis_desc_style((FONT, DESC_PX))
        .y_desc(label)
        .draw()?;
    const STEPS: usize = 128;
    let h = span / STEPS as f64;
    chart.draw_series((0..STEPS).map(|k| {
        let v0 = range.start + k as f64 * h;
        Rectangle::new([(0.0, v0), (1.0, v0 + h)], color(v0 + 0.5 * h).filled())
    }))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, range.start), (1.0, range.end)],
        BLACK.stroke_width(1),
    )))?;
    if infeasible_swatch {
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        let (ox, oy) = area.get_base_pixel();
        let (x0, y0) = (xs.start - ox, ys.end - oy + 14);
        area.draw(&Rectangle::new(
            [(x0, y0), (xs.end - ox, y0 + 16)],
            INFEASIBLE.filled(),
        ))?;
        area.draw(&Rectangle::new(
            [(x0, y0), (xs.end - ox, y0 + 16)],
            BLACK.stroke_width(1),
        ))?;
        area.draw(&Text::new("n/a", (xs.end - ox + 6, y0), (FONT, LABEL_PX)))?;
    }
    Ok(())
}

/// Writes "no data" in the middle of an area.
fn draw_no_data<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, what: &str) -> DrawResult<DB> {
    let (w, h) = area.dim_in_pixel();
    let style = TextStyle::from((FONT, DESC_PX).into_font())
        .color(&RGBColor(120, 120, 120))
        .pos(Pos::new(HPos::Center, VPos::Center));
    area.draw(&Text::new(
        what.to_string(),
        (w as i32 / 2, h as i32 / 2),
        style,
    ))
}

fn viridis(lo: f64, hi: f64) -> impl Fn(f64) -> RGBColor {
    move |v: f64| {
        let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
        ViridisRGB::get_color(t)
    }
}

fn count_ramp(max: f64) -> impl Fn(f64) -> RGBColor {
    move |v: f64| {
        let t = (v / max).clamp(0.0, 1.0) * (COUNT_RAMP.len() - 1) as f64;
        let k = (t.floor() as usize).min(COUNT_RAMP.len() - 2);
        let f = t - k as f64;
        let (a, b) = (COUNT_RAMP[k], COUNT_RAMP[k + 1]);
        let mix = |x: u8, y: u8| (x as f64 + f * (y as f64 - x as f64)).round() as u8;
        RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
    }
}

/// Draws the cells of a row-major field `values[ix * ny + iy]` on `chart`,
/// NaN cells in `nan` (or skipped when `None`).
fn draw_cells<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x_edges: &[f64],
    y_edges: &[f64],
    values: &[f64],
    color: &dyn Fn(f64) -> RGBColor,
    nan: Option<RGBColor>,
) -> DrawResult<DB> {
    let (nx, ny) = (x_edges.len() - 1, y_edges.len() - 1);
    let clip = clipper(&chart.x_range(), &chart.y_range());
    chart.draw_series(
        (0..nx)
            .flat_map(|i| (0..ny).map(move |j| (i, j)))
            .filter_map(|(i, j)| {
                let v = values[i * ny + j];
                let fill = if v.is_nan() { nan? } else { color(v) };
                let corners = [
                    clip((x_edges[i], y_edges[j])),
                    clip((x_edges[i + 1], y_edges[j + 1])),
                ];
                Some(Rectangle::new(corners, fill.filled()))
            }),
    )?;
    Ok(())
}

/// Maps points into `[start - span, end + span]` of both ranges, so that an
/// outlier far outside a chart cannot overflow plotters' pixel arithmetic
/// (what is clipped lies outside the plotting area anyway).
fn clipper(x: &Range<f64>, y: &Range<f64>) -> impl Fn((f64, f64)) -> (f64, f64) + use<> {
    let bound = |r: &Range<f64>| {
        let span = r.end - r.start;
        (r.start - span, r.end + span)
    };
    let ((x0, x1), (y0, y1)) = (bound(x), bound(y));
    move |(a, b)| (a.clamp(x0, x1), b.clamp(y0, y1))
}

/// Draws a time series on a strip: a line, or markers for a single sample.
fn plot_series<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    pts: Vec<(f64, f64)>,
    color: RGBColor,
    markers: bool,
) -> DrawResult<DB> {
    let clip = clipper(&chart.x_range(), &chart.y_range());
    let pts = pts.into_iter().map(clip);
    if markers {
        chart.draw_series(pts.map(|p| Circle::new(p, 4, color.filled())))?;
    } else {
        chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?;
    }
    Ok(())
}

/// Draws a node-based field smoothly: each grid cell between four nodes is
/// split into sub-cells coloured by bilinear interpolation of the non-NaN
/// corners. Where `y_max(x)` is known (e.g. the full-load torque), sub-cells
/// are drawn exactly up to it; elsewhere a sub-cell whose nearest corner is
/// NaN stays blank, so the feasible boundary is traced at sub-cell
/// resolution. A grid with a single node along an axis falls back to
/// [`draw_cells`].
fn draw_field<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: &[f64],
    y: &[f64],
    values: &[f64],
    color: &dyn Fn(f64) -> RGBColor,
    y_max: &dyn Fn(f64) -> Option<f64>,
) -> DrawResult<DB> {
    let (nx, ny) = (x.len(), y.len());
    if nx < 2 || ny < 2 {
        return draw_cells(chart, &cell_edges(x), &cell_edges(y), values, color, None);
    }
    // About 150 sub-cells per axis, at most 4 per grid cell.
    let sub = |n: usize| (150 / (n - 1)).clamp(1, 4);
    let (sx, sy) = (sub(nx), sub(ny));
    let clip = clipper(&chart.x_range(), &chart.y_range());
    let at = |i: usize, j: usize| values[i * ny + j];
    let mut rects = Vec::new();
    for i in 0..nx - 1 {
        for j in 0..ny - 1 {
            let corners = [at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)];
            if corners.iter().all(|v| v.is_nan()) {
                continue;
            }
            for a in 0..sx {
                for b in 0..sy {
                    let fx = (a as f64 + 0.5) / sx as f64;
                    let fy = (b as f64 + 0.5) / sy as f64;
                    let xc = x[i] + (x[i + 1] - x[i]) * fx;
                    let yc = y[j] + (y[j + 1] - y[j]) * fy;
                    let nearest = usize::from(fx >= 0.5) + 2 * usize::from(fy >= 0.5);
                    let feasible = match y_max(xc) {
                        Some(limit) => yc <= limit,
                        None => !corners[nearest].is_nan(),
                    };
                    if !feasible {
                        continue;
                    }
                    let weights = [
                        (1.0 - fx) * (1.0 - fy),
                        fx * (1.0 - fy),
                        (1.0 - fx) * fy,
                        fx * fy,
                    ];
                    let (mut sum, mut wsum) = (0.0, 0.0);
                    for (v, w) in corners.iter().zip(weights) {
                        if !v.is_nan() {
                            sum += v * w;
                            wsum += w;
                        }
                    }
                    let x0 = x[i] + (x[i + 1] - x[i]) * a as f64 / sx as f64;
                    let x1 = x[i] + (x[i + 1] - x[i]) * (a + 1) as f64 / sx as f64;
                    let y0 = y[j] + (y[j + 1] - y[j]) * b as f64 / sy as f64;
                    let y1 = y[j] + (y[j + 1] - y[j]) * (b + 1) as f64 / sy as f64;
                    rects.push(Rectangle::new(
                        [clip((x0, y0)), clip((x1, y1))],
                        color(sum / wsum).filled(),
                    ));
                }
            }
        }
    }
    chart.draw_series(rects)?;
    Ok(())
}

/// Splits `area` into a chart part and a colour-bar strip of `bar_px` on the right.
fn split_colorbar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    bar_px: u32,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let w = area.dim_in_pixel().0;
    area.split_horizontally(w.saturating_sub(bar_px) as i32)
}

// ---------------------------------------------------------------------------
// Figure 1: trajectories
// ---------------------------------------------------------------------------

struct TrajectoryFigure<'c, 'a> {
    cases: &'c [CaseTrajectory<'a>],
    plants: Vec<&'a str>,
    case_names: Vec<&'a str>,
    t: Range<f64>,
    v_kmh: Range<f64>,
    soc: Range<f64>,
    coolant: Range<f64>,
    gear: Range<f64>,
}

const STRIP_X_LABELS: u32 = 48;
const STRIP_PX: u32 = 118;
const CELL_TITLE_PX: u32 = 40;

impl<'c, 'a> TrajectoryFigure<'c, 'a> {
    fn new(cases: &'c [CaseTrajectory<'a>]) -> Result<Self, PlotError> {
        if cases.is_empty() {
            return Err(bad("no trajectories given"));
        }
        let mut plants: Vec<&'a str> = Vec::new();
        let mut case_names: Vec<&'a str> = Vec::new();
        for (k, c) in cases.iter().enumerate() {
            let who = format!("cases[{k}] ({} — {})", c.plant, c.case);
            let n = c.t_s.len();
            if n == 0 {
                return Err(bad(format!("{who}: t_s is empty")));
            }
            for (name, len) in [
                ("v_mps", c.v_mps.len()),
                ("soc", c.soc.len()),
                ("coolant_c", c.coolant_c.len()),
                ("gear", c.gear.len()),
                ("engine_on", c.engine_on.len()),
            ] {
                if len != n {
                    return Err(bad(format!("{who}: {name} has {len} samples, t_s has {n}")));
                }
            }
            for (name, s) in [
                ("t_s", c.t_s),
                ("v_mps", c.v_mps),
                ("soc", c.soc),
                ("coolant_c", c.coolant_c),
            ] {
                check_finite(&format!("{who}: {name}"), s)?;
            }
            if let Some(i) = c.t_s.windows(2).position(|w| w[1] < w[0]) {
                return Err(bad(format!(
                    "{who}: t_s decreases at index {}: {} after {}",
                    i + 1,
                    c.t_s[i + 1],
                    c.t_s[i]
                )));
            }
            if cases[..k]
                .iter()
                .any(|o| o.plant == c.plant && o.case == c.case)
            {
                return Err(bad(format!("{who}: this (plant, case) pair appears twice")));
            }
            if !plants.contains(&c.plant) {
                plants.push(c.plant);
            }
            if !case_names.contains(&c.case) {
                case_names.push(c.case);
            }
        }
        let all = |f: fn(&CaseTrajectory<'a>) -> &'a [f64]| {
            cases.iter().flat_map(move |c| f(c).iter().copied())
        };
        let v = finite_bounds(all(|c| c.v_mps).map(|v| v * 3.6));
        let v = union(v, Some((0.0, 0.0))).map(|(lo, hi)| (lo, hi.max(10.0)));
        let gear_max = cases
            .iter()
            .flat_map(|c| c.gear.iter().copied())
            .max()
            .unwrap_or(0)
            .max(6);
        Ok(Self {
            cases,
            t: axis_range(finite_bounds(all(|c| c.t_s)), 0.0, 1.0),
            v_kmh: axis_range(v, 0.04, 1.0),
            soc: axis_range(
                union(finite_bounds(all(|c| c.soc)), Some(SOC_WINDOW)),
                0.08,
                0.05,
            ),
            coolant: axis_range(finite_bounds(all(|c| c.coolant_c)), 0.06, 5.0),
            gear: -0.4..gear_max as f64 + 0.4,
            plants,
            case_names,
        })
    }

    fn cell_height() -> u32 {
        CELL_TITLE_PX + 5 * STRIP_PX + STRIP_X_LABELS + 16
    }

    fn draw_cell<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        c: &CaseTrajectory<'_>,
    ) -> DrawResult<DB> {
        let (_, h) = area.dim_in_pixel();
        let strip = ((h.saturating_sub(STRIP_X_LABELS)) / 5) as i32;
        let strips =
            area.split_by_breakpoints([] as [i32; 0], [strip, 2 * strip, 3 * strip, 4 * strip]);
        let t_fmt = ticks(&self.t, 12);
        let n = c.t_s.len();
        let single = n == 1;
        let blue = RGBColor(31, 90, 180);

        let config = |chart: &mut Chart<'_, DB>,
                      y_desc: &str,
                      last: bool,
                      y_fmt: &dyn Fn(&f64) -> String,
                      y_labels: usize| {
            let mut mesh = chart.configure_mesh();
            mesh.x_labels(12)
                .y_labels(y_labels)
                .x_label_formatter(&t_fmt)
                .y_label_formatter(y_fmt)
                .label_style((FONT, LABEL_PX))
                .axis_desc_style((FONT, DESC_PX))
                .x_max_light_lines(1)
                .y_max_light_lines(1)
                .light_line_style(RGBColor(242, 242, 242))
                .bold_line_style(RGBColor(215, 215, 215))
                .y_desc(y_desc);
            if last {
                mesh.x_desc("t [s]");
            }
            mesh.draw()
        };
        let frame = |last: bool| Frame {
            x_labels: if last { STRIP_X_LABELS } else { 0 },
            y_labels: 76,
            top: 5,
            right: 18,
        };
        let steps = |vals: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
            let mut pts = Vec::with_capacity(2 * n);
            for i in 0..n {
                if i > 0 {
                    pts.push((c.t_s[i], vals(i - 1)));
                }
                pts.push((c.t_s[i], vals(i)));
            }
            pts
        };

        // Speed.
        {
            let mut chart =
                build_chart(&strips[0], frame(false), self.t.clone(), self.v_kmh.clone())?;
            config(&mut chart, "v [km/h]", false, &ticks(&self.v_kmh, 5), 5)?;
            let pts: Vec<_> = c
                .t_s
                .iter()
                .zip(c.v_mps)
                .map(|(&t, &v)| (t, v * 3.6))
                .collect();
            plot_series(&mut chart, pts, RGBColor(40, 40, 40), single)?;
        }
        // State of charge with the admissible window.
        {
            let mut chart =
                build_chart(&strips[1], frame(false), self.t.clone(), self.soc.clone())?;
            config(&mut chart, "soc [-]", false, &ticks(&self.soc, 5), 5)?;
            for bound in [SOC_WINDOW.0, SOC_WINDOW.1] {
                chart.draw_series(DashedLineSeries::new(
                    [(self.t.start, bound), (self.t.end, bound)],
                    8,
                    5,
                    RGBColor(200, 30, 30).stroke_width(1),
                ))?;
            }
            let pts: Vec<_> = c.t_s.iter().copied().zip(c.soc.iter().copied()).collect();
            plot_series(&mut chart, pts, blue, single)?;
        }
        // Coolant temperature.
        {
            let mut chart = build_chart(
                &strips[2],
                frame(false),
                self.t.clone(),
                self.coolant.clone(),
            )?;
            config(&mut chart, "T [°C]", false, &ticks(&self.coolant, 5), 5)?;
            let pts: Vec<_> = c
                .t_s
                .iter()
                .copied()
                .zip(c.coolant_c.iter().copied())
                .collect();
            let red = RGBColor(200, 60, 20);
            plot_series(&mut chart, pts, red, single)?;
        }
        // Gear.
        let integer_fmt = |v: &f64| {
            if (v - v.round()).abs() < 1e-6 {
                format!("{:.0}", v)
            } else {
                String::new()
            }
        };
        {
            let mut chart =
                build_chart(&strips[3], frame(false), self.t.clone(), self.gear.clone())?;
            config(&mut chart, "gear [-]", false, &integer_fmt, 4)?;
            let pts = steps(&|i| f64::from(c.gear[i]));
            let green = RGBColor(20, 130, 60);
            plot_series(&mut chart, pts, green, single)?;
        }
        // Engine on/off: shaded on-intervals plus the step line.
        {
            let mut chart = build_chart(&strips[4], frame(true), self.t.clone(), -0.2..1.2)?;
            config(&mut chart, "on [-]", true, &integer_fmt, 2)?;
            let purple = RGBColor(120, 40, 150);
            let clip = clipper(&self.t, &(0.0..1.0));
            chart.draw_series(
                (0..n.saturating_sub(1))
                    .filter(|&i| c.engine_on[i])
                    .map(|i| {
                        Rectangle::new(
                            [clip((c.t_s[i], 0.0)), clip((c.t_s[i + 1], 1.0))],
                            purple.mix(0.18).filled(),
                        )
                    }),
            )?;
            let pts = steps(&|i| if c.engine_on[i] { 1.0 } else { 0.0 });
            plot_series(&mut chart, pts, purple, single)?;
        }
        Ok(())
    }
}

impl Figure for TrajectoryFigure<'_, '_> {
    fn size(&self) -> (u32, u32) {
        let cols = self.plants.len() as u32;
        let width = WIDTH.max(700 * cols);
        (
            width,
            16 + self.case_names.len() as u32 * Self::cell_height(),
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let body = root.margin(8, 8, 8, 8);
        let cells = body.split_evenly((self.case_names.len(), self.plants.len()));
        for (row, case) in self.case_names.iter().enumerate() {
            for (col, plant) in self.plants.iter().enumerate() {
                let cell = &cells[row * self.plants.len() + col];
                let inner = cell
                    .margin(0, 12, 4, 4)
                    .titled(&format!("{plant} — {case}"), panel_font())?;
                match self
                    .cases
                    .iter()
                    .find(|c| c.plant == *plant && c.case == *case)
                {
                    Some(c) => self.draw_cell(&inner, c)?,
                    None => draw_no_data(&inner, "no data")?,
                }
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Figure 2: ICE efficiency and operating points
// ---------------------------------------------------------------------------

struct IceFigure<'m, 'p, 'a> {
    map: &'m IceEfficiency,
    points: &'p [OperatingPoints<'a>],
    omega: Range<f64>,
    torque: Range<f64>,
    /// Efficiency colour range \[%\].
    eta: Range<f64>,
}

const ICE_MAIN_PX: u32 = 760;
const ICE_OCC_PX: u32 = 500;
const ICE_OCC_COLS: usize = 3;
const OCC_BINS: (usize, usize) = (40, 28);

impl<'m, 'p, 'a> IceFigure<'m, 'p, 'a> {
    fn new(map: &'m IceEfficiency, points: &'p [OperatingPoints<'a>]) -> Result<Self, PlotError> {
        check_grid("omega_rad_s", &map.omega_rad_s)?;
        check_grid("torque_nm", &map.torque_nm)?;
        let (nw, nt) = (map.omega_rad_s.len(), map.torque_nm.len());
        if map.efficiency.len() != nw * nt {
            return Err(bad(format!(
                "efficiency has {} values, expected n_omega × n_torque = {nw} × {nt} = {}",
                map.efficiency.len(),
                nw * nt
            )));
        }
        if let Some(k) = map
            .efficiency
            .iter()
            .position(|e| !e.is_nan() && !(0.0..=1.0).contains(e))
        {
            return Err(bad(format!(
                "efficiency[{k}] = {} is outside 0..1 (a fraction, not percent; NaN marks infeasible)",
                map.efficiency[k]
            )));
        }
        if let Some(k) = map
            .full_load
            .iter()
            .position(|(w, t)| !(w.is_finite() && t.is_finite()))
        {
            return Err(bad(format!(
                "full_load[{k}] = {:?} is not finite",
                map.full_load[k]
            )));
        }
        if !map.coolant_c.is_finite() {
            return Err(bad(format!("coolant_c = {} is not finite", map.coolant_c)));
        }
        for (k, p) in points.iter().enumerate() {
            let who = format!("points[{k}] ({})", p.label);
            if p.omega_rad_s.len() != p.torque_nm.len() {
                return Err(bad(format!(
                    "{who}: omega_rad_s has {} values, torque_nm has {}",
                    p.omega_rad_s.len(),
                    p.torque_nm.len()
                )));
            }
            check_finite(&format!("{who}: omega_rad_s"), p.omega_rad_s)?;
            check_finite(&format!("{who}: torque_nm"), p.torque_nm)?;
        }
        let mut w = Some(field_extent(&map.omega_rad_s));
        let mut t = Some(field_extent(&map.torque_nm));
        w = union(w, finite_bounds(map.full_load.iter().map(|p| p.0)));
        t = union(t, finite_bounds(map.full_load.iter().map(|p| p.1)));
        for p in points {
            w = union(w, finite_bounds(p.omega_rad_s.iter().copied()));
            t = union(t, finite_bounds(p.torque_nm.iter().copied()));
        }
        let eta = finite_bounds(map.efficiency.iter().map(|e| e * 100.0));
        Ok(Self {
            map,
            points,
            omega: axis_range(w, 0.0, 1.0),
            torque: axis_range(t, 0.0, 1.0),
            eta: axis_range(eta, 0.0, 0.5),
        })
    }

    fn occurrence_rows(&self) -> usize {
        self.points.len().div_ceil(ICE_OCC_COLS)
    }

    fn frame() -> Frame {
        Frame {
            x_labels: 56,
            y_labels: 76,
            top: 10,
            right: 20,
        }
    }

    fn axis_formatters(
        &self,
        nx: usize,
        ny: usize,
    ) -> (impl Fn(&f64) -> String, impl Fn(&f64) -> String) {
        (ticks(&self.omega, nx), ticks(&self.torque, ny))
    }

    fn draw_full_load<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        width: u32,
        legend: bool,
    ) -> DrawResult<DB> {
        if self.map.full_load.is_empty() {
            return Ok(());
        }
        let clip = clipper(&self.omega, &self.torque);
        let curve = self.map.full_load.iter().copied().map(clip);
        let s = chart.draw_series(LineSeries::new(curve, BLACK.stroke_width(width)))?;
        if legend {
            s.label("full load").legend(|(x, y)| {
                PathElement::new([(x - 12, y), (x + 12, y)], BLACK.stroke_width(3))
            });
        }
        Ok(())
    }

    fn draw_efficiency<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let title = format!(
            "ICE efficiency at T = {} °C",
            fmt_number(self.map.coolant_c)
        );
        let area = area.titled(&title, title_font())?;
        let (main, bar) = split_colorbar(&area, 140);
        let frame = Self::frame();
        let mut chart = build_chart(&main, frame, self.omega.clone(), self.torque.clone())?;
        let (wf, tf) = self.axis_formatters(12, 10);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(12)
            .y_labels(10)
            .x_label_formatter(&wf)
            .y_label_formatter(&tf)
            .label_style((FONT, LABEL_PX + 1))
            .axis_desc_style((FONT, DESC_PX + 1))
            .x_desc("ω [rad/s]")
            .y_desc("τ [N·m]")
            .draw()?;
        let color = viridis(self.eta.start, self.eta.end);
        let eta_pct: Vec<f64> = self.map.efficiency.iter().map(|e| e * 100.0).collect();
        let full_load = sorted_curve(&self.map.full_load);
        let limit = |w: f64| interpolate(&full_load, w);
        draw_field(
            &mut chart,
            &self.map.omega_rad_s,
            &self.map.torque_nm,
            &eta_pct,
            &color,
            &limit,
        )?;

        // Iso-efficiency lines; their labels are drawn last, on top of the markers.
        let step = nice_step(self.eta.end - self.eta.start, 8.0);
        let mut labels = Vec::new();
        let mut level = (self.eta.start / step).ceil() * step;
        while level < self.eta.end - 1e-9 * step {
            let segments =
                contour_segments(&self.map.omega_rad_s, &self.map.torque_nm, &eta_pct, level);
            let ink = WHITE.mix(0.6).stroke_width(1);
            let clip = clipper(&self.omega, &self.torque);
            chart.draw_series(
                segments
                    .iter()
                    .map(|s| PathElement::new(vec![clip(s.0), clip(s.1)], ink)),
            )?;
            if let Some(pos) = label_position(&segments, &self.omega, &self.torque) {
                labels.push((tick_label(level, step), pos));
            }
            level += step;
        }
        self.draw_full_load(&mut chart, 3, true)?;

        // Operating points: one colour and marker shape per set.
        for (k, p) in self.points.iter().enumerate() {
            let fill = SET_COLORS[k % SET_COLORS.len()].filled();
            let edge = BLACK.stroke_width(1);
            let label = format!("{} ({} points)", p.label, p.omega_rad_s.len());
            let pts = p
                .omega_rad_s
                .iter()
                .copied()
                .zip(p.torque_nm.iter().copied())
                .map(clipper(&self.omega, &self.torque));
            // The legend shows the same shape a bit larger.
            macro_rules! draw_set {
                ($fill:expr, $edge:expr) => {{
                    let (f, e) = ($fill, $edge);
                    chart
                        .draw_series(pts.map(|xy| EmptyElement::at(xy) + f(4, fill) + e(4, edge)))?
                        .label(label)
                        .legend(move |xy| EmptyElement::at(xy) + f(6, fill) + e(6, edge));
                }};
            }
            match k % 3 {
                0 => {
                    draw_set!(
                        |r: i32, st: ShapeStyle| Circle::new((0, 0), r, st),
                        |r: i32, st: ShapeStyle| Circle::new((0, 0), r, st)
                    )
                }
                1 => draw_set!(
                    |r: i32, st: ShapeStyle| Polygon::new(triangle(r + 1), st),
                    |r: i32, st: ShapeStyle| {
                        let mut v = triangle(r + 1);
                        v.push(v[0]);
                        PathElement::new(v, st)
                    }
                ),
                _ => draw_set!(
                    |r: i32, st: ShapeStyle| Rectangle::new([(-r, -r), (r, r)], st),
                    |r: i32, st: ShapeStyle| Rectangle::new([(-r, -r), (r, r)], st)
                ),
            }
        }
        let label_style = TextStyle::from((FONT, LABEL_PX - 1).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        for (text, pos) in labels {
            let (w, h) = main.estimate_text_size(&text, &label_style)?;
            let (hw, hh) = (w as i32 / 2 + 3, h as i32 / 2 + 1);
            chart.draw_series(std::iter::once(
                EmptyElement::at(pos)
                    + Rectangle::new([(-hw, -hh), (hw, hh)], WHITE.mix(0.75).filled())
                    + Text::new(text, (0, 0), label_style.clone()),
            ))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(12)
            .legend_area_size(28)
            .label_font((FONT, LABEL_PX + 1))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        draw_colorbar(&bar, frame, self.eta.clone(), "η [%]", &color, false)
    }

    fn draw_occurrences<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        p: &OperatingPoints<'_>,
    ) -> DrawResult<DB> {
        let area = area.titled(&format!("Occurrences: {}", p.label), panel_font())?;
        let (nx, ny) = OCC_BINS;
        let bin_w = (self.omega.end - self.omega.start) / nx as f64;
        let bin_t = (self.torque.end - self.torque.start) / ny as f64;
        let mut counts = vec![0.0f64; nx * ny];
        for (&w, &t) in p.omega_rad_s.iter().zip(p.torque_nm) {
            let i = (((w - self.omega.start) / bin_w).floor() as usize).min(nx - 1);
            let j = (((t - self.torque.start) / bin_t).floor() as usize).min(ny - 1);
            counts[i * ny + j] += 1.0;
        }
        let max = counts.iter().copied().fold(0.0, f64::max);
        for c in &mut counts {
            if *c == 0.0 {
                *c = f64::NAN;
            }
        }
        let bar_px = 118;
        let (main, bar) = split_colorbar(&area, bar_px);
        let frame = Frame {
            top: 6,
            ..Self::frame()
        };
        let mut chart = build_chart(&main, frame, self.omega.clone(), self.torque.clone())?;
        let (wf, tf) = self.axis_formatters(8, 6);
        chart
            .configure_mesh()
            .x_labels(8)
            .y_labels(6)
            .x_label_formatter(&wf)
            .y_label_formatter(&tf)
            .label_style((FONT, LABEL_PX))
            .axis_desc_style((FONT, DESC_PX))
            .max_light_lines(1)
            .light_line_style(RGBColor(245, 245, 245))
            .bold_line_style(RGBColor(225, 225, 225))
            .x_desc("ω [rad/s]")
            .y_desc("τ [N·m]")
            .draw()?;
        let xe: Vec<f64> = (0..=nx)
            .map(|i| self.omega.start + i as f64 * bin_w)
            .collect();
        let ye: Vec<f64> = (0..=ny)
            .map(|j| self.torque.start + j as f64 * bin_t)
            .collect();
        let color = count_ramp(max.max(1.0));
        draw_cells(&mut chart, &xe, &ye, &counts, &color, None)?;
        self.draw_full_load(&mut chart, 2, false)?;
        if p.omega_rad_s.is_empty() {
            let plot = chart.plotting_area().strip_coord_spec();
            draw_no_data(&plot, "engine never on")?;
        }
        draw_colorbar(
            &bar,
            frame,
            axis_range(Some((0.0, max.max(1.0))), 0.0, 1.0),
            "occurrences [-]",
            &color,
            false,
        )
    }
}

fn fmt_number(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// Marching squares: the segments of the iso-line `field == level` on the grid
/// x × y (row-major `[ix * ny + iy]`); cells with a NaN corner are skipped.
fn contour_segments(
    x: &[f64],
    y: &[f64],
    field: &[f64],
    level: f64,
) -> Vec<((f64, f64), (f64, f64))> {
    let (nx, ny) = (x.len(), y.len());
    let mut out = Vec::new();
    if nx < 2 || ny < 2 {
        return out;
    }
    let at = |i: usize, j: usize| field[i * ny + j];
    let lerp = |a: (f64, f64, f64), b: (f64, f64, f64)| {
        let f = if (b.2 - a.2).abs() > 0.0 {
            (level - a.2) / (b.2 - a.2)
        } else {
            0.5
        };
        (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
    };
    for i in 0..nx - 1 {
        for j in 0..ny - 1 {
            // Corners counter-clockwise: (i,j) (i+1,j) (i+1,j+1) (i,j+1).
            let c = [
                (x[i], y[j], at(i, j)),
                (x[i + 1], y[j], at(i + 1, j)),
                (x[i + 1], y[j + 1], at(i + 1, j + 1)),
                (x[i], y[j + 1], at(i, j + 1)),
            ];
            if c.iter().any(|p| p.2.is_nan()) {
                continue;
            }
            let mut crossings = Vec::with_capacity(4);
            for e in 0..4 {
                let (a, b) = (c[e], c[(e + 1) % 4]);
                if (a.2 >= level) != (b.2 >= level) {
                    crossings.push(lerp(a, b));
                }
            }
            match crossings.len() {
                2 => out.push((crossings[0], crossings[1])),
                4 => {
                    // Saddle: pair by the centre value.
                    let centre = c.iter().map(|p| p.2).sum::<f64>() / 4.0;
                    if (centre >= level) == (c[0].2 >= level) {
                        out.push((crossings[0], crossings[3]));
                        out.push((crossings[1], crossings[2]));
                    } else {
                        out.push((crossings[0], crossings[1]));
                        out.push((crossings[2], crossings[3]));
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// Where to label an iso-line: the segment midpoint nearest the middle of the
/// chart's right half (a stable, usually uncluttered spot).
fn label_position(
    segs: &[((f64, f64), (f64, f64))],
    x: &Range<f64>,
    y: &Range<f64>,
) -> Option<(f64, f64)> {
    let (sx, sy) = (x.end - x.start, y.end - y.start);
    let target = (x.start + 0.62 * sx, y.start + 0.5 * sy);
    segs.iter()
        .map(|(a, b)| (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1)))
        .min_by(|p, q| {
            let d =
                |p: &(f64, f64)| ((p.0 - target.0) / sx).powi(2) + ((p.1 - target.1) / sy).powi(2);
            d(p).total_cmp(&d(q))
        })
}

impl Figure for IceFigure<'_, '_, '_> {
    fn size(&self) -> (u32, u32) {
        (
            WIDTH,
            ICE_MAIN_PX + self.occurrence_rows() as u32 * ICE_OCC_PX + 16,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let body = root.margin(10, 8, 8, 8);
        let (top, bottom) = body.split_vertically(ICE_MAIN_PX as i32);
        self.draw_efficiency(&top)?;
        if self.points.is_empty() {
            return Ok(());
        }
        let rows = self.occurrence_rows();
        let cols = self.points.len().min(ICE_OCC_COLS);
        let cells = bottom.split_evenly((rows, cols));
        for (p, cell) in self.points.iter().zip(&cells) {
            self.draw_occurrences(&cell.margin(12, 0, 0, 30), p)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Figure 3: generic heat maps
// ---------------------------------------------------------------------------

struct HeatmapFigure<'m> {
    maps: &'m [Heatmap],
    cols: usize,
}

impl<'m> HeatmapFigure<'m> {
    fn new(maps: &'m [Heatmap]) -> Result<Self, PlotError> {
        if maps.is_empty() {
            return Err(bad("no heat maps given"));
        }
        for (k, m) in maps.iter().enumerate() {
            let who = format!("maps[{k}] ({})", m.title);
            check_grid(&format!("{who}: x"), &m.x)?;
            check_grid(&format!("{who}: y"), &m.y)?;
            if m.values.len() != m.x.len() * m.y.len() {
                return Err(bad(format!(
                    "{who}: values has {} entries, expected nx × ny = {} × {} = {}",
                    m.values.len(),
                    m.x.len(),
                    m.y.len(),
                    m.x.len() * m.y.len()
                )));
            }
            if let Some(i) = m.values.iter().position(|v| v.is_infinite()) {
                return Err(bad(format!(
                    "{who}: values[{i}] = {} (use NaN for infeasible cells)",
                    m.values[i]
                )));
            }
        }
        let cols = match maps.len() {
            1 => 1,
            2 | 4 => 2,
            _ => 3,
        };
        Ok(Self { maps, cols })
    }

    fn cell_px(&self) -> (u32, u32) {
        let w = WIDTH / self.cols as u32;
        let h = match self.cols {
            1 => 720,
            2 => 560,
            _ => 410,
        };
        (w, h)
    }

    fn draw_map<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        m: &Heatmap,
    ) -> DrawResult<DB> {
        let area = area.titled(&m.title, panel_font())?;
        let xe = cell_edges(&m.x);
        let ye = cell_edges(&m.y);
        let x = axis_range(Some((xe[0], xe[xe.len() - 1])), 0.0, 1e-9);
        let y = axis_range(Some((ye[0], ye[ye.len() - 1])), 0.0, 1e-9);
        let value_bounds = finite_bounds(m.values.iter().copied());
        // A constant map gets a colour range of ±1 % around its value (or ±0.5 around 0).
        let magnitude = value_bounds.map_or(0.0, |(lo, hi)| lo.abs().max(hi.abs()));
        let vr = axis_range(
            value_bounds,
            0.0,
            if magnitude > 0.0 {
                0.02 * magnitude
            } else {
                1.0
            },
        );
        let has_nan = m.values.iter().any(|v| v.is_nan());
        let (main, bar) = split_colorbar(&area, 128);
        let frame = Frame {
            x_labels: 54,
            y_labels: 74,
            top: 6,
            right: 14,
        };
        let mut chart = build_chart(&main, frame, x.clone(), y.clone())?;
        let labels = if self.cols >= 3 { 6 } else { 8 };
        let (xf, yf) = (ticks(&x, labels), ticks(&y, labels));
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(labels)
            .y_labels(labels)
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .label_style((FONT, LABEL_PX))
            .axis_desc_style((FONT, DESC_PX))
            .x_desc(m.x_label.as_str())
            .y_desc(m.y_label.as_str())
            .draw()?;
        let color = viridis(vr.start, vr.end);
        draw_cells(&mut chart, &xe, &ye, &m.values, &color, Some(INFEASIBLE))?;
        // Frame on top of the cells.
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x.start, y.start), (x.end, y.end)],
            BLACK.stroke_width(1),
        )))?;
        draw_colorbar(&bar, frame, vr, &m.value_label, &color, has_nan)
    }
}

impl Figure for HeatmapFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let rows = self.maps.len().div_ceil(self.cols) as u32;
        (WIDTH, rows * self.cell_px().1 + 16)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let body = root.margin(8, 8, 8, 8);
        let rows = self.maps.len().div_ceil(self.cols);
        let cells = body.split_evenly((rows, self.cols));
        for (m, cell) in self.maps.iter().zip(&cells) {
            self.draw_map(&cell.margin(6, 10, 4, 28), m)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // ---- synthetic data -------------------------------------------------

    /// An NEDC-like speed trace \[m/s\] at 1 Hz: four ECE-15 blocks and an EUDC.
    fn nedc_like() -> (Vec<f64>, Vec<f64>) {
        // (duration [s], speed at the end [km/h]) segments, linear in between.
        let ece = [
            (11.0, 0.0),
            (4.0, 15.0),
            (8.0, 15.0),
            (5.0, 0.0),
            (21.0, 0.0),
            (12.0, 32.0),
            (24.0, 32.0),
            (11.0, 0.0),
            (21.0, 0.0),
            (26.0, 50.0),
            (12.0, 50.0),
            (8.0, 35.0),
            (13.0, 35.0),
            (12.0, 0.0),
            (7.0, 0.0),
        ];
        let eudc = [
            (20.0, 0.0),
            (41.0, 70.0),
            (50.0, 70.0),
            (8.0, 50.0),
            (69.0, 50.0),
            (13.0, 70.0),
            (50.0, 70.0),
            (35.0, 100.0),
            (30.0, 100.0),
            (20.0, 120.0),
            (10.0, 120.0),
            (34.0, 0.0),
            (20.0, 0.0),
        ];
        let mut knots = vec![(0.0, 0.0)];
        for (d, v) in ece.iter().cycle().take(4 * ece.len()).chain(eudc.iter()) {
            let t0 = knots.last().unwrap().0;
            knots.push((t0 + d, *v));
        }
        let t_end = knots.last().unwrap().0;
        let t: Vec<f64> = (0..=t_end as usize).map(|k| k as f64).collect();
        let v = t
            .iter()
            .map(|&t| {
                let k = knots
                    .windows(2)
                    .position(|w| t <= w[1].0)
                    .unwrap_or(knots.len() - 2);
                let (a, b) = (knots[k], knots[k + 1]);
                let f = if b.0 > a.0 {
                    (t - a.0) / (b.0 - a.0)
                } else {
                    1.0
                };
                (a.1 + f * (b.1 - a.1)) / 3.6
            })
            .collect();
        (t, v)
    }

    struct Traj {
        t: Vec<f64>,
        v: Vec<f64>,
        soc: Vec<f64>,
        temp: Vec<f64>,
        gear: Vec<u8>,
        on: Vec<bool>,
    }

    /// A plausible optimal trajectory: ICE on in bursts, soc oscillating.
    fn trajectory(t0_c: f64, burst_s: usize, mild: bool) -> Traj {
        let (t, v) = nedc_like();
        let n = t.len();
        let (mut soc, mut temp, mut gear, mut on) =
            (vec![0.5; n], vec![t0_c; n], vec![0u8; n], vec![false; n]);
        let mut engine = false;
        let mut timer = 0;
        for k in 0..n {
            let kmh = v[k] * 3.6;
            gear[k] = match kmh {
                x if x < 1.0 => 0,
                x if x < 15.0 => 1,
                x if x < 30.0 => 2,
                x if x < 50.0 => 3,
                x if x < 70.0 => 4,
                x if x < 95.0 => 5,
                _ => 6,
            };
            timer += 1;
            if k > 0 {
                let s = soc[k - 1];
                if (engine && (timer > burst_s || s > 0.59))
                    || (!engine && (timer > burst_s || s < 0.41))
                {
                    engine = !engine;
                    timer = 0;
                }
                if mild && kmh > 90.0 {
                    engine = true;
                }
                let d = if engine {
                    0.0009
                } else {
                    -0.0006 * (0.3 + kmh / 60.0)
                };
                soc[k] = (s + d).clamp(0.4, 0.6);
                let heat = if engine { 0.25 } else { 0.0 };
                let tk = temp[k - 1];
                let cool = if tk > 90.0 {
                    0.08 * (tk - 90.0)
                } else {
                    0.002 * (tk - 20.0)
                };
                temp[k] = tk + heat - cool;
            }
            on[k] = engine;
        }
        Traj {
            t,
            v,
            soc,
            temp,
            gear,
            on,
        }
    }

    fn case<'a>(plant: &'a str, case: &'a str, d: &'a Traj) -> CaseTrajectory<'a> {
        CaseTrajectory {
            plant,
            case,
            t_s: &d.t,
            v_mps: &d.v,
            soc: &d.soc,
            coolant_c: &d.temp,
            gear: &d.gear,
            engine_on: &d.on,
        }
    }

    /// A Willans-like ICE: P_fuel = (P_mech + ω·τ_friction(ω) + P_0) / e.
    fn willans(n_omega: usize, n_torque: usize) -> IceEfficiency {
        let omega: Vec<f64> = (0..n_omega)
            .map(|i| 80.0 + 520.0 * i as f64 / (n_omega - 1) as f64)
            .collect();
        let torque: Vec<f64> = (0..n_torque)
            .map(|j| 180.0 * j as f64 / (n_torque - 1) as f64)
            .collect();
        let full = |w: f64| (165.0 - 0.0007 * (w - 330.0).powi(2)).max(60.0);
        let mut eff = Vec::with_capacity(n_omega * n_torque);
        for &w in &omega {
            for &tq in &torque {
                let friction = 9.0 + 0.00004 * w * w;
                let p = w * tq;
                let fuel = (p + w * friction + 1500.0) / 0.42;
                eff.push(if tq > full(w) { f64::NAN } else { p / fuel });
            }
        }
        let full_load = (0..=60)
            .map(|k| 80.0 + 520.0 * k as f64 / 60.0)
            .map(|w| (w, full(w)))
            .collect();
        IceEfficiency {
            omega_rad_s: omega,
            torque_nm: torque,
            efficiency: eff,
            full_load,
            coolant_c: 100.0,
        }
    }

    /// Deterministic pseudo-random numbers in [0, 1).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    fn point_cloud(
        n: usize,
        centre: (f64, f64),
        spread: (f64, f64),
        seed: u64,
    ) -> (Vec<f64>, Vec<f64>) {
        let mut s = seed;
        (0..n)
            .map(|_| {
                let a = lcg(&mut s) + lcg(&mut s) + lcg(&mut s) - 1.5;
                let b = lcg(&mut s) + lcg(&mut s) + lcg(&mut s) - 1.5;
                (centre.0 + spread.0 * a, (centre.1 + spread.1 * b).max(0.0))
            })
            .unzip()
    }

    fn heatmap(title: &str, nx: usize, ny: usize) -> Heatmap {
        let x: Vec<f64> = (0..nx).map(|i| 100.0 + 50.0 * i as f64).collect();
        let y: Vec<f64> = (0..ny).map(|j| -50.0 + 10.0 * j as f64).collect();
        let mut values = Vec::new();
        for &xi in &x {
            for &yj in &y {
                values.push(if yj > 120.0 - 0.05 * (xi - 300.0).abs() {
                    f64::NAN
                } else {
                    xi * yj / 1000.0 + 5.0
                });
            }
        }
        Heatmap {
            title: title.into(),
            x_label: "ω [rad/s]".into(),
            y_label: "τ_EM [N·m]".into(),
            value_label: "P_el [kW]".into(),
            x,
            y,
            values,
        }
    }

    // ---- checks ---------------------------------------------------------

    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = fs::read(path).unwrap();
        assert_eq!(
            &bytes[..8],
            b"\x89PNG\r\n\x1a\n",
            "{} is not a PNG",
            path.display()
        );
        assert_eq!(&bytes[12..16], b"IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    /// Both files exist, are non-empty, the PNG has the figure's size, the SVG
    /// holds every expected text and no temporary file is left behind.
    fn check_outputs(dir: &Path, stem: &str, files: &[PathBuf], size: (u32, u32), texts: &[&str]) {
        assert_eq!(
            files,
            [
                dir.join(format!("{stem}.png")),
                dir.join(format!("{stem}.svg"))
            ]
        );
        for f in files {
            assert!(
                fs::metadata(f).unwrap().len() > 1000,
                "{} is (nearly) empty",
                f.display()
            );
        }
        assert_eq!(png_size(&files[0]), size);
        let svg = fs::read_to_string(&files[1]).unwrap();
        for text in texts {
            assert!(svg.contains(text), "SVG lacks {text:?}");
        }
        let leftovers: Vec<_> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }

    fn expect_bad(result: Result<Vec<PathBuf>, PlotError>, needle: &str) {
        match result {
            Err(PlotError::BadData { what }) => {
                assert!(what.contains(needle), "{what:?} lacks {needle:?}")
            }
            other => panic!("expected BadData mentioning {needle:?}, got {other:?}"),
        }
    }

    // ---- trajectories ---------------------------------------------------

    #[test]
    fn trajectories_write_png_and_svg_with_labels() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("new/sub"); // created on demand
        let (a, b, c) = (
            trajectory(30.0, 60, false),
            trajectory(100.0, 60, true),
            trajectory(30.0, 300, false),
        );
        let cases = [
            case("combined", "cold", &a),
            case("mild", "cold", &b),
            case("combined", "hot", &c),
        ];
        let files = plot_trajectories(&out, "traj", &cases).unwrap();
        let size = TrajectoryFigure::new(&cases).unwrap().size();
        assert_eq!(size.0, 1400);
        check_outputs(
            &out,
            "traj",
            &files,
            size,
            &[
                "t [s]",
                "v [km/h]",
                "soc [-]",
                "T [°C]",
                "gear [-]",
                "on [-]",
                "combined — cold",
                "mild — hot",
                "no data",
            ],
        );
    }

    #[test]
    fn trajectories_order_follows_first_appearance() {
        let a = trajectory(30.0, 60, false);
        let cases = [
            case("mild", "z", &a),
            case("combined", "a", &a),
            case("mild", "a", &a),
        ];
        let fig = TrajectoryFigure::new(&cases).unwrap();
        assert_eq!(fig.plants, ["mild", "combined"]);
        assert_eq!(fig.case_names, ["z", "a"]);
    }

    #[test]
    fn trajectories_reject_bad_data() {
        let dir = tempfile::tempdir().unwrap();
        let a = trajectory(30.0, 60, false);
        expect_bad(plot_trajectories(dir.path(), "x", &[]), "no trajectories");
        let mut short = case("p", "c", &a);
        short.soc = &a.soc[1..];
        expect_bad(plot_trajectories(dir.path(), "x", &[short]), "soc has");
        let mut nan_v = a.v.clone();
        nan_v[3] = f64::NAN;
        let mut c = case("p", "c", &a);
        c.v_mps = &nan_v;
        expect_bad(plot_trajectories(dir.path(), "x", &[c]), "v_mps[3]");
        let mut back = a.t.clone();
        back[10] = 0.0;
        let mut c = case("p", "c", &a);
        c.t_s = &back;
        expect_bad(plot_trajectories(dir.path(), "x", &[c]), "decreases");
        let empty: [f64; 0] = [];
        let c = CaseTrajectory {
            t_s: &empty,
            v_mps: &empty,
            soc: &empty,
            coolant_c: &empty,
            gear: &[],
            engine_on: &[],
            ..case("p", "c", &a)
        };
        expect_bad(plot_trajectories(dir.path(), "x", &[c]), "empty");
        expect_bad(
            plot_trajectories(dir.path(), "x", &[case("p", "c", &a), case("p", "c", &a)]),
            "twice",
        );
        expect_bad(
            plot_trajectories(dir.path(), "a/b", &[case("p", "c", &a)]),
            "file stem",
        );
        expect_bad(
            plot_trajectories(dir.path(), "", &[case("p", "c", &a)]),
            "file stem",
        );
        assert_eq!(
            fs::read_dir(dir.path()).unwrap().count(),
            0,
            "nothing written on bad data"
        );
    }

    #[test]
    fn trajectories_degenerate_data_still_plot() {
        let dir = tempfile::tempdir().unwrap();
        // A single sample.
        let one = CaseTrajectory {
            plant: "p",
            case: "single",
            t_s: &[0.0],
            v_mps: &[0.0],
            soc: &[0.5],
            coolant_c: &[20.0],
            gear: &[0],
            engine_on: &[true],
        };
        // Constant signals, all at one time instant, extreme gear.
        let n = 50;
        let (t, z, s, c) = (vec![5.0; n], vec![0.0; n], vec![0.9; n], vec![-40.0; n]);
        let (g, on) = (vec![255u8; n], vec![false; n]);
        let flat = CaseTrajectory {
            plant: "p",
            case: "flat",
            t_s: &t,
            v_mps: &z,
            soc: &s,
            coolant_c: &c,
            gear: &g,
            engine_on: &on,
        };
        // Extreme magnitudes.
        let big = [0.0, f64::MAX];
        let huge = CaseTrajectory {
            plant: "p",
            case: "huge",
            t_s: &big,
            v_mps: &big,
            soc: &[-1e308, 1e308],
            coolant_c: &[f64::MIN_POSITIVE, 0.0],
            gear: &[0, 1],
            engine_on: &[false, true],
        };
        let cases = [one, flat, huge];
        let fig = TrajectoryFigure::new(&cases).unwrap();
        let files = plot_trajectories(dir.path(), "degenerate", &cases).unwrap();
        check_outputs(dir.path(), "degenerate", &files, fig.size(), &["soc [-]"]);
    }

    // ---- ICE operating points -------------------------------------------

    #[test]
    fn ice_operating_points_write_png_and_svg_with_labels() {
        let dir = tempfile::tempdir().unwrap();
        let map = willans(40, 30);
        let (w1, t1) = point_cloud(400, (260.0, 140.0), (60.0, 25.0), 1);
        let (w2, t2) = point_cloud(300, (200.0, 60.0), (120.0, 60.0), 2);
        let pts = [
            OperatingPoints {
                label: "combined",
                omega_rad_s: &w1,
                torque_nm: &t1,
            },
            OperatingPoints {
                label: "mild",
                omega_rad_s: &w2,
                torque_nm: &t2,
            },
        ];
        let files = plot_ice_operating_points(dir.path(), "ice", &map, &pts).unwrap();
        let size = IceFigure::new(&map, &pts).unwrap().size();
        assert_eq!(size, (1400, ICE_MAIN_PX + ICE_OCC_PX + 16));
        check_outputs(
            dir.path(),
            "ice",
            &files,
            size,
            &[
                "ω [rad/s]",
                "τ [N·m]",
                "η [%]",
                "ICE efficiency at T = 100 °C",
                "full load",
                "combined (400 points)",
                "occurrences [-]",
            ],
        );
    }

    #[test]
    fn ice_without_points_and_with_degenerate_inputs_still_plots() {
        let dir = tempfile::tempdir().unwrap();
        let map = willans(20, 15);
        let files = plot_ice_operating_points(dir.path(), "field_only", &map, &[]).unwrap();
        check_outputs(
            dir.path(),
            "field_only",
            &files,
            IceFigure::new(&map, &[]).unwrap().size(),
            &["τ [N·m]"],
        );

        // One grid node, constant efficiency, no full-load curve, one point, one empty set.
        let tiny = IceEfficiency {
            omega_rad_s: vec![100.0],
            torque_nm: vec![50.0],
            efficiency: vec![0.3],
            full_load: vec![],
            coolant_c: 87.5,
        };
        let pts = [
            OperatingPoints {
                label: "one",
                omega_rad_s: &[100.0],
                torque_nm: &[50.0],
            },
            OperatingPoints {
                label: "none",
                omega_rad_s: &[],
                torque_nm: &[],
            },
        ];
        let files = plot_ice_operating_points(dir.path(), "tiny", &tiny, &pts).unwrap();
        check_outputs(
            dir.path(),
            "tiny",
            &files,
            IceFigure::new(&tiny, &pts).unwrap().size(),
            &["T = 87.5 °C", "engine never on"],
        );

        // Outliers of extreme magnitude.
        let far = [OperatingPoints {
            label: "far",
            omega_rad_s: &[1e300, -1e300, 200.0],
            torque_nm: &[0.0, 1e300, 50.0],
        }];
        plot_ice_operating_points(dir.path(), "far", &map, &far).unwrap();

        // An all-infeasible field.
        let nan = IceEfficiency {
            efficiency: vec![f64::NAN; 20 * 15],
            ..willans(20, 15)
        };
        plot_ice_operating_points(dir.path(), "nan", &nan, &pts).unwrap();
    }

    #[test]
    fn ice_rejects_bad_data() {
        let dir = tempfile::tempdir().unwrap();
        let ok = willans(10, 8);
        let bad_len = IceEfficiency {
            efficiency: vec![0.3; 7],
            ..ok.clone()
        };
        expect_bad(
            plot_ice_operating_points(dir.path(), "x", &bad_len, &[]),
            "efficiency has 7",
        );
        let mut pct = ok.clone();
        pct.efficiency[5] = 38.0;
        expect_bad(
            plot_ice_operating_points(dir.path(), "x", &pct, &[]),
            "not percent",
        );
        let mut unsorted = ok.clone();
        unsorted.omega_rad_s.swap(2, 3);
        expect_bad(
            plot_ice_operating_points(dir.path(), "x", &unsorted, &[]),
            "strictly increasing",
        );
        let empty = IceEfficiency {
            torque_nm: vec![],
            efficiency: vec![],
            ..ok.clone()
        };
        expect_bad(
            plot_ice_operating_points(dir.path(), "x", &empty, &[]),
            "torque_nm is empty",
        );
        let mut fl = ok.clone();
        fl.full_load[2].1 = f64::INFINITY;
        expect_bad(
            plot_ice_operating_points(dir.path(), "x", &fl, &[]),
            "full_load[2]",
        );
        let hot = IceEfficiency {
            coolant_c: f64::NAN,
            ..ok.clone()
        };
        expect_bad(
            plot_ice_operating_points(dir.path(), "x", &hot, &[]),
            "coolant_c",
        );
        let uneven = [OperatingPoints {
            label: "u",
            omega_rad_s: &[1.0, 2.0],
            torque_nm: &[1.0],
        }];
        expect_bad(
            plot_ice_operating_points(dir.path(), "x", &ok, &uneven),
            "points[0] (u)",
        );
        let nan = [OperatingPoints {
            label: "n",
            omega_rad_s: &[1.0],
            torque_nm: &[f64::NAN],
        }];
        expect_bad(
            plot_ice_operating_points(dir.path(), "x", &ok, &nan),
            "torque_nm[0]",
        );
    }

    // ---- heat maps ------------------------------------------------------

    #[test]
    fn heatmaps_write_png_and_svg_with_labels() {
        let dir = tempfile::tempdir().unwrap();
        for n in [1, 2, 3, 5] {
            let maps: Vec<_> = (0..n)
                .map(|k| heatmap(&format!("Map {k}"), 12, 20))
                .collect();
            let stem = format!("maps{n}");
            let files = plot_heatmaps(dir.path(), &stem, &maps).unwrap();
            let size = HeatmapFigure::new(&maps).unwrap().size();
            assert_eq!(size.0, 1400);
            check_outputs(
                dir.path(),
                &stem,
                &files,
                size,
                &["ω [rad/s]", "τ_EM [N·m]", "P_el [kW]", "n/a", "Map 0"],
            );
        }
    }

    #[test]
    fn heatmaps_degenerate_data_still_plot() {
        let dir = tempfile::tempdir().unwrap();
        let single = Heatmap {
            x: vec![0.0],
            y: vec![0.0],
            values: vec![7.0],
            ..heatmap("single", 1, 1)
        };
        let constant = Heatmap {
            values: vec![3.0; 12 * 20],
            ..heatmap("constant", 12, 20)
        };
        let all_nan = Heatmap {
            values: vec![f64::NAN; 12 * 20],
            ..heatmap("infeasible", 12, 20)
        };
        let huge = Heatmap {
            x: vec![1e12, 1e12 + 1.0],
            y: vec![-1e-12, 0.0],
            values: vec![1e300, -1e300, 0.0, 1.0],
            ..heatmap("huge", 2, 2)
        };
        let extreme = Heatmap {
            x: vec![-1e308, 1e308],
            y: vec![f64::MIN_POSITIVE, 2.0 * f64::MIN_POSITIVE],
            values: vec![f64::MAX, -f64::MAX, f64::NAN, 0.0],
            ..heatmap("extreme", 2, 2)
        };
        let maps = [single, constant, all_nan, huge, extreme];
        let files = plot_heatmaps(dir.path(), "degenerate", &maps).unwrap();
        check_outputs(
            dir.path(),
            "degenerate",
            &files,
            HeatmapFigure::new(&maps).unwrap().size(),
            &["single"],
        );
    }

    #[test]
    fn heatmaps_reject_bad_data() {
        let dir = tempfile::tempdir().unwrap();
        expect_bad(plot_heatmaps(dir.path(), "x", &[]), "no heat maps");
        let short = Heatmap {
            values: vec![1.0; 5],
            ..heatmap("short", 3, 3)
        };
        expect_bad(
            plot_heatmaps(dir.path(), "x", &[heatmap("fine", 3, 3), short]),
            "maps[1] (short): values has 5",
        );
        let mut inf = heatmap("inf", 3, 3);
        inf.values[4] = f64::NEG_INFINITY;
        expect_bad(plot_heatmaps(dir.path(), "x", &[inf]), "values[4]");
        let mut nan_grid = heatmap("g", 3, 3);
        nan_grid.y[1] = f64::NAN;
        expect_bad(plot_heatmaps(dir.path(), "x", &[nan_grid]), "y[1]");
        let empty = Heatmap {
            x: vec![],
            values: vec![],
            ..heatmap("e", 3, 3)
        };
        expect_bad(plot_heatmaps(dir.path(), "x", &[empty]), "x is empty");
    }

    // ---- writing --------------------------------------------------------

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
    }

    #[test]
    fn helpers_behave() {
        assert_eq!(axis_range(Some((2.0, 2.0)), 0.1, 1.0), 1.5..2.5);
        assert_eq!(axis_range(None, 0.0, 1.0), 0.0..1.0);
        let wide = axis_range(Some((f64::MIN, f64::MAX)), 0.1, 1.0);
        assert!((wide.end - wide.start).is_finite() && wide.end > wide.start);
        assert_eq!(axis_range(Some((f64::NAN, 1.0)), 0.0, 1.0), 0.0..1.0);
        assert_eq!(cell_edges(&[0.0, 1.0, 3.0]), [-0.5, 0.5, 2.0, 4.0]);
        assert_eq!(cell_edges(&[10.0]), [9.5, 10.5]);
        assert_eq!(nice_step(50.0, 8.0), 5.0);
        assert_eq!(tick_step(&(0.384..0.616), 5), 0.05);
        assert_eq!(tick_step(&(0.0..1180.0), 12), 100.0);
        assert_eq!(tick_step(&(-0.4..6.4), 4), 2.0);
        assert_eq!(tick_label(-0.0001, 10.0), "0");
        assert_eq!(tick_label(0.5, 0.05), "0.50");
        assert_eq!(tick_label(0.45, 0.025), "0.450");
        // A square field with a single peak: the 0.5 iso-line encloses it.
        let x = [0.0, 1.0, 2.0];
        let f = [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(contour_segments(&x, &x, &f, 0.5).len(), 4);
        assert!(contour_segments(&x, &x, &f, 2.0).is_empty());
        let curve = sorted_curve(&[(2.0, 20.0), (0.0, 0.0)]);
        assert_eq!(interpolate(&curve, 1.0), Some(10.0));
        assert_eq!(interpolate(&curve, 2.0), Some(20.0));
        assert_eq!(interpolate(&curve, 2.5), None);
        assert_eq!(interpolate(&[], 0.0), None);
    }

    /// Random small inputs built from awkward values never panic inside
    /// plotters (which `draw_guarded` would report as `Draw`).
    #[test]
    fn awkward_random_inputs_never_reach_a_backend_panic() {
        const VALUES: [f64; 9] = [0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, 1.0, 3.5, -7.0];
        let dir = tempfile::tempdir().unwrap();
        let mut seed = 7;
        let pick = |seed: &mut u64| VALUES[(lcg(seed) * VALUES.len() as f64) as usize];
        let ok = |r: Result<Vec<PathBuf>, PlotError>| match r {
            Ok(_) | Err(PlotError::BadData { .. }) => {}
            Err(e) => panic!("{e}"),
        };
        for round in 0..12 {
            let n = 1 + (lcg(&mut seed) * 4.0) as usize;
            let series = |seed: &mut u64| (0..n).map(|_| pick(seed)).collect::<Vec<f64>>();
            let mut t = series(&mut seed);
            t.sort_by(f64::total_cmp);
            let (v, soc, temp) = (series(&mut seed), series(&mut seed), series(&mut seed));
            let gear: Vec<u8> = (0..n).map(|k| (k * 97 % 256) as u8).collect();
            let on: Vec<bool> = (0..n).map(|k| k % 2 == 0).collect();
            let c = CaseTrajectory {
                plant: "p",
                case: "c",
                t_s: &t,
                v_mps: &v,
                soc: &soc,
                coolant_c: &temp,
                gear: &gear,
                engine_on: &on,
            };
            ok(plot_trajectories(dir.path(), &format!("t{round}"), &[c]));

            let grid = |seed: &mut u64| {
                let mut g = series(seed);
                g.sort_by(f64::total_cmp);
                g.dedup_by(|a, b| a == b);
                g
            };
            let (x, y) = (grid(&mut seed), grid(&mut seed));
            let values: Vec<f64> = (0..x.len() * y.len())
                .map(|k| {
                    if k % 3 == 1 {
                        f64::NAN
                    } else {
                        pick(&mut seed)
                    }
                })
                .collect();
            let eff: Vec<f64> = values
                .iter()
                .map(|v| if v.is_nan() { *v } else { v.abs().min(1.0) })
                .collect();
            let map = Heatmap {
                x: x.clone(),
                y: y.clone(),
                values,
                ..heatmap("r", 1, 1)
            };
            ok(plot_heatmaps(dir.path(), &format!("h{round}"), &[map]));
            let ice = IceEfficiency {
                omega_rad_s: x,
                torque_nm: y,
                efficiency: eff,
                full_load: (0..n).map(|k| (t[k], v[k])).collect(),
                coolant_c: pick(&mut seed),
            };
            let pts = [OperatingPoints {
                label: "r",
                omega_rad_s: &soc,
                torque_nm: &temp,
            }];
            ok(plot_ice_operating_points(
                dir.path(),
                &format!("i{round}"),
                &ice,
                &pts,
            ));
        }
    }

    /// Renders realistic examples into /tmp/capsimo-plots for eyeballing:
    /// `cargo test -p capsimo --lib plots::tests::render_examples -- --ignored`.
    #[test]
    #[ignore = "writes example figures to /tmp/capsimo-plots"]
    fn render_examples() {
        let out = Path::new("/tmp/capsimo-plots");
        let runs = [
            ("combined", "cold, penalised", trajectory(30.0, 90, false)),
            ("mild", "cold, penalised", trajectory(30.0, 60, true)),
            ("combined", "hot, penalised", trajectory(100.0, 90, false)),
            ("mild", "hot, penalised", trajectory(100.0, 60, true)),
            ("combined", "cold, no penalty", trajectory(30.0, 8, false)),
            ("mild", "cold, no penalty", trajectory(30.0, 5, true)),
        ];
        let cases: Vec<_> = runs.iter().map(|(p, c, d)| case(p, c, d)).collect();
        plot_trajectories(out, "trajectories", &cases).unwrap();
        plot_trajectories(out, "trajectories_single", &cases[..1]).unwrap();

        let map = willans(60, 45);
        let (mut w1, mut t1) = point_cloud(500, (250.0, 145.0), (50.0, 20.0), 1);
        w1.extend(std::iter::repeat_n(230.0, 150));
        t1.extend(std::iter::repeat_n(150.0, 150));
        let (w2, t2) = point_cloud(600, (220.0, 50.0), (140.0, 70.0), 2);
        let pts = [
            OperatingPoints {
                label: "combined",
                omega_rad_s: &w1,
                torque_nm: &t1,
            },
            OperatingPoints {
                label: "mild parallel",
                omega_rad_s: &w2,
                torque_nm: &t2,
            },
        ];
        plot_ice_operating_points(out, "ice_operating_points", &map, &pts).unwrap();

        let mut maps = vec![
            heatmap("EM1 electric power", 30, 40),
            heatmap("EM2 electric power", 20, 25),
        ];
        maps.push(Heatmap {
            value_label: "η [-]".into(),
            ..heatmap("Battery", 10, 10)
        });
        plot_heatmaps(out, "heatmaps", &maps).unwrap();

        // Degenerate inputs, to see that they stay readable.
        let (t, v, soc, temp, gear, on) = ([0.0], [10.0], [0.5], [20.0], [2u8], [true]);
        let one = CaseTrajectory {
            plant: "p",
            case: "single sample",
            t_s: &t,
            v_mps: &v,
            soc: &soc,
            coolant_c: &temp,
            gear: &gear,
            engine_on: &on,
        };
        plot_trajectories(out, "degenerate_trajectory", &[one]).unwrap();
        let tiny = IceEfficiency {
            omega_rad_s: vec![100.0],
            torque_nm: vec![50.0],
            efficiency: vec![0.3],
            full_load: vec![],
            coolant_c: 87.5,
        };
        let pts = [
            OperatingPoints {
                label: "one",
                omega_rad_s: &[100.0],
                torque_nm: &[50.0],
            },
            OperatingPoints {
                label: "none",
                omega_rad_s: &[],
                torque_nm: &[],
            },
        ];
        plot_ice_operating_points(out, "degenerate_ice", &tiny, &pts).unwrap();
        let single = Heatmap {
            x: vec![0.0],
            y: vec![0.0],
            values: vec![7.0],
            ..heatmap("single node", 1, 1)
        };
        let constant = Heatmap {
            values: vec![3.0; 12 * 20],
            ..heatmap("constant", 12, 20)
        };
        plot_heatmaps(out, "degenerate_heatmaps", &[single, constant]).unwrap();
    }
}
