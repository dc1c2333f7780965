//! The series car's operating line: for each engine power the speed at
//! which the hot engine burns least fuel, within its full-load curve and
//! EM1's generating torque less a reserve ([`TORQUE_RESERVE`]).

use super::components::interp;
use super::params::{PlantKind, PlantParams};

/// Power steps of the operating line, 1.
const LINE_POWERS: usize = 41;
/// Speed steps searched for each power, 1.
const LINE_SPEEDS: usize = 200;
/// Share of the torque limit (full load, or EM1's generating torque) the
/// line uses where a speed within it gives the power, 1. Production
/// operating lines keep a reserve below full load (they stay out of
/// full-load enrichment and hold the speed through a load step); without
/// one, the line of this Willans engine, most efficient at full load, would
/// run on its full-load curve. Powers only the full limit gives use it.
pub(crate) const TORQUE_RESERVE: f64 = 0.95;

/// The engine's operating line: for each mechanical power the speed at
/// which the hot engine burns least fuel, within its full-load curve and
/// EM1's generating torque.
#[derive(Clone, Debug)]
pub(crate) struct OperatingLine {
    /// Engine brake powers, W (increasing from 0).
    power_w: Vec<f64>,
    /// Engine speed for each power, rad/s.
    speed_rad_s: Vec<f64>,
}

impl OperatingLine {
    /// The line of a series plant's engine and EM1 (`None` for other kinds).
    pub(crate) fn new(p: &PlantParams) -> Option<OperatingLine> {
        if p.kind != PlantKind::Series {
            return None;
        }
        let em1 = p.em1.as_ref()?;
        let e = &p.engine;
        let hot = e.friction_reference_temp_c;
        let (lo, hi) = (e.idle_speed_rad_s, e.max_speed_rad_s * 0.98);
        let speeds: Vec<f64> = (0..LINE_SPEEDS)
            .map(|i| lo + (hi - lo) * i as f64 / (LINE_SPEEDS - 1) as f64)
            .collect();
        let limit = |w: f64| e.max_brake_torque_nm(w, hot).min(em1.max_regen_nm(w));
        let p_max = speeds.iter().map(|&w| limit(w) * w).fold(0.0, f64::max);
        // The most efficient speed within `share` of the torque limit.
        let best_within = |pw: f64, share: f64| {
            speeds
                .iter()
                .filter(|&&w| pw / w <= share * limit(w))
                .map(|&w| (w, e.fuel_power_w(pw / w, e.friction_nm(w, hot), w)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
        };
        let mut power_w = Vec::with_capacity(LINE_POWERS);
        let mut speed_rad_s = Vec::with_capacity(LINE_POWERS);
        for k in 0..LINE_POWERS {
            let pw = p_max * k as f64 / (LINE_POWERS - 1) as f64;
            // Powers beyond the reserve's reach (the top of the line) use
            // the full limit: the car's peak power stays available.
            let best = best_within(pw, TORQUE_RESERVE).or_else(|| best_within(pw, 1.0));
            if let Some((w, _)) = best {
                power_w.push(pw);
                speed_rad_s.push(w);
            }
        }
        Some(OperatingLine {
            power_w,
            speed_rad_s,
        })
    }

    /// The highest power on the line, W.
    pub(crate) fn max_power_w(&self) -> f64 {
        self.power_w.last().copied().unwrap_or(0.0)
    }

    /// The speed for engine power `p_w` (W), rad/s.
    pub(crate) fn speed_rad_s(&self, p_w: f64) -> f64 {
        interp(&self.power_w, &self.speed_rad_s, p_w)
    }
}
