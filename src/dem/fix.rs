//! Fixes: what acts on the particles besides their contacts, as LAMMPS' and LIGGGHTS' fixes do (radius expansion,
//! an excavation's force release, a tunnel support, the seepage coupling, a calibration test's measurement).
//!
//! A fix is called at three points of a run: when a stage starts ([`Fix::start_stage`]), before every cycle
//! ([`Fix::pre_cycle`], where it sets its forces for the cycle — LIGGGHTS' `post_force`, whose forces hold for
//! the step) and after every cycle ([`Fix::post_cycle`], where it may end the stage). Each fix owns its force
//! buffer (registered under its name in the world's `ExternalForces`, `external.rs`, which sums the buffers), its
//! state, its time-series columns and its checkpoint section, written and read back under its name (as LAMMPS
//! writes each fix's restart data after its id and style), so that adding one edits neither the run driver nor
//! the checkpoint reader. The engine calls no fix itself: the application's driver does, in its fixes' order.

use crate::dem::math::Dim;
use crate::dem::world::World;
use anyhow::Result;
use std::any::Any;

/// Where the run is when a fix is called: the stage (its index and name), the cycles it has run and its limit.
#[derive(Clone, Copy, Debug)]
pub struct StageClock<'a> {
    pub index: usize,
    pub name: &'a str,
    /// Cycles of this stage run so far (before the cycle about to run, in `pre_cycle`; after it, in `post_cycle`).
    pub cycle: u64,
    pub cycles: u64,
}

/// What a fix sees when it is called.
pub struct FixCtx<'a, D: Dim> {
    pub world: &'a mut World<D>,
    pub stage: StageClock<'a>,
    /// The fixes before this one in the order, read-only (the support reads the excavation's opening).
    pub earlier: &'a [Box<dyn Fix<D>>],
    /// The run's log (a line above the progress bar, or stdout).
    pub log: &'a dyn Fn(String),
}

impl<D: Dim> FixCtx<'_, D> {
    /// The state of an earlier fix of type `T`, if the run has one.
    pub fn earlier<T: 'static>(&self) -> Option<&T> {
        self.earlier.iter().find_map(|f| f.as_any().downcast_ref::<T>())
    }
}

/// A fix of a run. Every method but `name`, the restart pair and `as_any` has a default that does nothing.
pub trait Fix<D: Dim>: Any {
    /// The fix's name: the key of its force buffer and of its checkpoint section.
    fn name(&self) -> &'static str;
    /// A stage starts (after the stage's own settings: walls, carving, bonds, damping).
    fn start_stage(&mut self, _ctx: &mut FixCtx<D>) -> Result<()> {
        Ok(())
    }
    /// Before each cycle: act on the world and set this fix's forces for the cycle. An error stops the run with
    /// its checkpoint intact.
    fn pre_cycle(&mut self, _ctx: &mut FixCtx<D>) -> Result<()> {
        Ok(())
    }
    /// After each cycle: a reason to end the stage now (a calibration test's failure), if there is one.
    fn post_cycle(&mut self, _ctx: &mut FixCtx<D>) -> Option<String> {
        None
    }
    /// Whether the stage may not yet end by its unbalanced-force ratio (radius expansion still growing).
    fn holds_stage(&self) -> bool {
        false
    }
    /// Its time-series columns (after the world's) and their values now.
    fn columns(&self) -> Vec<String> {
        vec![]
    }
    fn row(&self, _w: &World<D>) -> Vec<String> {
        vec![]
    }
    /// Its part of the live status line (the progress bar's message).
    fn status(&self) -> String {
        String::new()
    }
    /// Per-particle fields it adds to the particle frames (name, components per particle).
    fn particle_fields(&self, _w: &World<D>) -> Vec<(&'static str, Vec<f64>)> {
        vec![]
    }
    /// Its own VTK frames of this cycle, into `dir`.
    fn write_frames(&self, _w: &World<D>, _dir: &std::path::Path) -> Result<()> {
        Ok(())
    }
    /// Its figures at the end of a run, into `dir`.
    fn write_figures(&self, _w: &World<D>, _dir: &std::path::Path) -> Result<()> {
        Ok(())
    }
    /// Its checkpoint section, and the state read back from one (with its force buffer set again).
    fn write_restart(&self) -> Result<Vec<u8>>;
    fn read_restart(&mut self, bytes: &[u8], w: &mut World<D>) -> Result<()>;
    fn as_any(&self) -> &dyn Any;
}
