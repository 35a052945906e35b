//! Checkpoints of formats 1 to 3, read into the present format, and written again for the tests that show an old
//! checkpoint still resumes. Formats 1 and 2 (before 2026-12-18) held the fixes' states as fields of one `RunState`
//! and the opening in the world; all three held the neighbour list's index by second particle (`j_start`, `j_adj`:
//! `NeighborListV3`), which format 4 (2026-12-21) dropped with the gather that read it: it is read past, and made
//! again from the pairs when an old format is written.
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
use crate::dem::contact::ContactModel;
use crate::dem::math::{Dim, VecN};
use crate::dem::neighbor::{NeighborList, Pair};
use crate::dem::particles::Particles;
use crate::dem::walls::Wall;
use crate::dem::world::{Crack, EnergyBook, Params, World};
use crate::fluid::DropTracker;
use crate::fluid::{FluidCoupling, FluidSection, FluidState};
use anyhow::{bail, Result};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The neighbour list as formats 1 to 3 held it: format 4's fields with the index by second particle after
/// `i_start` (pairs whose second particle is b: `j_adj[j_start[b]..j_start[b + 1]]`, in pair order).
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct NeighborListV3<D: Dim> {
    skin: f64,
    pairs: Vec<Pair<D>>,
    ref_pos: Vec<D::V>,
    builds: u64,
    i_start: Vec<u32>,
    j_start: Vec<u32>,
    j_adj: Vec<u32>,
}

/// The world as formats 1 to 3 held it: `World`'s checkpointed fields, in their order, with the old list.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
pub(super) struct WorldV3<D: Dim> {
    particles: Particles<D>,
    model: ContactModel,
    wall_friction: Option<f64>,
    walls: Vec<Wall<D>>,
    nlist: NeighborListV3<D>,
    params: Params<D>,
    cycle: u64,
    time: f64,
    dt: f64,
    cracks: Vec<Crack<D>>,
    rng: ChaCha8Rng,
    energy: EnergyBook,
    bonds0: Vec<u32>,
    applied_f: Vec<D::V>,
    applied_t: Vec<D::A>,
    dt_floor: f64,
    rayleigh: Option<f64>,
    broken: [u64; 2],
}

impl<D: Dim> WorldV3<D> {
    /// The world it holds (the index by second particle dropped; the fields no checkpoint holds as a load leaves
    /// them, for `World::after_load`).
    fn into_world(self) -> World<D> {
        let l = self.nlist;
        World {
            particles: self.particles,
            model: self.model,
            wall_friction: self.wall_friction,
            walls: self.walls,
            nlist: NeighborList {
                skin: l.skin,
                pairs: l.pairs,
                ref_pos: l.ref_pos,
                builds: l.builds,
                i_start: l.i_start,
                blocks: Default::default(),
            },
            params: self.params,
            cycle: self.cycle,
            time: self.time,
            dt: self.dt,
            cracks: self.cracks,
            rng: self.rng,
            energy: self.energy,
            bonds0: self.bonds0,
            applied_f: self.applied_f,
            applied_t: self.applied_t,
            k_tran: vec![],
            k_rot: vec![],
            pair_force: vec![],
            touching: vec![],
            far_out: vec![],
            wall_out: vec![],
            stiffness_every: 0,
            sort: false,
            orientation: false,
            scalar_kernel: false,
            damp_work: vec![],
            breaks: Default::default(),
            profile: None,
            dt_floor: self.dt_floor,
            rayleigh: self.rayleigh,
            broken: self.broken,
            external: Default::default(),
        }
    }

    /// A world as the old formats held it, its index by second particle made from the pairs.
    fn of_world(w: World<D>) -> Self {
        let l = w.nlist;
        let n = l.i_start.len().saturating_sub(1);
        let mut j_start = vec![0u32; n + 1];
        for p in &l.pairs {
            j_start[p.j as usize + 1] += 1;
        }
        for k in 0..n {
            j_start[k + 1] += j_start[k];
        }
        let mut fill: Vec<u32> = j_start[..n].to_vec();
        let mut j_adj = vec![0u32; l.pairs.len()];
        for (k, p) in l.pairs.iter().enumerate() {
            let j = p.j as usize;
            j_adj[fill[j] as usize] = k as u32;
            fill[j] += 1;
        }
        WorldV3 {
            particles: w.particles,
            model: w.model,
            wall_friction: w.wall_friction,
            walls: w.walls,
            nlist: NeighborListV3 {
                skin: l.skin,
                pairs: l.pairs,
                ref_pos: l.ref_pos,
                builds: l.builds,
                i_start: l.i_start,
                j_start,
                j_adj,
            },
            params: w.params,
            cycle: w.cycle,
            time: w.time,
            dt: w.dt,
            cracks: w.cracks,
            rng: w.rng,
            energy: w.energy,
            bonds0: w.bonds0,
            applied_f: w.applied_f,
            applied_t: w.applied_t,
            dt_floor: w.dt_floor,
            rayleigh: w.rayleigh,
            broken: w.broken,
        }
    }
}

