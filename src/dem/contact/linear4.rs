//! PFC's `linear` and `linear-pbond` contacts of discs and spheres over four pairs at once, for the pair kernel's
//! blocks (`lanes`: the batch, the arrays and the lanes' arithmetic). Each lane does the scalar path's operations
//! in the scalar path's order — `World::pair_geom`, `linear::force`, `pbond::force` and the sums of `StyleOut` —
//! so that every lane's bits are the scalar path's; the branches (an open contact, the incremental normal force,
//! sliding, a pair with or without a bond, a bond that breaks) are computed on every lane and blended. The lanes
//! run without dashpots (`dp_nratio` and `dp_sratio` 0, the default and the study's: `Linear4::new`); with them
//! the scalar path runs. A bond that breaks is updated as `pbond::force` updates it and left in its pair for the
//! caller, which reports and removes it (`Batch::broke`); the results leave its force out, as `pbond::force` does.

pub use super::lanes::{available, Arrays, Batch, States, BATCH};
use super::linear::LinearParams;
use super::pbond::{BondState, PbondParams};
use crate::dem::math::{Dim, VecN};

/// The linear model's constants for the lanes, from the style's parameters and the cycle's Δt.
#[derive(Clone, Copy, Debug)]
pub struct Linear4 {
    /// PFC's `kn` and `ks` where given (the same for every contact), else the deformability method's E* and
    /// k_n/k_s.
    kn_ks: Option<[f64; 2]>,
    emod: f64,
    kratio: f64,
    fric: f64,
    /// `lin_mode` 1: the normal force incremental.
    incremental: bool,
    bond: Option<Bond4>,
    dt: f64,
}

/// The parallel bond's constants (`PbondParams`, tan φ̄ as `pbond::force` takes it).
#[derive(Clone, Copy, Debug)]
struct Bond4 {
    emod: f64,
    kratio: f64,
    ten: f64,
    coh: f64,
    tan: f64,
    rmul: f64,
    mcf: f64,
}

impl Linear4 {
    /// The lanes' constants, or None where the scalar path has work the lanes do not do (the dashpots) or the
    /// processor lacks AVX.
    pub fn new(p: &LinearParams, bond: Option<&PbondParams>, dt: f64) -> Option<Self> {
        // `linear::force` runs a dashpot only where its ratio is > 0
        if p.dp_nratio > 0.0 || p.dp_sratio > 0.0 || !available() {
            return None;
        }
        Some(Linear4 {
            kn_ks: p.kn_ks,
            emod: p.emod,
            kratio: p.kratio,
            fric: p.fric,
            incremental: p.lin_mode != 0,
            bond: bond.map(|b| Bond4 {
                emod: b.pb_emod,
                kratio: b.pb_kratio,
                ten: b.pb_ten,
                coh: b.pb_coh,
                tan: b.tan(),
                rmul: b.pb_rmul,
                mcf: b.pb_mcf,
            }),
            dt,
        })
    }

