//! Solver settings, their validating builder, and the progress observer.

use crate::DpError;

/// How infeasibility (of the final-state windows in particular) enters the
/// interpolated cost-to-go.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Boundary {
    /// Classic big-penalty treatment (DPM's `BoundaryMethod = 'none'`):
    /// infeasible states cost `big`, every stage total is capped at `big`,
    /// and the penalty is interpolated like any other value. Grid points next
    /// to an infeasible region leak a fraction of `big` into their
    /// neighbours, which biases the optimum on coarse grids; kept to show
    /// that error.
    Penalty {
        /// The penalty ("MyInf"); DPM's HEV example uses 1000.
        big: f64,
    },
    /// Level-set method (Sundström, Ambühl & Guzzella 2010): a second value
    /// function `L_k(x) = min_u L_{k+1}(f(x, u))`, with `L_N` the signed
    /// distance (in grid steps) to the final windows, decides feasibility; a
    /// transition is feasible iff the interpolated `L_{k+1} <= 0`. The cost
    /// `V_k` is the best feasible cost, or the cost of the least-violating
    /// control where none is feasible, so it stays finite and smooth and no
    /// penalty is interpolated. Works for any number of dimensions. Default.
    LevelSet,
    /// Boundary lines (DPM's `BoundaryMethod = 'Line'`, fixed grid): for a
    /// problem with exactly one continuous and no discrete dimension, the
    /// band `[lo_k, hi_k]` of states from which the final window can be
    /// reached is computed at every stage (by bisection on the problem's own
    /// transitions, assuming the next state increases with the state), with
    /// the optimal cost on each line; interpolation next to a line uses the
    /// line and its cost instead of an infeasible grid point.
    Line,
}

/// How the forward pass picks the control at each stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ForwardMode {
    /// Re-optimise at the actual (off-grid) state: enumerate the problem's
    /// transitions there and pick the best by the interpolated cost-to-go.
    /// More accurate than the stored policy. Default.
    Reoptimize,
    /// Apply the stored policy of the nearest grid point (falls back to
    /// re-optimisation where that control is not admissible at the actual
    /// state; the fallbacks are counted in the trajectory).
    Policy,
}

/// What happens to a next state outside the grid box of the continuous
/// dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum OutOfGrid {
    /// The transition is infeasible (the grid box is the state constraint).
    /// Values within 1e-9 grid steps of the box are snapped onto it. Default.
    Infeasible,
    /// The next state is clamped to the box for the cost-to-go lookup (the
    /// forward trajectory keeps the true value).
    Clamp,
}

/// Validated solver settings; build with [`Solver::builder`](crate::Solver::builder).
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    pub(crate) parallel: bool,
    pub(crate) threads: Option<usize>,
    pub(crate) boundary: Boundary,
    pub(crate) memory_limit_bytes: u64,
    pub(crate) forward: ForwardMode,
    pub(crate) out_of_grid: OutOfGrid,
    pub(crate) store_policy: bool,
}

impl Settings {
    /// Whether the recursion runs in parallel.
    pub fn parallel(&self) -> bool {
        self.parallel
    }
    /// Worker threads (`None`: rayon's global pool).
    pub fn threads(&self) -> Option<usize> {
        self.threads
    }
    /// The boundary method.
    pub fn boundary(&self) -> Boundary {
        self.boundary
    }
    /// Memory limit in bytes.
    pub fn memory_limit_bytes(&self) -> u64 {
        self.memory_limit_bytes
    }
    /// The forward-pass mode.
    pub fn forward(&self) -> ForwardMode {
        self.forward
    }
    /// The out-of-grid rule.
    pub fn out_of_grid(&self) -> OutOfGrid {
        self.out_of_grid
    }
    /// Whether the backward pass keeps the optimal control of every stage
    /// and grid point.
    pub fn store_policy(&self) -> bool {
        self.store_policy
    }
}

/// Builder for a [`Solver`](crate::Solver). Defaults: parallel on rayon's
/// global pool, [`Boundary::LevelSet`], 4 GiB memory limit,
/// [`ForwardMode::Reoptimize`], [`OutOfGrid::Infeasible`], policy stored.
#[derive(Debug, Clone)]
pub struct SolverBuilder {
    s: Settings,
}

