//! The DPM parallel-HEV benchmark model (ETH DPM toolbox `hev` example), as
//! written in `benchmarks/dpm-parallel-hev/PROBLEM.md`: one state (battery
//! soc), one control (torque split u in [-1, 1]), 661 one-second stages of
//! the Japanese 10-15 cycle.
// Shared by the example, the bench and the tests (`#[path]`); each uses
// only part of it.
#![allow(dead_code)]

use capsimo_dp::{
    ContinuousAxis, DpError, FinalSet, Problem, Row, RowSink, State, StateSpace, TransitionSink,
};

/// The JN1015 cycle shipped with this crate (`examples/data/jn1015.csv`).
pub const CYCLE_CSV: &str = include_str!("../data/jn1015.csv");

/// Per-sample disturbances of the cycle.
#[derive(Debug, Clone)]
pub struct Cycle {
    /// Speed, m/s.
    pub v: Vec<f64>,
    /// Acceleration (stored segment value), m/s².
    pub a: Vec<f64>,
    /// Gear number 1..5.
    pub gear: Vec<usize>,
}

impl Cycle {
    /// Parses `k,t_s,speed_m_per_s,acceleration_m_per_s2,gear` rows.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut c = Cycle {
            v: vec![],
            a: vec![],
            gear: vec![],
        };
        for (ln, line) in text.lines().enumerate().skip(1) {
            let f: Vec<&str> = line.trim().split(',').collect();
            if f.len() != 5 {
                return Err(format!("line {}: expected 5 fields", ln + 1));
            }
            let num = |i: usize| {
                f[i].trim()
                    .parse::<f64>()
                    .map_err(|e| format!("line {}: {e}", ln + 1))
            };
            c.v.push(num(2)?);
            c.a.push(num(3)?);
            let g = num(4)?;
            if !(1.0..=6.0).contains(&g) {
                return Err(format!("line {}: gear {g} outside 1..6", ln + 1));
            }
            c.gear.push(g as usize);
        }
        Ok(c)
    }
    /// Total distance Σ v·1 s, m.
    pub fn distance_m(&self) -> f64 {
        self.v.iter().sum()
    }
}

/// `interp1(xs, ys, x, 'linear', 'extrap')` on increasing breakpoints.
fn lin(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    let i = xs[1..n - 1].partition_point(|&b| b <= x); // segment index 0..n-2
    ys[i] + (ys[i + 1] - ys[i]) * (x - xs[i]) / (xs[i + 1] - xs[i])
}

