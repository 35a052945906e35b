//! The checkpoint: a run's whole state (the world and the run's own state, `RunState`) in one file, written
//! atomically, read back for `resume` and for `start_from`. Its format and the readers of the older ones.

use crate::expansion::Expansion;
use crate::math::Dim;
use crate::output;
use crate::world::World;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The checkpoint formats: `SEEPDEM2` (this one) is the magic, the dimension byte, the payload's length (u64,
/// little-endian) and its CRC-32, then the payload; `SEEPDEM1` (before 2026-12-17) has no length or checksum and
/// is still read.
const MAGIC: &[u8; 8] = b"SEEPDEM2";
const MAGIC_V1: &[u8; 8] = b"SEEPDEM1";
pub const CHECKPOINT: &str = "checkpoint.bin";

#[derive(Clone, Debug, Serialize, Deserialize, Default)]
pub struct RunState {
    pub stage: usize,
    pub stage_cycle: u64,
    pub started: bool,
    pub vtk_frames: Vec<(u64, f64)>,
    pub expansion: Option<Expansion>,
    pub elapsed_s: f64,
    /// Per stage: (name, cycles run, stop reason).
    pub stages_done: Vec<(String, u64, String)>,
    pub fluid: crate::fluid::FluidState,
    /// The walls named in the time-series header (removed walls keep their columns, left empty).
    pub ts_walls: Vec<String>,
    /// A calibration test's measurement (with a `[calibration]` table).
    pub calib: crate::calibration::CalibState,
    /// The tunnel support (with a `[support]` table). Kept near the end, with `monitors`: checkpoints written
    /// before they existed are read with their defaults (see `decode_checkpoint`).
    pub support: crate::support::SupportState,
    /// The monitor-head drop, per monitor point.
    pub monitors: Vec<crate::support::DropTracker>,
    /// What the seepage solver's kept factorisation was built from (K per cell, Δt): a resume rebuilds it, so the
    /// solves after it are the same to the bit. Last of all: older checkpoints are read without it.
    pub fluid_factor: Option<(Vec<f64>, Option<f64>)>,
    /// The excavation's record: bonds it cut and the release of the removed particles' forces. After
    /// `fluid_factor`: older checkpoints are read with its default.
    pub excavation: ExcavationState,
}

/// What the excavation did, for the summary and the relaxation (`excavate.release_cycles`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ExcavationState {
    /// Intact bonds between an excavated and a kept particle, removed with the particles (neither broken nor
    /// counted in the damage).
    pub bonds_cut: u64,
    pub release: crate::release::ReleaseState,
}

#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Checkpoint<D: Dim> {
    pub scenario_file: String,
    pub scenario_text: String,
    pub world: World<D>,
    pub state: RunState,
}

/// Read a checkpoint of a known dimension (a specimen to start from).
pub fn read_checkpoint<D: Dim>(path: &Path) -> Result<Checkpoint<D>> {
    let (dim, body) = checkpoint_bytes(path)?;
    if dim as usize != D::N {
        bail!("{} holds a {dim}D state, the scenario is {}D", path.display(), D::N);
    }
    load_checkpoint(&body, path)
}

/// Decode a checkpoint's payload and check that its state is whole.
pub(crate) fn load_checkpoint<D: Dim>(body: &[u8], path: &Path) -> Result<Checkpoint<D>> {
    let mut cp: Checkpoint<D> = decode_checkpoint(body).with_context(|| format!("decoding {}", path.display()))?;
    cp.world
        .check_loaded()
        .map_err(|e| anyhow::anyhow!("{} is damaged: {e}", path.display()))?;
    cp.world.after_load();
    Ok(cp)
}

/// Decode a checkpoint's body. Fields were added at the end of `RunState` (its last struct): checkpoints written
/// before `excavation` existed end where it begins, before `fluid_factor` where that begins, those written
/// before the support existed where `RunState.support` begins; each is read with the missing fields' defaults.
fn decode_checkpoint<D: Dim>(body: &[u8]) -> Result<Checkpoint<D>> {
    let first = match bincode::deserialize(body) {
        Ok(cp) => return Ok(cp),
        Err(e) => e,
    };
    let excavation = ExcavationState::default();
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
            crate::support::SupportState::default(),
            Vec::<crate::support::DropTracker>::new(),
            Option::<(Vec<f64>, Option<f64>)>::None,
            &excavation,
        ),
    )?;
    bincode::deserialize(&before_support).map_err(|_| first.into())
}

/// A checkpoint file's dimension and payload, its length and checksum verified (format 2).
pub(crate) fn checkpoint_bytes(path: &Path) -> Result<(u8, Vec<u8>)> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let damaged = |why: String| {
        anyhow::anyhow!(
            "{} is damaged: {why}; nothing was resumed from it (run the scenario again, or resume a copy of the \
             folder that holds an undamaged checkpoint)",
            path.display()
        )
    };
    let mut bytes = bytes;
    if bytes.len() >= 9 && &bytes[..8] == MAGIC_V1 {
        let dim = bytes[8];
        bytes.drain(..9);
        return Ok((dim, bytes));
    }
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        bail!("{} is not a seepdem checkpoint", path.display());
    }
    if bytes.len() < 21 {
        return Err(damaged(format!(
            "{} bytes, shorter than a checkpoint's header",
            bytes.len()
        )));
    }
    let dim = bytes[8];
    let len = u64::from_le_bytes(bytes[9..17].try_into().expect("8 bytes"));
    let crc = u32::from_le_bytes(bytes[17..21].try_into().expect("4 bytes"));
    let body = &bytes[21..];
    if body.len() as u64 != len {
        return Err(damaged(format!(
            "its payload is {} bytes, its header says {len}",
            body.len()
        )));
    }
    if crc32fast::hash(body) != crc {
        return Err(damaged("its checksum does not match its contents".into()));
    }
    if dim != 2 && dim != 3 {
        return Err(damaged(format!("unknown dimension {dim}")));
    }
    // the payload in place, without a copy of a file that runs to tens of MB
    bytes.drain(..21);
    Ok((dim, bytes))
}

pub fn write_checkpoint<D: Dim>(cp: &Checkpoint<D>, dir: &Path) -> Result<()> {
    // the header with room for the length and checksum, the payload serialised after it, then the two filled in
    let mut bytes = MAGIC.to_vec();
    bytes.push(D::N as u8);
    bytes.resize(21, 0);
    bincode::serialize_into(&mut bytes, cp)?;
    let len = (bytes.len() - 21) as u64;
    let crc = crc32fast::hash(&bytes[21..]);
    bytes[9..17].copy_from_slice(&len.to_le_bytes());
    bytes[17..21].copy_from_slice(&crc.to_le_bytes());
    output::write_atomic(&dir.join(CHECKPOINT), &bytes)?;
    output::write_atomic(&dir.join("cracks.csv"), output::cracks_csv(&cp.world).as_bytes())
}
