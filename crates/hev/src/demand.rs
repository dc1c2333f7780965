//! The demand of a cycle: what the wheels need in each sample interval, from
//! the forward simulation of the dynamic plant with its own controller
//! (paper Section 2.3).

use capsimo_plant::{Cycle, CycleRun};
use capsimo_qsmodel::{STANDSTILL_MPS, SampleDemand};

/// The demand at each sample interval `k = 0..N`.
#[derive(Clone, Debug, PartialEq)]
pub struct Demand {
    /// Vehicle speed over each interval, m/s.
    pub v_mps: Vec<f64>,
    /// Traction force at the wheels over each interval, N.
    pub f_n: Vec<f64>,
    /// Step h, s.
    pub h_s: f64,
}

impl Demand {
    /// The per-interval demand of a forward simulation `run` of `cycle`:
    /// interval means (trapezoid) of the dynamic model's true speed and
    /// force. Intervals the cycle stands still over, and intervals slower
    /// than [`STANDSTILL_MPS`], need no force.
    pub fn from_run(run: &CycleRun, cycle: &Cycle) -> Demand {
        let v: Vec<f64> = run.samples.iter().map(|o| o.v_veh_mps).collect();
        let force: Vec<f64> = run.samples.iter().map(|o| o.f_veh_n).collect();
        let n = v.len().saturating_sub(1);
        let speed = cycle.speed_mps();
        let mut demand = Demand {
            v_mps: Vec::with_capacity(n),
            f_n: Vec::with_capacity(n),
            h_s: cycle.time_s()[1] - cycle.time_s()[0],
        };
        for k in 0..n {
            let vm = 0.5 * (v[k] + v[k + 1]);
            let standing = speed[k] == 0.0 && speed[k + 1] == 0.0;
            demand.v_mps.push(if standing { 0.0 } else { vm });
            demand.f_n.push(if standing || vm < STANDSTILL_MPS {
                0.0
            } else {
                0.5 * (force[k] + force[k + 1])
            });
        }
        demand
    }

    /// Number of sample intervals N.
    pub fn len(&self) -> usize {
        self.v_mps.len()
    }

    /// Whether there is no interval.
    pub fn is_empty(&self) -> bool {
        self.v_mps.is_empty()
    }

    /// The demand of interval `k` (`None` beyond the end).
    pub fn sample(&self, k: usize) -> Option<SampleDemand> {
        Some(SampleDemand {
            v_mps: *self.v_mps.get(k)?,
            f_veh_n: *self.f_n.get(k)?,
        })
    }

    /// Distance driven, m (the interval speeds times the step).
    pub fn distance_m(&self) -> f64 {
        self.v_mps.iter().sum::<f64>() * self.h_s
    }
}
