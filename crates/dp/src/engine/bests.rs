//! The best transitions of a row's points as structure of arrays: what the
//! row sink ([`RowBest`](super::RowBest)) keeps and the SIMD row loop
//! ([`simd`](super::simd)) reads and blends.

use super::Best;

/// The [`Best`] transitions of a row's points, as structure of arrays (the
/// SIMD row loop reads and blends four points' fields at once). A point's
/// `feasible` is not stored: it is `level <= 0`, as [`Best::consider`] sets
/// it (and [`Best::NONE`]'s infinite level is infeasible). The arrays are
/// padded to a multiple of 4 points with [`Best::NONE`] (whole SIMD steps).
#[derive(Debug, Default)]
pub(crate) struct Bests {
    n: usize,
    pub total: Vec<f64>,
    pub level: Vec<f64>,
    pub min_level: Vec<f64>,
    pub id: Vec<u32>,
}

impl Bests {
    /// `n` points with nothing considered yet.
    pub fn reset(&mut self, n: usize) {
        self.n = n;
        let (b, padded) = (Best::NONE, n.next_multiple_of(4));
        for (a, x) in [
            (&mut self.total, b.total),
            (&mut self.level, b.level),
            (&mut self.min_level, b.min_level),
        ] {
            a.clear();
            a.resize(padded, x);
        }
        self.id.clear();
        self.id.resize(padded, b.id);
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Point `j`'s best transition.
    #[inline(always)]
    pub fn get(&self, j: usize) -> Best {
        let level = self.level[j];
        Best {
            total: self.total[j],
            level,
            feasible: level <= 0.0,
            id: self.id[j],
            min_level: self.min_level[j],
        }
    }

    /// Whether point `j`'s best transition is feasible.
    #[inline(always)]
    pub fn feasible(&self, j: usize) -> bool {
        self.level[j] <= 0.0
    }

    /// [`Best::consider`] for point `j`.
    #[inline(always)]
    pub fn consider(&mut self, j: usize, control: u32, lv: f64, sum: f64, cap: f64) {
        let mut f = self.fields();
        f.consider(j, control, lv, sum, cap);
    }

    /// The arrays of the `len()` points, as slices of that length (loops
    /// over them need no bounds checks).
    #[inline(always)]
    pub(super) fn fields(&mut self) -> Fields<'_> {
        let n = self.n;
        Fields {
            total: &mut self.total[..n],
            level: &mut self.level[..n],
            min_level: &mut self.min_level[..n],
            id: &mut self.id[..n],
        }
    }
}

/// [`Bests`]'s arrays of one row, of one length.
pub(super) struct Fields<'a> {
    total: &'a mut [f64],
    /// Each point's level (the feasibility measure).
    pub(super) level: &'a mut [f64],
    min_level: &'a mut [f64],
    id: &'a mut [u32],
}

impl Fields<'_> {
    /// [`Best::consider`] for point `j`.
    #[inline(always)]
    pub(super) fn consider(&mut self, j: usize, control: u32, lv: f64, sum: f64, cap: f64) {
        let level = self.level[j];
        let mut b = Best {
            total: self.total[j],
            level,
            feasible: level <= 0.0,
            id: self.id[j],
            min_level: self.min_level[j],
        };
        if b.consider(control, lv, sum, cap) {
            self.total[j] = b.total;
            self.level[j] = b.level;
            self.id[j] = b.id;
        }
        self.min_level[j] = b.min_level;
    }
}
