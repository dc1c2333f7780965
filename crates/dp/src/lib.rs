//! # capsimo-dp — generic dynamic programming for discrete-time optimal control
//!
//! This crate owns the optimisation engine of capsimo (paper Section 2.6, eq. 10):
//! backward recursion of the cost-to-go over a grid of continuous and discrete
//! states, and the forward pass that recovers the optimal state and control
//! trajectories. It knows nothing about cars: any problem that implements its
//! problem trait can be solved with it.
#![warn(missing_docs)]
