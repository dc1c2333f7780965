//! # capsimo-dp — generic dynamic programming for discrete-time optimal control
//!
//! This crate owns the optimisation engine of capsimo (paper Section 2.6, eq. 10):
//! backward recursion of the cost-to-go over a grid of continuous and discrete
//! states, and the forward pass that recovers the optimal state and control
//! trajectories. It knows nothing about cars: any problem that implements its
//! problem trait can be solved with it.
//!
//! ## A tour
//!
//! * A [`StateSpace`] holds any number of continuous dimensions ([`ContinuousAxis`]:
//!   regular grids, multilinear interpolation of the cost-to-go) and discrete
//!   dimensions ([`DiscreteAxis`]: exact, never interpolated — gear, engine
//!   on/off).
//! * A [`Problem`] describes stages `k = 0..N`, and for a stage and a
//!   [`State`] enumerates its admissible controls by pushing
//!   `(control id, next state, stage cost)` into a [`TransitionSink`]. The
//!   problem prunes what is infeasible itself, may precompute per-stage
//!   tables in [`Problem::prepare_stage`], and sees the grid indices of the
//!   state during the backward pass. Optional: [`Problem::terminal_cost`] and
//!   hard final-state windows ([`FinalSet`], e.g. a charge-sustaining soc
//!   window).
//! * Optionally, [`Problem::row_transitions`] enumerates a [`Row`] of grid
//!   points that differ only in the last continuous dim at once (one
//!   control for every point: [`RowSink::push_row`]), for problems whose
//!   transitions share work along it; [`PointByPoint`] solves without it.
//! * A [`Solver`] is built by [`Solver::builder`] (parallelism, thread count,
//!   [`Boundary`] method, memory limit, [`ForwardMode`], [`OutOfGrid`] rule);
//!   [`Solver::backward`] runs the recursion in parallel over the grid
//!   points of each stage (bit-identical to a serial run) and returns a
//!   [`ValueFunction`]; [`ValueFunction::forward`] gives the [`Trajectory`]
//!   from an initial [`Point`], re-optimising the control at the actual
//!   off-grid state by default, and reports missed final windows.
//! * Before allocating, the solver estimates its memory
//!   ([`Solver::estimate_memory`]) and refuses with [`DpError::MemoryLimit`]
//!   above the configured limit. Progress goes to an [`Observer`].
//!
//! Infeasibility never leaks into the cost-to-go as a big number by default:
//! [`Boundary::LevelSet`] carries a second value function that decides
//! feasibility (Sundström, Ambühl & Guzzella 2010); [`Boundary::Line`] is
//! DPM's boundary-line method for one-state problems, and
//! [`Boundary::Penalty`] the plain big-penalty method, kept to show its error.
//!
//! ## Example
//!
//! A store bought at prices `p_k` (up to 2 units a stage) must hold between
//! 4 and 10 units at the end:
//!
//! ```
//! use capsimo_dp::*;
//!
//! struct Store { space: StateSpace, price: Vec<f64> }
//!
//! impl Problem for Store {
//!     type StageData = ();
//!     fn state_space(&self) -> &StateSpace { &self.space }
//!     fn stages(&self) -> usize { self.price.len() }
//!     fn transitions<S: TransitionSink>(&self, k: usize, _: &(), x: &State<'_>, sink: &mut S) {
//!         for u in 0..3u32 {
//!             let next = x.continuous()[0] + f64::from(u);
//!             sink.push(u, &[next], &[], self.price[k] * f64::from(u));
//!         }
//!     }
//!     fn final_set(&self) -> FinalSet { FinalSet::unconstrained().with_window(0, 4.0, 10.0) }
//! }
//!
//! # fn main() -> Result<(), DpError> {
//! let store = Store {
//!     space: StateSpace::new(vec![ContinuousAxis::new("stock", 0.0, 10.0, 11)?], vec![])?,
//!     price: vec![3.0, 1.0, 2.0, 1.0],
//! };
//! let solver = Solver::builder().build()?;
//! let (_value, traj) = solver.solve(&store, &Point::new(vec![0.0], vec![]))?;
//! assert_eq!(traj.controls, vec![0, 2, 0, 2]);   // buy when cheap
//! assert_eq!(traj.total_cost, 4.0);
//! assert!(traj.final_violations.is_empty());
//! # Ok(()) }
//! ```
#![doc = include_str!("../README.md")]

mod engine;
mod error;
mod problem;
mod settings;
mod solver;
mod space;

pub use error::{DpError, Infeasibility};
pub use problem::{NO_CONTROL, PointByPoint, PointSink, Problem, Row, RowSink, TransitionSink};
pub use settings::{
    Boundary, ForwardMode, NoObserver, Observer, OutOfGrid, Settings, SolverBuilder,
};
pub use solver::{MemoryEstimate, SolveStats, Solver, Trajectory, ValueFunction};
pub use space::{ContinuousAxis, DiscreteAxis, FinalSet, FinalViolation, Point, State, StateSpace};