impl Default for SolverBuilder {
    fn default() -> Self {
        Self {
            s: Settings {
                parallel: true,
                threads: None,
                boundary: Boundary::LevelSet,
                memory_limit_bytes: 4 << 30,
                forward: ForwardMode::Reoptimize,
                out_of_grid: OutOfGrid::Infeasible,
                store_policy: true,
            },
        }
    }
}

impl SolverBuilder {
    /// Run the recursion over the state grid in parallel (default `true`).
    /// Results are bit-identical either way.
    pub fn parallel(mut self, on: bool) -> Self {
        self.s.parallel = on;
        self
    }
    /// Use a dedicated pool of `n >= 1` threads instead of rayon's global pool.
    pub fn threads(mut self, n: usize) -> Self {
        self.s.threads = Some(n);
        self
    }
    /// The boundary method (default [`Boundary::LevelSet`]).
    pub fn boundary(mut self, b: Boundary) -> Self {
        self.s.boundary = b;
        self
    }
    /// Refuse problems whose estimated memory exceeds `bytes` (default 4 GiB).
    pub fn memory_limit_bytes(mut self, bytes: u64) -> Self {
        self.s.memory_limit_bytes = bytes;
        self
    }
    /// The forward-pass mode (default [`ForwardMode::Reoptimize`]).
    pub fn forward(mut self, f: ForwardMode) -> Self {
        self.s.forward = f;
        self
    }
    /// The out-of-grid rule (default [`OutOfGrid::Infeasible`]).
    pub fn out_of_grid(mut self, o: OutOfGrid) -> Self {
        self.s.out_of_grid = o;
        self
    }
    /// Keep the optimal control id of every stage and grid point
    /// ([`ValueFunction::policy`](crate::ValueFunction::policy); default
    /// `true`). The re-optimising forward pass does not need it; leaving it
    /// out saves 2–4 bytes per state and stage.
    pub fn store_policy(mut self, on: bool) -> Self {
        self.s.store_policy = on;
        self
    }
    /// Checks the settings and builds the solver (and its thread pool).
    pub fn build(self) -> Result<crate::Solver, DpError> {
        let s = self.s;
        if s.threads == Some(0) {
            return Err(DpError::InvalidSettings {
                setting: "threads",
                reason: "must be at least 1".into(),
            });
        }
        if s.memory_limit_bytes == 0 {
            return Err(DpError::InvalidSettings {
                setting: "memory_limit_bytes",
                reason: "must be positive".into(),
            });
        }
        if s.forward == ForwardMode::Policy && !s.store_policy {
            return Err(DpError::InvalidSettings {
                setting: "store_policy",
                reason: "the stored-policy forward pass needs the policy stored".into(),
            });
        }
        if let Boundary::Penalty { big } = s.boundary {
            if !(big.is_finite() && big > 0.0) {
                return Err(DpError::InvalidSettings {
                    setting: "boundary",
                    reason: format!("penalty must be finite and positive, got {big}"),
                });
            }
        }
        let pool = match (s.parallel, s.threads) {
            (true, Some(n)) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| DpError::ThreadPool(e.to_string()))?,
            ),
            _ => None,
        };
        Ok(crate::Solver { settings: s, pool })
    }
}

/// Progress hooks, called from the thread that runs the solve. Every hook
/// does nothing by default; a CLI implements [`stage_done`](Self::stage_done)
/// to draw a progress bar.
pub trait Observer {
    /// The backward recursion starts: `stages` stages over `states` grid points.
    fn backward_started(&mut self, stages: usize, states: usize) {
        let _ = (stages, states);
    }
    /// Stage `stage` of the backward recursion is done (`done` of `total`).
    fn stage_done(&mut self, stage: usize, done: usize, total: usize) {
        let _ = (stage, done, total);
    }
    /// The backward recursion finished after `seconds`.
    fn backward_finished(&mut self, seconds: f64) {
        let _ = seconds;
    }
    /// Asked after every stage: `true` ends the solve with
    /// [`DpError::Stopped`](crate::DpError::Stopped) (e.g. on Ctrl-C).
    fn should_stop(&mut self) -> bool {
        false
    }
}

/// An [`Observer`] that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {}
