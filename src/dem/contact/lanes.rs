//! What the four-lane contact paths share (`hertz4`, `linear4`): the batch of pairs a call computes and its
//! results (structure of arrays), the particle arrays the lanes read, where the pairs' states lie, and the lanes'
//! arithmetic (AVX: four f64 per register) — IEEE add, subtract, multiply, divide and square root, lane-wise and
//! never fused (no FMA: the functions enable `avx` only), vectors formed as nalgebra forms them, and the pair
//! geometry of `World::pair_geom` — so that every lane's bits are the scalar path's.
//!
//! The pair kernel's blocks (`world::PairCtx::block_lanes`) gather the pairs to compute (those within reach or
//! live), run a style's lanes over the batch and add the results to the particles themselves, in the blocks'
//! fixed order: the scatter stays scalar, so the sums are formed as the scalar kernel forms them, the same bits
//! for any thread count.

use super::PairState;
use crate::dem::math::{Dim, VecN};

/// How many pairs one call computes at most (a multiple of 4).
pub const BATCH: usize = 64;

/// Whether this processor runs the lanes (AVX, detected at run time).
pub fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The particle arrays the lanes read (`Dim::N` f64 per vector, `D::A::LEN` per angular vector).
#[derive(Clone, Copy)]
pub struct Arrays {
    pub pos: *const f64,
    pub vel: *const f64,
    pub omega: *const f64,
    pub radius: *const f64,
    pub mass: *const f64,
}

/// The pairs' states where they lie in the caller's pair list: pair k's at `base + k·stride` bytes (the list's
/// element size; this module knows the state, not the list).
#[derive(Clone, Copy)]
pub struct States {
    pub base: *mut u8,
    pub stride: usize,
}

impl States {
    #[inline(always)]
    pub(crate) fn at<D: Dim>(&self, k: usize) -> *mut PairState<D> {
        self.base.wrapping_add(k * self.stride) as *mut PairState<D>
    }
}

/// One call's pairs and results, structure of arrays: entry c is pair `k[c]` of particles `i[c]` < `j[c]`.
pub struct Batch {
    pub n: usize,
    pub k: [u32; BATCH],
    pub i: [u32; BATCH],
    pub j: [u32; BATCH],
    /// The pair's far slot (`neighbor::Blocks::far`), `u32::MAX` for a pair that is not far.
    pub slot: [u32; BATCH],
    /// The caller's: how many of the entries are each particle's of its run.
    pub count: [u8; BATCH],
    /// The force on j (n·F_n + F_s).
    pub f: [[f64; BATCH]; 3],
    /// Its torque on j (arm_j × f + M_j) and on i (arm_i × (−f) − M_j): 3 components in 3D, 1 in 2D.
    pub tj: [[f64; BATCH]; 3],
    pub ti: [[f64; BATCH]; 3],
    /// `StyleOut::k_n` and `k_s` (0 for an open contact).
    pub kn: [f64; BATCH],
    pub ks: [f64; BATCH],
    /// `StyleOut::k_rot` (0 where the style has no rotational stiffness: hertz without rolling resistance).
    pub kr: [f64; BATCH],
    /// 1 where the pair's bond broke in this call: its state holds the bond as updated, for the caller to report
    /// and remove (`pbond::force`'s break), and the results leave the bond out.
    pub broke: [u8; BATCH],
}

impl Default for Batch {
    fn default() -> Self {
        Batch {
            n: 0,
            k: [0; BATCH],
            i: [0; BATCH],
            j: [0; BATCH],
            slot: [0; BATCH],
            count: [0; BATCH],
            f: [[0.0; BATCH]; 3],
            tj: [[0.0; BATCH]; 3],
            ti: [[0.0; BATCH]; 3],
            kn: [0.0; BATCH],
            ks: [0.0; BATCH],
            kr: [0.0; BATCH],
            broke: [0; BATCH],
        }
    }
}