    /// The batch's pairs: their states updated (the linear part's F_n, F_s and flag; an intact bond's force and
    /// moments) and their results filled, four at a time (the last group padded with its last pair, computed
    /// twice and written twice with the same bits).
    ///
    /// # Safety
    /// As `Hertz4::run`: `a`'s arrays hold every particle the batch names, `states` every pair's `PairState<D>`
    /// (a bond, where there is one, owned by its state); no other thread touches the batch's pairs; the processor
    /// has AVX (`new` checked).
    pub unsafe fn run<D: Dim>(&self, a: &Arrays, states: States, b: &mut Batch) {
        #[cfg(target_arch = "x86_64")]
        unsafe {
            x86::run::<D>(self, a, states, b)
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("Linear4::new gives None off x86_64")
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use crate::dem::contact::lanes::x86::*;
    use std::arch::x86_64::*;

    /// `v · v` of `n` components as `VecN::norm_sq` forms it (nalgebra's dot; one component: its square).
    #[inline]
    #[target_feature(enable = "avx")]
    fn sq(n: usize, v: [V; 3]) -> V {
        if n == 1 {
            mul(v[0], v[0])
        } else {
            dot3(n, v, v)
        }
    }

    /// `math::project_keep_norm(v, n)`: v's part in the plane normal to n, scaled back to v's length (v where it
    /// is zero, zero where only its normal part is left).
    #[inline]
    #[target_feature(enable = "avx")]
    fn keep_norm(nv: usize, v: [V; 3], n: [V; 3]) -> [V; 3] {
        let zero = _mm256_setzero_pd();
        let old = sq(nv, v);
        let p = sub3(nv, v, scale3(nv, n, dot3(nv, v, n)));
        let new = sq(nv, p);
        let kept = scale3(nv, p, _mm256_sqrt_pd(_mm256_div_pd(old, new)));
        let kept = pick3(nv, _mm256_cmp_pd::<_CMP_EQ_OQ>(new, zero), [zero; 3], kept);
        pick3(nv, _mm256_cmp_pd::<_CMP_EQ_OQ>(old, zero), v, kept)
    }

    #[target_feature(enable = "avx")]
    pub(super) unsafe fn run<D: Dim>(h: &Linear4, a: &Arrays, states: States, b: &mut Batch) {
        let (nv, na) = (D::N, D::A::LEN);
        let zero = _mm256_setzero_pd();
        let z3 = [zero; 3];
        let sign = splat(-0.0);
        let dt = splat(h.dt);
        // what the lanes of pairs without a bond read (never written)
        let none = BondState::<D>::default();
        let mut c0 = 0;
        while c0 < b.n {
            let (ii, jj, st) = group::<D>(b, states, c0);
            // `World::pair_geom`
            let g = unsafe { geom::<D>(a, ii, jj) };
            let Geom4 {
                n,
                overlap,
                l,
                r_min,
                vn,
                vt,
                wrel,
                ..
            } = g;
            // `linear::force`: k_n = A E*/L (A = 2r or π r², r = min radius), k_s = k_n/kratio, or PFC's kn, ks
            let (kn, ks) = match h.kn_ks {
                Some([kn, ks]) => (splat(kn), splat(ks)),
                None => {
                    let area = if nv == 2 {
                        mul(splat(2.0), r_min)
                    } else {
                        mul(mul(splat(std::f64::consts::PI), r_min), r_min)
                    };
                    let kn = _mm256_div_pd(mul(area, splat(h.emod)), l);
                    (kn, _mm256_div_pd(kn, splat(h.kratio)))
                }
            };
            // in contact unless overlap ≤ 0 (a NaN overlap goes on, as the scalar test lets it)
            let touch = _mm256_cmp_pd::<_CMP_NLE_UQ>(overlap, zero);
            let active = four!(l => if unsafe { (*st[l]).active } { f64::from_bits(!0) } else { 0.0 });
            let fn_old = four!(l => unsafe { (*st[l]).fn_lin });
            let mut fs = z3;
            for (d, fd) in fs.iter_mut().enumerate().take(nv) {
                *fd = four!(l => unsafe { (*st[l]).fs.get(d) });
            }
            let dun = mul(vn, dt);
            let dus = scale3(nv, vt, dt);
            // f64::max(x, 0.0): x where x > 0, else 0 (a NaN too) — `_mm256_max_pd`'s second operand on a tie
            let max0 = |x: V| _mm256_max_pd(x, zero);
            let absolute = mul(kn, overlap);
            let fnl = if h.incremental {
                pick(active, max0(sub(fn_old, mul(kn, dun))), absolute)
            } else {
                absolute
            };
            let fnl = max0(fnl);
            let fs = sub3(nv, keep_norm(nv, fs, n), scale3(nv, dus, ks));
            let fs_mag = _mm256_sqrt_pd(sq(nv, fs));
            let limit = mul(splat(h.fric), fnl);
            let slipping = _mm256_cmp_pd::<_CMP_GT_OQ>(fs_mag, limit);
            let slid = pick3(
                nv,
                _mm256_cmp_pd::<_CMP_GT_OQ>(fs_mag, zero),
                scale3(nv, fs, _mm256_div_pd(limit, fs_mag)),
                z3,
            );
            let fs = pick3(nv, slipping, slid, fs);
            // an open contact: no tension, no memory
            let fs = pick3(nv, touch, fs, z3);
            let fnl = pick(touch, fnl, zero);
            let mut out_fn = pick(touch, add(zero, fnl), zero);
            let mut out_fs = pick3(nv, touch, add3(nv, z3, fs), z3);
            let mut out_kn = pick(touch, add(zero, kn), zero);
            let mut out_ks = pick(touch, add(zero, ks), zero);
            let mut out_kr = zero;
            let mut m_j = z3;
            let touch_bits = _mm256_movemask_pd(touch);
            {
                let x = unpack(nv, fs);
                let fnv = unpack(1, [fnl, zero, zero])[0];
                for (l, &p) in st.iter().enumerate() {
                    unsafe {
                        let s = &mut *p;
                        s.fs = D::V::from_fn(|d| x[d][l]);
                        s.fn_lin = fnv[l];
                        s.active = touch_bits & (1 << l) != 0;
                    }
                }
            }
            // `pbond::force`, on the lanes whose pair holds a bond
            if let Some(p) = &h.bond {
                let bonds: [*mut BondState<D>; 4] = st.map(|s| unsafe {
                    match (*s).bond.as_deref_mut() {
                        Some(bd) => bd as *mut BondState<D>,
                        None => &none as *const BondState<D> as *mut BondState<D>,
                    }
                });
                let has_bits = (0..4).fold(0, |m, l| m | (unsafe { (*st[l]).bond.is_some() } as i32) << l);
                if has_bits != 0 {
                    let has = four!(l => if has_bits & (1 << l) != 0 { f64::from_bits(!0) } else { 0.0 });
                    let bfn = four!(l => unsafe { (*bonds[l]).f_n });
                    let bmt = four!(l => unsafe { (*bonds[l]).m_t });
                    let (mut bfs, mut bmb) = (z3, z3);
                    for (d, v) in bfs.iter_mut().enumerate().take(nv) {
                        *v = four!(l => unsafe { (*bonds[l]).f_s.get(d) });
                    }
                    for (d, v) in bmb.iter_mut().enumerate().take(na) {
                        *v = four!(l => unsafe { (*bonds[l]).m_b.get(d) });
                    }
                    // `pbond::section`: R̄ = λ̄ r_min; 2D Ā = 2R̄, Ī = ⅔R̄³, J̄ = 0; 3D Ā = πR̄², Ī = ¼ĀR̄², J̄ = 2Ī
                    let r = mul(splat(p.rmul), r_min);
                    let (area, inertia, polar) = if nv == 2 {
                        (mul(splat(2.0), r), mul(mul(mul(splat(2.0 / 3.0), r), r), r), zero)
                    } else {
                        let ar = mul(mul(splat(std::f64::consts::PI), r), r);
                        let i = mul(mul(mul(splat(0.25), ar), r), r);
                        (ar, i, mul(splat(2.0), i))
                    };
                    let bkn = _mm256_div_pd(splat(p.emod), l);
                    let bks = _mm256_div_pd(bkn, splat(p.kratio));
                    // `Dim::split_twist(ω_rel Δt, n)`
                    let wdt = scale3(na, wrel, dt);
                    let (dth_t, dth_b) = if nv == 3 {
                        let t = dot3(3, wdt, n);
                        (t, sub3(3, wdt, scale3(3, n, t)))
                    } else {
                        (zero, wdt)
                    };
                    let bfn = sub(bfn, mul(mul(bkn, area), dun));
                    let bfs = sub3(nv, keep_norm(nv, bfs, n), scale3(nv, dus, mul(bks, area)));
                    let mut bmt = bmt;
                    if nv == 3 {
                        // the bending moment turned with the contact plane, then the increment
                        let t = dot3(3, bmb, n);
                        let mb = sub3(3, bmb, scale3(3, n, t));
                        let old = _mm256_sqrt_pd(sq(3, bmb));
                        let now = _mm256_sqrt_pd(sq(3, mb));
                        bmb = pick3(
                            3,
                            _mm256_cmp_pd::<_CMP_GT_OQ>(now, zero),
                            scale3(3, mb, _mm256_div_pd(old, now)),
                            mb,
                        );
                        bmt = sub(bmt, mul(mul(bks, polar), dth_t));
                    }
                    let bmb = sub3(na, bmb, scale3(na, dth_b, mul(bkn, inertia)));
                    // `PbondParams::stresses`
                    let sigma_avg = _mm256_div_pd(_mm256_xor_pd(bfn, sign), area);
                    let mcf = splat(p.mcf);
                    let sigma = add(
                        sigma_avg,
                        _mm256_div_pd(mul(mul(mcf, _mm256_sqrt_pd(sq(na, bmb))), r), inertia),
                    );
                    let twist = _mm256_div_pd(mul(mul(mcf, _mm256_andnot_pd(sign, bmt)), r), polar);
                    let tau = add(
                        _mm256_div_pd(_mm256_sqrt_pd(sq(nv, bfs)), area),
                        pick(_mm256_cmp_pd::<_CMP_GT_OQ>(polar, zero), twist, zero),
                    );
                    let (ten, coh, tan) = (splat(p.ten), splat(p.coh), splat(p.tan));
                    let tau_c = pick(
                        _mm256_cmp_pd::<_CMP_LE_OQ>(sigma_avg, ten),
                        sub(coh, mul(sigma_avg, tan)),
                        sub(coh, mul(ten, tan)),
                    );
                    let broke = _mm256_and_pd(
                        has,
                        _mm256_or_pd(
                            _mm256_cmp_pd::<_CMP_GE_OQ>(sigma, ten),
                            _mm256_cmp_pd::<_CMP_GE_OQ>(tau, tau_c),
                        ),
                    );
                    let keep = _mm256_andnot_pd(broke, has);
                    // the bond's force and moment added where it holds
                    out_fn = pick(keep, add(out_fn, bfn), out_fn);
                    out_fs = pick3(nv, keep, add3(nv, out_fs, bfs), out_fs);
                    let along = if nv == 3 { scale3(3, n, bmt) } else { z3 };
                    m_j = pick3(na, keep, add3(na, z3, add3(na, bmb, along)), z3);
                    out_kn = pick(keep, add(out_kn, mul(bkn, area)), out_kn);
                    out_ks = pick(keep, add(out_ks, mul(bks, area)), out_ks);
                    out_kr = pick(keep, add(zero, add(mul(bkn, inertia), mul(bks, polar))), zero);
                    // every bond updated, a broken one too (its caller reports it from these values)
                    let x = [unpack(nv, bfs), unpack(na, bmb)];
                    let [fnv, mtv, _] = unpack(2, [bfn, bmt, zero]);
                    for (l, &bp) in bonds.iter().enumerate() {
                        if has_bits & (1 << l) != 0 {
                            let bd = unsafe { &mut *bp };
                            bd.f_n = fnv[l];
                            bd.f_s = D::V::from_fn(|d| x[0][d][l]);
                            bd.m_b = D::A::from_fn(|d| x[1][d][l]);
                            bd.m_t = mtv[l];
                        }
                    }
                    let broke_bits = _mm256_movemask_pd(broke);
                    for l in 0..4 {
                        b.broke[c0 + l] = ((broke_bits >> l) & 1) as u8;
                    }
                } else {
                    b.broke[c0..c0 + 4].fill(0);
                }
            }
            // the kernel's force and torques
            unsafe {
                results::<D>(b, c0, &g, out_fn, out_fs, m_j, out_kn, out_ks);
                st1(&mut b.kr, c0, out_kr);
            }
            c0 += 4;
        }
    }
}
