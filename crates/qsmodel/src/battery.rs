//! `f_bat`: the battery's soc rate over its terminal power, for plants that
//! report their battery power.
//!
//! Paper eq. 4 adds the soc rates of the auxiliaries, EM1 and EM2, each
//! measured with its part alone. A battery's resistive loss grows with the
//! square of its current, so when two parts run at once (a series car's
//! generator charging while EM2 drives) that sum counts a loss `2 R I₁ I₂`
//! that never happens. When the plant reports the electrical power at its
//! battery's terminals (an optional output of the contract), each map also
//! records its part's electrical power; the QS model adds the powers, and
//! `f_bat` turns their sum into one soc rate
//! ([`QsModel::soc_rate`](crate::QsModel::soc_rate)).
//!
//! `f_bat` is not simulated on its own (the contract has no battery-power
//! input): it is read off the equilibria the machine maps already hold. At
//! each soc node every feasible node of `f_EM1` and `f_EM2`, with the
//! auxiliary load added back, is a pair (terminal power, soc rate) of the
//! battery, as is the auxiliary load alone; sorted by power and resampled
//! onto a regular power axis they make one row of `f_bat`. Beyond the powers
//! measured at a soc (two machines drawing at once can exceed what either
//! drew alone) a row extrapolates linearly with the slope over the outermost
//! tenth of its measured range; the power axis spans half the measured
//! range again on each side, so that beyond it too the end cells continue
//! those lines.

use crate::error::QsError;
use crate::grid::{Axis, interp_extrapolate_spanned};

/// Nodes of `f_bat`'s power axis.
pub const POWER_NODES: usize = 257;

/// `f_bat(P_bat, soc) → soċ`: the battery's soc rate (1/s) at terminal
/// power `P_bat` (W, > 0 discharging) and soc (1); bilinear on a regular
/// grid, soc clamped to its axis, power extrapolated linearly beyond it.
#[derive(Clone, Debug, PartialEq)]
pub struct BatteryMap {
    soc: Axis,
    power: Axis,
    /// Soc rate, 1/s, row-major `[soc node][power node]`.
    dsoc: Vec<f64>,
}

impl BatteryMap {
    /// Names and units of the axes and the output (as saved to HDF5).
    pub const AXES: [(&'static str, &'static str); 2] = [("soc", "1"), ("p_bat", "W")];
    /// Name and unit of the output.
    pub const OUTPUT: (&'static str, &'static str) = ("dsoc_dt", "1/s");

