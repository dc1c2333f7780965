//! The AVX2 row loop ([`simd`](super::simd)) against the scalar paths it
//! must equal bit for bit: the 1-D level-set point ([`single_level_point`])
//! and the row sink ([`RowBest`]) without AVX2.

use super::bests::Bests;
use super::simd::{Shape, avx2, row_level};
use super::{Dim, Grid, Lookup, Read, ReadLevel, RowBest};
use crate::space::SNAP;
use crate::{ContinuousAxis, DiscreteAxis, OutOfGrid, RowSink, StateSpace};

/// One point of the 1-D level-set row loop: the transition to `x` of stage
/// cost `c` (finite), as [`Lookup::eval`] and [`BestSink`](super::BestSink)
/// treat it: a reference of the SIMD loop (its tests).
#[inline(always)]
fn single_level_point(
    r: ReadLevel<'_>,
    g: &Grid,
    a: Dim,
    best: &mut Bests,
    (j, control): (usize, u32),
    (x, c): (f64, f64),
    cap: f64,
) {
    if let Some((lv, ctg)) = r.single(g, a, x, best.feasible(j)) {
        best.consider(j, control, lv, c + ctg, cap);
    }
}

/// xorshift64*: reproducible numbers without a dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// A stored value: mostly finite (negative, zero, positive), sometimes
/// infinite (and NaN for cost-to-go values).
fn stored(rng: &mut Rng, nan: bool) -> f64 {
    match rng.below(10) {
        0 => f64::INFINITY,
        1 if nan => f64::NAN,
        2 => 0.0,
        3 => -0.0,
        _ => rng.unit() * 4.0 - 2.0,
    }
}

/// A next state on an axis `[min, max]` of `n` nodes: inside, on and
/// next to nodes (within and beyond the snap distance), at and beyond
/// the ends, infinite or NaN.
fn next_state(rng: &mut Rng, min: f64, max: f64, n: usize) -> f64 {
    let step = (max - min) / (n - 1) as f64;
    let node = min + rng.below(n as u64) as f64 * step;
    let tiny = step * SNAP * [0.25, 0.999, 1.001, 3.0][rng.below(4) as usize];
    match rng.below(12) {
        0 => node,
        1 => node + tiny,
        2 => node - tiny,
        3 => min - tiny,
        4 => max + tiny,
        5 => min - rng.unit() * (max - min),
        6 => max + rng.unit() * (max - min),
        7 => [f64::INFINITY, f64::NEG_INFINITY, f64::NAN][rng.below(3) as usize],
        _ => min + rng.unit() * (max - min),
    }
}

fn cost(rng: &mut Rng) -> f64 {
    match rng.below(12) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => 0.0,
        _ => rng.unit() * 3.0,
    }
}

/// Every field of every point, bit for bit (`feasible` follows `level`).
fn assert_same(a: &Bests, b: &Bests, what: &str) {
    for j in 0..a.len() {
        let (x, y) = (a.get(j), b.get(j));
        let bits = |b: crate::engine::Best| {
            (
                b.total.to_bits(),
                b.level.to_bits(),
                b.min_level.to_bits(),
                b.id,
                b.feasible,
            )
        };
        assert_eq!(bits(x), bits(y), "{what}, point {j}: {x:?} vs {y:?}");
    }
}

/// Whether this machine can run the AVX2 row loop. Without AVX2 the
/// equality tests fail (a green run would claim a check that did not
/// happen), unless `CAPSIMO_ALLOW_NO_AVX2=1` says that skipping is meant;
/// then the skip is printed.
fn simd_checkable() -> bool {
    if avx2() {
        return true;
    }
    assert!(
        std::env::var_os("CAPSIMO_ALLOW_NO_AVX2").is_some_and(|v| v == "1"),
        "this CPU has no AVX2, so the SIMD row loop cannot be checked against the scalar one here; set CAPSIMO_ALLOW_NO_AVX2=1 to skip this test on such a machine"
    );
    eprintln!("SKIPPED: no AVX2 (CAPSIMO_ALLOW_NO_AVX2=1): the SIMD row loop is not run here");
    false
}

