//! An allocation-free adaptive Dormand–Prince 5(4) integrator over fixed-size
//! state arrays.
//!
//! Solves `dy/dt = f(t, y)` for `y: [f64; N]` with the embedded 5(4) pair of
//! Dormand and Prince (Hairer, Nørsett & Wanner, *Solving ODEs I*, II.5), the
//! first-same-as-last property within one [`Dopri5::integrate`] call, and a PI
//! step-size controller (Hairer & Wanner II.4, β = 0.04). The error of each
//! component is scaled by `atol[i] + rtol·max(|y_i|, |y_new,i|)`; a component
//! with `atol = f64::INFINITY` is not error-controlled (use it for pure
//! quadratures such as an energy ledger).
//!
//! ```
//! use capsimo_plant::ode::Dopri5;
//! let mut solver = Dopri5::<1>::new(1e-8, [1e-10]);
//! let mut y = [1.0];
//! solver.integrate(|_t, y, dy| dy[0] = -y[0], 0.0, &mut y, 2.0).unwrap();
//! assert!((y[0] - (-2.0f64).exp()).abs() < 1e-7);
//! ```

/// Why an integration failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OdeError {
    /// The step size fell below the minimum step at time `t_s`.
    #[error("step size {h_s:e} s below the minimum at t = {t_s} s")]
    StepSizeTooSmall {
        /// Time of the failure, s.
        t_s: f64,
        /// The rejected step, s.
        h_s: f64,
    },
    /// More than the allowed number of steps in one call.
    #[error("more than {max_steps} steps between t = {t0_s} s and t = {t1_s} s")]
    TooManySteps {
        /// Start of the interval, s.
        t0_s: f64,
        /// End of the interval, s.
        t1_s: f64,
        /// The step budget.
        max_steps: usize,
    },
    /// The right-hand side returned a non-finite value.
    #[error("non-finite derivative or state at t = {t_s} s")]
    NonFinite {
        /// Time of the failure, s.
        t_s: f64,
    },
}

/// Counters of one or more integrations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OdeStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

// Dormand–Prince 5(4) tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error coefficients: b (5th order) minus b* (4th order).
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// The adaptive Dormand–Prince 5(4) solver for `N` states.
///
/// It keeps the last accepted step size between calls, so that a sequence of
/// short intervals (a plant stepped by its controller ticks) starts each one
/// with a good step.
#[derive(Clone, Debug)]
pub struct Dopri5<const N: usize> {
    /// Relative tolerance, 1.
    pub rtol: f64,
    /// Absolute tolerance per component, in the component's unit
    /// (`f64::INFINITY`: not error-controlled).
    pub atol: [f64; N],
    /// Largest step, s.
    pub h_max: f64,
    /// Smallest step before [`OdeError::StepSizeTooSmall`], s.
    pub h_min: f64,
    /// Step budget per [`Dopri5::integrate`] call.
    pub max_steps: usize,
    h: f64,
    err_old: f64,
    stats: OdeStats,
}

impl<const N: usize> Dopri5<N> {
    /// A solver with the given tolerances, `h_max = ∞`, `h_min = 1e-12 s`,
    /// 100 000 steps per call.
    pub fn new(rtol: f64, atol: [f64; N]) -> Self {
        Dopri5 {
            rtol,
            atol,
            h_max: f64::INFINITY,
            h_min: 1e-12,
            max_steps: 100_000,
            h: 0.0,
            err_old: 1e-4,
            stats: OdeStats::default(),
        }
    }

    /// Counters accumulated since creation or [`Dopri5::reset`].
    pub fn stats(&self) -> OdeStats {
        self.stats
    }

    /// Forgets the remembered step size and the counters.
    pub fn reset(&mut self) {
        self.h = 0.0;
        self.err_old = 1e-4;
        self.stats = OdeStats::default();
    }