impl Batch {
    /// Write pair k of particles i < j (far slot `slot`) at entry n, without counting it: the caller adds 1 to
    /// `n` where it keeps the pair (entry n must exist: n < BATCH).
    #[inline(always)]
    pub fn put(&mut self, k: usize, i: usize, j: usize, slot: u32) {
        let c = self.n;
        self.k[c] = k as u32;
        self.i[c] = i as u32;
        self.j[c] = j as u32;
        self.slot[c] = slot;
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use super::*;
    use std::arch::x86_64::*;

    pub(crate) type V = __m256d;

    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn splat(x: f64) -> V {
        _mm256_set1_pd(x)
    }
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn add(a: V, b: V) -> V {
        _mm256_add_pd(a, b)
    }
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn sub(a: V, b: V) -> V {
        _mm256_sub_pd(a, b)
    }
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn mul(a: V, b: V) -> V {
        _mm256_mul_pd(a, b)
    }
    /// `m ? a : b` lane-wise (m all ones or all zeros per lane).
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn pick(m: V, a: V, b: V) -> V {
        _mm256_blendv_pd(b, a, m)
    }

    // Vectors as lanes, x, y and z: the first `n` (2 or 3) components used, the others left as they are.
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn add3(n: usize, mut a: [V; 3], b: [V; 3]) -> [V; 3] {
        for d in 0..n {
            a[d] = add(a[d], b[d]);
        }
        a
    }
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn sub3(n: usize, mut a: [V; 3], b: [V; 3]) -> [V; 3] {
        for d in 0..n {
            a[d] = sub(a[d], b[d]);
        }
        a
    }
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn scale3(n: usize, mut a: [V; 3], s: V) -> [V; 3] {
        for ad in a.iter_mut().take(n) {
            *ad = mul(*ad, s);
        }
        a
    }
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn pick3(n: usize, m: V, mut a: [V; 3], b: [V; 3]) -> [V; 3] {
        for d in 0..n {
            a[d] = pick(m, a[d], b[d]);
        }
        a
    }
    /// nalgebra's dot: a0 b0 + a1 b1 (2D), (a0 b0 + a1 b1) + a2 b2 (3D).
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn dot3(n: usize, a: [V; 3], b: [V; 3]) -> V {
        let mut s = add(mul(a[0], b[0]), mul(a[1], b[1]));
        if n == 3 {
            s = add(s, mul(a[2], b[2]));
        }
        s
    }
    /// `Dim::cross_av`, ω × r: 3D nalgebra's cross (w1 r2 − w2 r1, w2 r0 − w0 r2, w0 r1 − w1 r0); 2D
    /// (−w r1, w r0).
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn cross_av(n: usize, w: [V; 3], r: [V; 3]) -> [V; 3] {
        if n == 3 {
            [
                sub(mul(w[1], r[2]), mul(w[2], r[1])),
                sub(mul(w[2], r[0]), mul(w[0], r[2])),
                sub(mul(w[0], r[1]), mul(w[1], r[0])),
            ]
        } else {
            let z = _mm256_setzero_pd();
            [mul(_mm256_xor_pd(w[0], splat(-0.0)), r[1]), mul(w[0], r[0]), z]
        }
    }
    /// `Dim::cross_vv`, r × f: 3D nalgebra's cross; 2D the scalar r0 f1 − r1 f0.
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn cross_vv(n: usize, r: [V; 3], f: [V; 3]) -> [V; 3] {
        if n == 3 {
            cross_av(3, r, f)
        } else {
            let z = _mm256_setzero_pd();
            [sub(mul(r[0], f[1]), mul(r[1], f[0])), z, z]
        }
    }

    /// Four particles' scalars.
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) unsafe fn ld1(p: *const f64, x: [usize; 4]) -> V {
        unsafe { _mm256_set_pd(*p.add(x[3]), *p.add(x[2]), *p.add(x[1]), *p.add(x[0])) }
    }
    /// Four particles' vectors of `n` components, as x, y and z lanes (zero beyond n).
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) unsafe fn ld3(n: usize, p: *const f64, x: [usize; 4]) -> [V; 3] {
        let mut v = [_mm256_setzero_pd(); 3];
        unsafe {
            let q = [p.add(n * x[0]), p.add(n * x[1]), p.add(n * x[2]), p.add(n * x[3])];
            for (d, vd) in v.iter_mut().enumerate().take(n) {
                *vd = _mm256_set_pd(*q[3].add(d), *q[2].add(d), *q[1].add(d), *q[0].add(d));
            }
        }
        v
    }
    /// `World::pair_geom` for four pairs of particles `ii` < `jj`, lane by lane in the scalar path's order.
    pub(crate) struct Geom4 {
        pub n: [V; 3],
        pub overlap: V,
        pub l: V,
        pub r_eff: V,
        pub m_eff: V,
        pub r_min: V,
        pub arm_i: [V; 3],
        pub arm_j: [V; 3],
        pub vn: V,
        pub vt: [V; 3],
        pub wrel: [V; 3],
    }

    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) unsafe fn geom<D: Dim>(a: &Arrays, ii: [usize; 4], jj: [usize; 4]) -> Geom4 {
        let (nv, na) = (D::N, D::A::LEN);
        let zero = _mm256_setzero_pd();
        let (pi, pj) = unsafe { (ld3(nv, a.pos, ii), ld3(nv, a.pos, jj)) };
        let (ri, rj) = unsafe { (ld1(a.radius, ii), ld1(a.radius, jj)) };
        let d = sub3(nv, pj, pi);
        let dist = _mm256_sqrt_pd(dot3(nv, d, d));
        let inv = _mm256_div_pd(splat(1.0), dist);
        let n = pick3(
            nv,
            _mm256_cmp_pd::<_CMP_GT_OQ>(dist, zero),
            scale3(nv, d, inv),
            [zero; 3],
        );
        let l = add(ri, rj);
        let overlap = sub(l, dist);
        let xc = add3(nv, pi, scale3(nv, n, sub(ri, mul(splat(0.5), overlap))));
        let arm_i = sub3(nv, xc, pi);
        let arm_j = sub3(nv, xc, pj);
        let (vi, vj) = unsafe { (ld3(nv, a.vel, ii), ld3(nv, a.vel, jj)) };
        let (wi, wj) = unsafe { (ld3(na, a.omega, ii), ld3(na, a.omega, jj)) };
        let vci = add3(nv, vi, cross_av(nv, wi, arm_i));
        let vcj = add3(nv, vj, cross_av(nv, wj, arm_j));
        let vrel = sub3(nv, vcj, vci);
        let vn = dot3(nv, vrel, n);
        let (mi, mj) = unsafe { (ld1(a.mass, ii), ld1(a.mass, jj)) };
        Geom4 {
            n,
            overlap,
            l,
            r_eff: _mm256_div_pd(mul(ri, rj), l),
            m_eff: _mm256_div_pd(mul(mi, mj), add(mi, mj)),
            // f64::min of two radii (positive: no NaN or signed zero to tell the operands apart)
            r_min: _mm256_min_pd(ri, rj),
            arm_i,
            arm_j,
            vn,
            vt: sub3(nv, vrel, scale3(nv, n, vn)),
            wrel: sub3(na, wj, wi),
        }
    }

    /// Four lanes to `dst[at..at + 4]`.
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) unsafe fn st1(dst: &mut [f64; BATCH], at: usize, v: V) {
        unsafe { _mm256_storeu_pd(dst.as_mut_ptr().add(at), v) }
    }

    /// The four lanes of `n` vector components, lane by lane: `[component][lane]`.
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn unpack(n: usize, v: [V; 3]) -> [[f64; 4]; 3] {
        let mut x = [[0.0f64; 4]; 3];
        for (d, xd) in x.iter_mut().enumerate().take(n) {
            unsafe { _mm256_storeu_pd(xd.as_mut_ptr(), v[d]) };
        }
        x
    }

    /// Group `c0`'s four entries of the batch (the last group padded with the batch's last entry): the first and
    /// second particles and the pairs' states.
    #[inline]
    pub(crate) fn group<D: Dim>(
        b: &Batch,
        states: States,
        c0: usize,
    ) -> ([usize; 4], [usize; 4], [*mut PairState<D>; 4]) {
        let lane = |l: usize| (c0 + l).min(b.n - 1);
        (
            [0, 1, 2, 3].map(|l| b.i[lane(l)] as usize),
            [0, 1, 2, 3].map(|l| b.j[lane(l)] as usize),
            [0, 1, 2, 3].map(|l| states.at::<D>(b.k[lane(l)] as usize)),
        )
    }

    /// The kernel's results of group `c0` into the batch: the force on j (n F_n + F_s), its torque on j
    /// (arm_j × f + M_j) and on i (arm_i × (−f) − M_j), as the scalar kernel forms them, and k_n, k_s.
    #[inline]
    #[target_feature(enable = "avx")]
    #[allow(clippy::too_many_arguments)]
    pub(crate) unsafe fn results<D: Dim>(
        b: &mut Batch,
        c0: usize,
        g: &Geom4,
        f_n: V,
        f_s: [V; 3],
        m_j: [V; 3],
        kn: V,
        ks: V,
    ) {
        let (nv, na) = (D::N, D::A::LEN);
        let f = add3(nv, scale3(nv, g.n, f_n), f_s);
        let t_j = add3(na, cross_vv(nv, g.arm_j, f), m_j);
        let neg_f = [0, 1, 2].map(|d| _mm256_xor_pd(f[d], splat(-0.0)));
        let t_i = sub3(na, cross_vv(nv, g.arm_i, neg_f), m_j);
        unsafe {
            for (bd, fd) in b.f.iter_mut().zip(f).take(nv) {
                st1(bd, c0, fd);
            }
            for d in 0..na {
                st1(&mut b.tj[d], c0, t_j[d]);
                st1(&mut b.ti[d], c0, t_i[d]);
            }
            st1(&mut b.kn, c0, kn);
            st1(&mut b.ks, c0, ks);
        }
    }

    /// Four lanes from an expression of the lane `l` (0 to 3).
    macro_rules! four {
        ($l:ident => $e:expr) => {
            _mm256_set_pd(
                {
                    let $l = 3;
                    $e
                },
                {
                    let $l = 2;
                    $e
                },
                {
                    let $l = 1;
                    $e
                },
                {
                    let $l = 0;
                    $e
                },
            )
        };
    }
    pub(crate) use four;
}
