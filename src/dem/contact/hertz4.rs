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
        let nv = D::N;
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
            let (ii, jj, st) = group::<D>(b, states, c0);
            // `World::pair_geom`
            let g = unsafe { geom::<D>(a, ii, jj) };
            let Geom4 {
                n,
                overlap,
                r_eff,
                m_eff,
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
                *fd = four!(l => unsafe { (*st[l]).fs.get(d) });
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
            let touch_bits = _mm256_movemask_pd(touch);
            let x = unpack(nv, xi);
            for (l, &p) in st.iter().enumerate() {
                unsafe {
                    let s = &mut *p;
                    s.fs = D::V::from_fn(|d| x[d][l]);
                    s.active = touch_bits & (1 << l) != 0;
                }
            }
            // the kernel's force and torques (M_j = 0: no rolling resistance)
            unsafe { results::<D>(b, c0, &g, out_fn, out_fs, z3, out_kn, out_ks) };
            c0 += 4;
        }
    }
}
