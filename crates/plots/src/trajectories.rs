//! Optimal state trajectories, like Fig. 3 of the paper: [`plot_trajectories`].

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::axes::{
    Chart, DrawResult, Frame, axis_range, build_chart, clipper, finite_bounds, ticks, union,
};
use crate::error::{PlotError, bad, check_finite};
use crate::panels::{draw_no_data, plot_series};
use crate::style::{DESC_PX, FONT, LABEL_PX, WIDTH, panel_font};
use crate::write::{Figure, write_figure};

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
    pub coolant_temp_c: &'a [f64],
    /// Engaged gear \[-\] (0 = neutral).
    pub gear: &'a [u8],
    /// Whether the ICE runs.
    pub engine_on: &'a [bool],
}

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

/// The soc window of the paper's study, drawn dashed in the soc strip \[-\].
const SOC_WINDOW: (f64, f64) = (0.4, 0.6);
/// Height of the time-label area under the last strip \[px\].
const STRIP_X_LABELS: u32 = 48;

/// Where a strip is in its column: the bottom one carries the time axis'
/// labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Place {
    /// Above another strip: no time labels.
    Above,
    /// The bottom strip: with the time labels.
    Bottom,
}
/// Height of one strip \[px\].
const STRIP_PX: u32 = 118;
/// Height of a cell's title \[px\].
const CELL_TITLE_PX: u32 = 40;

/// Validated trajectories with their grid of cells and shared value axes.
struct TrajectoryFigure<'c, 'a> {
    cases: &'c [CaseTrajectory<'a>],
    plants: Vec<&'a str>,
    case_names: Vec<&'a str>,
    /// Time \[s\].
    t: Range<f64>,
    /// Speed \[km/h\].
    v_kmh: Range<f64>,
    /// State of charge \[-\].
    soc: Range<f64>,
    /// Coolant temperature \[°C\].
    coolant: Range<f64>,
    /// Gear \[-\].
    gear: Range<f64>,
}

impl<'c, 'a> TrajectoryFigure<'c, 'a> {
    fn new(cases: &'c [CaseTrajectory<'a>]) -> Result<Self, PlotError> {
        if cases.is_empty() {
            return Err(bad("no trajectories given"));
        }
        let mut plants: Vec<&'a str> = Vec::new();
        let mut case_names: Vec<&'a str> = Vec::new();
        for (k, c) in cases.iter().enumerate() {
            check_case(k, c, &cases[..k])?;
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
            coolant: axis_range(finite_bounds(all(|c| c.coolant_temp_c)), 0.06, 5.0),
            gear: -0.4..gear_max as f64 + 0.4,
            plants,
            case_names,
        })
    }

    fn cell_height() -> u32 {
        CELL_TITLE_PX + 5 * STRIP_PX + STRIP_X_LABELS + 16
    }

    /// The five strips of one case, stacked in `area`.
    fn draw_cell<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        c: &CaseTrajectory<'_>,
    ) -> DrawResult<DB> {
        let (_, h) = area.dim_in_pixel();
        let strip = ((h.saturating_sub(STRIP_X_LABELS)) / 5) as i32;
        let strips =
            area.split_by_breakpoints([] as [i32; 0], [strip, 2 * strip, 3 * strip, 4 * strip]);
        self.draw_speed(&strips[0], c)?;
        self.draw_soc(&strips[1], c)?;
        self.draw_coolant(&strips[2], c)?;
        self.draw_gear(&strips[3], c)?;
        self.draw_engine(&strips[4], c)
    }

    /// A strip over the shared time axis and `y`, with its mesh drawn; only
    /// the `last` strip of a cell shows the time labels.
    fn strip<'b, DB: DrawingBackend>(
        &self,
        area: &'b DrawingArea<DB, Shift>,
        y: Range<f64>,
        y_desc: &str,
        y_fmt: &dyn Fn(&f64) -> String,
        y_labels: usize,
        place: Place,
    ) -> Result<Chart<'b, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
        let frame = Frame {
            x_labels: match place {
                Place::Bottom => STRIP_X_LABELS,
                Place::Above => 0,
            },
            y_labels: 76,
            top: 5,
            right: 18,
        };
        let mut chart = build_chart(area, frame, self.t.clone(), y)?;
        let t_fmt = ticks(&self.t, 12);
        {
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
            if place == Place::Bottom {
                mesh.x_desc("t [s]");
            }
            mesh.draw()?;
        }
        Ok(chart)
    }

    /// Speed.
    fn draw_speed<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        c: &CaseTrajectory<'_>,
    ) -> DrawResult<DB> {
        let y_fmt = ticks(&self.v_kmh, 5);
        let mut chart = self.strip(
            area,
            self.v_kmh.clone(),
            "v [km/h]",
            &y_fmt,
            5,
            Place::Above,
        )?;
        let pts: Vec<_> = c
            .t_s
            .iter()
            .zip(c.v_mps)
            .map(|(&t, &v)| (t, v * 3.6))
            .collect();
        plot_series(&mut chart, pts, RGBColor(40, 40, 40), c.t_s.len() == 1)
    }

    /// State of charge with the admissible window.
    fn draw_soc<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        c: &CaseTrajectory<'_>,
    ) -> DrawResult<DB> {
        let y_fmt = ticks(&self.soc, 5);
        let mut chart = self.strip(area, self.soc.clone(), "soc [-]", &y_fmt, 5, Place::Above)?;
        for bound in [SOC_WINDOW.0, SOC_WINDOW.1] {
            chart.draw_series(DashedLineSeries::new(
                [(self.t.start, bound), (self.t.end, bound)],
                8,
                5,
                RGBColor(200, 30, 30).stroke_width(1),
            ))?;
        }
        let pts: Vec<_> = c.t_s.iter().copied().zip(c.soc.iter().copied()).collect();
        plot_series(&mut chart, pts, RGBColor(31, 90, 180), c.t_s.len() == 1)
    }

    /// Coolant temperature.
    fn draw_coolant<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        c: &CaseTrajectory<'_>,
    ) -> DrawResult<DB> {
        let y_fmt = ticks(&self.coolant, 5);
        let mut chart = self.strip(
            area,
            self.coolant.clone(),
            "T [°C]",
            &y_fmt,
            5,
            Place::Above,
        )?;
        let pts: Vec<_> = c
            .t_s
            .iter()
            .copied()
            .zip(c.coolant_temp_c.iter().copied())
            .collect();
        plot_series(&mut chart, pts, RGBColor(200, 60, 20), c.t_s.len() == 1)
    }

    /// Gear, as steps.
    fn draw_gear<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        c: &CaseTrajectory<'_>,
    ) -> DrawResult<DB> {
        let mut chart = self.strip(
            area,
            self.gear.clone(),
            "gear [-]",
            &integer_label,
            4,
            Place::Above,
        )?;
        let pts = steps(c, &|i| f64::from(c.gear[i]));
        plot_series(&mut chart, pts, RGBColor(20, 130, 60), c.t_s.len() == 1)
    }

    /// Engine on/off: shaded on-intervals plus the step line.
    fn draw_engine<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        c: &CaseTrajectory<'_>,
    ) -> DrawResult<DB> {
        let mut chart = self.strip(area, -0.2..1.2, "on [-]", &integer_label, 2, Place::Bottom)?;
        let purple = RGBColor(120, 40, 150);
        let clip = clipper(&self.t, &(0.0..1.0));
        let n = c.t_s.len();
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
        let pts = steps(c, &|i| if c.engine_on[i] { 1.0 } else { 0.0 });
        plot_series(&mut chart, pts, purple, n == 1)
    }
}

