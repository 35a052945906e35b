//! Radius expansion (a fix of a random specimen's first stage): the radii grow from `initial_scale` of their
//! final value to the full value over the first 80 % of the stage, as PFC's radius-expansion packing does.

use crate::math::Dim;
use crate::world::World;

/// Radius expansion state of a random specimen: final radii and the starting scale.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Expansion {
    pub final_radius: Vec<f64>,
    pub initial_scale: f64,
}

/// Set the radii for cycle `stage_cycle` of a stage of `stage_cycles`; the expansion ends (None) at full size.
pub fn step<D: Dim>(w: &mut World<D>, expansion: &mut Option<Expansion>, stage_cycle: u64, stage_cycles: u64) {
    let Some(ex) = expansion.as_ref() else { return };
    let span = ((stage_cycles as f64) * 0.8).max(1.0);
    let f = ((stage_cycle + 1) as f64 / span).min(1.0);
    let s = ex.initial_scale + (1.0 - ex.initial_scale) * f;
    let conv = w.params.mass_convention;
    for i in 0..w.particles.len() {
        w.particles.set_radius(i, ex.final_radius[i] * s, conv);
    }
    w.refresh_bounds();
    if f >= 1.0 {
        *expansion = None;
    }
}
