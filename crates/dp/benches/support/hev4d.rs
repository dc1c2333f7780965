//! A synthetic problem of the HEV's shape (paper eqs. 6-10): states
//! [T (coolant temperature), soc] continuous and [gear 0..6, on 0/1]
//! discrete; controls u_on in {-1,0,1}, u_gamma in {-6..2} (next gear), and
//! gridded ICE torque and EM2 force. The physics is made up but has the
//! structure of the real problem: per-stage tables indexed by control
//! (prepare_stage), state-dependent pruning, off-grid next states.
// Shared by the bench and the tests (`#[path]`); each uses only part of it.
#![allow(dead_code)]

use capsimo_dp::{
    ContinuousAxis, DiscreteAxis, DpError, FinalSet, Problem, Row, RowSink, State, StateSpace,
    TransitionSink,
};

const RATIO: [f64; 7] = [0.0, 14.0, 8.5, 5.8, 4.3, 3.4, 2.8];
const H: f64 = 1.0;
const E_BAT: f64 = 1.5e6 * 3.6; // J (1.5 kWh)

/// Control-dependent data of one (gear', torque, force) triple.
#[derive(Debug, Clone, Copy)]
struct Cand {
    id: u32,
    gear: u32,
    on: u32,
    /// Battery energy drawn in the stage, J (before efficiency).
    e_bat: f64,
    /// Fuel power at hot engine, W.
    fuel_w: f64,
    /// Engine speed, rad/s (for the friction term).
    omega: f64,
}

impl Cand {
    /// Fuel power (W) and next coolant temperature (°C) from `temp` (°C)
    /// with the cold-engine friction factor `friction`.
    #[inline]
    fn flows(&self, temp: f64, friction: f64) -> (f64, f64) {
        let fuel = self.fuel_w * friction
            + if self.on == 1 {
                8.0 * self.omega * (friction - 1.0)
            } else {
                0.0
            };
        let heat = if self.on == 1 { 2e-4 * fuel } else { 0.0 };
        (fuel, (temp + H * (heat - 0.01 * (temp - 20.0))).min(100.0))
    }

    /// The cold-engine friction factor at `temp` (°C).
    #[inline]
    fn friction(temp: f64) -> f64 {
        1.0 + 0.6 * ((90.0 - temp) / 70.0).max(0.0)
    }
}

/// Per-stage table: candidates grouped by (on', gear').
#[derive(Debug, Default)]
pub struct Table {
    cands: Vec<Cand>,
    /// start offsets of group (on', gear') in `cands`, 2*7+1 entries
    group: Vec<usize>,
}

/// The synthetic 4-D problem.
pub struct Hev4d {
    space: StateSpace,
    v: Vec<f64>,
    p_dem: Vec<f64>,
    tau: Vec<f64>,
    force: Vec<f64>,
}

impl Hev4d {
    /// `nt` x `nsoc` continuous grid, `ntau` x `nf` continuous-control grid,
    /// `n` stages of a made-up speed profile.
    pub fn new(nt: usize, nsoc: usize, ntau: usize, nf: usize, n: usize) -> Result<Self, DpError> {
        let space = StateSpace::new(
            vec![
                ContinuousAxis::new("T", 20.0, 100.0, nt)?,
                ContinuousAxis::new("soc", 0.3, 0.8, nsoc)?,
            ],
            vec![DiscreteAxis::new("gear", 7)?, DiscreteAxis::new("on", 2)?],
        )?;
        let v: Vec<f64> = (0..n)
            .map(|k| 12.0 + 8.0 * (k as f64 * 0.13).sin())
            .collect();
        let p_dem = (0..n)
            .map(|k| 6000.0 + 9000.0 * (k as f64 * 0.29).cos())
            .collect();
        let tau = (0..ntau)
            .map(|i| 150.0 * i as f64 / (ntau - 1).max(1) as f64)
            .collect();
        let force = (0..nf)
            .map(|i| -1500.0 + 3000.0 * i as f64 / (nf - 1).max(1) as f64)
            .collect();
        Ok(Self {
            space,
            v,
            p_dem,
            tau,
            force,
        })
    }
    /// Nominal controls per state: 3 x 9 x ntau x nf.
    pub fn nominal_controls(&self) -> usize {
        3 * 9 * self.tau.len() * self.force.len()
    }
    /// Initial state: cold engine, soc 0.55, first gear, engine off.
    pub fn initial(&self) -> capsimo_dp::Point {
        capsimo_dp::Point::new(vec![30.0, 0.55], vec![1, 0])
    }
}

