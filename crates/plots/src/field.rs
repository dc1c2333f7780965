//! Fields on a grid: flat cells, smoothly interpolated fields and iso-lines
//! (marching squares).

use std::ops::Range;

use plotters::prelude::*;

use crate::axes::{Chart, DrawResult, cell_edges, clipper};

/// A line segment between two points (in chart coordinates).
pub(crate) type Segment = ((f64, f64), (f64, f64));

/// Draws the cells of a row-major field `values[ix * ny + iy]` on `chart`,
/// NaN cells in `nan` (or skipped when `None`).
pub(crate) fn draw_cells<DB: DrawingBackend>(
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

/// Draws a node-based field smoothly: each grid cell between four nodes is
/// split into sub-cells coloured by bilinear interpolation of the non-NaN
/// corners. Where `y_max(x)` is known (e.g. the full-load torque), sub-cells
/// are drawn exactly up to it; elsewhere a sub-cell whose nearest corner is
/// NaN stays blank, so the feasible boundary is traced at sub-cell
/// resolution. A grid with a single node along an axis falls back to
/// [`draw_cells`].
pub(crate) fn draw_field<DB: DrawingBackend>(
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
            let cell = GridCell {
                x: (x[i], x[i + 1]),
                y: (y[j], y[j + 1]),
                corners: [at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)],
            };
            if cell.corners.iter().all(|v| v.is_nan()) {
                continue;
            }
            for a in 0..sx {
                for b in 0..sy {
                    if let Some(([p0, p1], v)) = cell.sub_cell((a, sx), (b, sy), y_max) {
                        rects.push(Rectangle::new([clip(p0), clip(p1)], color(v).filled()));
                    }
                }
            }
        }
    }
    chart.draw_series(rects)?;
    Ok(())
}

/// One cell of a node-based field: its extent and its corner values
/// `[(x0, y0), (x1, y0), (x0, y1), (x1, y1)]` (NaN = infeasible).
struct GridCell {
    x: (f64, f64),
    y: (f64, f64),
    corners: [f64; 4],
}

impl GridCell {
    /// Sub-cell `a` of `sx` along x and `b` of `sy` along y: its two corners
    /// and its value (bilinear in the non-NaN corners at its centre), or
    /// `None` when it lies beyond `y_max` (or, where that is unknown, when
    /// its nearest corner is NaN).
    fn sub_cell(
        &self,
        (a, sx): (usize, usize),
        (b, sy): (usize, usize),
        y_max: &dyn Fn(f64) -> Option<f64>,
    ) -> Option<([(f64, f64); 2], f64)> {
        let (x0, x1) = self.x;
        let (y0, y1) = self.y;
        let fx = (a as f64 + 0.5) / sx as f64;
        let fy = (b as f64 + 0.5) / sy as f64;
        let xc = x0 + (x1 - x0) * fx;
        let yc = y0 + (y1 - y0) * fy;
        let nearest = usize::from(fx >= 0.5) + 2 * usize::from(fy >= 0.5);
        let feasible = match y_max(xc) {
            Some(limit) => yc <= limit,
            None => !self.corners[nearest].is_nan(),
        };
        if !feasible {
            return None;
        }
        let weights = [
            (1.0 - fx) * (1.0 - fy),
            fx * (1.0 - fy),
            (1.0 - fx) * fy,
            fx * fy,
        ];
        let (mut sum, mut wsum) = (0.0, 0.0);
        for (v, w) in self.corners.iter().zip(weights) {
            if !v.is_nan() {
                sum += v * w;
                wsum += w;
            }
        }
        let corner = |a: usize, b: usize| {
            (
                x0 + (x1 - x0) * a as f64 / sx as f64,
                y0 + (y1 - y0) * b as f64 / sy as f64,
            )
        };
        Some(([corner(a, b), corner(a + 1, b + 1)], sum / wsum))
    }
}

/// Marching squares: the segments of the iso-line `field == level` on the grid
/// x × y (row-major `[ix * ny + iy]`); cells with a NaN corner are skipped.
pub(crate) fn contour_segments(x: &[f64], y: &[f64], field: &[f64], level: f64) -> Vec<Segment> {
    let (nx, ny) = (x.len(), y.len());
    let mut out = Vec::new();
    if nx < 2 || ny < 2 {
        return out;
    }
    let at = |i: usize, j: usize| field[i * ny + j];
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
            cell_segments(&c, level, &mut out);
        }
    }
    out
}

/// The iso-line segments of one cell with counter-clockwise corners
/// `(x, y, value)`, appended to `out`.
fn cell_segments(c: &[(f64, f64, f64); 4], level: f64, out: &mut Vec<Segment>) {
    let lerp = |a: (f64, f64, f64), b: (f64, f64, f64)| {
        let f = if (b.2 - a.2).abs() > 0.0 {
            (level - a.2) / (b.2 - a.2)
        } else {
            0.5
        };
        (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
    };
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

/// Where to label an iso-line: the segment midpoint nearest the middle of the
/// chart's right half (a stable, usually uncluttered spot).
pub(crate) fn label_position(
    segs: &[Segment],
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_lines_enclose_a_peak() {
        // A square field with a single peak: the 0.5 iso-line encloses it.
        let x = [0.0, 1.0, 2.0];
        let f = [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(contour_segments(&x, &x, &f, 0.5).len(), 4);
        assert!(contour_segments(&x, &x, &f, 2.0).is_empty());
        // A NaN corner removes the cell around it.
        let mut holed = f;
        holed[0] = f64::NAN;
        assert_eq!(contour_segments(&x, &x, &holed, 0.5).len(), 3);
    }

    #[test]
    fn a_saddle_gives_two_segments_paired_by_the_centre() {
        let c = [
            (0.0, 0.0, 1.0),
            (1.0, 0.0, 0.0),
            (1.0, 1.0, 1.0),
            (0.0, 1.0, 0.0),
        ];
        let mut out = Vec::new();
        cell_segments(&c, 0.4, &mut out); // the centre (0.5) is above, like corner 0
        assert_eq!(out, [((0.6, 0.0), (0.0, 0.6)), ((1.0, 0.4), (0.4, 1.0))]);
    }

    #[test]
    fn sub_cells_stop_at_the_limit_and_skip_nan_corners() {
        let cell = GridCell {
            x: (0.0, 2.0),
            y: (0.0, 2.0),
            corners: [1.0, 1.0, f64::NAN, 3.0],
        };
        let none = |_: f64| None;
        let (rect, v) = cell.sub_cell((0, 2), (0, 2), &none).unwrap();
        assert_eq!(rect, [(0.0, 0.0), (1.0, 1.0)]);
        // Weights 9/16, 3/16, (3/16 on the NaN corner), 1/16.
        assert!((v - 0.9375 / 0.8125).abs() < 1e-12, "{v}");
        assert!(cell.sub_cell((0, 2), (1, 2), &none).is_none()); // nearest corner NaN
        // A known limit decides instead (the sub-cell centre is at y = 1.5).
        assert!(cell.sub_cell((0, 2), (1, 2), &|_| Some(1.6)).is_some());
        assert!(cell.sub_cell((1, 2), (0, 2), &|_| Some(0.4)).is_none());
    }
}
