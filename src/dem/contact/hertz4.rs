//! The `hertz` contact of discs and spheres over four pairs at once (AVX: four f64 lanes per register), for the pair
//! kernel's blocks (`world::PairCtx`). Each lane does the scalar path's operations in the scalar path's order —
//! `World::pair_geom`, `hertz::coefficients`, `granular::normal`, `granular::tangential_history` and the sums of
//! `StyleOut` — with IEEE add, subtract, multiply, divide and square root, lane-wise and never fused (no FMA: the
//! functions enable `avx` only), so every lane's bits are the scalar path's; the branches are computed on every
//! lane and blended. Only the settings whose scalar path has no further work take it: `limitForce` off and
//! `rolling_friction` off (`Hertz4::new`); a pair's bond, which a granular style never reads, is left as it is.
//! The batch, the arrays and the lanes' arithmetic are `lanes`'.

use super::granular::GranularParams;
pub use super::lanes::{available, Arrays, Batch, States, BATCH};
use super::PairState;
use crate::dem::math::{Dim, VecN};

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
    use crate::dem::contact::lanes::x86::*;
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx")]
    pub(super) unsafe fn run<D: Dim>(h: &Hertz4, a: &Arrays, states: States, b: &mut Batch) {
        let (nv, na) = (D::N, D::A::LEN);
        let zero = _mm256_setzero_pd();
        let z3 = [zero; 3];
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
            // `World::pair_geom`
            let g = unsafe { geom::<D>(a, ii, jj) };
            let Geom4 {
                n,
                overlap,
                r_eff,
                m_eff,
                arm_i,
                arm_j,
                vn,
                vt,
                ..
            } = g;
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
