//! Axes shared by every figure: ranges that always draw, tick steps and
//! labels, grid cell edges, and the chart panel with its layout and clipping.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

// ---------------------------------------------------------------------------
// Ranges
// ---------------------------------------------------------------------------

/// Min and max of the finite values, if any.
pub(crate) fn finite_bounds(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// The smallest interval holding both (either may be missing).
pub(crate) fn union(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    match (a, b) {
        (Some((a0, a1)), Some((b0, b1))) => Some((a0.min(b0), a1.max(b1))),
        (x, None) | (None, x) => x,
    }
}

/// A drawable axis range: `[lo, hi]` padded by `pad` of its width on each side,
/// widened around its centre to at least `min_width` (so constant data plots)
/// and never empty, infinite or NaN.
pub(crate) fn axis_range(bounds: Option<(f64, f64)>, pad: f64, min_width: f64) -> Range<f64> {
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
pub(crate) fn cell_edges(nodes: &[f64]) -> Vec<f64> {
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
pub(crate) fn field_extent(nodes: &[f64]) -> (f64, f64) {
    match nodes {
        [] => (0.0, 1.0),
        [_] => {
            let e = cell_edges(nodes);
            (e[0], e[1])
        }
        [first, .., last] => (*first, *last),
    }
}

// ---------------------------------------------------------------------------
// Ticks and number formatting
// ---------------------------------------------------------------------------

/// A "nice" step (1, 2, 2.5 or 5 × 10^k) giving about `target` intervals over `span`.
pub(crate) fn nice_step(span: f64, target: f64) -> f64 {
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
pub(crate) fn tick_step(range: &Range<f64>, max_points: usize) -> f64 {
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
pub(crate) fn ticks(range: &Range<f64>, max_points: usize) -> impl Fn(&f64) -> String + use<> {
    let step = tick_step(range, max_points);
    move |v: &f64| tick_label(*v, step)
}

/// Formats `v` with the fewest decimals that represent `step` exactly
/// (step 0.25 → 2 decimals, 5 → none); never prints "-0".
pub(crate) fn tick_label(v: f64, step: f64) -> String {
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

/// A number for a title: no decimals when whole, else one (87.5).
pub(crate) fn fmt_number(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

// ---------------------------------------------------------------------------
// Chart panels
// ---------------------------------------------------------------------------

/// What drawing on a backend `DB` returns.
pub(crate) type DrawResult<DB> =
    Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A chart with two linear `f64` axes.
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Layout of one chart panel \[px\].
#[derive(Clone, Copy)]
pub(crate) struct Frame {
    /// Height of the x-label area (0 = no x labels).
    pub x_labels: u32,
    /// Width of the y-label area.
    pub y_labels: u32,
    /// Margin above the plotting area.
    pub top: u32,
    /// Margin right of the plotting area.
    pub right: u32,
}

/// A chart over `x` × `y` in `area`, laid out by `frame`.
pub(crate) fn build_chart<'a, DB: DrawingBackend>(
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

/// Maps points into `[start - span, end + span]` of both ranges, so that an
/// outlier far outside a chart cannot overflow plotters' pixel arithmetic
/// (what is clipped lies outside the plotting area anyway).
pub(crate) fn clipper(x: &Range<f64>, y: &Range<f64>) -> impl Fn((f64, f64)) -> (f64, f64) + use<> {
    let bound = |r: &Range<f64>| {
        let span = r.end - r.start;
        (r.start - span, r.end + span)
    };
    let ((x0, x1), (y0, y1)) = (bound(x), bound(y));
    move |(a, b)| (a.clamp(x0, x1), b.clamp(y0, y1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_ranges_always_draw() {
        assert_eq!(axis_range(Some((2.0, 2.0)), 0.1, 1.0), 1.5..2.5);
        assert_eq!(axis_range(None, 0.0, 1.0), 0.0..1.0);
        let wide = axis_range(Some((f64::MIN, f64::MAX)), 0.1, 1.0);
        assert!((wide.end - wide.start).is_finite() && wide.end > wide.start);
        assert_eq!(axis_range(Some((f64::NAN, 1.0)), 0.0, 1.0), 0.0..1.0);
        assert_eq!(finite_bounds([3.0, f64::NAN, -1.0]), Some((-1.0, 3.0)));
        assert_eq!(union(None, Some((0.0, 1.0))), Some((0.0, 1.0)));
    }

    #[test]
    fn cells_reach_half_way_to_the_neighbours() {
        assert_eq!(cell_edges(&[0.0, 1.0, 3.0]), [-0.5, 0.5, 2.0, 4.0]);
        assert_eq!(cell_edges(&[10.0]), [9.5, 10.5]);
        assert_eq!(field_extent(&[10.0]), (9.5, 10.5));
        assert_eq!(field_extent(&[1.0, 2.0, 5.0]), (1.0, 5.0));
    }

    #[test]
    fn ticks_match_plotters_and_print_the_needed_decimals() {
        assert_eq!(nice_step(50.0, 8.0), 5.0);
        assert_eq!(tick_step(&(0.384..0.616), 5), 0.05);
        assert_eq!(tick_step(&(0.0..1180.0), 12), 100.0);
        assert_eq!(tick_step(&(-0.4..6.4), 4), 2.0);
        assert_eq!(tick_label(-0.0001, 10.0), "0");
        assert_eq!(tick_label(0.5, 0.05), "0.50");
        assert_eq!(tick_label(0.45, 0.025), "0.450");
        assert_eq!(fmt_number(100.0), "100");
        assert_eq!(fmt_number(87.5), "87.5");
    }

    #[test]
    fn the_clipper_keeps_outliers_near_the_chart() {
        let clip = clipper(&(0.0..10.0), &(-1.0..1.0));
        assert_eq!(clip((1e300, -1e300)), (20.0, -3.0));
        assert_eq!(clip((5.0, 0.5)), (5.0, 0.5));
    }
}
