//! Small problems shared by the tests.
// Each test file uses only some of these helpers.
#![allow(dead_code)]

use capsimo_dp::*;

/// A grid-aligned problem: continuous states on integer grids moved by
/// -1/0/+1 per stage (optionally one discrete mode 0/1 that may toggle), so
/// every next state is a grid node and DP must equal exhaustive search.
pub struct Lattice {
    pub space: StateSpace,
    pub n: usize,
    pub costs: Vec<f64>,
    pub window: Option<(usize, f64, f64)>,
    pub modes: usize,
}

impl Lattice {
    pub fn new(
        cont: &[usize],
        modes: usize,
        n: usize,
        seed: u64,
        window: Option<(usize, f64, f64)>,
    ) -> Self {
        let axes = cont
            .iter()
            .enumerate()
            .map(|(j, &m)| ContinuousAxis::new(format!("x{j}"), 0.0, (m - 1) as f64, m).unwrap())
            .collect();
        let disc = if modes > 1 {
            vec![DiscreteAxis::new("mode", modes).unwrap()]
        } else {
            vec![]
        };
        let space = StateSpace::new(axes, disc).unwrap();
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let costs = (0..4096)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 33) % 1000) as f64 / 8.0 // multiples of 1/8: exact sums
            })
            .collect();
        Self {
            space,
            n,
            costs,
            window,
            modes,
        }
    }
    fn dc(&self) -> usize {
        self.space.continuous().len()
    }
    /// Number of controls: 3^dc moves times `modes` targets.
    pub fn controls(&self) -> u32 {
        3u32.pow(self.dc() as u32) * self.modes as u32
    }
    /// Applies control `id` at (k, x, d): next state and cost.
    pub fn step(&self, k: usize, x: &[f64], d: &[u32], id: u32) -> (Vec<f64>, Vec<u32>, f64) {
        let mut r = id;
        let mode2 = r % self.modes as u32;
        r /= self.modes as u32;
        let mut nx = Vec::new();
        let mut h: usize = k * 131 + id as usize * 7 + d.first().copied().unwrap_or(0) as usize * 3;
        for &xj in x {
            nx.push(xj + (r % 3) as f64 - 1.0);
            r /= 3;
            h = h.wrapping_mul(31).wrapping_add(xj as usize);
        }
        let nd = if self.modes > 1 { vec![mode2] } else { vec![] };
        (nx, nd, self.costs[h % self.costs.len()])
    }
    fn inside(&self, x: &[f64]) -> bool {
        x.iter()
            .zip(self.space.continuous())
            .all(|(&v, a)| v >= a.min() && v <= a.max())
    }
    /// Exhaustive search over all control sequences from `x0`.
    pub fn brute_force(&self, x0: &Point) -> Option<f64> {
        fn rec(p: &Lattice, k: usize, x: &[f64], d: &[u32]) -> Option<f64> {
            if k == p.n {
                if let Some((j, lo, hi)) = p.window {
                    if x[j] < lo || x[j] > hi {
                        return None;
                    }
                }
                return Some(p.terminal(x));
            }
            let mut best: Option<f64> = None;
            for id in 0..p.controls() {
                let (nx, nd, c) = p.step(k, x, d, id);
                if !p.inside(&nx) {
                    continue;
                }
                if let Some(rest) = rec(p, k + 1, &nx, &nd) {
                    let t = c + rest;
                    if best.is_none_or(|b| t < b) {
                        best = Some(t);
                    }
                }
            }
            best
        }
        rec(self, 0, &x0.continuous, &x0.discrete)
    }
    fn terminal(&self, x: &[f64]) -> f64 {
        x.iter().map(|v| v * 0.5).sum()
    }
}

