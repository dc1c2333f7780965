//! Equilibrium (steady-state) detection on signals sampled at a fixed step.
//!
//! A simulation has settled at time `t` when, over the window `[t − W, t]`,
//! every watched signal `s_i` with scale `σ_i` satisfies
//! `max − min ≤ range_tol·σ_i` and `|slope| ≤ deriv_tol·σ_i` (least-squares
//! slope over the window), and `t ≥ min_time`. Because the whole window must
//! satisfy the range test, the condition is "held over a window". For a
//! first-order signal `x∞ + A·e^{−t/τ}` the residual at detection is at most
//! `max(range_tol, τ·deriv_tol)·σ`, and detection comes at most one window
//! (plus a sample) after the signal enters the band `range_tol·σ/2` with
//! slope below `deriv_tol·σ` (see the tests).

use serde::{Deserialize, Serialize};

/// Tolerances of the detector (dimensionless multiples of each signal's scale).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// Sampling step of the observations, s.
    pub dt_s: f64,
    /// Window over which the conditions must hold, s.
    pub window_s: f64,
    /// Allowed range (max − min) over the window, in signal scales.
    pub range_tol: f64,
    /// Allowed least-squares slope over the window, in signal scales per second, 1/s.
    pub deriv_tol_per_s: f64,
    /// Earliest detection after a point starts, s.
    pub min_time_s: f64,
    /// Cap: a point still moving after this long is reported unsettled, s.
    pub max_time_s: f64,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            dt_s: 0.1,
            window_s: 1.5,
            range_tol: 0.01,
            deriv_tol_per_s: 0.01,
            min_time_s: 0.5,
            max_time_s: 120.0,
        }
    }
}

/// What the detector concluded after a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// Still moving; the index of the first watched signal that failed a test.
    Moving(usize),
    /// Settled: every condition held over the window.
    Settled,
    /// The cap was reached; the index of a signal that was still moving.
    Capped(usize),
}

/// Detects when a set of sampled signals has settled. Reusable: call
/// [`EquilibriumDetector::restart`] for each new operating point.
#[derive(Clone, Debug)]
pub struct EquilibriumDetector {
    config: DetectorConfig,
    scales: Vec<f64>,
    window: usize,
    /// Ring buffer, `window` samples × signals.
    buffer: Vec<f64>,
    count: usize,
    head: usize,
    t0: f64,
    t: f64,
}

