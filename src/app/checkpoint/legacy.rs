//! Checkpoints of formats 1 and 2 (before 2026-12-18), whose payload held the fixes' states as fields of one
//! `RunState` and the opening in the world: read into the sections of format 3, and written again for the tests
//! that show an old checkpoint still resumes.
//!
//! Fields were added at the end of the old `RunState` over time: payloads written before the excavation record
//! end where it begins, those before the kept factorisation where that begins, those before the support where
//! `support` begins; each is read with the missing fields' defaults.

use crate::app::calibration::{CalibState, Calibration};
use crate::app::checkpoint::{RunState, Saved};
use crate::app::excavation::{Excavation, ExcavationState, Tunnel};
use crate::app::expansion::{Expansion, RadiusExpansion};
use crate::app::release::ReleaseState;
use crate::app::support::{Support, SupportState};
use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use crate::fluid::DropTracker;
use crate::fluid::{FluidCoupling, FluidSection, FluidState};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// The payload of formats 1 and 2: the world's fields end with the opening.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct PayloadV2<D: Dim> {
    scenario_file: String,
    scenario_text: String,
    world: World<D>,
    tunnel: Option<Tunnel>,
    state: RunStateV2,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct RunStateV2 {
    stage: usize,
    stage_cycle: u64,
    started: bool,
    vtk_frames: Vec<(u64, f64)>,
    expansion: Option<Expansion>,
    elapsed_s: f64,
    stages_done: Vec<(String, u64, String)>,
    fluid: FluidState,
    ts_walls: Vec<String>,
    calib: CalibState,
    support: SupportState,
    monitors: Vec<DropTracker>,
    fluid_factor: Option<(Vec<f64>, Option<f64>)>,
    excavation: ExcavationV2,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct ExcavationV2 {
    bonds_cut: u64,
    release: ReleaseState,
}

/// Decode a payload of format 1 or 2 into the world, the run's state and the sections of the fixes it held.
pub fn decode<D: Dim>(body: &[u8]) -> Result<Saved<D>> {
    let p = decode_v2::<D>(body)?;
    let s = p.state;
    let fluid = FluidSection {
        particle_force: fluid_forces(&p.world, &s),
        state: s.fluid,
        factor: s.fluid_factor,
        monitors: s.monitors,
    };
    let excavation = ExcavationState {
        bonds_cut: s.excavation.bonds_cut,
        release: s.excavation.release,
        tunnel: p.tunnel,
    };
    let sections = vec![
        (RadiusExpansion::NAME.to_string(), bincode::serialize(&s.expansion)?),
        (Excavation::NAME.to_string(), bincode::serialize(&excavation)?),
        (FluidCoupling::NAME.to_string(), bincode::serialize(&fluid)?),
        (Calibration::NAME.to_string(), bincode::serialize(&s.calib)?),
        (Support::NAME.to_string(), bincode::serialize(&s.support)?),
    ];
    Ok(Saved {
        scenario_file: p.scenario_file,
        scenario_text: p.scenario_text,
        world: p.world,
        state: RunState {
            stage: s.stage,
            stage_cycle: s.stage_cycle,
            started: s.started,
            vtk_frames: s.vtk_frames,
            elapsed_s: s.elapsed_s,
            stages_done: s.stages_done,
            ts_walls: s.ts_walls,
        },
        sections,
        legacy: true,
    })
}

/// The old formats kept one external force per particle (fluid + support + release) and not the fluid's own:
/// it is that total less the support's and the release's (to round-off where those act too).
fn fluid_forces<D: Dim>(w: &World<D>, s: &RunStateV2) -> Option<(Vec<u32>, Vec<[f64; 2]>)> {
    if !s.fluid.started || s.fluid.exchanges == 0 {
        return None;
    }
    let p = &w.particles;
    let mut f: Vec<[f64; 2]> = p.ext_force.iter().map(|e| [e.get(0), e.get(1)]).collect();
    let index = |id: &u32| p.index_of(*id);
    for (id, g) in &s.support.applied {
        if let Some(a) = index(id) {
            f[a] = [f[a][0] - g[0], f[a][1] - g[1]];
        }
    }
    let r = &s.excavation.release;
    if r.active() {
        for (id, g) in &r.forces {
            if let Some(a) = index(id) {
                f[a] = [f[a][0] - g[0] * r.factor, f[a][1] - g[1] * r.factor];
            }
        }
    }
    Some((p.id.clone(), f))
}

fn decode_v2<D: Dim>(body: &[u8]) -> Result<PayloadV2<D>> {
    let first = match bincode::deserialize(body) {
        Ok(cp) => return Ok(cp),
        Err(e) => e,
    };
    let excavation = ExcavationV2::default();
    let mut before_excavation = body.to_vec();
    bincode::serialize_into(&mut before_excavation, &excavation)?;
    if let Ok(cp) = bincode::deserialize(&before_excavation) {
        return Ok(cp);
    }
    let mut before_factor = body.to_vec();
    bincode::serialize_into(
        &mut before_factor,
        &(Option::<(Vec<f64>, Option<f64>)>::None, &excavation),
    )?;
    if let Ok(cp) = bincode::deserialize(&before_factor) {
        return Ok(cp);
    }
    let mut before_support = body.to_vec();
    bincode::serialize_into(
        &mut before_support,
        &(
            SupportState::default(),
            Vec::<DropTracker>::new(),
            Option::<(Vec<f64>, Option<f64>)>::None,
            &excavation,
        ),
    )?;
    bincode::deserialize(&before_support).map_err(|_| first.into())
}

/// A checkpoint file of format 3 rewritten as format 2 wrote it (magic, dimension, payload length and CRC-32,
/// payload), for the tests that show an old checkpoint still resumes. Sections the old format had no place for
/// (the fluid's own particle forces) are dropped, as the old format never held them.
pub fn as_format_2(bytes: &[u8]) -> Result<Vec<u8>> {
    if bytes.len() < 21 || &bytes[..8] != b"SEEPDEM3" {
        bail!("not a checkpoint of format 3");
    }
    match bytes[8] {
        2 => rewrite::<crate::dem::math::D2>(bytes),
        3 => rewrite::<crate::dem::math::D3>(bytes),
        d => bail!("unknown dimension {d}"),
    }
}

fn rewrite<D: Dim>(bytes: &[u8]) -> Result<Vec<u8>> {
    let saved: Saved<D> =
        crate::app::checkpoint::load_checkpoint(*b"SEEPDEM3", &bytes[21..], std::path::Path::new("checkpoint"))?;
    let section = |name: &str| saved.sections.iter().find(|s| s.0 == name).map(|s| &s.1[..]);
    let mut st = RunStateV2 {
        stage: saved.state.stage,
        stage_cycle: saved.state.stage_cycle,
        started: saved.state.started,
        vtk_frames: saved.state.vtk_frames.clone(),
        elapsed_s: saved.state.elapsed_s,
        stages_done: saved.state.stages_done.clone(),
        ts_walls: saved.state.ts_walls.clone(),
        ..Default::default()
    };
    let mut tunnel = None;
    if let Some(b) = section(RadiusExpansion::NAME) {
        st.expansion = bincode::deserialize(b)?;
    }
    if let Some(b) = section(Excavation::NAME) {
        let x: ExcavationState = bincode::deserialize(b)?;
        st.excavation = ExcavationV2 {
            bonds_cut: x.bonds_cut,
            release: x.release,
        };
        tunnel = x.tunnel;
    }
    if let Some(b) = section(FluidCoupling::NAME) {
        let f: FluidSection = bincode::deserialize(b)?;
        st.fluid = f.state;
        st.fluid_factor = f.factor;
        st.monitors = f.monitors;
    }
    if let Some(b) = section(Calibration::NAME) {
        st.calib = bincode::deserialize(b)?;
    }
    if let Some(b) = section(Support::NAME) {
        st.support = bincode::deserialize(b)?;
    }
    let p = PayloadV2 {
        scenario_file: saved.scenario_file,
        scenario_text: saved.scenario_text,
        world: saved.world,
        tunnel,
        state: st,
    };
    crate::app::checkpoint::frame(b"SEEPDEM2", D::N, &p)
}
