//! A grid of generic 2-D map slices with colour bars: [`plot_heatmaps`].

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::axes::{DrawResult, Frame, axis_range, build_chart, cell_edges, finite_bounds, ticks};
use crate::error::{PlotError, bad, check_grid};
use crate::field::draw_cells;
use crate::panels::{Swatch, draw_colorbar, split_colorbar};
use crate::style::{DESC_PX, FONT, INFEASIBLE, LABEL_PX, WIDTH, panel_font, viridis};
use crate::write::{Figure, write_figure};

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

/// Validated maps laid out in `cols` columns.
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
            check_map(k, m)?;
        }
        let cols = match maps.len() {
            1 => 1,
            2 | 4 => 2,
            _ => 3,
        };
        Ok(Self { maps, cols })
    }

    /// Size of one panel \[px\].
    fn cell_px(&self) -> (u32, u32) {
        let w = WIDTH / self.cols as u32;
        let h = match self.cols {
            1 => 720,
            2 => 560,
            _ => 410,
        };
        (w, h)
    }

    /// One panel: the map's cells, a frame and the colour bar.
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
        let swatch = if m.values.iter().any(|v| v.is_nan()) {
            Swatch::Infeasible
        } else {
            Swatch::None
        };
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
        draw_colorbar(&bar, frame, vr, &m.value_label, &color, swatch)
    }
}

/// Checks map `k`: its grids, the number of values and that none is ±∞.
fn check_map(k: usize, m: &Heatmap) -> Result<(), PlotError> {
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
    Ok(())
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
    use crate::testdata::{check_outputs, expect_bad, heatmap};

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
}
