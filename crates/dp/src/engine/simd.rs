//! The AVX2 row loop of level-set mode ([`ReadLevel`]) for the commonest
//! shapes: one continuous dim and no discrete one ([`Shape::Single`]), and
//! two continuous dims, any discrete ones, the first dim's next value shared
//! by the row ([`Shape::Edge`], [`Shape::Plane`]). Four points per step,
//! branch free: [`Grid::position_of`] (snap bands and clamping included),
//! [`Grid::cell_of`]'s snap rules, the interpolations of
//! [`Lerp::at`](super::Lerp) and [`Fixed::at`](super::Fixed), the masks of
//! [`ReadLevel::combine`] and
//! [`Best::consider`](super::Best::consider)'s rule, all as compares and
//! blends. Every lane computes the same operations in the same order as the
//! scalar code (separate multiplies and adds: no FMA), so the results are
//! bit for bit those of the scalar row loop (the tests below hold them to
//! it).

use super::bests::Bests;
use super::{Grid, ReadLevel};

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Whether this CPU runs [`row_level`] (checked once per [`RowBest`](super::RowBest)).
pub(super) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The interpolation a row push's lookups share, from the located head
/// ([`Head`](super::rows) in level-set mode).
#[derive(Debug, Clone, Copy)]
pub(super) enum Shape {
    /// One continuous dim, no discrete one: [`Lerp`](super::Lerp) along it.
    Single,
    /// Two continuous dims, the first on a node: [`Edge`](super::Edge)
    /// along the second from flat index `base`.
    Edge { base: usize },
    /// Two continuous dims: [`Plane`](super::Plane) from lower corner
    /// `base`, the first dim's stride `s0` and upper weight `w0`.
    Plane { base: usize, s0: usize, w0: f64 },
}

/// [`step4`]'s interpolations, by [`Shape`] (a const parameter: one
/// monomorphic loop each).
const SINGLE: u8 = 0;
const EDGE: u8 = 1;
const PLANE: u8 = 2;

/// The stored arrays of a row's lookups, from the head's flat index on, of
/// the last dim's `n` nodes each: levels and values at the lower (`l0`,
/// `v0`) and, for [`Shape::Plane`], the upper node of the first dim (`l1`,
/// `v1`; the lower ones again otherwise), and that dim's weights.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Src<'a> {
    l0: &'a [f64],
    v0: &'a [f64],
    l1: &'a [f64],
    v1: &'a [f64],
    /// The upper weight `w0` and `1 − w0` of [`Shape::Plane`].
    w0: __m256d,
    g0: __m256d,
}

/// The loop's constants, broadcast once per row push.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Consts {
    zero: __m256d,
    one: __m256d,
    inf: __m256d,
    neg_inf: __m256d,
    /// All bits but the sign.
    abs: __m256d,
    min: __m256d,
    inv_step: __m256d,
    last: __m256d,
    snap: __m256d,
    neg_snap: __m256d,
    /// `1 − SNAP`.
    snap_hi: __m256d,
    /// `last + SNAP`.
    last_snap: __m256d,
    /// All ones when clamping.
    clamp: __m256d,
    cap: __m256d,
    /// The last cell's lower node, `n − 2`.
    top: __m128i,
    iota: __m128i,
    /// The lane numbers 0..4, as 64-bit integers.
    lane: __m256i,
    nan: __m256d,
    control: __m128i,
}

