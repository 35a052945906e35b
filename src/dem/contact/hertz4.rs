//! The `hertz` contact of discs and spheres over four pairs at once (AVX: four f64 lanes per register), for the pair
//! kernel's blocks (`world::PairCtx`). Each lane does the scalar path's operations in the scalar path's order —
//! `World::pair_geom`, `hertz::coefficients`, `granular::normal`, `granular::tangential_history` and the sums of
//! `StyleOut` — with IEEE add, subtract, multiply, divide and square root, lane-wise and never fused (no FMA: the
//! functions enable `avx` only), so every lane's bits are the scalar path's; the branches are computed on every
//! lane and blended. Only the settings whose scalar path has no further work take it: `limitForce` off and
//! `rolling_friction` off (`Hertz4::new`); a pair's bond, which a granular style never reads, is left as it is.
//!
//! The caller gathers the pairs to compute (those within reach or live), runs `Hertz4::run`, and adds the
//! results to the particles itself, in the blocks' fixed order: the scatter stays scalar, so the sums are formed
//! as the scalar kernel forms them, the same bits for any thread count.

use super::granular::GranularParams;
use super::PairState;
use crate::dem::math::{Dim, VecN};

/// How many pairs one call computes at most (a multiple of 4).
pub const BATCH: usize = 64;

/// The hertz constants of the lanes, from the style's parameters and the cycle's Δt.
#[derive(Clone, Copy, Debug)]
pub struct Hertz4 {
    /// 2Y*, 8G*, 4/3·Y* (the factors of √(R*δ) in S_n, S_t, k_n) and −2√(5/6)β.
    sn: f64,
    st: f64,
    kn: f64,
    c: f64,
    mu: f64,
    damping: bool,
    dt: f64,
}