/// Checks case `k` (its series and that its (plant, case) pair is not among
/// the `earlier` ones).
fn check_case(
    k: usize,
    c: &CaseTrajectory<'_>,
    earlier: &[CaseTrajectory<'_>],
) -> Result<(), PlotError> {
    let who = format!("cases[{k}] ({} — {})", c.plant, c.case);
    let n = c.t_s.len();
    if n == 0 {
        return Err(bad(format!("{who}: t_s is empty")));
    }
    for (name, len) in [
        ("v_mps", c.v_mps.len()),
        ("soc", c.soc.len()),
        ("coolant_temp_c", c.coolant_temp_c.len()),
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
        ("coolant_temp_c", c.coolant_temp_c),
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
    if earlier
        .iter()
        .any(|o| o.plant == c.plant && o.case == c.case)
    {
        return Err(bad(format!("{who}: this (plant, case) pair appears twice")));
    }
    Ok(())
}

/// A step line through the samples of `c`: each value `vals(i)` holds until
/// the next sample time.
fn steps(c: &CaseTrajectory<'_>, vals: &dyn Fn(usize) -> f64) -> Vec<(f64, f64)> {
    let n = c.t_s.len();
    let mut pts = Vec::with_capacity(2 * n);
    for i in 0..n {
        if i > 0 {
            pts.push((c.t_s[i], vals(i - 1)));
        }
        pts.push((c.t_s[i], vals(i)));
    }
    pts
}

/// Labels whole numbers only (gear, on/off).
fn integer_label(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-6 {
        format!("{:.0}", v)
    } else {
        String::new()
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

#[cfg(test)]
mod tests {
    use std::fs;

    use super::*;
    use crate::testdata::{case, check_outputs, expect_bad, trajectory};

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
            coolant_temp_c: &empty,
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
            coolant_temp_c: &[20.0],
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
            coolant_temp_c: &c,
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
            coolant_temp_c: &[f64::MIN_POSITIVE, 0.0],
            gear: &[0, 1],
            engine_on: &[false, true],
        };
        let cases = [one, flat, huge];
        let fig = TrajectoryFigure::new(&cases).unwrap();
        let files = plot_trajectories(dir.path(), "degenerate", &cases).unwrap();
        check_outputs(dir.path(), "degenerate", &files, fig.size(), &["soc [-]"]);
    }
}