/// One control's transitions from every point of a row in level-set mode,
/// the lookups of shape `shape`: `last` the next values of the last
/// continuous dim, `cost` the stage costs (non-finite: not admissible),
/// totals capped at `cap`; returns the number of evaluations (admissible
/// transitions). `last` and `cost` have `best.len()` values.
///
/// # Safety
/// The CPU must have AVX2 ([`avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn row_level(
    r: ReadLevel<'_>,
    g: &Grid,
    shape: Shape,
    best: &mut Bests,
    control: u32,
    (last, cost): (&[f64], &[f64]),
    cap: f64,
) -> u64 {
    let a = match shape {
        Shape::Single => g.plane[0],
        Shape::Edge { .. } | Shape::Plane { .. } => g.plane[1],
    };
    let n = best.len();
    // The bounds of the unchecked loads and stores: the row's arrays,
    // `best` padded to whole steps, and nodes i and i + 1 of the stored
    // arrays' slices for lower nodes i <= a.n − 2 (`Grid::new` gives
    // a.n >= 2; the slices below are of a.n values, the last dim's nodes
    // consecutive: stride 1).
    let padded = n.next_multiple_of(4);
    assert!(last.len() == n && cost.len() == n);
    assert!(
        [
            best.total.len(),
            best.level.len(),
            best.min_level.len(),
            best.id.len()
        ]
        .iter()
        .all(|&len| len >= padded)
    );
    assert!(a.n >= 2 && a.stride == 1);
    let at = |base: usize| (&r.l[base..][..a.n], &r.v[base..][..a.n]);
    let (lower, upper, w0) = match shape {
        Shape::Single => (at(0), at(0), 0.0),
        Shape::Edge { base } => (at(base), at(base), 0.0),
        Shape::Plane { base, s0, w0 } => (at(base), at(base + s0), w0),
    };
    let src = Src {
        l0: lower.0,
        v0: lower.1,
        l1: upper.0,
        v1: upper.1,
        w0: _mm256_set1_pd(w0),
        g0: _mm256_set1_pd(1.0 - w0),
    };
    let snap = crate::space::SNAP;
    let k = Consts {
        zero: _mm256_setzero_pd(),
        one: _mm256_set1_pd(1.0),
        inf: _mm256_set1_pd(f64::INFINITY),
        neg_inf: _mm256_set1_pd(f64::NEG_INFINITY),
        abs: _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX)),
        min: _mm256_set1_pd(a.min),
        inv_step: _mm256_set1_pd(a.inv_step),
        last: _mm256_set1_pd(a.last),
        snap: _mm256_set1_pd(snap),
        neg_snap: _mm256_set1_pd(-snap),
        snap_hi: _mm256_set1_pd(1.0 - snap),
        last_snap: _mm256_set1_pd(a.last + snap),
        clamp: _mm256_castsi256_pd(_mm256_set1_epi64x(-i64::from(g.clamp))),
        cap: _mm256_set1_pd(cap),
        top: _mm_set1_epi32((a.n - 2) as i32),
        iota: _mm_setr_epi32(0, 1, 2, 3),
        lane: _mm256_setr_epi64x(0, 1, 2, 3),
        nan: _mm256_set1_pd(f64::NAN),
        control: _mm_set1_epi32(control as i32),
    };
    // SAFETY: AVX2 (this function's contract); the bounds are asserted above.
    unsafe {
        match shape {
            Shape::Single => row_loop::<SINGLE>(&k, src, best, (last, cost)),
            Shape::Edge { .. } => row_loop::<EDGE>(&k, src, best, (last, cost)),
            Shape::Plane { .. } => row_loop::<PLANE>(&k, src, best, (last, cost)),
        }
    }
}