const WE: [f64; 8] = [112.0, 168.0, 224.0, 280.0, 336.0, 392.0, 447.0, 503.0];
const TE0: [f64; 8] = [22.24, 22.24, 22.47, 23.37, 24.65, 27.27, 29.85, 29.77];
const ETA_E: [f64; 8] = [0.423, 0.420, 0.446, 0.445, 0.446, 0.445, 0.440, 0.423];
const TE_MAX: [f64; 8] = [129.0, 163.0, 190.0, 194.0, 197.0, 199.0, 198.0, 196.0];
const WM: [f64; 13] = [
    0.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0, 400.0, 450.0, 500.0, 550.0, 600.0,
];
const TM_MAX: [f64; 13] = [
    130.0, 130.0, 130.0, 110.0, 105.0, 95.0, 80.0, 70.0, 59.0, 50.0, 40.0, 32.0, 28.0,
];
#[rustfmt::skip]
const EM_MAP: [[f64; 17]; 13] = [
    [50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50.],
    [68., 70., 71., 71., 71., 71., 70., 70., 69., 69., 69., 68., 67., 67., 67., 67., 67.],
    [68., 75., 80., 81., 81., 81., 81., 81., 81., 81., 80., 80., 79., 78., 77., 76., 76.],
    [68., 77., 81., 85., 85., 85., 85., 85., 85., 84., 84., 83., 83., 82., 82., 80., 79.],
    [68., 78., 82., 87., 88., 88., 88., 88., 88., 87., 87., 86., 86., 85., 84., 83., 83.],
    [68., 78., 82., 88., 88., 89., 89., 89., 88., 88., 87., 85., 85., 84., 84., 84., 83.],
    [69., 78., 83., 87., 88., 89., 89., 88., 87., 85., 85., 84., 84., 84., 84., 84., 83.],
    [69., 73., 82., 86., 87., 88., 87., 86., 85., 84., 84., 84., 84., 84., 84., 84., 83.],
    [69., 71., 80., 83., 85., 86., 85., 85., 84., 84., 84., 84., 84., 84., 83., 83., 83.],
    [69., 69., 79., 82., 84., 84., 84., 84., 83., 83., 83., 83., 83., 83., 83., 82., 82.],
    [69., 68., 75., 81., 82., 81., 81., 81., 81., 81., 81., 80., 80., 80., 80., 80., 80.],
    [69., 68., 73., 80., 81., 80., 76., 76., 76., 76., 76., 76., 76., 76., 75., 75., 75.],
    [69., 68., 71., 75., 75., 75., 75., 75., 75., 75., 75., 75., 74., 74., 74., 74., 74.],
];
const SOC_BP: [f64; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
const R_DIS: [f64; 6] = [1.75, 0.60, 0.40, 0.30, 0.30, 0.30];
const R_CHG: [f64; 6] = [0.35, 0.50, 0.85, 1.00, 2.00, 5.00];
const V_OC: [f64; 6] = [230.0, 240.0, 245.0, 250.0, 255.0, 257.0];
const RATIOS: [f64; 6] = [17.0, 9.6, 6.3, 4.6, 3.7, 3.5];
const H_LHV: f64 = 42.5e6;

/// Motor efficiency (fraction) by bilinear interpolation at (|T|, ω); NaN
/// outside the table.
fn em_eff(t_abs: f64, w: f64) -> f64 {
    let (ti, wi) = (t_abs / 10.0, w / 50.0);
    if !(0.0..=16.0).contains(&ti) || !(0.0..=12.0).contains(&wi) {
        return f64::NAN;
    }
    let (i, j) = ((wi.floor() as usize).min(11), (ti.floor() as usize).min(15));
    let (fw, ft) = (wi - i as f64, ti - j as f64);
    let m = |r: usize, c: usize| EM_MAP[r][c];
    let lo = m(i, j) * (1.0 - ft) + m(i, j + 1) * ft;
    let hi = m(i + 1, j) * (1.0 - ft) + m(i + 1, j + 1) * ft;
    0.01 * (lo * (1.0 - fw) + hi * fw)
}

/// Control-dependent part of one stage (does not depend on soc): fuel and
/// motor electric power per u, or infeasible.
#[derive(Debug, Clone, Copy)]
pub struct Split {
    /// Fuel used in the stage, kg.
    pub fuel_kg: f64,
    /// Motor electric power, W (positive = discharging).
    pub p_m: f64,
}

/// Evaluates the vehicle, transmission, split, engine and motor for data
/// `(v, a, g)` and split `u`; `None` if infeasible.
pub fn split(v: f64, a: f64, g: usize, u: f64) -> Option<Split> {
    let (wv, dwv) = (v / 0.3, a / 0.3);
    let tv = (144.0 + 0.48 * v * v + 1800.0 * a) * 0.3;
    let r = RATIOS[g - 1];
    let (wg, dwg) = (r * wv, r * dwv);
    let tg = if tv > 0.0 {
        tv / (r * 0.95)
    } else {
        tv * 0.95 / r
    };
    let te0 = 0.14 * dwg + lin(&WE, &TE0, wg.clamp(112.0, 503.0));
    let tm0 = 0.03 * dwg;
    let ttot = if u != 1.0 { te0 } else { 0.0 } + tm0 + tg;
    let moving = wg > 0.0;
    let te = if moving && ttot > 0.0 {
        (1.0 - u) * ttot
    } else {
        0.0
    };
    let tm = if moving { u * ttot } else { 0.0 };
    if (te > 0.0 && wg < 100.0) || (ttot < 0.0 && tm > 0.0) {
        return None;
    }
    let e_th = lin(&WE, &ETA_E, wg);
    let fuel_kg = te * wg / (e_th * H_LHV);
    if te > lin(&WE, &TE_MAX, wg) {
        return None;
    }
    let em = if wg != 0.0 { em_eff(tm.abs(), wg) } else { 1.0 };
    let tmax = lin(&WM, &TM_MAX, wg);
    if em.is_nan() || (tm < 0.0 && tm < -tmax) || (tm >= 0.0 && tm > tmax) {
        return None;
    }
    let p_m = if tm < 0.0 { wg * tm * em } else { wg * tm / em };
    Some(Split { fuel_kg, p_m })
}

/// The battery at one soc: the soc-dependent terms, computed once per state.
#[derive(Debug, Clone, Copy)]
pub struct Battery {
    soc: f64,
    v2: f64,
    v: f64,
    r4: [f64; 2],
    scale: [f64; 2],
}

impl Battery {
    /// Battery parameters interpolated at `soc`.
    #[inline]
    pub fn at(soc: f64) -> Self {
        let v = lin(&SOC_BP, &V_OC, soc);
        let (rd, rc) = (lin(&SOC_BP, &R_DIS, soc), lin(&SOC_BP, &R_CHG, soc));
        // index 0: discharging (eta 1, R_dis), 1: charging (eta 0.9, R_chg)
        Battery {
            soc,
            v2: v * v,
            v,
            r4: [4.0 * rd, 4.0 * rc],
            scale: [1.0 / (2.0 * rd), 0.9 / (2.0 * rc)],
        }
    }
    /// Next soc for motor power `p_m` [W], `None` if infeasible (complex
    /// root or current beyond 100 A discharge / 125 A charge).
    #[inline]
    pub fn next(&self, p_m: f64) -> Option<f64> {
        let (b, imax) = branch(p_m);
        let (ok, next) = step(
            self.v2,
            self.v,
            self.r4[b],
            self.scale[b],
            self.soc,
            p_m,
            imax,
        );
        ok.then_some(next)
    }
}

/// `linspace(a, b, n)` as MATLAB computes it (the last value exactly `b`).
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n.saturating_sub(1))
        .map(|i| a + i as f64 * (b - a) / (n - 1) as f64)
        .collect();
    v.push(b);
    v
}

