//! Radius expansion (a fix of a random specimen's first stage): the radii grow from `initial_scale` of their
//! final value to the full value over the first 80 % of the stage, as PFC's radius-expansion packing does.

use crate::dem::math::Dim;
use crate::dem::world::World;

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

/// The radius-expansion fix: grows the radii in the stages that ask for it (`radius_expansion = true`).
pub struct RadiusExpansion {
    stages: Vec<usize>,
    pub state: Option<Expansion>,
}

impl RadiusExpansion {
    pub const NAME: &'static str = "expansion";

    /// The fix of the stages (by index) that expand, with the expansion `setup::build` made for a random
    /// specimen (None otherwise).
    pub fn new(stages: Vec<usize>, state: Option<Expansion>) -> Self {
        Self { stages, state }
    }
}

impl<D: Dim> crate::dem::fix::Fix<D> for RadiusExpansion {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn pre_cycle(&mut self, ctx: &mut crate::dem::fix::FixCtx<D>) -> anyhow::Result<()> {
        if self.stages.contains(&ctx.stage.index) {
            step(ctx.world, &mut self.state, ctx.stage.cycle, ctx.stage.cycles);
        }
        Ok(())
    }

    /// No stage ends by its ratio while the radii still grow.
    fn holds_stage(&self) -> bool {
        self.state.is_some()
    }

    fn write_restart(&self) -> anyhow::Result<Vec<u8>> {
        Ok(bincode::serialize(&self.state)?)
    }

    fn read_restart(&mut self, bytes: &[u8], _w: &mut World<D>) -> anyhow::Result<()> {
        self.state = bincode::deserialize(bytes)?;
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
