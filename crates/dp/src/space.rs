//! State spaces: regular continuous grids, exact discrete dimensions, the
//! state view handed to a problem, and final-state constraints.

use crate::DpError;

/// Snapping tolerance, in grid steps: a continuous value this close to a grid
/// node is treated as lying on it, so problems whose dynamics land on nodes
/// are solved exactly despite rounding.
pub(crate) const SNAP: f64 = 1e-9;

/// A continuous state dimension discretised on a regular grid of `n` points
/// from `min` to `max` (both included). The cost-to-go is interpolated
/// linearly between the points; values outside `[min, max]` are outside the
/// state space (see [`OutOfGrid`](crate::OutOfGrid)).
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousAxis {
    name: String,
    min: f64,
    max: f64,
    n: usize,
}

impl ContinuousAxis {
    /// A regular grid `linspace(min, max, n)`; needs `n >= 2`, finite
    /// `min < max`.
    pub fn new(name: impl Into<String>, min: f64, max: f64, n: usize) -> Result<Self, DpError> {
        let name = name.into();
        let bad = |reason: String| DpError::InvalidGrid {
            dim: name.clone(),
            reason,
        };
        if n < 2 {
            return Err(bad(format!("needs at least 2 points, got {n}")));
        }
        if !(min.is_finite() && max.is_finite() && min < max) {
            return Err(bad(format!("needs finite min < max, got [{min}, {max}]")));
        }
        Ok(Self { name, min, max, n })
    }
    /// Name of the dimension (used in messages).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Lower end of the grid.
    pub fn min(&self) -> f64 {
        self.min
    }
    /// Upper end of the grid.
    pub fn max(&self) -> f64 {
        self.max
    }
    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.n
    }
    /// Always false: an axis has at least two points.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Grid spacing `(max - min) / (n - 1)`.
    pub fn step(&self) -> f64 {
        (self.max - self.min) / (self.n - 1) as f64
    }
    /// Value of grid point `i` (as MATLAB's `linspace`; the last point is
    /// exactly `max`).
    pub fn value(&self, i: usize) -> f64 {
        if i + 1 >= self.n {
            self.max
        } else {
            self.min + i as f64 * self.step()
        }
    }
    /// All grid values.
    pub fn values(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.value(i)).collect()
    }
}

/// A discrete state dimension with values `0..n` (gear, engine on/off, ...).
/// The solver never interpolates across it: next-state indices are exact.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteAxis {
    name: String,
    n: usize,
}

impl DiscreteAxis {
    /// A discrete dimension with `n >= 1` values `0..n`.
    pub fn new(name: impl Into<String>, n: usize) -> Result<Self, DpError> {
        let name = name.into();
        if n == 0 || n > u32::MAX as usize {
            return Err(DpError::InvalidGrid {
                dim: name,
                reason: format!("needs 1..=2^32-1 values, got {n}"),
            });
        }
        Ok(Self { name, n })
    }
    /// Name of the dimension.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Number of values.
    pub fn len(&self) -> usize {
        self.n
    }
    /// Always false: a discrete axis has at least one value.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The state space: any number of continuous [`ContinuousAxis`] dimensions and any
/// number of [`DiscreteAxis`] dimensions (at least one dimension in all).
///
/// Grid points are numbered with the discrete dimensions outermost and the
/// last continuous dimension fastest; [`State::flat_index`] gives this number.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    continuous: Vec<ContinuousAxis>,
    discrete: Vec<DiscreteAxis>,
}

impl StateSpace {
    /// A state space from its continuous and discrete dimensions.
    pub fn new(
        continuous: Vec<ContinuousAxis>,
        discrete: Vec<DiscreteAxis>,
    ) -> Result<Self, DpError> {
        if continuous.is_empty() && discrete.is_empty() {
            return Err(DpError::InvalidGrid {
                dim: "<none>".into(),
                reason: "a state space needs at least one dimension".into(),
            });
        }
        if continuous.len() > 16 {
            return Err(DpError::InvalidGrid {
                dim: continuous[16].name().into(),
                reason: "at most 16 continuous dimensions (2^d interpolation corners)".into(),
            });
        }
        Ok(Self {
            continuous,
            discrete,
        })
    }
    /// The continuous dimensions.
    pub fn continuous(&self) -> &[ContinuousAxis] {
        &self.continuous
    }
    /// The discrete dimensions.
    pub fn discrete(&self) -> &[DiscreteAxis] {
        &self.discrete
    }
    /// Number of grid points (product of all dimension sizes), `None` on
    /// overflow.
    pub fn num_states(&self) -> Option<usize> {
        self.continuous
            .iter()
            .map(ContinuousAxis::len)
            .chain(self.discrete.iter().map(DiscreteAxis::len))
            .try_fold(1usize, |a, n| a.checked_mul(n))
    }
    /// Human-readable sizes, e.g. `soc[801] x gear{7} = 5607 points`.
    pub fn describe(&self) -> String {
        let dims: Vec<String> = self
            .continuous
            .iter()
            .map(|a| format!("{}[{}]", a.name, a.n))
            .chain(
                self.discrete
                    .iter()
                    .map(|a| format!("{}{{{}}}", a.name, a.n)),
            )
            .collect();
        match self.num_states() {
            Some(n) => format!("{} = {n} points", dims.join(" x ")),
            None => format!("{} = overflowing points", dims.join(" x ")),
        }
    }
}

