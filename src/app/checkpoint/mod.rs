//! The checkpoint: a run's whole state (the world and the run's own state, `RunState`) in one file, written
//! atomically, read back for `resume` and for `start_from`. Its format and the readers of the older ones.

use crate::app::fixes::Fixes;
use crate::app::output;
use crate::dem::math::Dim;
use crate::dem::world::World;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The checkpoint formats: `SEEPDEM4` (this one) is the magic, the dimension byte, the payload's length (u64,
/// little-endian) and its CRC-32, then the payload: the writer's version, the scenario, the world, the run's own
/// state and one section per fix, keyed by the fix's name (as LAMMPS writes each fix's restart data after its id).
/// `SEEPDEM3` (2026-12-18) was the same but for the neighbour list, which held an index by second particle too.
/// `SEEPDEM2` (the same frame, 2026-12-17) and `SEEPDEM1` (no length or checksum, before it) held the fixes' states
/// as fields of one struct. All three are still read (`legacy.rs`).
pub mod legacy;

const MAGIC: &[u8; 8] = b"SEEPDEM4";
const MAGIC_V3: &[u8; 8] = b"SEEPDEM3";
const MAGIC_V2: &[u8; 8] = b"SEEPDEM2";
const MAGIC_V1: &[u8; 8] = b"SEEPDEM1";
pub const CHECKPOINT: &str = "checkpoint.bin";

/// The run's own state: where it is in its stages and what it has written. The fixes keep theirs.
#[derive(Clone, Debug, Serialize, Deserialize, Default)]
pub struct RunState {
    pub stage: usize,
    pub stage_cycle: u64,
    pub started: bool,
    pub vtk_frames: Vec<(u64, f64)>,
    pub elapsed_s: f64,
    /// Per stage: (name, cycles run, stop reason).
    pub stages_done: Vec<(String, u64, String)>,
    /// The walls named in the time-series header (removed walls keep their columns, left empty).
    pub ts_walls: Vec<String>,
}

/// A run in memory: the scenario, the world, the run's state and its fixes.
pub struct Checkpoint<D: Dim> {
    pub scenario_file: String,
    pub scenario_text: String,
    pub world: World<D>,
    pub state: RunState,
    pub fixes: Fixes<D>,
}

/// A checkpoint as read: the fixes' sections not yet handed to the fixes (a resume builds the fixes from the
/// scenario and gives each its section; a specimen to start from keeps only the world).
pub struct Saved<D: Dim> {
    pub scenario_file: String,
    pub scenario_text: String,
    pub world: World<D>,
    pub state: RunState,
    pub sections: Vec<(String, Vec<u8>)>,
    /// Read from an older format (its sections are all the old format held, whatever the scenario's fixes).
    pub legacy: bool,
}

/// The payload of format 4.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct Payload<D: Dim> {
    /// The seepdem version that wrote it.
    writer: String,
    scenario_file: String,
    scenario_text: String,
    world: World<D>,
    state: RunState,
    sections: Vec<(String, Vec<u8>)>,
}

/// Read a checkpoint of a known dimension (a specimen to start from).
pub fn read_checkpoint<D: Dim>(path: &Path) -> Result<Saved<D>> {
    let (magic, dim, body) = checkpoint_bytes(path)?;
    if dim as usize != D::N {
        bail!("{} holds a {dim}D state, the scenario is {}D", path.display(), D::N);
    }
    load_checkpoint(magic, &body, path)
}

/// Decode a checkpoint's payload (of the format its magic names) and check that its state is whole.
pub(crate) fn load_checkpoint<D: Dim>(magic: [u8; 8], body: &[u8], path: &Path) -> Result<Saved<D>> {
    let mut saved: Saved<D> = if &magic == MAGIC {
        let p: Payload<D> = bincode::deserialize(body).with_context(|| format!("decoding {}", path.display()))?;
        Saved {
            scenario_file: p.scenario_file,
            scenario_text: p.scenario_text,
            world: p.world,
            state: p.state,
            sections: p.sections,
            legacy: false,
        }
    } else if &magic == MAGIC_V3 {
        legacy::decode_v3::<D>(body).with_context(|| {
            format!(
                "decoding {} (format 3, written by seepdem before 2026-12-21)",
                path.display()
            )
        })?
    } else {
        crate::app::checkpoint::legacy::decode::<D>(body).with_context(|| {
            format!(
                "decoding {} (format {}, written by seepdem before 2026-12-18)",
                path.display(),
                String::from_utf8_lossy(&magic)
            )
        })?
    };
    saved
        .world
        .check_loaded()
        .map_err(|e| anyhow::anyhow!("{} is damaged: {e}", path.display()))?;
    saved.world.after_load();
    Ok(saved)
}