    /// The map from its axes and row-major values (`soc.len() × power.len()`
    /// soc rates, 1/s, all finite).
    pub fn new(soc: Axis, power: Axis, dsoc: Vec<f64>) -> Result<BatteryMap, QsError> {
        if dsoc.len() != soc.len() * power.len() || power.len() < 2 {
            return Err(QsError::Format {
                message: format!(
                    "battery map: {} values for {} socs x {} powers (at least 2 powers)",
                    dsoc.len(),
                    soc.len(),
                    power.len()
                ),
            });
        }
        if let Some((k, v)) = dsoc.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(QsError::Format {
                message: format!("battery map: value [{k}] is {v}: expected a finite soc rate"),
            });
        }
        Ok(BatteryMap { soc, power, dsoc })
    }

    /// Builds `f_bat` from measured pairs (terminal power W, soc rate 1/s):
    /// `samples[i]` are those at the soc node `soc.node(i)`. `plant` names
    /// the plant in errors: a soc with fewer than two distinct powers, or
    /// whose soc rate rises with the power (the output's sign is reversed:
    /// discharging must lower the soc).
    pub fn from_samples(
        plant: &str,
        soc: Axis,
        samples: &[Vec<(f64, f64)>],
    ) -> Result<BatteryMap, QsError> {
        let problem = |problem: String| QsError::BatteryPower {
            plant: plant.to_string(),
            problem,
        };
        let rows: Vec<Vec<(f64, f64)>> = samples.iter().map(|s| merged(s)).collect();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (i, row) in rows.iter().enumerate() {
            let at = soc.node(i);
            let (Some(first), Some(last)) = (row.first(), row.last()) else {
                return Err(problem(format!("no settled machine point at soc {at}")));
            };
            if row.len() < 2 {
                return Err(problem(format!(
                    "one battery power only ({} W) at soc {at}: expected the machines to span a range",
                    first.0
                )));
            }
            if last.1 >= first.1 {
                return Err(problem(format!(
                    "at soc {at} the soc rate rises from {:e} 1/s at {} W to {:e} 1/s at {} W: \
                     expected the power > 0 discharging (the soc falling)",
                    first.1, first.0, last.1, last.0
                )));
            }
            lo = lo.min(first.0);
            hi = hi.max(last.0);
        }
        let margin = 0.5 * (hi - lo);
        let power = Axis::linspace(lo - margin, hi + margin, POWER_NODES)?;
        let nodes = power.nodes();
        let mut dsoc = Vec::with_capacity(rows.len() * nodes.len());
        for row in &rows {
            let (xs, ys): (Vec<f64>, Vec<f64>) = row.iter().copied().unzip();
            let span = 0.1 * (xs[xs.len() - 1] - xs[0]);
            dsoc.extend(
                nodes
                    .iter()
                    .map(|&p| interp_extrapolate_spanned(&xs, &ys, p, span)),
            );
        }
        BatteryMap::new(soc, power, dsoc)
    }

    /// The soc axis.
    pub fn soc_axis(&self) -> &Axis {
        &self.soc
    }

    /// The power axis, W.
    pub fn power_axis(&self) -> &Axis {
        &self.power
    }

    /// Soc rates, 1/s, row-major `[soc node][power node]`.
    pub fn values(&self) -> &[f64] {
        &self.dsoc
    }

    /// The soc rate (1/s) at terminal power `p_w` (W, > 0 discharging) and
    /// `soc` (1).
    #[inline]
    pub fn soc_rate(&self, p_w: f64, soc: f64) -> f64 {
        let n = self.power.len();
        let (i, f, _) = self.soc.locate(soc);
        let j = (i + 1).min(self.soc.len() - 1);
        let u = (p_w - self.power.start()) / self.power.step();
        let row = |r: usize| cell(&self.dsoc[r * n..][..n], u);
        (1.0 - f) * row(i) + f * row(j)
    }

    /// `f_bat` at one soc (1): a row blended between the soc nodes.
    pub fn curve(&self, soc: f64) -> BatteryCurve {
        let n = self.power.len();
        let (i, f, _) = self.soc.locate(soc);
        let j = (i + 1).min(self.soc.len() - 1);
        let (a, b) = (&self.dsoc[i * n..][..n], &self.dsoc[j * n..][..n]);
        BatteryCurve {
            start_w: self.power.start(),
            inv_step_per_w: 1.0 / self.power.step(),
            dsoc: a
                .iter()
                .zip(b)
                .map(|(a, b)| (1.0 - f) * a + f * b)
                .collect(),
        }
    }
}

/// `f_bat` at one soc: the soc rate over the terminal power, piecewise
/// linear on a regular power axis and extrapolated linearly beyond it.
#[derive(Clone, Debug, PartialEq)]
pub struct BatteryCurve {
    start_w: f64,
    inv_step_per_w: f64,
    dsoc: Vec<f64>,
}

impl BatteryCurve {
    /// The soc rate (1/s) at terminal power `p_w` (W, > 0 discharging); NaN
    /// for a NaN power.
    #[inline]
    pub fn soc_rate(&self, p_w: f64) -> f64 {
        cell(&self.dsoc, (p_w - self.start_w) * self.inv_step_per_w)
    }
}

/// Linear interpolation of the regular row `values` (at least 2) at the
/// fractional index `u`; the end cells extend beyond the row (linear
/// extrapolation). NaN for a NaN `u`.
#[inline]
fn cell(values: &[f64], u: f64) -> f64 {
    let last = values.len() - 2;
    let k = if u > 0.0 { (u as usize).min(last) } else { 0 };
    let (a, b) = (values[k], values[k + 1]);
    a + (u - k as f64) * (b - a)
}