/// The battery branch of motor power `p_m` (W): index 0 discharging
/// (current limit 100 A), 1 charging (125 A).
#[inline]
fn branch(p_m: f64) -> (usize, f64) {
    if p_m > 0.0 { (0, 100.0) } else { (1, 125.0) }
}

/// One battery step, branch-free: whether it is feasible (a real root,
/// the current within `imax`) and the next soc, from the terms of
/// [`Battery`] for the branch of `p_m`.
#[inline(always)]
fn step(v2: f64, v: f64, r4: f64, scale: f64, soc: f64, p_m: f64, imax: f64) -> (bool, f64) {
    let disc = v2 - r4 * p_m;
    let ib = scale * (v - disc.max(0.0).sqrt());
    (
        disc >= 0.0 && ib.abs() <= imax,
        soc - ib * (1.0 / (6.0 * 3600.0)),
    )
}

/// The benchmark as a [`Problem`]: state soc on `linspace(0.4, 0.7, nx)`,
/// controls `linspace(-1, 1, nu)` with id = index, stage cost fuel in kg,
/// final window soc(N) in [0.55, 0.56].
pub struct DpmHev {
    space: StateSpace,
    u: Vec<f64>,
    cycle: Cycle,
}

/// Per-stage table: the split evaluated once per control.
#[derive(Debug, Default)]
pub struct StageTable {
    ok: Vec<(u32, Split)>,
}