/// The AVX2 loop against the scalar reference on random rows: the same
/// [`Best`](crate::engine::Best) of every point after every control,
/// and the same evaluation count.
#[test]
fn simd_row_loop_matches_scalar() {
    if !simd_checkable() {
        return;
    }
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut updates, mut feasible, mut rows) = (0u64, 0u64, 0u64);
    for case in 0..400 {
        let n = [2, 3, 5, 8, 33][case % 5];
        let (min, max) = (-0.5 + rng.unit(), 1.0 + rng.unit());
        let out = [OutOfGrid::Infeasible, OutOfGrid::Clamp][case / 5 % 2];
        let space =
            StateSpace::new(vec![ContinuousAxis::new("x", min, max, n).unwrap()], vec![]).unwrap();
        let g = Grid::new(&space, out).unwrap();
        let l: Vec<f64> = (0..n).map(|_| stored(&mut rng, false)).collect();
        let v: Vec<f64> = (0..n).map(|_| stored(&mut rng, true)).collect();
        let r = ReadLevel { v: &v, l: &l };
        let cap = [f64::INFINITY, 1.5][case / 10 % 2];
        // Row lengths around multiples of 4 (the SIMD steps and tail).
        let len = 1 + rng.below(13) as usize;
        let (mut a, mut b) = (Bests::default(), Bests::default());
        a.reset(len);
        b.reset(len);
        for control in 0..6 {
            let x: Vec<f64> = (0..len)
                .map(|_| next_state(&mut rng, min, max, n))
                .collect();
            let c: Vec<f64> = (0..len).map(|_| cost(&mut rng)).collect();
            let mut evals = 0;
            for j in 0..len {
                if c[j].is_finite() {
                    evals += 1;
                    single_level_point(r, &g, g.plane[0], &mut a, (j, control), (x[j], c[j]), cap);
                }
            }
            // SAFETY: AVX2 is checked above.
            let simd = unsafe { row_level(r, &g, Shape::Single, &mut b, control, (&x, &c), cap) };
            assert_eq!(evals, simd, "case {case}, control {control}: evaluations");
            assert_same(&a, &b, &format!("case {case}, control {control}"));
            updates += (0..len).filter(|&j| a.id[j] == control).count() as u64;
        }
        feasible += (0..len).filter(|&j| a.feasible(j)).count() as u64;
        rows += 1;
    }
    // The rows exercised both outcomes of the rule.
    assert!(
        updates > 500 && feasible > 100 && rows == 400,
        "{updates} {feasible}"
    );
}

/// The AVX2 loop of two continuous dims (heads on a node of the first
/// and between nodes, with a discrete dim) against the scalar row loop
/// of the same sink: every point's best after every control, bit for
/// bit, and the same evaluation count.
#[test]
fn simd_plane_rows_match_scalar() {
    if !simd_checkable() {
        return;
    }
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let (mut updates, mut feasible, mut heads) = (0u64, 0u64, [0u64; 3]);
    for case in 0..300 {
        let (m, n) = ([2, 3, 9][case % 3], [2, 3, 5, 8, 33][case / 3 % 5]);
        let (min0, max0) = (20.0 + rng.unit(), 100.0 + rng.unit());
        let (min1, max1) = (-0.5 + rng.unit(), 1.0 + rng.unit());
        let out = [OutOfGrid::Infeasible, OutOfGrid::Clamp][case / 15 % 2];
        let space = StateSpace::new(
            vec![
                ContinuousAxis::new("t", min0, max0, m).unwrap(),
                ContinuousAxis::new("x", min1, max1, n).unwrap(),
            ],
            vec![DiscreteAxis::new("d", 2).unwrap()],
        )
        .unwrap();
        let g = Grid::new(&space, out).unwrap();
        let states = 2 * m * n;
        let l: Vec<f64> = (0..states).map(|_| stored(&mut rng, false)).collect();
        let v: Vec<f64> = (0..states).map(|_| stored(&mut rng, true)).collect();
        let lookup = Lookup::Level { v: &v, l: &l };
        let cap = [f64::INFINITY, 1.5][case / 30 % 2];
        let (mut wa, mut wb) = ([0.0; 2], [0.0; 2]);
        let mut scalar = RowBest::new(&g, lookup, &mut wa, cap).scalar_only();
        let mut simd = RowBest::new(&g, lookup, &mut wb, cap);
        // The last dim's row: its n nodes, as the solver's rows.
        scalar.reset(n);
        simd.reset(n);
        for control in 0..6 {
            // The first dim's next value: on a node, near one (snapped
            // or not), between nodes, or beyond the ends.
            let head = next_state(&mut rng, min0, max0, m);
            let d = [rng.below(2) as u32];
            let x: Vec<f64> = (0..n)
                .map(|_| next_state(&mut rng, min1, max1, n))
                .collect();
            let c: Vec<f64> = (0..n).map(|_| cost(&mut rng)).collect();
            let before = (scalar.evals, simd.evals);
            scalar.push_row(control, &[head], &d, &x, &c);
            simd.push_row(control, &[head], &d, &x, &c);
            assert_eq!(
                scalar.evals - before.0,
                simd.evals - before.1,
                "case {case}, control {control}: evaluations"
            );
            assert_same(
                &scalar.best,
                &simd.best,
                &format!("case {case}, control {control}, head {head}"),
            );
            let shape = simd.shape_of(head, &d);
            heads[shape] += 1;
            updates += (0..n).filter(|&j| scalar.best.id[j] == control).count() as u64;
        }
        feasible += (0..n).filter(|&j| scalar.best.feasible(j)).count() as u64;
    }
    // Both outcomes of the rule, and every head shape, were exercised.
    assert!(
        updates > 400 && feasible > 100 && heads.iter().all(|&h| h > 100),
        "{updates} {feasible} {heads:?}"
    );
}
