//! ICE operating points on the efficiency field, like Fig. 4 of the paper:
//! [`plot_ice_operating_points`].

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axes::{
    Chart, DrawResult, Frame, axis_range, build_chart, clipper, field_extent, finite_bounds,
    fmt_number, nice_step, tick_label, ticks, union,
};
use crate::error::{PlotError, bad, check_finite, check_grid};
use crate::field::{contour_segments, draw_field, label_position};
use crate::panels::{Swatch, draw_colorbar, split_colorbar};
use crate::style::{DESC_PX, FONT, LABEL_PX, WIDTH, title_font, viridis};
use crate::write::{Figure, write_figure};

mod occurrences;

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
    pub coolant_temp_c: f64,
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

/// Plots ICE operating points on the efficiency field, like Fig. 4 of the paper.
///
/// Top: the efficiency `η [%]` as a heat map with iso-efficiency contours and a
/// colour bar over `ω [rad/s]` × `τ [N·m]`, titled "ICE efficiency at T =
/// {coolant_temp_c} °C", the full-load curve as a black line, and each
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

/// Height of the efficiency field \[px\].
const ICE_MAIN_PX: u32 = 760;
/// Height of one row of occurrence panels \[px\].
const ICE_OCC_PX: u32 = 500;
/// Occurrence panels per row.
const ICE_OCC_COLS: usize = 3;
/// Marker colours for operating-point sets (distinct on the viridis field).
const SET_COLORS: [RGBColor; 6] = [
    RGBColor(230, 25, 45),
    RGBColor(255, 255, 255),
    RGBColor(255, 140, 0),
    RGBColor(240, 50, 230),
    RGBColor(0, 200, 255),
    RGBColor(0, 0, 0),
];

/// An iso-line's label and where it goes (ω \[rad/s\], τ \[N·m\]).
type IsoLabel = (String, (f64, f64));

/// Whether the full-load curve gets a legend entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Legend {
    /// In the legend (the main panel).
    Entry,
    /// Not in any legend (the occurrence panels).
    None,
}

/// A validated field with its point sets and axes.
struct IceFigure<'m, 'p, 'a> {
    map: &'m IceEfficiency,
    points: &'p [OperatingPoints<'a>],
    /// Engine speed axis \[rad/s\].
    omega: Range<f64>,
    /// Engine torque axis \[N·m\].
    torque: Range<f64>,
    /// Efficiency colour range \[%\].
    eta: Range<f64>,
}

impl<'m, 'p, 'a> IceFigure<'m, 'p, 'a> {
    fn new(map: &'m IceEfficiency, points: &'p [OperatingPoints<'a>]) -> Result<Self, PlotError> {
        check_map(map)?;
        check_points(points)?;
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
        legend: Legend,
    ) -> DrawResult<DB> {
        if self.map.full_load.is_empty() {
            return Ok(());
        }
        let clip = clipper(&self.omega, &self.torque);
        let curve = self.map.full_load.iter().copied().map(clip);
        let s = chart.draw_series(LineSeries::new(curve, BLACK.stroke_width(width)))?;
        if legend == Legend::Entry {
            s.label("full load").legend(|(x, y)| {
                PathElement::new([(x - 12, y), (x + 12, y)], BLACK.stroke_width(3))
            });
        }
        Ok(())
    }

    /// The top panel: the efficiency field, iso-lines, full load, the point
    /// sets, the legend and the colour bar.
    fn draw_efficiency<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let title = format!(
            "ICE efficiency at T = {} °C",
            fmt_number(self.map.coolant_temp_c)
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
        // The iso-lines' labels are drawn last, on top of the markers.
        let labels = self.draw_iso_lines(&mut chart, &eta_pct)?;
        self.draw_full_load(&mut chart, 3, Legend::Entry)?;
        self.draw_point_sets(&mut chart)?;
        draw_iso_labels(&main, &mut chart, labels)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(12)
            .legend_area_size(28)
            .label_font((FONT, LABEL_PX + 1))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        draw_colorbar(&bar, frame, self.eta.clone(), "η [%]", &color, Swatch::None)
    }

    /// Iso-efficiency lines of `eta_pct` \[%\] at nice levels; returns each
    /// labelled line's label and where to put it.
    fn draw_iso_lines<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        eta_pct: &[f64],
    ) -> Result<Vec<IsoLabel>, DrawingAreaErrorKind<DB::ErrorType>> {
        let step = nice_step(self.eta.end - self.eta.start, 8.0);
        let mut labels = Vec::new();
        let mut level = (self.eta.start / step).ceil() * step;
        while level < self.eta.end - 1e-9 * step {
            let segments =
                contour_segments(&self.map.omega_rad_s, &self.map.torque_nm, eta_pct, level);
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
        Ok(labels)
    }

    /// Operating points: one colour and marker shape per set.
    fn draw_point_sets<'b, DB: DrawingBackend + 'b>(
        &self,
        chart: &mut Chart<'b, DB>,
    ) -> DrawResult<DB> {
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
        Ok(())
    }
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

/// Checks the efficiency field, its full-load curve and coolant temperature.
fn check_map(map: &IceEfficiency) -> Result<(), PlotError> {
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
    if !map.coolant_temp_c.is_finite() {
        return Err(bad(format!(
            "coolant_temp_c = {} is not finite",
            map.coolant_temp_c
        )));
    }
    Ok(())
}

/// Checks that each set's slices are equally long and finite.
fn check_points(points: &[OperatingPoints<'_>]) -> Result<(), PlotError> {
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
    Ok(())
}

/// Draws the iso-line `labels` on a white box each, on `chart` (in `area`).
fn draw_iso_labels<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &mut Chart<'_, DB>,
    labels: Vec<IsoLabel>,
) -> DrawResult<DB> {
    let label_style =
        TextStyle::from((FONT, LABEL_PX - 1).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
    for (text, pos) in labels {
        let (w, h) = area.estimate_text_size(&text, &label_style)?;
        let (hw, hh) = (w as i32 / 2 + 3, h as i32 / 2 + 1);
        chart.draw_series(std::iter::once(
            EmptyElement::at(pos)
                + Rectangle::new([(-hw, -hh), (hw, hh)], WHITE.mix(0.75).filled())
                + Text::new(text, (0, 0), label_style.clone()),
        ))?;
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testdata::{check_outputs, expect_bad, point_cloud, tiny_ice, tiny_points, willans};

    #[test]
    fn the_full_load_curve_interpolates_inside_its_range_only() {
        let curve = sorted_curve(&[(2.0, 20.0), (0.0, 0.0)]);
        assert_eq!(interpolate(&curve, 1.0), Some(10.0));
        assert_eq!(interpolate(&curve, 2.0), Some(20.0));
        assert_eq!(interpolate(&curve, 2.5), None);
        assert_eq!(interpolate(&[], 0.0), None);
        assert_eq!(triangle(10), [(0, -10), (-9, 5), (9, 5)]);
    }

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
        let (tiny, pts) = (tiny_ice(), tiny_points());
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
            coolant_temp_c: f64::NAN,
            ..ok.clone()
        };
        expect_bad(
            plot_ice_operating_points(dir.path(), "x", &hot, &[]),
            "coolant_temp_c",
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
}
