//! LIGGGHTS `model hooke` (`normal_model_hooke.h`, dem-models.md §2.5):
//! k_n = 16/15·√R*·Y*·(15 m* V_c² / (16 √R* Y*))^(1/5), k_t = k_n (2/7 k_n with `ktToKnUser`),
//! γ_n = √(4 m* k_n / (1 + (π/ln e)²)), γ_t = γ_n.

use super::granular::{self, GranularParams};
use super::{Geom, PairState, StyleOut};
use crate::dem::math::Dim;

/// (k_n, k_t, γ_n, γ_t), independent of the overlap.
pub fn coefficients(p: &GranularParams, r_eff: f64, m_eff: f64) -> [f64; 4] {
    let ys = p.y_star();
    let vc = p.characteristicVelocity;
    let sr = r_eff.sqrt();
    let kn = 16.0 / 15.0 * sr * ys * (15.0 * m_eff * vc * vc / (16.0 * sr * ys)).powf(0.2);
    let kt = if p.kt_to_kn_user { 2.0 / 7.0 * kn } else { kn };
    let le = p.coefficientRestitution.ln();
    let gn = (4.0 * m_eff * kn / (1.0 + (std::f64::consts::PI / le).powi(2))).sqrt();
    let gt = if p.tangential_damping { gn } else { 0.0 };
    [kn, kt, gn, gt]
}

pub fn force<D: Dim>(p: &GranularParams, g: &Geom<D>, st: &mut PairState<D>, out: &mut StyleOut<D>) {
    granular::contact(p, g, st, out, || coefficients(p, g.r_eff, g.m_eff));
}