/// [`row_level`]'s loop over the row in steps of 4 points, with the
/// interpolation `S` (one of [`SINGLE`], [`EDGE`], [`PLANE`]).
///
/// # Safety
/// AVX2; as [`step4`], for every step.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn row_loop<const S: u8>(
    k: &Consts,
    src: Src<'_>,
    best: &mut Bests,
    (last, cost): (&[f64], &[f64]),
) -> u64 {
    let n = best.len();
    // Per lane: the number of admissible points.
    let mut evals = _mm256_setzero_si256();
    for j in (0..n).step_by(4) {
        let (x, c) = if j + 4 <= n {
            // SAFETY: j + 4 <= n = last.len() = cost.len().
            unsafe {
                (
                    _mm256_loadu_pd(last.as_ptr().add(j)),
                    _mm256_loadu_pd(cost.as_ptr().add(j)),
                )
            }
        } else {
            // The tail: the lanes past the row's end read nothing and get
            // a NaN cost (inadmissible), into the padding of `best`.
            let lanes = _mm256_cmpgt_epi64(_mm256_set1_epi64x((n - j) as i64), k.lane);
            // SAFETY: the loads read only lanes j.. < n (the mask).
            unsafe {
                let x = _mm256_maskload_pd(last.as_ptr().add(j), lanes);
                let c = _mm256_maskload_pd(cost.as_ptr().add(j), lanes);
                (x, _mm256_blendv_pd(k.nan, c, _mm256_castsi256_pd(lanes)))
            }
        };
        // SAFETY: `best` holds n rounded up to 4 points; the node bounds
        // are the caller's. (One call site: it is inlined.)
        unsafe { step4::<S>(k, src, best, j, (x, c), &mut evals) };
    }
    let mut lanes = [0u64; 4];
    // SAFETY: 32 bytes into a [u64; 4].
    unsafe { _mm256_storeu_si256(lanes.as_mut_ptr().cast(), evals) };
    lanes.iter().sum()
}

/// Points `j..j + 4` of [`row_level`]: next values `x`, stage costs `c`;
/// adds each lane's admissible point to `evals`.
///
/// # Safety
/// AVX2; `best` holds at least `j + 4` points; `src`'s arrays hold at least
/// the `n >= 2` nodes of `k.top`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn step4<const S: u8>(
    k: &Consts,
    src: Src<'_>,
    best: &mut Bests,
    j: usize,
    (x, c): (__m256d, __m256d),
    evals: &mut __m256i,
) {
    let lt = |a, b| _mm256_cmp_pd::<_CMP_LT_OQ>(a, b);
    let le = |a, b| _mm256_cmp_pd::<_CMP_LE_OQ>(a, b);
    let (and, or, andnot) = (_mm256_and_pd, _mm256_or_pd, _mm256_andnot_pd);
    // |c| < inf: finite (false for NaN), i.e. admissible.
    let cfin = lt(and(c, k.abs), k.inf);
    let t = _mm256_mul_pd(_mm256_sub_pd(x, k.min), k.inv_step);
    // `Grid::position_of`: t itself in [0, last]; 0 or last in the snap
    // bands (or, clamping, anywhere beyond but ±inf); NaN never. Mostly
    // every admissible point is inside: the rest only then.
    let inside = and(le(k.zero, t), le(t, k.last));
    let (t, act) = if _mm256_testc_pd(inside, cfin) != 0 {
        (t, and(cfin, inside))
    } else {
        let below = and(
            lt(t, k.zero),
            or(le(k.neg_snap, t), and(k.clamp, lt(k.neg_inf, t))),
        );
        let above = and(
            lt(k.last, t),
            or(le(t, k.last_snap), and(k.clamp, lt(t, k.inf))),
        );
        let t = _mm256_blendv_pd(_mm256_blendv_pd(t, k.last, above), k.zero, below);
        (t, and(cfin, or(inside, or(below, above))))
    };
    // − (−1) per admissible lane.
    *evals = _mm256_sub_epi64(*evals, _mm256_castpd_si256(cfin));
    if _mm256_testz_pd(act, act) != 0 {
        return;
    }
    // `Grid::cell_of` on the position (0 in the other lanes, so their nodes
    // are in range too).
    let t = and(act, t);
    let mut i = _mm256_cvttpd_epi32(t);
    let f = _mm256_sub_pd(t, _mm256_cvtepi32_pd(i));
    let lo = lt(f, k.snap);
    let hi = andnot(lo, lt(k.snap_hi, f));
    let f = _mm256_blendv_pd(f, k.zero, or(lo, hi));
    i = _mm_sub_epi32(i, narrow(hi)); // + 1 where hi (−1 in the mask)
    let end = _mm_cmpgt_epi32(i, k.top); // i + 1 >= n
    i = _mm_blendv_epi8(i, k.top, end);
    let f = _mm256_blendv_pd(f, k.one, _mm256_castsi256_pd(_mm256_cvtepi32_epi64(end)));
    // SAFETY: every lane's i is in [0, n − 2] (the caller's contract).
    let (lv, ctg) = unsafe { interpolate::<S>(k, src, i, f) };
    // `ReadLevel::combine`: an infinite (or NaN) level is skipped.
    let ok = and(act, lt(and(lv, k.abs), k.inf));
    // SAFETY: j + 4 <= the length of every array of `best`.
    let (old_total, old_level, old_min, old_id) = unsafe {
        (
            _mm256_loadu_pd(best.total.as_ptr().add(j)),
            _mm256_loadu_pd(best.level.as_ptr().add(j)),
            _mm256_loadu_pd(best.min_level.as_ptr().add(j)),
            _mm_loadu_si128(best.id.as_ptr().add(j).cast()),
        )
    };
    // `ReadLevel::combine` gives an infeasible transition past a feasible
    // one an infinite cost-to-go; such a transition never wins below, so
    // the interpolated value is used as it is.
    // `Best::consider`: by the key (max(level, 0), total), the first
    // smaller. The same rule: feasible ones (key 0) before infeasible
    // ones, those by level; each by total (never NaN).
    let sum = _mm256_add_pd(c, ctg);
    let total = _mm256_blendv_pd(k.cap, sum, lt(sum, k.cap));
    let (key, old_key) = (_mm256_max_pd(lv, k.zero), _mm256_max_pd(old_level, k.zero));
    let less = lt(total, old_total);
    let better = and(
        ok,
        or(
            lt(key, old_key),
            and(_mm256_cmp_pd::<_CMP_EQ_OQ>(key, old_key), less),
        ),
    );
    let new_min = and(ok, lt(lv, old_min));
    let id = _mm_blendv_epi8(old_id, k.control, narrow(better));
    // SAFETY: as the loads above.
    unsafe {
        let p = |a: &mut Vec<f64>| a.as_mut_ptr().add(j);
        _mm256_storeu_pd(
            p(&mut best.total),
            _mm256_blendv_pd(old_total, total, better),
        );
        _mm256_storeu_pd(p(&mut best.level), _mm256_blendv_pd(old_level, lv, better));
        _mm256_storeu_pd(
            p(&mut best.min_level),
            _mm256_blendv_pd(old_min, lv, new_min),
        );
        _mm_storeu_si128(best.id.as_mut_ptr().add(j).cast(), id);
    }
}