/// The pairs sorted by power, non-finite ones dropped, powers closer than a
/// millionth of the range (plus 1 mW) merged into their mean.
fn merged(samples: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut s: Vec<(f64, f64)> = samples
        .iter()
        .copied()
        .filter(|(p, r)| p.is_finite() && r.is_finite())
        .collect();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let range = s.last().map_or(0.0, |l| l.0) - s.first().map_or(0.0, |f| f.0);
    let tol = 1e-6 * range + 1e-3;
    let mut out: Vec<(f64, f64, usize)> = Vec::with_capacity(s.len());
    for (p, r) in s {
        match out.last_mut() {
            Some(last) if p - last.0 / last.2 as f64 <= tol => {
                last.0 += p;
                last.1 += r;
                last.2 += 1;
            }
            _ => out.push((p, r, 1)),
        }
    }
    out.into_iter()
        .map(|(p, r, n)| (p / n as f64, r / n as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A resistive battery: open-circuit voltage `v` (V), resistance `r`
    /// (Ω), capacity `q` (C); soc rate at terminal power `p` (W).
    fn rint(v: f64, r: f64, q: f64, p: f64) -> f64 {
        let i = (v - (v * v - 4.0 * r * p).sqrt()) / (2.0 * r);
        -i / q
    }

    fn soc_axis() -> Axis {
        Axis::linspace(0.3, 0.7, 3).unwrap()
    }

    /// Pairs of a Rint battery whose voltage rises with soc, at powers from
    /// `lo` to `hi` W.
    fn samples(lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
        soc_axis()
            .nodes()
            .iter()
            .map(|&s| {
                (0..=160)
                    .map(|k| {
                        let p = lo + (hi - lo) * f64::from(k) / 160.0;
                        (p, rint(250.0 + 50.0 * s, 0.3, 18_000.0, p))
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn the_map_reproduces_the_battery_it_was_measured_on_and_adds_powers_not_rates() {
        let map = BatteryMap::from_samples("rint", soc_axis(), &samples(-30e3, 40e3)).unwrap();
        let exact = |p: f64, soc: f64| rint(250.0 + 50.0 * soc, 0.3, 18_000.0, p);
        // Linear in soc between the nodes, the battery is not: 1e-3 of the
        // largest rate (8e-3 1/s) is the interpolation's error there.
        for &(p, soc) in &[(-25e3, 0.3), (0.0, 0.5), (12e3, 0.7), (35e3, 0.45)] {
            let (got, want) = (map.soc_rate(p, soc), exact(p, soc));
            assert!(
                (got - want).abs() < 2e-3 * want.abs() + 1e-7,
                "{p} W, soc {soc}: {got} vs {want}"
            );
        }
        // A generator charging at 25 kW while a motor draws 25 kW: the
        // battery carries nothing; the sum of the two soc rates counts the
        // loss of both currents (about 5 kW, 1e-6 1/s).
        let composed = map.soc_rate(-25e3 + 25e3, 0.5);
        let summed = exact(-25e3, 0.5) + exact(25e3, 0.5);
        assert!(summed < -8e-7, "{summed}: the double-counted loss");
        assert!(
            composed.abs() < 0.05 * summed.abs(),
            "{composed} vs {summed}"
        );
    }

    #[test]
    fn beyond_the_measured_powers_the_map_extrapolates_linearly() {
        let map = BatteryMap::from_samples("rint", soc_axis(), &samples(-20e3, 20e3)).unwrap();
        let curve = map.curve(0.5);
        // The slope over the last tenth of the measured 40 kW, on the axis
        // (30 kW) and beyond it (60 kW).
        let exact = |p: f64| rint(275.0, 0.3, 18_000.0, p);
        let slope = (exact(20e3) - exact(16e3)) / 4e3;
        for p in [30e3, 60e3] {
            let (got, want) = (curve.soc_rate(p), exact(20e3) + slope * (p - 20e3));
            assert!(
                (got - want).abs() < 1e-9 * want.abs(),
                "{p} W: {got} vs {want}"
            );
        }
        assert!(curve.soc_rate(f64::NAN).is_nan());
    }

    #[test]
    fn a_reversed_power_sign_or_too_few_points_is_named() {
        let mut reversed = samples(-20e3, 20e3);
        for row in &mut reversed {
            for pair in row.iter_mut() {
                pair.0 = -pair.0;
            }
        }
        let e = BatteryMap::from_samples("car", soc_axis(), &reversed).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("car") && msg.contains("soc 0.3") && msg.contains("> 0 discharging"),
            "{msg}"
        );
        let mut one = samples(-20e3, 20e3);
        one[1] = vec![(5e3, -1e-4), (5e3 + 1e-6, -1e-4)];
        let msg = BatteryMap::from_samples("car", soc_axis(), &one)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("one battery power only") && msg.contains("soc 0.5"),
            "{msg}"
        );
    }
}
