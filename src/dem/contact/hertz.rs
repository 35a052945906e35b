//! LIGGGHTS `model hertz` (Hertz–Mindlin after Di Renzo & Di Maio; `normal_model_hertz.h`, dem-models.md §2.4):
//! S_n = 2Y*√(R*δ), S_t = 8G*√(R*δ); k_n = 4/3·Y*√(R*δ), k_t = S_t;
//! γ_n = −2√(5/6)·β·√(S_n m*), γ_t = −2√(5/6)·β·√(S_t m*).

use super::granular::{self, GranularParams};
use super::{Geom, PairState, StyleOut};
use crate::dem::math::Dim;

/// (k_n, k_t, γ_n, γ_t) at overlap δ.
#[inline(always)]
pub fn coefficients(p: &GranularParams, r_eff: f64, m_eff: f64, overlap: f64) -> [f64; 4] {
    let [ys, gs, c] = if p.derived[0] > 0.0 {
        p.derived
    } else {
        [p.y_star(), p.g_star(), -2.0 * (5.0f64 / 6.0).sqrt() * p.beta()]
    };
    let sqrt_rd = (r_eff * overlap).sqrt();
    let sn = 2.0 * ys * sqrt_rd;
    let st = 8.0 * gs * sqrt_rd;
    let kn = 4.0 / 3.0 * ys * sqrt_rd;
    [kn, st, c * (sn * m_eff).sqrt(), c * (st * m_eff).sqrt()]
}

/// Hertz contact duration of an undamped head-on impact at speed v: 2.87 (m*²/(R* Y*² v))^(1/5).
pub fn contact_time(p: &GranularParams, r_eff: f64, m_eff: f64, v: f64) -> f64 {
    2.87 * (m_eff * m_eff / (r_eff * p.y_star().powi(2) * v)).powf(0.2)
}

#[inline(always)]
pub fn force<D: Dim>(p: &GranularParams, g: &Geom<D>, st: &mut PairState<D>, out: &mut StyleOut<D>) {
    granular::contact(p, g, st, out, || coefficients(p, g.r_eff, g.m_eff, g.overlap));
}