impl DpmHev {
    /// The benchmark on an `nx` x `nu` grid over `cycle`.
    pub fn new(cycle: Cycle, nx: usize, nu: usize) -> Result<Self, DpError> {
        if nu < 2 {
            return Err(DpError::InvalidGrid {
                dim: "u".into(),
                reason: format!("needs at least 2 controls, got {nu}"),
            });
        }
        let space = StateSpace::new(vec![ContinuousAxis::new("soc", 0.4, 0.7, nx)?], vec![])?;
        Ok(Self {
            space,
            u: linspace(-1.0, 1.0, nu),
            cycle,
        })
    }
    /// The control value of id `id`.
    pub fn control(&self, id: u32) -> f64 {
        self.u[id as usize]
    }
    /// The cycle.
    pub fn cycle(&self) -> &Cycle {
        &self.cycle
    }
    /// Initial soc.
    pub const SOC0: f64 = 0.55;

    /// [`Problem::row_transitions`] compiled for AVX2.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn rows_avx2<S: RowSink>(
        &self,
        k: usize,
        t: &StageTable,
        row: &Row<'_>,
        sink: &mut S,
    ) -> bool {
        self.rows(k, t, row, sink)
    }

    /// [`Problem::row_transitions`]'s code, inlined into both versions.
    #[inline(always)]
    fn rows<S: RowSink>(&self, _k: usize, t: &StageTable, row: &Row<'_>, sink: &mut S) -> bool {
        let socs = row.last_values();
        let n = socs.len();
        let bats: Vec<Battery> = socs.iter().map(|&s| Battery::at(s)).collect();
        let (v2, v): (Vec<f64>, Vec<f64>) = bats.iter().map(|b| (b.v2, b.v)).unzip();
        // [discharging, charging]
        let r4: [Vec<f64>; 2] = [0, 1].map(|i| bats.iter().map(|b| b.r4[i]).collect());
        let scale: [Vec<f64>; 2] = [0, 1].map(|i| bats.iter().map(|b| b.scale[i]).collect());
        let (mut next, mut cost) = (vec![0.0; n], vec![0.0; n]);
        for &(j, s) in &t.ok {
            let (b, imax) = branch(s.p_m);
            let (r4, scale) = (&r4[b][..n], &scale[b][..n]);
            for i in 0..n {
                let (ok, x) = step(v2[i], v[i], r4[i], scale[i], socs[i], s.p_m, imax);
                next[i] = x;
                cost[i] = if ok { s.fuel_kg } else { f64::NAN };
            }
            sink.push_row(j, &[], &[], &next, &cost);
        }
        true
    }
}

impl Problem for DpmHev {
    type StageData = StageTable;
    fn state_space(&self) -> &StateSpace {
        &self.space
    }
    fn stages(&self) -> usize {
        self.cycle.v.len()
    }
    fn prepare_stage(&self, k: usize) -> StageTable {
        let (v, a, g) = (self.cycle.v[k], self.cycle.a[k], self.cycle.gear[k]);
        StageTable {
            ok: (0..self.u.len() as u32)
                .filter_map(|j| split(v, a, g, self.u[j as usize]).map(|s| (j, s)))
                .collect(),
        }
    }
    #[inline]
    fn transitions<S: TransitionSink>(
        &self,
        _k: usize,
        t: &StageTable,
        x: &State<'_>,
        sink: &mut S,
    ) {
        let bat = Battery::at(x.continuous()[0]);
        for &(j, s) in &t.ok {
            if let Some(next) = bat.next(s.p_m) {
                sink.push(j, &[next], &[], s.fuel_kg);
            }
        }
    }
    /// The same transitions, control by control over a row of socs: the
    /// battery terms once per soc (as arrays), then one branch-free loop per
    /// control (the same arithmetic as [`Battery::next`]). On AVX2 CPUs the
    /// same code compiled for AVX2 ([`DpmHev::rows_avx2`]): four socs per
    /// step instead of two, and the solver's AVX2 row loop inlined.
    fn row_transitions<S: RowSink>(
        &self,
        k: usize,
        t: &StageTable,
        row: &Row<'_>,
        sink: &mut S,
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { self.rows_avx2(k, t, row, sink) };
        }
        self.rows(k, t, row, sink)
    }
    fn final_set(&self) -> FinalSet {
        FinalSet::unconstrained().with_window(0, 0.55, 0.56)
    }
    fn control_count(&self) -> u32 {
        self.u.len() as u32
    }
}