impl Hertz4 {
    /// The lanes' constants, or None where the scalar path has work the lanes do not do (`limitForce`, rolling
    /// resistance) or the processor lacks AVX.
    pub fn new(p: &GranularParams, dt: f64) -> Option<Self> {
        // `rolling_cdt` works unless μ_r ≤ 0 (a NaN included)
        let rolling = p.coefficientRollingFriction > 0.0 || p.coefficientRollingFriction.is_nan();
        if p.limit_force || rolling || !available() {
            return None;
        }
        // as `hertz::coefficients` forms them
        let [ys, gs, c] = if p.derived[0] > 0.0 {
            p.derived
        } else {
            [p.y_star(), p.g_star(), -2.0 * (5.0f64 / 6.0).sqrt() * p.beta()]
        };
        Some(Hertz4 {
            sn: 2.0 * ys,
            st: 8.0 * gs,
            kn: 4.0 / 3.0 * ys,
            c,
            mu: p.coefficientFriction,
            damping: p.tangential_damping,
            dt,
        })
    }
}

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
    fn at<D: Dim>(&self, k: usize) -> *mut PairState<D> {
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

impl Hertz4 {
    /// The batch's pairs: their states updated (ξ, active) and their results filled, four at a time (the last
    /// group padded with its last pair, computed twice and written twice with the same bits).
    ///
    /// # Safety
    /// `a`'s arrays hold every particle the batch names, `states` every pair's `PairState<D>`; no other thread
    /// touches the batch's pairs; the processor has AVX (`new` checked).
    pub unsafe fn run<D: Dim>(&self, a: &Arrays, states: States, b: &mut Batch) {
        #[cfg(target_arch = "x86_64")]
        unsafe {
            x86::run::<D>(self, a, states, b)
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("Hertz4::new gives None off x86_64")
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use std::arch::x86_64::*;

    type V = __m256d;

    #[inline]
    #[target_feature(enable = "avx")]
    fn splat(x: f64) -> V {
        _mm256_set1_pd(x)
    }
    #[inline]
    #[target_feature(enable = "avx")]
    fn add(a: V, b: V) -> V {
        _mm256_add_pd(a, b)
    }
    #[inline]
    #[target_feature(enable = "avx")]
    fn sub(a: V, b: V) -> V {
        _mm256_sub_pd(a, b)
    }
    #[inline]
    #[target_feature(enable = "avx")]
    fn mul(a: V, b: V) -> V {
        _mm256_mul_pd(a, b)
    }
    /// `m ? a : b` lane-wise (m all ones or all zeros per lane).
    #[inline]
    #[target_feature(enable = "avx")]
    fn pick(m: V, a: V, b: V) -> V {
        _mm256_blendv_pd(b, a, m)
    }

    // Vectors as lanes, x, y and z: the first `n` (2 or 3) components used, the others left as they are.
    #[inline]
    #[target_feature(enable = "avx")]
    fn add3(n: usize, mut a: [V; 3], b: [V; 3]) -> [V; 3] {
        for d in 0..n {
            a[d] = add(a[d], b[d]);
        }
        a
    }
    #[inline]
    #[target_feature(enable = "avx")]
    fn sub3(n: usize, mut a: [V; 3], b: [V; 3]) -> [V; 3] {
        for d in 0..n {
            a[d] = sub(a[d], b[d]);
        }
        a
    }
    #[inline]
    #[target_feature(enable = "avx")]
    fn scale3(n: usize, mut a: [V; 3], s: V) -> [V; 3] {
        for ad in a.iter_mut().take(n) {
            *ad = mul(*ad, s);
        }
        a
    }
    #[inline]
    #[target_feature(enable = "avx")]
    fn pick3(n: usize, m: V, mut a: [V; 3], b: [V; 3]) -> [V; 3] {
        for d in 0..n {
            a[d] = pick(m, a[d], b[d]);
        }
        a
    }
    /// nalgebra's dot: a0 b0 + a1 b1 (2D), (a0 b0 + a1 b1) + a2 b2 (3D).
    #[inline]
    #[target_feature(enable = "avx")]
    fn dot3(n: usize, a: [V; 3], b: [V; 3]) -> V {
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
    fn cross_av(n: usize, w: [V; 3], r: [V; 3]) -> [V; 3] {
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
    fn cross_vv(n: usize, r: [V; 3], f: [V; 3]) -> [V; 3] {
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
    unsafe fn ld1(p: *const f64, x: [usize; 4]) -> V {
        unsafe { _mm256_set_pd(*p.add(x[3]), *p.add(x[2]), *p.add(x[1]), *p.add(x[0])) }
    }
    /// Four particles' vectors of `n` components, as x, y and z lanes (zero beyond n).
    #[inline]
    #[target_feature(enable = "avx")]
    unsafe fn ld3(n: usize, p: *const f64, x: [usize; 4]) -> [V; 3] {
        let mut v = [_mm256_setzero_pd(); 3];
        unsafe {
            let q = [p.add(n * x[0]), p.add(n * x[1]), p.add(n * x[2]), p.add(n * x[3])];
            for (d, vd) in v.iter_mut().enumerate().take(n) {
                *vd = _mm256_set_pd(*q[3].add(d), *q[2].add(d), *q[1].add(d), *q[0].add(d));
            }
        }
        v
    }
    #[inline]
    #[target_feature(enable = "avx")]
    unsafe fn st1(dst: &mut [f64; BATCH], at: usize, v: V) {
        unsafe { _mm256_storeu_pd(dst.as_mut_ptr().add(at), v) }
    }

    #[target_feature(enable = "avx")]
    pub(super) unsafe fn run<D: Dim>(h: &Hertz4, a: &Arrays, states: States, b: &mut Batch) {
        let (nv, na) = (D::N, D::A::LEN);
        let zero = _mm256_setzero_pd();
        let z3 = [zero; 3];
        let half = splat(0.5);
        let one = splat(1.0);
        let (c_sn, c_st, c_kn, c_c, c_mu, dt) = (
            splat(h.sn),
            splat(h.st),
            splat(h.kn),
            splat(h.c),
            splat(h.mu),
            splat(h.dt),
        );
        let sign = splat(-0.0);
        let mut c0 = 0;
        while c0 < b.n {
            let lane = |l: usize| (c0 + l).min(b.n - 1);
            let ii = [0, 1, 2, 3].map(|l| b.i[lane(l)] as usize);
            let jj = [0, 1, 2, 3].map(|l| b.j[lane(l)] as usize);
            let st: [*mut PairState<D>; 4] = [0, 1, 2, 3].map(|l| states.at::<D>(b.k[lane(l)] as usize));
            let (pi, pj) = unsafe { (ld3(nv, a.pos, ii), ld3(nv, a.pos, jj)) };
            let (ri, rj) = unsafe { (ld1(a.radius, ii), ld1(a.radius, jj)) };
            // `World::pair_geom`
            let d = sub3(nv, pj, pi);
            let dist = _mm256_sqrt_pd(dot3(nv, d, d));
            let inv = _mm256_div_pd(one, dist);
            let n = pick3(nv, _mm256_cmp_pd::<_CMP_GT_OQ>(dist, zero), scale3(nv, d, inv), z3);
            let l = add(ri, rj);
            let overlap = sub(l, dist);
            let xc = add3(nv, pi, scale3(nv, n, sub(ri, mul(half, overlap))));
            let arm_i = sub3(nv, xc, pi);
            let arm_j = sub3(nv, xc, pj);
            let (vi, vj) = unsafe { (ld3(nv, a.vel, ii), ld3(nv, a.vel, jj)) };
            let (wi, wj) = unsafe { (ld3(na, a.omega, ii), ld3(na, a.omega, jj)) };
            let vci = add3(nv, vi, cross_av(nv, wi, arm_i));
            let vcj = add3(nv, vj, cross_av(nv, wj, arm_j));
            let vrel = sub3(nv, vcj, vci);
            let vn = dot3(nv, vrel, n);
            let (mi, mj) = unsafe { (ld1(a.mass, ii), ld1(a.mass, jj)) };
            let r_eff = _mm256_div_pd(mul(ri, rj), l);
            let m_eff = _mm256_div_pd(mul(mi, mj), add(mi, mj));
            let vt = sub3(nv, vrel, scale3(nv, n, vn));
            // `hertz::coefficients`
            let sqrt_rd = _mm256_sqrt_pd(mul(r_eff, overlap));
            let sn = mul(c_sn, sqrt_rd);
            let stf = mul(c_st, sqrt_rd);
            let kn = mul(c_kn, sqrt_rd);
            let gn = mul(c_c, _mm256_sqrt_pd(mul(sn, m_eff)));
            let gt = mul(c_c, _mm256_sqrt_pd(mul(stf, m_eff)));
            let kt = stf;
            // `granular::normal` (limitForce off)
            let f_n = sub(mul(kn, overlap), mul(gn, vn));
            // `granular::tangential_history`
            let mut fs = z3;
            for (d, fd) in fs.iter_mut().enumerate().take(nv) {
                let q = |l: usize| unsafe { (*st[l]).fs.get(d) };
                *fd = _mm256_set_pd(q(3), q(2), q(1), q(0));
            }
            let xi = add3(nv, fs, scale3(nv, vt, dt));
            let xi = sub3(nv, xi, scale3(nv, n, dot3(nv, xi, n)));
            let ft = scale3(nv, xi, _mm256_xor_pd(kt, sign));
            let ft_shear = mul(kt, _mm256_sqrt_pd(dot3(nv, xi, xi)));
            let ft_friction = mul(c_mu, _mm256_andnot_pd(sign, f_n));
            let slide = _mm256_cmp_pd::<_CMP_GT_OQ>(ft_shear, ft_friction);
            let shear = _mm256_cmp_pd::<_CMP_GT_OQ>(ft_shear, zero);
            let ft_slid = scale3(nv, ft, _mm256_div_pd(ft_friction, ft_shear));
            let xi_slid = scale3(nv, ft_slid, _mm256_div_pd(splat(-1.0), kt));
            let ft_stuck = if h.damping {
                sub3(nv, ft, scale3(nv, vt, gt))
            } else {
                ft
            };
            let ft = pick3(nv, slide, pick3(nv, shear, ft_slid, z3), ft_stuck);
            let xi = pick3(nv, _mm256_and_pd(slide, shear), xi_slid, xi);
            // `granular::contact`: an open contact loses its history and adds nothing
            let touch = _mm256_cmp_pd::<_CMP_NLE_UQ>(overlap, zero);
            let xi = pick3(nv, touch, xi, z3);
            let out_fn = pick(touch, add(zero, f_n), zero);
            let out_fs = pick3(nv, touch, add3(nv, z3, ft), z3);
            let out_kn = pick(touch, add(zero, kn), zero);
            let out_ks = pick(touch, add(zero, kt), zero);
            // the kernel's force and torques (M_j = 0: no rolling resistance)
            let f = add3(nv, scale3(nv, n, out_fn), out_fs);
            let t_j = add3(na, cross_vv(nv, arm_j, f), z3);
            let neg_f = [0, 1, 2].map(|d| _mm256_xor_pd(f[d], sign));
            let t_i = sub3(na, cross_vv(nv, arm_i, neg_f), z3);
            let touch_bits = _mm256_movemask_pd(touch);
            let mut x = [[0.0f64; 4]; 3];
            for (d, xd) in x.iter_mut().enumerate().take(nv) {
                unsafe { _mm256_storeu_pd(xd.as_mut_ptr(), xi[d]) };
            }
            for (l, &p) in st.iter().enumerate() {
                unsafe {
                    let s = &mut *p;
                    s.fs = D::V::from_fn(|d| x[d][l]);
                    s.active = touch_bits & (1 << l) != 0;
                }
            }
            unsafe {
                for (bd, fd) in b.f.iter_mut().zip(f).take(nv) {
                    st1(bd, c0, fd);
                }
                for d in 0..na {
                    st1(&mut b.tj[d], c0, t_j[d]);
                    st1(&mut b.ti[d], c0, t_i[d]);
                }
                st1(&mut b.kn, c0, out_kn);
                st1(&mut b.ks, c0, out_ks);
            }
            c0 += 4;
        }
    }
}