/// `(level, value)` of lanes at lower nodes `i` of the last dim, upper
/// weights `f`, interpolated as [`Lerp::at`](super::Lerp) (`SINGLE`) or
/// [`Fixed::at`](super::Fixed) of an [`Edge`](super::Edge) or a
/// [`Plane`](super::Plane) does it.
///
/// # Safety
/// AVX2; every lane of `i` in `[0, n − 2]` for `src`'s arrays of `n` values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn interpolate<const S: u8>(
    k: &Consts,
    src: Src<'_>,
    i: __m128i,
    f: __m256d,
) -> (__m256d, __m256d) {
    let (mul, add) = (_mm256_mul_pd, _mm256_add_pd);
    // SAFETY: the caller's contract.
    let (la, lb, va, vb) = unsafe { nodes(src.l0, src.v0, i, k.iota) };
    let g1 = _mm256_sub_pd(k.one, f);
    if S == SINGLE {
        // `Lerp::at`: the lower node alone on a node (an infinite upper one
        // must not leak), else (1 − f)·a + f·b.
        let on_node = _mm256_cmp_pd::<_CMP_EQ_OQ>(f, k.zero);
        let lerp = |a, b| _mm256_blendv_pd(add(mul(g1, a), mul(f, b)), a, on_node);
        return (lerp(la, lb), lerp(va, vb));
    }
    // `Fixed::at`: from 0, each corner's weight times its value in order,
    // +0 for a corner of weight 0 (an infinite value must not leak).
    let term = |w: __m256d, x| _mm256_and_pd(mul(w, x), _mm256_cmp_pd::<_CMP_NEQ_UQ>(w, k.zero));
    if S == EDGE {
        // Corners (lower, upper) of the last dim, weights (1 − f, f).
        let sum = |a, b| add(add(k.zero, term(g1, a)), term(f, b));
        return (sum(la, lb), sum(va, vb));
    }
    // SAFETY: the caller's contract.
    let (la1, lb1, va1, vb1) = unsafe { nodes(src.l1, src.v1, i, k.iota) };
    // `Plane::new`'s corners in order: offsets 0, s0, 1, s0 + 1.
    let cw = [
        mul(src.g0, g1),
        mul(src.w0, g1),
        mul(src.g0, f),
        mul(src.w0, f),
    ];
    let sum = |x: [__m256d; 4]| {
        let acc = add(k.zero, term(cw[0], x[0]));
        let acc = add(acc, term(cw[1], x[1]));
        let acc = add(acc, term(cw[2], x[2]));
        add(acc, term(cw[3], x[3]))
    };
    (sum([la, la1, lb, lb1]), sum([va, va1, vb, vb1]))
}