impl EquilibriumDetector {
    /// A detector for signals with the given scales (their units; > 0).
    pub fn new(config: DetectorConfig, scales: &[f64]) -> Self {
        let window = ((config.window_s / config.dt_s).round() as usize).max(2) + 1;
        EquilibriumDetector {
            config,
            scales: scales.to_vec(),
            window,
            buffer: vec![0.0; window * scales.len()],
            count: 0,
            head: 0,
            t0: 0.0,
            t: 0.0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Forget the history: a new operating point starts at time `t_s`.
    pub fn restart(&mut self, t_s: f64) {
        self.count = 0;
        self.head = 0;
        self.t0 = t_s;
        self.t = t_s;
    }

    /// Time since the last restart, s.
    pub fn elapsed_s(&self) -> f64 {
        self.t - self.t0
    }

    /// Value of signal `i` `lag` samples ago (0 = latest), if recorded.
    pub fn past(&self, i: usize, lag: usize) -> Option<f64> {
        if lag >= self.count.min(self.window) {
            return None;
        }
        let row = (self.head + self.window - 1 - lag) % self.window;
        Some(self.buffer[row * self.scales.len() + i])
    }

    /// Record the sample `values` (one per signal) taken at time `t_s` and judge.
    pub fn push(&mut self, t_s: f64, values: &[f64]) -> Verdict {
        let m = self.scales.len();
        self.t = t_s;
        self.buffer[self.head * m..(self.head + 1) * m].copy_from_slice(&values[..m]);
        self.head = (self.head + 1) % self.window;
        self.count += 1;
        let verdict = self.judge();
        match verdict {
            Verdict::Moving(i) if self.elapsed_s() >= self.config.max_time_s - 1e-9 => {
                Verdict::Capped(i)
            }
            v => v,
        }
    }

    fn judge(&self) -> Verdict {
        if self.count < self.window {
            return Verdict::Moving(0);
        }
        let n = self.window;
        let dt = self.config.dt_s;
        // Least-squares slope over equally spaced samples: Σ (k − k̄)·y_k / Σ (k − k̄)².
        let kbar = (n - 1) as f64 / 2.0;
        let denom: f64 = (0..n).map(|k| (k as f64 - kbar).powi(2)).sum::<f64>() * dt;
        let m = self.scales.len();
        for (i, &scale) in self.scales.iter().enumerate() {
            if scale == f64::INFINITY {
                continue; // not watched (it may even be NaN: an unreported output)
            }
            let (mut lo, mut hi, mut num) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
            for k in 0..n {
                let row = (self.head + k) % n; // oldest first
                let y = self.buffer[row * m + i];
                lo = lo.min(y);
                hi = hi.max(y);
                num += (k as f64 - kbar) * y;
            }
            let slope = num / denom;
            if !(hi - lo <= self.config.range_tol * scale
                && slope.abs() <= self.config.deriv_tol_per_s * scale)
            {
                return Verdict::Moving(i);
            }
        }
        if self.elapsed_s() + 1e-9 < self.config.min_time_s {
            return Verdict::Moving(0);
        }
        Verdict::Settled
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs the detector on `f(t)` and returns the detection time.
    fn detect(config: DetectorConfig, scale: f64, f: impl Fn(f64) -> f64) -> Option<f64> {
        let mut d = EquilibriumDetector::new(config, &[scale]);
        d.restart(0.0);
        let mut t = 0.0;
        loop {
            match d.push(t, &[f(t)]) {
                Verdict::Settled => return Some(t),
                Verdict::Capped(_) => return None,
                Verdict::Moving(_) => t += config.dt_s,
            }
        }
    }

    /// Earliest time after which `f` stays within `band` of `x_inf` and
    /// `|f'|` below `slope` (found on a fine grid).
    fn true_settling(f: impl Fn(f64) -> f64, x_inf: f64, band: f64, slope: f64) -> f64 {
        let h = 1e-3;
        let mut last_bad = 0.0;
        let mut t = 0.0;
        while t < 200.0 {
            let d = (f(t + h) - f(t - h)) / (2.0 * h);
            if (f(t) - x_inf).abs() > band || d.abs() > slope {
                last_bad = t;
            }
            t += h;
        }
        last_bad
    }

    #[test]
    fn first_order_detection_delay_is_bounded() {
        let c = DetectorConfig::default();
        for tau in [0.3, 1.0, 3.0, 8.0] {
            let f = |t: f64| 5.0 - 4.0 * (-t / tau).exp();
            let t_det = detect(c, 1.0, f).unwrap();
            let t_true = true_settling(f, 5.0, c.range_tol / 2.0, c.deriv_tol_per_s);
            assert!(
                t_det <= t_true + c.window_s + 2.0 * c.dt_s,
                "tau {tau}: {t_det} vs {t_true}"
            );
            // Not too early: the residual is within the documented bound.
            let resid = (f(t_det) - 5.0).abs();
            assert!(
                resid <= c.range_tol.max(tau * c.deriv_tol_per_s) * 1.0 + 1e-12,
                "tau {tau}: {resid}"
            );
        }
    }

    #[test]
    fn second_order_underdamped_waits_for_the_ringing() {
        let c = DetectorConfig::default();
        let (wn, zeta) = (2.0_f64, 0.2_f64);
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let f = |t: f64| {
            1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin())
        };
        let t_det = detect(c, 1.0, f).unwrap();
        let t_true = true_settling(f, 1.0, c.range_tol / 2.0, c.deriv_tol_per_s);
        assert!(t_det >= t_true - c.window_s, "{t_det} vs {t_true}");
        assert!(
            t_det <= t_true + c.window_s + 2.0 * c.dt_s,
            "{t_det} vs {t_true}"
        );
        assert!((f(t_det) - 1.0).abs() <= c.range_tol);
    }

    #[test]
    fn a_ramp_never_settles_and_is_capped() {
        let c = DetectorConfig {
            max_time_s: 10.0,
            ..Default::default()
        };
        assert_eq!(detect(c, 1.0, |t| 0.1 * t), None);
    }

    #[test]
    fn reports_the_moving_signal() {
        let c = DetectorConfig::default();
        let mut d = EquilibriumDetector::new(c, &[1.0, 1.0]);
        d.restart(0.0);
        let mut last = Verdict::Settled;
        for k in 0..40 {
            let t = k as f64 * c.dt_s;
            last = d.push(t, &[1.0, t]);
        }
        assert_eq!(last, Verdict::Moving(1));
        assert!((d.past(1, 0).unwrap() - 39.0 * c.dt_s).abs() < 1e-9);
        assert!((d.past(1, 1).unwrap() - 38.0 * c.dt_s).abs() < 1e-9);
    }
}
