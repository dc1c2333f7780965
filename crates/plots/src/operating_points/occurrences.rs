//! The occurrence panels under the efficiency field: a 2-D histogram of
//! each operating-point set on the field's axes.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{IceFigure, Legend, OperatingPoints};
use crate::axes::{DrawResult, Frame, axis_range, build_chart};
use crate::field::draw_cells;
use crate::panels::{Swatch, draw_colorbar, draw_no_data, split_colorbar};
use crate::style::{DESC_PX, FONT, LABEL_PX, count_ramp, panel_font};

/// Histogram bins along ω and τ.
const OCC_BINS: (usize, usize) = (40, 28);

impl IceFigure<'_, '_, '_> {
    /// One occurrence panel: the 2-D histogram of the set `p`.
    pub(super) fn draw_occurrences<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        p: &OperatingPoints<'_>,
    ) -> DrawResult<DB> {
        let area = area.titled(&format!("Occurrences: {}", p.label), panel_font())?;
        let (counts, max, (xe, ye)) = self.occurrences(p);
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
        let color = count_ramp(max.max(1.0));
        draw_cells(&mut chart, &xe, &ye, &counts, &color, None)?;
        self.draw_full_load(&mut chart, 2, Legend::None)?;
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
            Swatch::None,
        )
    }

    /// The histogram of `p` on [`OCC_BINS`] bins over the axes: counts
    /// (row-major, NaN where empty), the largest count, and the bin edges
    /// along ω \[rad/s\] and τ \[N·m\].
    fn occurrences(&self, p: &OperatingPoints<'_>) -> (Vec<f64>, f64, (Vec<f64>, Vec<f64>)) {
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
        let xe: Vec<f64> = (0..=nx)
            .map(|i| self.omega.start + i as f64 * bin_w)
            .collect();
        let ye: Vec<f64> = (0..=ny)
            .map(|j| self.torque.start + j as f64 * bin_t)
            .collect();
        (counts, max, (xe, ye))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::IceEfficiency;

    #[test]
    fn every_point_is_counted_once_and_empty_bins_are_nan() {
        let map = IceEfficiency {
            omega_rad_s: vec![0.0, 40.0],
            torque_nm: vec![0.0, 28.0],
            efficiency: vec![0.1, 0.2, 0.3, 0.4],
            full_load: vec![],
            coolant_temp_c: 90.0,
        };
        // Two points in the first bin, one on the upper corner (the last bin).
        let p = OperatingPoints {
            label: "p",
            omega_rad_s: &[0.2, 0.7, 40.0],
            torque_nm: &[0.5, 0.1, 28.0],
        };
        let fig = IceFigure::new(&map, std::slice::from_ref(&p)).unwrap();
        let (counts, max, (xe, ye)) = fig.occurrences(&p);
        let (nx, ny) = OCC_BINS;
        assert_eq!((xe.len(), ye.len()), (nx + 1, ny + 1));
        assert_eq!((xe[0], xe[nx], ye[0], ye[ny]), (0.0, 40.0, 0.0, 28.0));
        assert_eq!(max, 2.0);
        assert_eq!((counts[0], counts[nx * ny - 1]), (2.0, 1.0));
        assert_eq!(counts.iter().filter(|c| !c.is_nan()).count(), 2);
    }
}