/// A checkpoint file's dimension and payload, its length and checksum verified (formats 2 to 4).
pub(crate) fn checkpoint_bytes(path: &Path) -> Result<([u8; 8], u8, Vec<u8>)> {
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
        return Ok((*MAGIC_V1, dim, bytes));
    }
    let framed = |b: &[u8]| [MAGIC, MAGIC_V3, MAGIC_V2].iter().any(|m| &b[..8] == *m);
    if bytes.len() >= 8 && bytes.starts_with(b"SEEPDEM") && !framed(&bytes) {
        bail!(
            "{} is a checkpoint of format {}, written by a newer seepdem than this one ({}, which reads formats 1 to \
             4): resume it with the version that wrote it",
            path.display(),
            String::from_utf8_lossy(&bytes[7..8]),
            env!("CARGO_PKG_VERSION")
        );
    }
    if bytes.len() < 8 || !framed(&bytes) {
        bail!("{} is not a seepdem checkpoint", path.display());
    }
    let magic: [u8; 8] = bytes[..8].try_into().expect("8 bytes");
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
    Ok((magic, dim, bytes))
}

/// A checkpoint file's bytes: `magic`, the dimension, the payload's length and CRC-32, the payload.
pub(crate) fn frame(magic: &[u8; 8], dim: usize, payload: &impl Serialize) -> Result<Vec<u8>> {
    // the header with room for the length and checksum, the payload serialised after it, then the two filled in
    let mut bytes = magic.to_vec();
    bytes.push(dim as u8);
    bytes.resize(21, 0);
    bincode::serialize_into(&mut bytes, payload)?;
    let len = (bytes.len() - 21) as u64;
    let crc = crc32fast::hash(&bytes[21..]);
    bytes[9..17].copy_from_slice(&len.to_le_bytes());
    bytes[17..21].copy_from_slice(&crc.to_le_bytes());
    Ok(bytes)
}

fn writer() -> String {
    format!("seepdem {}", env!("CARGO_PKG_VERSION"))
}

/// Write a run's checkpoint (and its crack list) into `dir`.
pub fn write_checkpoint<D: Dim>(cp: &Checkpoint<D>, dir: &Path) -> Result<()> {
    // `Payload`'s layout, by reference (a clone of the world would double a large state's memory)
    let payload = (
        writer(),
        &cp.scenario_file,
        &cp.scenario_text,
        &cp.world,
        &cp.state,
        cp.fixes.sections()?,
    );
    output::write_atomic(&dir.join(CHECKPOINT), &frame(MAGIC, D::N, &payload)?)?;
    output::write_atomic(&dir.join("cracks.csv"), output::cracks_csv(&cp.world).as_bytes())
}

/// Write a checkpoint as read (a study's shared specimen under another scenario), in this format.
pub fn write_saved<D: Dim>(saved: &Saved<D>, dir: &Path) -> Result<()> {
    let payload = (
        writer(),
        &saved.scenario_file,
        &saved.scenario_text,
        &saved.world,
        &saved.state,
        &saved.sections,
    );
    output::write_atomic(&dir.join(CHECKPOINT), &frame(MAGIC, D::N, &payload)?)?;
    output::write_atomic(&dir.join("cracks.csv"), output::cracks_csv(&saved.world).as_bytes())
}

#[cfg(test)]
mod tests {
    use crate::app::scenario::Scenario;
    use crate::dem::math::D2;

    /// A loaded list whose index lists a pair under another particle, or which lists a pair twice, is refused: the
    /// pair kernel's blocks would write a particle another block writes at the same time (or add a force twice).
    #[test]
    fn a_loaded_pair_index_that_misplaces_or_repeats_a_pair_is_refused() {
        // touching discs, so that the list has pairs
        let text = crate::app::scenario::tests::OK.replace("radius = 4e-4", "radius = 5e-4");
        let sc = Scenario::parse(&text, "t.toml").unwrap();
        let (mut w, _, _) = crate::app::setup::build::<D2>(&sc, "t.toml").unwrap();
        w.rebuild(0.0);
        assert!(w.nlist.pairs.len() > 2);
        assert_eq!(w.check_loaded(), Ok(()));
        // in range and increasing, but the first particle's last pair moved under the next particle
        let good = w.nlist.clone();
        let a = (0..w.particles.len())
            .find(|&a| w.nlist.i_start[a + 1] > w.nlist.i_start[a])
            .unwrap();
        w.nlist.i_start[a + 1] -= 1;
        let e = w.check_loaded().unwrap_err();
        assert!(e.contains("pair index does not match its pairs"), "{e}");
        // pair 0 twice in place of pair 1 (the index still counting one pair per place)
        w.nlist = good;
        w.nlist.pairs[1] = w.nlist.pairs[0].clone();
        let e = w.check_loaded().unwrap_err();
        assert!(e.contains("not sorted"), "{e}");
    }
}