    /// One explicit step of size `h` from `(t, y)`, given `k1 = f(t, y)`
    /// (the state and its derivative, `from`). Writes the 5th-order solution
    /// `y_new` and `k7 = f(t+h, y_new)` to `to` and returns the scaled error
    /// norm (RMS over controlled components).
    fn step<F: FnMut(f64, &[f64; N], &mut [f64; N])>(
        &mut self,
        f: &mut F,
        (t, h): (f64, f64),
        (y, k1): (&[f64; N], &[f64; N]),
        (y_new, k7): (&mut [f64; N], &mut [f64; N]),
    ) -> f64 {
        let mut k2 = [0.0; N];
        let mut k3 = [0.0; N];
        let mut k4 = [0.0; N];
        let mut k5 = [0.0; N];
        let mut k6 = [0.0; N];
        let mut tmp = [0.0; N];
        for i in 0..N {
            tmp[i] = y[i] + h * A21 * k1[i];
        }
        f(t + C2 * h, &tmp, &mut k2);
        for i in 0..N {
            tmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        f(t + C3 * h, &tmp, &mut k3);
        for i in 0..N {
            tmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        f(t + C4 * h, &tmp, &mut k4);
        for i in 0..N {
            tmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        f(t + C5 * h, &tmp, &mut k5);
        for i in 0..N {
            tmp[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        f(t + h, &tmp, &mut k6);
        for i in 0..N {
            y_new[i] = y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
        }
        f(t + h, y_new, k7);
        self.stats.evaluations += 6;
        let mut sum = 0.0;
        let mut count = 0usize;
        for i in 0..N {
            if !self.atol[i].is_finite() {
                continue;
            }
            let err =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let scale = self.atol[i] + self.rtol * y[i].abs().max(y_new[i].abs());
            sum += (err / scale).powi(2);
            count += 1;
        }
        if count == 0 {
            0.0
        } else {
            (sum / count as f64).sqrt()
        }
    }

    /// Integrates `y` from `t0` to `t1 > t0` in place with step control.
    /// `f(t, y, dy)` writes the derivative into `dy`; it must be smooth over
    /// the interval (put discontinuities at interval boundaries).
    pub fn integrate<F: FnMut(f64, &[f64; N], &mut [f64; N])>(
        &mut self,
        mut f: F,
        t0: f64,
        y: &mut [f64; N],
        t1: f64,
    ) -> Result<OdeStats, OdeError> {
        let before = self.stats;
        let span = t1 - t0;
        if span <= 0.0 {
            return Ok(OdeStats::default());
        }
        let mut k1 = [0.0; N];
        f(t0, y, &mut k1);
        self.stats.evaluations += 1;
        let mut h = if self.h > 0.0 {
            self.h
        } else {
            (span * 0.1).min(0.01)
        };
        h = h.min(self.h_max);
        let mut t = t0;
        let mut y_new = [0.0; N];
        let mut k7 = [0.0; N];
        let mut steps = 0usize;
        let mut rejected_last = false;
        loop {
            let remaining = t1 - t;
            // Stretch a step by up to 10 % to land on t1 rather than leave a sliver.
            let last = h >= remaining * 0.999_999 || h * 1.1 >= remaining;
            let h_try = if last { remaining } else { h };
            let err = self.step(&mut f, (t, h_try), (y, &k1), (&mut y_new, &mut k7));
            steps += 1;
            if steps > self.max_steps {
                return Err(OdeError::TooManySteps {
                    t0_s: t0,
                    t1_s: t1,
                    max_steps: self.max_steps,
                });
            }
            if !err.is_finite() || y_new.iter().any(|v| !v.is_finite()) {
                // Treat like a large error: shrink hard.
                self.stats.rejected += 1;
                h = h_try * 0.2;
                if h < self.h_min {
                    return Err(OdeError::NonFinite { t_s: t });
                }
                rejected_last = true;
                continue;
            }
            if err <= 1.0 {
                self.stats.accepted += 1;
                t = if last { t1 } else { t + h_try };
                *y = y_new;
                k1 = k7;
                // PI controller (Hairer & Wanner): fac = err^-alpha * err_old^beta.
                let beta = 0.04;
                let alpha = 0.2 - 0.75 * beta;
                let e = err.max(1e-10);
                let mut fac = 0.9 * e.powf(-alpha) * self.err_old.powf(beta);
                fac = fac.clamp(0.2, if rejected_last { 1.0 } else { 10.0 });
                self.err_old = e.max(1e-4);
                let h_next = (h_try * fac).min(self.h_max);
                // Remember the natural step, not a shortened last one.
                if !last || h_try >= h {
                    h = h_next;
                } else {
                    h = h.max(h_next).min(self.h_max);
                }
                rejected_last = false;
                if last {
                    self.h = h;
                    break;
                }
            } else {
                self.stats.rejected += 1;
                let fac = (0.9 * err.powf(-0.2)).clamp(0.2, 1.0);
                h = h_try * fac;
                rejected_last = true;
                if h < self.h_min {
                    return Err(OdeError::StepSizeTooSmall { t_s: t, h_s: h });
                }
            }
        }
        let s = self.stats;
        Ok(OdeStats {
            accepted: s.accepted - before.accepted,
            rejected: s.rejected - before.rejected,
            evaluations: s.evaluations - before.evaluations,
        })
    }

    /// Integrates from `t0` to `t1` with `n` equal steps and no error control
    /// (for convergence studies).
    pub fn integrate_fixed<F: FnMut(f64, &[f64; N], &mut [f64; N])>(
        &mut self,
        mut f: F,
        t0: f64,
        y: &mut [f64; N],
        t1: f64,
        n: usize,
    ) {
        let h = (t1 - t0) / n.max(1) as f64;
        let mut k1 = [0.0; N];
        let mut y_new = [0.0; N];
        let mut k7 = [0.0; N];
        f(t0, y, &mut k1);
        for j in 0..n.max(1) {
            let t = t0 + j as f64 * h;
            self.step(&mut f, (t, h), (y, &k1), (&mut y_new, &mut k7));
            *y = y_new;
            k1 = k7;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oscillator(_t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }

    #[test]
    fn exponential_decay_meets_tolerance() {
        for &tol in &[1e-4, 1e-6, 1e-8, 1e-10] {
            let mut s = Dopri5::<1>::new(tol, [tol]);
            let mut y = [1.0];
            s.integrate(|_t, y, dy| dy[0] = -0.7 * y[0], 0.0, &mut y, 5.0)
                .unwrap();
            let exact = (-3.5f64).exp();
            assert!(
                (y[0] - exact).abs() < 20.0 * tol,
                "tol {tol}: error {}",
                (y[0] - exact).abs()
            );
        }
    }

    #[test]
    fn oscillator_error_shrinks_with_tolerance_and_conserves_energy() {
        let mut last_err = f64::INFINITY;
        for &tol in &[1e-3, 1e-5, 1e-7, 1e-9] {
            let mut s = Dopri5::<2>::new(tol, [tol; 2]);
            let mut y = [1.0, 0.0];
            let t1 = 4.0 * std::f64::consts::PI;
            s.integrate(oscillator, 0.0, &mut y, t1).unwrap();
            let err = ((y[0] - 1.0).powi(2) + y[1].powi(2)).sqrt();
            assert!(err < last_err, "tol {tol}: {err} not below {last_err}");
            assert!(err < 200.0 * tol, "tol {tol}: {err}");
            last_err = err;
        }
    }

    #[test]
    fn fixed_steps_converge_at_fifth_order() {
        let mut s = Dopri5::<2>::new(1e-6, [1e-6; 2]);
        let err = |n: usize, s: &mut Dopri5<2>| {
            let mut y = [1.0, 0.0];
            s.integrate_fixed(oscillator, 0.0, &mut y, 2.0, n);
            ((y[0] - 2.0f64.cos()).powi(2) + (y[1] + 2.0f64.sin()).powi(2)).sqrt()
        };
        let e1 = err(20, &mut s);
        let e2 = err(40, &mut s);
        let order = (e1 / e2).log2();
        assert!((4.7..5.5).contains(&order), "observed order {order}");
    }

    #[test]
    fn uncontrolled_components_do_not_limit_steps() {
        let mut s = Dopri5::<2>::new(1e-6, [1e-8, f64::INFINITY]);
        let mut y = [1.0, 0.0];
        // y1 is a quadrature of y0.
        s.integrate(
            |_t, y, dy| {
                dy[0] = -y[0];
                dy[1] = y[0];
            },
            0.0,
            &mut y,
            3.0,
        )
        .unwrap();
        assert!((y[1] - (1.0 - (-3.0f64).exp())).abs() < 1e-6);
    }

    #[test]
    fn non_finite_rhs_is_an_error() {
        let mut s = Dopri5::<1>::new(1e-6, [1e-6]);
        let mut y = [1.0];
        let r = s.integrate(|_t, _y, dy| dy[0] = f64::NAN, 0.0, &mut y, 1.0);
        assert!(matches!(r, Err(OdeError::NonFinite { .. })));
    }

    #[test]
    fn remembered_step_carries_over_between_calls() {
        let mut s = Dopri5::<1>::new(1e-6, [1e-9]);
        let mut y = [1.0];
        let mut t = 0.0;
        for _ in 0..100 {
            s.integrate(|_t, y, dy| dy[0] = -y[0], t, &mut y, t + 0.05)
                .unwrap();
            t += 0.05;
        }
        assert!((y[0] - (-5.0f64).exp()).abs() < 1e-7);
        // One step per short interval once the step has grown.
        assert!(s.stats().accepted < 130, "{:?}", s.stats());
    }
}
