//! A run's fixes, built from its scenario in one fixed order, and called in that order at every hook (`fix.rs`):
//!
//! 1. `expansion` — radius expansion of a random specimen (stages with `radius_expansion = true`);
//! 2. `excavation` — a stage's `excavate`: the opening, its surface, the release of the removed particles' forces;
//! 3. `fluid` — the seepage coupling (`[fluid]`), from its `start_stage` on;
//! 4. `calibration` — a uniaxial or Brazilian test's measurement (`[calibration]`);
//! 5. `support` — the tunnel support (`[support]`), which reads the excavation's opening.
//!
//! The order is also that of their time-series columns and of their forces in the sum the world forms
//! (excavation release + fluid + support). A fix only reads the fixes before it.

use crate::app::calibration::Calibration;
use crate::app::excavation::{Excavation, Tunnel};
use crate::app::expansion::{Expansion, RadiusExpansion};
use crate::app::scenario::Scenario;
use crate::app::support::Support;
use crate::dem::fix::{Fix, FixCtx, StageClock};
use crate::dem::math::Dim;
use crate::dem::world::World;
use crate::fluid::FluidCoupling;
use anyhow::{bail, Context, Result};

pub struct Fixes<D: Dim> {
    list: Vec<Box<dyn Fix<D>>>,
}

impl<D: Dim> Fixes<D> {
    /// The fixes of a scenario, their force buffers registered in the world in their order; `expansion` is the
    /// radius expansion `setup::build` made for a random specimen.
    pub fn of(sc: &Scenario, w: &mut World<D>, expansion: Option<Expansion>) -> Self {
        let stages = sc.stages.iter().enumerate();
        let expanding = stages.clone().filter(|(_, s)| s.radius_expansion).map(|(k, _)| k);
        let excavating = stages.filter_map(|(k, s)| Some((k, s.excavate.clone()?)));
        let mut list: Vec<Box<dyn Fix<D>>> = vec![
            Box::new(RadiusExpansion::new(expanding.collect(), expansion)),
            Box::new(Excavation::new(excavating.collect())),
        ];
        if let Some(f) = &sc.fluid {
            list.push(Box::new(FluidCoupling::new(f.clone(), sc.monitor.drop_fraction)));
        }
        if let Some(c) = &sc.calibration {
            list.push(Box::new(Calibration::new(c.clone(), closing_speed(sc, c))));
        }
        if let Some(s) = &sc.support {
            list.push(Box::new(Support::new(s.clone())));
        }
        for f in &list {
            w.external.register(f.name());
        }
        Self { list }
    }

    /// Call `hook` on each fix in order, each seeing the ones before it (nothing allocated: it runs every cycle).
    fn each(
        &mut self,
        world: &mut World<D>,
        stage: StageClock,
        log: &dyn Fn(String),
        mut hook: impl FnMut(&mut dyn Fix<D>, &mut FixCtx<D>) -> Result<()>,
    ) -> Result<()> {
        for k in 0..self.list.len() {
            let (earlier, rest) = self.list.split_at_mut(k);
            let fix = &mut rest[0];
            let mut ctx = FixCtx {
                world: &mut *world,
                stage,
                earlier,
                log,
            };
            let name = fix.name();
            hook(fix.as_mut(), &mut ctx).with_context(|| format!("fix `{name}`"))?;
        }
        Ok(())
    }

    /// A stage starts (after its own settings).
    pub fn start_stage(&mut self, w: &mut World<D>, stage: StageClock, log: &dyn Fn(String)) -> Result<()> {
        self.each(w, stage, log, |f, c| f.start_stage(c))
    }

    /// Before a cycle.
    pub fn pre_cycle(&mut self, w: &mut World<D>, stage: StageClock, log: &dyn Fn(String)) -> Result<()> {
        self.each(w, stage, log, |f, c| f.pre_cycle(c))
    }

    /// After a cycle: the first fix's reason to end the stage (every fix is called).
    pub fn post_cycle(&mut self, w: &mut World<D>, stage: StageClock, log: &dyn Fn(String)) -> Option<String> {
        let mut first = None;
        // every fix is called; the first reason wins (`each` fails only when a hook does, and these cannot)
        let _ = self.each(w, stage, log, |f, c| {
            let why = f.post_cycle(c);
            first = first.take().or(why);
            Ok(())
        });
        first
    }

    /// Whether a fix holds the stage from ending by its ratio.
    pub fn hold_stage(&self) -> bool {
        self.list.iter().any(|f| f.holds_stage())
    }

    pub fn columns(&self) -> Vec<String> {
        self.list.iter().flat_map(|f| f.columns()).collect()
    }

    pub fn row(&self, w: &World<D>) -> Vec<String> {
        self.list.iter().flat_map(|f| f.row(w)).collect()
    }

    pub fn status(&self) -> String {
        self.list.iter().map(|f| f.status()).collect()
    }

    pub fn particle_fields(&self, w: &World<D>) -> Vec<(&'static str, Vec<f64>)> {
        self.list.iter().flat_map(|f| f.particle_fields(w)).collect()
    }

    pub fn write_frames(&self, w: &World<D>, dir: &std::path::Path) -> Result<()> {
        self.list.iter().try_for_each(|f| f.write_frames(w, dir))
    }

    pub fn write_figures(&self, w: &World<D>, dir: &std::path::Path) -> Result<()> {
        self.list.iter().try_for_each(|f| f.write_figures(w, dir))
    }

    /// The fix of type `T`, if the run has one.
    pub fn get<T: 'static>(&self) -> Option<&T> {
        self.list.iter().find_map(|f| f.as_any().downcast_ref::<T>())
    }

    /// The opening, once a stage has excavated.
    pub fn tunnel(&self) -> Option<&Tunnel> {
        self.get::<Excavation>().and_then(|x| x.tunnel())
    }

    /// Each fix's checkpoint section, under its name.
    pub fn sections(&self) -> Result<Vec<(String, Vec<u8>)>> {
        self.list
            .iter()
            .map(|f| Ok((f.name().to_string(), f.write_restart()?)))
            .collect()
    }

    /// Give each fix its section from a checkpoint (a fix without one keeps its start state, as a checkpoint
    /// written before the fix existed has none). A section no fix of this run reads is an error, unless
    /// `lenient` (a checkpoint of an older format, whose readers write every section they know).
    pub fn restore(&mut self, sections: &[(String, Vec<u8>)], w: &mut World<D>, lenient: bool) -> Result<()> {
        for (name, bytes) in sections {
            match self.list.iter_mut().find(|f| f.name() == name) {
                Some(f) => f
                    .read_restart(bytes, w)
                    .with_context(|| format!("reading the checkpoint section of fix `{name}`"))?,
                None if lenient => {}
                None => bail!(
                    "the checkpoint holds a section for fix `{name}`, which this run does not have (its fixes: {}): \
                     it was written by another seepdem version or for another scenario",
                    self.list.iter().map(|f| f.name()).collect::<Vec<_>>().join(", ")
                ),
            }
        }
        Ok(())
    }
}

/// The platens' closing speed in a calibration's loading stage: ymin's upward plus ymax's downward speed (m/s).
fn closing_speed(sc: &Scenario, c: &crate::app::calibration::CalibrationSpec) -> f64 {
    let Some(st) = sc.stages.iter().find(|s| s.name == c.stage) else {
        return 0.0;
    };
    let vy = |name: &str| {
        st.wall_velocity
            .get(name)
            .and_then(|v| v.get(1).copied())
            .unwrap_or(0.0)
    };
    vy("ymin") - vy("ymax")
}