impl Problem for Lattice {
    type StageData = ();
    fn state_space(&self) -> &StateSpace {
        &self.space
    }
    fn stages(&self) -> usize {
        self.n
    }
    fn transitions<S: TransitionSink>(&self, k: usize, _: &(), x: &State<'_>, sink: &mut S) {
        for id in 0..self.controls() {
            let (nx, nd, c) = self.step(k, x.continuous(), x.discrete(), id);
            sink.push(id, &nx, &nd, c);
        }
    }
    fn terminal_cost(&self, x: &State<'_>) -> f64 {
        self.terminal(x.continuous())
    }
    fn final_set(&self) -> FinalSet {
        match self.window {
            Some((j, lo, hi)) => FinalSet::unconstrained().with_window(j, lo, hi),
            None => FinalSet::unconstrained(),
        }
    }
    fn control_count(&self) -> u32 {
        self.controls()
    }
}

/// Scalar linear-quadratic problem x+ = a x + b u, cost q x^2 + r u^2,
/// terminal s x^2, on a gridded state and control.
pub struct Lq {
    pub space: StateSpace,
    pub u: Vec<f64>,
    pub n: usize,
    pub a: f64,
    pub b: f64,
    pub q: f64,
    pub r: f64,
    pub s: f64,
}

impl Lq {
    pub fn new(nx: usize, nu: usize, n: usize) -> Self {
        let space = StateSpace::new(
            vec![ContinuousAxis::new("x", -2.0, 2.0, nx).unwrap()],
            vec![],
        )
        .unwrap();
        let u = (0..nu)
            .map(|i| -3.0 + 6.0 * i as f64 / (nu - 1) as f64)
            .collect();
        Self {
            space,
            u,
            n,
            a: 1.0,
            b: 0.5,
            q: 1.0,
            r: 0.5,
            s: 2.0,
        }
    }
    /// Riccati cost-to-go coefficient P_0 (V_0(x) = P_0 x^2).
    pub fn riccati_p0(&self) -> f64 {
        let mut p = self.s;
        for _ in 0..self.n {
            p = self.q + self.a * self.a * p
                - (self.a * self.b * p).powi(2) / (self.r + self.b * self.b * p);
        }
        p
    }
}

impl Problem for Lq {
    type StageData = ();
    fn state_space(&self) -> &StateSpace {
        &self.space
    }
    fn stages(&self) -> usize {
        self.n
    }
    fn transitions<S: TransitionSink>(&self, _k: usize, _: &(), x: &State<'_>, sink: &mut S) {
        let x = x.continuous()[0];
        for (i, &u) in self.u.iter().enumerate() {
            sink.push(
                i as u32,
                &[self.a * x + self.b * u],
                &[],
                self.q * x * x + self.r * u * u,
            );
        }
    }
    fn terminal_cost(&self, x: &State<'_>) -> f64 {
        self.s * x.continuous()[0].powi(2)
    }
}

pub fn solver(b: Boundary) -> Solver {
    Solver::builder().boundary(b).build().unwrap()
}

pub const ALL: [Boundary; 3] = [
    Boundary::Penalty { big: 1e6 },
    Boundary::LevelSet,
    Boundary::Line,
];

/// Transitions of a [`Scripted`] problem: (control, next state, cost).
pub type Script = fn(usize, f64) -> Vec<(u32, Vec<f64>, f64)>;

/// A one-dimensional problem on x in [0, 1] (3 points) whose transitions are
/// given by a function of (stage, x): for error-path tests.
pub struct Scripted {
    pub space: StateSpace,
    pub n: usize,
    pub f: Script,
}

impl Scripted {
    pub fn new(n: usize, f: Script) -> Self {
        Self {
            space: StateSpace::new(vec![ContinuousAxis::new("x", 0.0, 1.0, 3).unwrap()], vec![])
                .unwrap(),
            n,
            f,
        }
    }
}

impl Problem for Scripted {
    type StageData = ();
    fn state_space(&self) -> &StateSpace {
        &self.space
    }
    fn stages(&self) -> usize {
        self.n
    }
    fn transitions<S: TransitionSink>(&self, k: usize, _: &(), x: &State<'_>, sink: &mut S) {
        for (id, nx, c) in (self.f)(k, x.continuous()[0]) {
            sink.push(id, &nx, &[], c);
        }
    }
}
