//! The stop flag in the sweep's own long loops, those that call no plant
//! (building and writing the variants, reading their records, writing the
//! tables): each looks at the flag once per step, so a Ctrl-C or SIGTERM
//! ends a sweep of many variants within one variant or one table row, with
//! [`capsimo::Error::Interrupted`] and nothing half-written.

use capsimo::Error;
use capsimo_plant::StopFlag;

use crate::error::SweepError;

/// A loop's look at the flag: `Err` (interrupted, naming `stage`) once it
/// is raised. `point` names the place for the tests' hook.
pub(crate) fn check(stop: &StopFlag, stage: &'static str, point: Point) -> Result<(), SweepError> {
    #[cfg(test)]
    hook::reached(point);
    #[cfg(not(test))]
    let _ = point;
    if stop.is_raised() {
        return Err(Error::Interrupted { stage }.into());
    }
    Ok(())
}

/// Where a loop looks at the flag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Point {
    /// Before each variant is built and written (the expansion, and so
    /// `capsimo sweep --emit`).
    Variant,
    /// Before each variant's record is read.
    Record,
    /// Before each row of the CSV table.
    Row,
    /// Before each column and each variant link of the HDF5 table.
    Hdf5,
}

/// The stage the expansion names when stopped.
pub(crate) const EXPANSION: &str = "sweep expansion";
/// The stage the table building names when stopped.
pub(crate) const TABLE: &str = "sweep table";

#[cfg(test)]
mod tests;

/// The tests' loop-count hook: raises the flag when a point is reached
/// for the n-th time (per thread, so tests running at once do not meet).
#[cfg(test)]
pub(crate) mod hook {
    use std::cell::{Cell, RefCell};

    use super::{Point, StopFlag};

    thread_local! {
        /// The point to raise a flag at, how many visits are left before
        /// it is raised, and the flag (the caller's own: a loop that looks
        /// at another flag does not see it).
        static AT: RefCell<Option<(Point, usize, StopFlag)>> = const { RefCell::new(None) };
        /// Visits of every point so far, per point (in [`Point`] order).
        static SEEN: Cell<[usize; 4]> = const { Cell::new([0; 4]) };
    }

    /// Raises `flag` on the `n`-th visit (1-based) of `point` from now;
    /// the visit counts start again from 0.
    pub(crate) fn raise_at(point: Point, n: usize, flag: &StopFlag) {
        AT.set(Some((point, n, flag.clone())));
        SEEN.set([0; 4]);
    }

    /// How often `point` was reached since the last [`raise_at`] or
    /// [`reset`].
    pub(crate) fn seen(point: Point) -> usize {
        SEEN.get()[point as usize]
    }

    /// No raising; visit counts from 0.
    pub(crate) fn reset() {
        AT.set(None);
        SEEN.set([0; 4]);
    }

    pub(super) fn reached(point: Point) {
        let mut seen = SEEN.get();
        seen[point as usize] += 1;
        SEEN.set(seen);
        AT.with_borrow_mut(|at| {
            if let Some((p, n, flag)) = at
                && *p == point
            {
                if *n <= 1 {
                    flag.raise();
                    *at = None;
                } else {
                    *n -= 1;
                }
            }
        });
    }
}