/// A 4 × 64-bit lane mask as 4 × 32 bits (each lane's low half).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn narrow(m: __m256d) -> __m128i {
    let (lo, hi) = (_mm256_castpd256_pd128(m), _mm256_extractf128_pd::<1>(m));
    _mm_castps_si128(_mm_shuffle_ps::<0b10_00_10_00>(
        _mm_castpd_ps(lo),
        _mm_castpd_ps(hi),
    ))
}

/// `(l[i], l[i + 1], v[i], v[i + 1])` lane by lane. Consecutive points
/// mostly fall in consecutive cells (the next state moves by about one
/// node per point), then each is two plain loads; otherwise one 16-byte
/// load per lane and array, transposed.
///
/// # Safety
/// Every lane of `i` must be in `[0, min(l.len(), v.len()) − 2]`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn nodes(
    l: &[f64],
    v: &[f64],
    i: __m128i,
    iota: __m128i,
) -> (__m256d, __m256d, __m256d, __m256d) {
    let i0 = _mm_cvtsi128_si32(i) as usize;
    let run = _mm_add_epi32(_mm_shuffle_epi32::<0>(i), iota);
    if _mm_movemask_epi8(_mm_cmpeq_epi32(i, run)) == 0xffff {
        // SAFETY: i0 + 3 is lane 3's node, so i0 + 4 < len.
        return unsafe {
            let at = |a: &[f64], o: usize| _mm256_loadu_pd(a.as_ptr().add(i0 + o));
            (at(l, 0), at(l, 1), at(v, 0), at(v, 1))
        };
    }
    let ix = [
        i0,
        _mm_extract_epi32::<1>(i) as usize,
        _mm_extract_epi32::<2>(i) as usize,
        _mm_extract_epi32::<3>(i) as usize,
    ];
    // SAFETY: ix[k] + 1 < len for both arrays (the caller's contract).
    let pair = |a: &[f64], k: usize| unsafe { _mm_loadu_pd(a.as_ptr().add(ix[k])) };
    let split = |a: &[f64]| {
        let (p0, p1, p2, p3) = (pair(a, 0), pair(a, 1), pair(a, 2), pair(a, 3));
        (
            _mm256_set_m128d(_mm_unpacklo_pd(p2, p3), _mm_unpacklo_pd(p0, p1)),
            _mm256_set_m128d(_mm_unpackhi_pd(p2, p3), _mm_unpackhi_pd(p0, p1)),
        )
    };
    let ((la, lb), (va, vb)) = (split(l), split(v));
    (la, lb, va, vb)
}