/// A state as the solver hands it to a problem: continuous values, discrete
/// indices and, when the state is a grid point, its grid indices.
///
/// During the backward recursion every state is a grid point; the forward pass
/// calls the problem at off-grid states, where [`State::grid_index`] is `None`.
#[derive(Debug, Clone, Copy)]
pub struct State<'a> {
    continuous: &'a [f64],
    discrete: &'a [u32],
    grid: Option<(&'a [usize], usize)>,
}

impl<'a> State<'a> {
    /// An off-grid state (for calling a problem directly, e.g. in tests).
    pub fn new(continuous: &'a [f64], discrete: &'a [u32]) -> Self {
        Self {
            continuous,
            discrete,
            grid: None,
        }
    }
    pub(crate) fn on_grid(
        continuous: &'a [f64],
        discrete: &'a [u32],
        idx: &'a [usize],
        flat: usize,
    ) -> Self {
        Self {
            continuous,
            discrete,
            grid: Some((idx, flat)),
        }
    }
    /// Values of the continuous dimensions, in state-space order.
    pub fn continuous(&self) -> &'a [f64] {
        self.continuous
    }
    /// Indices of the discrete dimensions, in state-space order.
    pub fn discrete(&self) -> &'a [u32] {
        self.discrete
    }
    /// Grid indices of the continuous dimensions when the state is a grid
    /// point (backward pass), `None` off the grid (forward pass).
    pub fn grid_index(&self) -> Option<&'a [usize]> {
        self.grid.map(|g| g.0)
    }
    /// Flat grid-point number (see [`StateSpace`]) when on the grid.
    pub fn flat_index(&self) -> Option<usize> {
        self.grid.map(|g| g.1)
    }
}

/// An owned state, used for initial states and trajectories.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Continuous values.
    pub continuous: Vec<f64>,
    /// Discrete indices.
    pub discrete: Vec<u32>,
}

impl Point {
    /// A point from its continuous values and discrete indices.
    pub fn new(continuous: Vec<f64>, discrete: Vec<u32>) -> Self {
        Self {
            continuous,
            discrete,
        }
    }
    /// Borrow as a [`State`] (off-grid).
    pub fn as_state(&self) -> State<'_> {
        State::new(&self.continuous, &self.discrete)
    }
}

/// Hard constraint on the final state `x(N)`: a window `[lo, hi]` on any of
/// the continuous dimensions (e.g. a charge-sustaining soc window). Soft
/// final costs belong in [`Problem::terminal_cost`](crate::Problem::terminal_cost).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FinalSet {
    windows: Vec<(usize, f64, f64)>,
}

impl FinalSet {
    /// No final-state constraint.
    pub fn unconstrained() -> Self {
        Self::default()
    }
    /// Adds the constraint `lo <= x_dim(N) <= hi` on continuous dimension
    /// `dim` (checked against the state space when solving).
    pub fn with_window(mut self, dim: usize, lo: f64, hi: f64) -> Self {
        self.windows.push((dim, lo, hi));
        self
    }
    /// The windows as `(dim, lo, hi)`.
    pub fn windows(&self) -> &[(usize, f64, f64)] {
        &self.windows
    }
    pub(crate) fn validate(&self, space: &StateSpace) -> Result<(), DpError> {
        for &(dim, lo, hi) in &self.windows {
            let Some(axis) = space.continuous().get(dim) else {
                return Err(DpError::InvalidProblem {
                    reason: format!(
                        "final window on continuous dimension {dim}, which does not exist"
                    ),
                });
            };
            if lo.is_nan() || hi.is_nan() || lo > hi || hi < axis.min() || lo > axis.max() {
                return Err(DpError::InvalidProblem {
                    reason: format!(
                        "final window [{lo}, {hi}] on `{}` is empty or outside its grid [{}, {}]",
                        axis.name(),
                        axis.min(),
                        axis.max()
                    ),
                });
            }
        }
        Ok(())
    }
    /// Signed violation in grid steps: `<= 0` inside every window (the more
    /// negative the deeper inside), `> 0` outside. `-1` when unconstrained.
    pub(crate) fn level(&self, space: &StateSpace, x: &[f64]) -> f64 {
        self.windows.iter().fold(
            if self.windows.is_empty() {
                -1.0
            } else {
                f64::NEG_INFINITY
            },
            |acc, &(dim, lo, hi)| {
                let step = space.continuous()[dim].step();
                acc.max((lo - x[dim]).max(x[dim] - hi) / step)
            },
        )
    }
    /// Amount by which `x` lies outside each window, in state units.
    pub(crate) fn violations(&self, space: &StateSpace, x: &[f64]) -> Vec<FinalViolation> {
        self.windows
            .iter()
            .filter_map(|&(dim, lo, hi)| {
                let v = x[dim];
                (v < lo || v > hi).then(|| FinalViolation {
                    dim: space.continuous()[dim].name().to_owned(),
                    value: v,
                    lo,
                    hi,
                })
            })
            .collect()
    }
}

/// A final-state window that the forward trajectory misses.
#[derive(Debug, Clone, PartialEq)]
pub struct FinalViolation {
    /// Name of the continuous dimension.
    pub dim: String,
    /// Its final value.
    pub value: f64,
    /// Window lower bound.
    pub lo: f64,
    /// Window upper bound.
    pub hi: f64,
}