/// The payload of format 3: format 4's with the old world.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct PayloadV3<D: Dim> {
    writer: String,
    scenario_file: String,
    scenario_text: String,
    world: WorldV3<D>,
    state: RunState,
    sections: Vec<(String, Vec<u8>)>,
}

/// Decode a payload of format 3 (the present one but for the world's neighbour list).
pub fn decode_v3<D: Dim>(body: &[u8]) -> Result<Saved<D>> {
    let p: PayloadV3<D> = bincode::deserialize(body)?;
    Ok(Saved {
        scenario_file: p.scenario_file,
        scenario_text: p.scenario_text,
        world: p.world.into_world(),
        state: p.state,
        sections: p.sections,
        legacy: false,
    })
}

/// The payload of formats 1 and 2: the world's fields end with the opening.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct PayloadV2<D: Dim> {
    scenario_file: String,
    scenario_text: String,
    world: WorldV3<D>,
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
    let world = p.world.into_world();
    let s = p.state;
    let fluid = FluidSection {
        particle_force: fluid_forces(&world, &s),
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
        world,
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

/// A checkpoint file of the present format (4) as read, for the writers of the old formats below.
fn read_present<D: Dim>(bytes: &[u8]) -> Result<Saved<D>> {
    crate::app::checkpoint::load_checkpoint(*super::MAGIC, &bytes[21..], std::path::Path::new("checkpoint"))
}

/// A checkpoint file of the present format's dimension, or why it is not one.
fn present_dimension(bytes: &[u8]) -> Result<u8> {
    if bytes.len() < 21 || &bytes[..8] != super::MAGIC {
        bail!("not a checkpoint of format 4");
    }
    match bytes[8] {
        d @ (2 | 3) => Ok(d),
        d => bail!("unknown dimension {d}"),
    }
}

/// A checkpoint file of format 4 rewritten as format 3 wrote it (the same frame and payload, but the neighbour
/// list with its index by second particle), for the tests that show an old checkpoint still resumes.
pub fn as_format_3(bytes: &[u8]) -> Result<Vec<u8>> {
    fn rewrite<D: Dim>(bytes: &[u8]) -> Result<Vec<u8>> {
        let saved: Saved<D> = read_present(bytes)?;
        let p = PayloadV3 {
            writer: super::writer(),
            scenario_file: saved.scenario_file,
            scenario_text: saved.scenario_text,
            world: WorldV3::of_world(saved.world),
            state: saved.state,
            sections: saved.sections,
        };
        crate::app::checkpoint::frame(super::MAGIC_V3, D::N, &p)
    }
    match present_dimension(bytes)? {
        2 => rewrite::<crate::dem::math::D2>(bytes),
        _ => rewrite::<crate::dem::math::D3>(bytes),
    }
}

/// A checkpoint file of format 4 rewritten as format 2 wrote it (magic, dimension, payload length and CRC-32,
/// payload), for the tests that show an old checkpoint still resumes. Sections the old format had no place for
/// (the fluid's own particle forces) are dropped, as the old format never held them.
pub fn as_format_2(bytes: &[u8]) -> Result<Vec<u8>> {
    match present_dimension(bytes)? {
        2 => rewrite::<crate::dem::math::D2>(bytes),
        _ => rewrite::<crate::dem::math::D3>(bytes),
    }
}

fn rewrite<D: Dim>(bytes: &[u8]) -> Result<Vec<u8>> {
    let saved: Saved<D> = read_present(bytes)?;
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
        world: WorldV3::of_world(saved.world),
        tunnel,
        state: st,
    };
    crate::app::checkpoint::frame(b"SEEPDEM2", D::N, &p)
}