impl Problem for Hev4d {
    type StageData = Table;
    fn state_space(&self) -> &StateSpace {
        &self.space
    }
    fn stages(&self) -> usize {
        self.v.len()
    }
    fn prepare_stage(&self, k: usize) -> Table {
        let (v, p_dem) = (self.v[k], self.p_dem[k]);
        let (nt, nf) = (self.tau.len(), self.force.len());
        let mut t = Table {
            cands: Vec::new(),
            group: vec![0],
        };
        for on in 0..2u32 {
            for gear in 0..7u32 {
                let omega = if gear == 0 {
                    90.0
                } else {
                    RATIO[gear as usize] * v / 0.3
                };
                for (it, &tau) in self.tau.iter().enumerate() {
                    if (on == 0 && it > 0) || omega > 600.0 || tau > 160.0 - 0.1 * omega {
                        continue;
                    }
                    for (jf, &f) in self.force.iter().enumerate() {
                        let p_ice = if on == 1 { tau * omega } else { 0.0 };
                        let p_trn = if gear == 0 { 0.0 } else { p_ice };
                        let p_em2 = f * v;
                        let p_em1 = p_dem - p_trn - p_em2; // EM1 (or brake) covers the rest
                        let p_gen = if gear == 0 { p_ice } else { 0.0 };
                        let p_bat = p_em1 / 0.9 + p_em2 / 0.88 - 0.92 * p_gen;
                        let id = ((gear * 2 + on) * nt as u32 + it as u32) * nf as u32 + jf as u32;
                        t.cands.push(Cand {
                            id,
                            gear,
                            on,
                            e_bat: p_bat * H,
                            fuel_w: p_ice / 0.36,
                            omega,
                        });
                    }
                }
                t.group.push(t.cands.len());
            }
        }
        t
    }
    #[inline]
    fn transitions<S: TransitionSink>(&self, _k: usize, t: &Table, x: &State<'_>, sink: &mut S) {
        let (temp, soc) = (x.continuous()[0], x.continuous()[1]);
        let (gear, on) = (x.discrete()[0] as i32, x.discrete()[1]);
        let friction = Cand::friction(temp); // cold engine
        let wear = ((soc - 0.6).max(0.0) + (0.4 - soc).max(0.0)).powi(2);
        for on2 in 0..2u32 {
            // u_on in {-1, 0, 1} keeps on' in {0, 1}: both reachable
            for g2 in (gear - 6).max(0)..=(gear + 2).min(6) {
                let grp = (on2 * 7 + g2 as u32) as usize;
                let switch = 2e-4 * f64::from(on2 != on) + 1e-4 * f64::from(g2 != gear);
                for c in &t.cands[t.group[grp]..t.group[grp + 1]] {
                    let (fuel, temp2) = c.flows(temp, friction);
                    let soc2 = soc - c.e_bat / E_BAT;
                    let cost = (fuel / 42.5e6 + 0.1 * wear) * H + switch;
                    sink.push(c.id, &[temp2, soc2], &[c.gear, c.on], cost);
                }
            }
        }
    }
    /// The same transitions for a row of socs: the next temperature and the
    /// fuel depend on T only, so each candidate is one row push (the engine
    /// at 100 °C gives next temperatures on the grid's top node).
    fn row_transitions<S: RowSink>(
        &self,
        _k: usize,
        t: &Table,
        row: &Row<'_>,
        sink: &mut S,
    ) -> bool {
        let temp = row.head()[0];
        let (gear, on) = (row.discrete()[0] as i32, row.discrete()[1]);
        let friction = Cand::friction(temp);
        let socs = row.last_values();
        let wear: Vec<f64> = socs
            .iter()
            .map(|&soc| ((soc - 0.6).max(0.0) + (0.4 - soc).max(0.0)).powi(2))
            .collect();
        let (mut next, mut cost) = (vec![0.0; socs.len()], vec![0.0; socs.len()]);
        for on2 in 0..2u32 {
            for g2 in (gear - 6).max(0)..=(gear + 2).min(6) {
                let grp = (on2 * 7 + g2 as u32) as usize;
                let switch = 2e-4 * f64::from(on2 != on) + 1e-4 * f64::from(g2 != gear);
                for c in &t.cands[t.group[grp]..t.group[grp + 1]] {
                    let (fuel, temp2) = c.flows(temp, friction);
                    for (((n, co), &soc), &wear) in
                        next.iter_mut().zip(&mut cost).zip(socs).zip(&wear)
                    {
                        *n = soc - c.e_bat / E_BAT;
                        *co = (fuel / 42.5e6 + 0.1 * wear) * H + switch;
                    }
                    sink.push_row(c.id, &[temp2], &[c.gear, c.on], &next, &cost);
                }
            }
        }
        true
    }
    fn final_set(&self) -> FinalSet {
        FinalSet::unconstrained().with_window(1, 0.5, 0.6)
    }
    fn control_count(&self) -> u32 {
        (14 * self.tau.len() * self.force.len()) as u32
    }
}
