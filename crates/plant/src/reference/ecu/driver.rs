//! The driver of the reference plants: PI on the speed error with feedforward
//! of the road load and of the filtered change of `v_dem`.

use super::Ecu;
use crate::contract::PlantInputs;
use crate::reference::dynamics::Model;

impl Ecu {
    pub(super) fn push_v_dem(&mut self, v_dem: f64) {
        let n = self.v_dem_hist.len();
        if self.v_dem_count < n {
            // Not full yet: the oldest sample stays at index 0.
            self.v_dem_hist[self.v_dem_count] = v_dem;
        } else {
            self.v_dem_hist[self.v_dem_count % n] = v_dem;
        }
        self.v_dem_count += 1;
    }

    /// The driver: wheel force demand, N.
    pub(super) fn driver(&mut self, m: &Model, v: f64, inp: &PlantInputs, dt: f64) -> f64 {
        let d = &m.p.driver;
        // Feedforward acceleration over the last ticks, so that a reference
        // refreshed slower than the ECU (a staircase) gives a smooth estimate.
        let n = self.v_dem_hist.len();
        let oldest = if self.v_dem_count < n {
            self.v_dem_hist[0]
        } else {
            self.v_dem_hist[self.v_dem_count % n]
        };
        let span = self.v_dem_count.min(n);
        let raw = if span == 0 {
            0.0
        } else {
            (inp.v_dem_mps - oldest) / (span as f64 * dt)
        };
        self.push_v_dem(inp.v_dem_mps);
        let alpha = dt / (dt + d.feedforward_filter_s);
        self.a_ff += alpha * (raw - self.a_ff);
        if inp.v_dem_mps < 0.01 && v < 0.3 {
            self.integ_n = 0.0;
            self.a_ff = 0.0;
            return -d.hold_force_n;
        }
        let e = inp.v_dem_mps - v;
        let winding_up = (self.sat_pos && e > 0.0) || (self.sat_neg && e < 0.0);
        if !winding_up {
            self.integ_n = (self.integ_n + d.ki_per_s2 * m.m_eq * e * dt)
                .clamp(-d.integrator_limit_n, d.integrator_limit_n);
        }
        let f_ff = m.m_eq * self.a_ff + m.p.vehicle.road_load_n(inp.v_dem_mps, inp.slope_rad);
        f_ff + d.kp_per_s * m.m_eq * e + self.integ_n
    }
}
