//! Drawing pieces shared by the figures: colour bars, "no data" notes and
//! time series.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axes::{Chart, DrawResult, Frame, clipper, ticks};
use crate::style::{DESC_PX, FONT, INFEASIBLE, LABEL_PX};

/// Splits `area` into a chart part and a colour-bar strip of `bar_px` on the right.
pub(crate) fn split_colorbar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    bar_px: u32,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let w = area.dim_in_pixel().0;
    area.split_horizontally(w.saturating_sub(bar_px) as i32)
}

/// Whether a colour bar has the grey "n/a" box of infeasible cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Swatch {
    /// With the box (the field has infeasible cells).
    Infeasible,
    /// Without.
    None,
}

/// Draws a vertical colour bar for `range` (drawn with `color`) in `area`,
/// aligned with a neighbouring chart that uses the same `frame.top` and
/// `frame.x_labels`. With [`Swatch::Infeasible`], adds a grey "n/a" box beneath.
pub(crate) fn draw_colorbar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    frame: Frame,
    range: Range<f64>,
    label: &str,
    color: &dyn Fn(f64) -> RGBColor,
    swatch: Swatch,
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
    if swatch == Swatch::Infeasible {
        draw_infeasible_swatch(area, &chart)?;
    }
    Ok(())
}

/// The grey "n/a" box beneath a colour bar's `chart` in `area`.
fn draw_infeasible_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart<'_, DB>,
) -> DrawResult<DB> {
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
    area.draw(&Text::new("n/a", (xs.end - ox + 6, y0), (FONT, LABEL_PX)))
}

/// Writes `what` (e.g. "no data") in the middle of an area.
pub(crate) fn draw_no_data<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    what: &str,
) -> DrawResult<DB> {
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

/// Draws a time series on a strip: a line, or markers for a single sample.
pub(crate) fn plot_series<DB: DrawingBackend>(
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
