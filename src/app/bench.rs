//! Benchmarks: `seepdem bench NAME` runs a case from examples/ (built in) and reports throughput, memory and the
//! figures that must agree with the peer on the same case (bed height, kinetic energy). Timing is never asserted
//! in a test; the side-by-side runs with LIGGGHTS/LAMMPS are `bench/run-peers.sh`.

use crate::app::scenario::Scenario;
use crate::app::setup;
use crate::dem::math::{Dim, VecN, D2, D3};
use crate::dem::world::World;
use anyhow::{bail, Result};
use serde::Serialize;
use std::io::Write;
use std::path::Path;

pub const CASES: &[(&str, &str)] = &[
    ("settle3d", include_str!("../../examples/settle3d.toml")),
    ("settle2d", include_str!("../../examples/settle2d.toml")),
    ("bonded2d", include_str!("../../examples/bonded2d.toml")),
];

#[derive(Debug, Serialize)]
pub struct BenchResult {
    pub name: String,
    /// The case's growth (`--scale`, 1: as in examples/).
    pub scale: f64,
    pub particles: usize,
    pub steps: u64,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    pub peak_rss_mb: f64,
    pub bytes_per_particle: f64,
    pub threads: usize,
    /// 2 × mean height (z in 3D, y in 2D), m.
    pub height_m: f64,
    pub ke_3000: Option<f64>,
    pub ke_6000: Option<f64>,
    pub ke_end: f64,
    pub contacts: usize,
    /// Pairs in the Verlet list at the end.
    pub pairs: usize,
    pub bonds: usize,
    pub cracks: u64,
    /// Share of the timed loop per pipeline stage.
    pub profile: std::collections::BTreeMap<String, f64>,
}

/// How a case is grown: `scale` times its particles (1 = as in examples/), and the timed stage's cycles (None:
/// as in examples/).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Size {
    pub scale: f64,
    pub steps: Option<u64>,
}

impl Default for Size {
    fn default() -> Self {
        Size {
            scale: 1.0,
            steps: None,
        }
    }
}

/// The largest `--scale` accepted (settle3d's 20,000 spheres × 500 = 10 million).
pub const MAX_SCALE: f64 = 500.0;

pub fn scenario(name: &str) -> Result<Scenario> {
    scenario_of_size(name, Size::default())
}

/// A case at a size: about `scale` times its particles at the same packing, height and loading — a lattice
/// grows along its horizontal axes (counts and the walls' box; gravity acts along the last axis, so the bed's
/// height and its settling stay those of the original case), a random specimen along every axis (its box and
/// the walls', which follow it); `steps` replaces the timed (last) stage's cycles.
pub fn scenario_of_size(name: &str, size: Size) -> Result<Scenario> {
    let Some((_, text)) = CASES.iter().find(|(n, _)| *n == name) else {
        bail!(
            "unknown benchmark '{name}'; known: {}",
            CASES.iter().map(|c| c.0).collect::<Vec<_>>().join(", ")
        );
    };
    let file = format!("examples/{name}.toml");
    let sc = Scenario::parse(text, &file)?;
    if size == Size::default() {
        return Ok(sc);
    }
    if !(size.scale > 0.0 && size.scale <= MAX_SCALE) {
        bail!("--scale {} : give a factor in (0, {MAX_SCALE}]", size.scale);
    }
    let sets = size_settings(&sc, size)?;
    let grown = crate::app::scenario::with_settings(text, &file, &sets)?;
    Ok(Scenario::parse(&grown, &file)?)
}

/// The `--set` overrides that grow a case (`scenario_of_size`).
fn size_settings(sc: &Scenario, size: Size) -> Result<Vec<crate::app::scenario::Setting>> {
    use crate::app::scenario::Setting;
    let floats = |v: Vec<f64>| toml::Value::Array(v.into_iter().map(toml::Value::Float).collect());
    let set = |key: &str, value: toml::Value| Setting { key: key.into(), value };
    let n = sc.dimension as usize;
    let mut sets = vec![];
    let ps = sc.particles.as_ref();
    if let Some(l) = ps.and_then(|p| p.lattice.as_ref()) {
        // the horizontal axes (all but the last) share the growth
        let per_axis = size.scale.powf(1.0 / (n - 1).max(1) as f64);
        let counts: Vec<usize> = l
            .counts
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                if k + 1 < n {
                    ((c as f64 * per_axis).round() as usize).max(1)
                } else {
                    c
                }
            })
            .collect();
        if let Some(w) = sc
            .walls
            .as_ref()
            .and_then(|w| w.box_min.as_ref().zip(w.box_max.as_ref()))
        {
            let (lo, hi) = w;
            let grown: Vec<f64> = (0..n)
                .map(|k| {
                    if k + 1 < n {
                        lo[k] + (hi[k] - lo[k]) * counts[k] as f64 / l.counts[k] as f64
                    } else {
                        hi[k]
                    }
                })
                .collect();
            sets.push(set("walls.box_max", floats(grown)));
        }
        sets.push(set(
            "particles.lattice.counts",
            toml::Value::Array(counts.into_iter().map(|c| toml::Value::Integer(c as i64)).collect()),
        ));
    } else if let Some(r) = ps.and_then(|p| p.random.as_ref()) {
        let per_axis = size.scale.powf(1.0 / n as f64);
        let hi: Vec<f64> = (0..n)
            .map(|k| r.box_min[k] + (r.box_max[k] - r.box_min[k]) * per_axis)
            .collect();
        if sc.walls.as_ref().is_some_and(|w| w.box_max.is_some()) {
            bail!("--scale: this case sets its own wall box beside its random specimen; grow it by hand");
        }
        sets.push(set("particles.random.box_max", floats(hi)));
    } else {
        bail!("--scale needs a case made by a generator ([particles.lattice] or [particles.random])");
    }
    if let Some(steps) = size.steps {
        let last = sc.stages.len() - 1;
        sets.push(set(&format!("stage.{last}.cycles"), toml::Value::Integer(steps as i64)));
    }
    Ok(sets)
}

pub fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok()))
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// Bytes the world holds per particle, counted from its allocations (`World::heap_bytes`, `dem::heap`): every
/// vector of the state at its capacity (the particles' arrays, the neighbour list's pairs, index and blocks, the
/// per-pair arrays of the cycle, the walls' contacts, the crack log, the fixes' buffers), each intact bond as the
/// chunk glibc's malloc takes for its boxed state (48 B for a 2D bond, 80 B for a 3D one), divided by the
/// particles. Left out: the fixed-size fields and the allocator's few bytes per vector buffer.
pub fn bytes_per_particle<D: Dim>(w: &World<D>) -> f64 {
    w.heap_bytes() as f64 / w.particles.len().max(1) as f64
}

fn height<D: Dim>(w: &World<D>) -> f64 {
    let up = D::N - 1;
    let p = &w.particles;
    2.0 * p.pos.iter().map(|x| x.get(up)).sum::<f64>() / p.len().max(1) as f64
}

/// LAMMPS/LIGGGHTS data file of the start state (id type diameter density x y z).
pub fn write_data<D: Dim>(w: &World<D>, sc: &Scenario, path: &Path) -> Result<()> {
    let p = &w.particles;
    let ws = sc.walls.as_ref();
    let lo = ws.and_then(|w| w.box_min.clone()).unwrap_or(vec![0.0; D::N]);
    let hi = ws.and_then(|w| w.box_max.clone()).unwrap_or(vec![1.0; D::N]);
    let mut s = format!(
        "seepdem {} start state\n\n{} atoms\n1 atom types\n\n",
        sc.title,
        p.len()
    );
    s += &format!("{} {} xlo xhi\n{} {} ylo yhi\n", lo[0], hi[0], lo[1], hi[1]);
    if D::N == 3 {
        s += &format!("{} {} zlo zhi\n", lo[2], hi[2]);
    } else {
        s += "-0.5e-3 0.5e-3 zlo zhi\n";
    }
    s += "\nAtoms\n\n";
    for a in 0..p.len() {
        let x = p.pos[a].to_vec();
        let z = x.get(2).cloned().unwrap_or(0.0);
        s += &format!(
            "{} 1 {:.17e} {} {:.17e} {:.17e} {:.17e}\n",
            a + 1,
            2.0 * p.radius[a],
            p.density[a],
            x[0],
            x[1],
            z
        );
    }
    std::fs::File::create(path)?.write_all(s.as_bytes())?;
    Ok(())
}

pub fn run(name: &str, size: Size, threads: usize, write_data_to: Option<&Path>) -> Result<Option<BenchResult>> {
    let sc = scenario_of_size(name, size)?;
    match sc.dimension {
        2 => run_dim::<D2>(name, size, &sc, threads, write_data_to),
        _ => run_dim::<D3>(name, size, &sc, threads, write_data_to),
    }
}

fn run_dim<D: Dim>(
    name: &str,
    size: Size,
    sc: &Scenario,
    threads: usize,
    write_data_to: Option<&Path>,
) -> Result<Option<BenchResult>> {
    let file = format!("examples/{name}.toml");
    let (mut w, mut expansion, _) = setup::build::<D>(sc, &file)?;
    crate::app::run::run_settings(sc, &mut w);
    if let Some(path) = write_data_to {
        write_data(&w, sc, path)?;
        return Ok(None);
    }
    w.prime();
    // All stages but the last prepare the case (untimed); the last is timed.
    let (prep, timed) = sc.stages.split_at(sc.stages.len() - 1);
    let mut fixes = crate::app::fixes::Fixes::of(sc, &mut w, expansion.take());
    for k in 0..prep.len() {
        crate::app::run::run_stage_plain(sc, &mut w, &mut fixes, k)?;
    }
    let st = &timed[0];
    crate::app::run::apply_stage(sc, &mut w, st);
    let (mut ke3, mut ke6) = (None, None);
    w.profile = Some([0.0; 8]);
    let t0 = std::time::Instant::now();
    for k in 1..=st.cycles {
        w.cycle();
        if k == 3000 {
            ke3 = Some(w.particles.kinetic_energy());
        }
        if k == 6000 {
            ke6 = Some(w.particles.kinetic_energy());
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let prof = w.profile.unwrap();
    let profile = crate::dem::world::STAGES
        .iter()
        .zip(prof)
        .map(|(n, v)| (n.to_string(), v / wall))
        .collect();
    Ok(Some(BenchResult {
        name: name.to_string(),
        scale: size.scale,
        particles: w.particles.len(),
        steps: st.cycles,
        wall_s: wall,
        particle_steps_per_s: w.particles.len() as f64 * st.cycles as f64 / wall,
        peak_rss_mb: peak_rss_mb(),
        bytes_per_particle: bytes_per_particle(&w),
        threads,
        height_m: height(&w),
        ke_3000: ke3,
        ke_6000: ke6,
        ke_end: w.particles.kinetic_energy(),
        contacts: w.contact_count(),
        pairs: w.nlist.pairs.len(),
        bonds: w.bond_count(),
        cracks: w.broken[0] + w.broken[1],
        profile,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grown_lattice_keeps_its_spacing_and_height() {
        let sc = scenario_of_size(
            "settle3d",
            Size {
                scale: 5.0,
                steps: Some(100),
            },
        )
        .unwrap();
        let l = sc.particles.as_ref().unwrap().lattice.as_ref().unwrap();
        // √5 = 2.236 along x and y: 40 → 89, 25 → 56; the height's 20 layers stay
        assert_eq!(l.counts, vec![89, 56, 20]);
        assert_eq!(l.spacing, 2.5e-3);
        let w = sc.walls.as_ref().unwrap();
        let hi = w.box_max.as_ref().unwrap();
        assert!((hi[0] - 0.1 * 89.0 / 40.0).abs() < 1e-15 && (hi[1] - 0.0625 * 56.0 / 25.0).abs() < 1e-15);
        assert_eq!(hi[2], 0.06);
        assert_eq!(sc.stages.last().unwrap().cycles, 100);
        // 500k: five times along each horizontal axis
        let big = scenario_of_size(
            "settle3d",
            Size {
                scale: 25.0,
                steps: None,
            },
        )
        .unwrap();
        assert_eq!(big.particles.unwrap().lattice.unwrap().counts, vec![200, 125, 20]);
        assert_eq!(big.stages.last().unwrap().cycles, 15000);
    }

    #[test]
    fn a_grown_random_specimen_grows_along_every_axis() {
        let sc = scenario_of_size(
            "bonded2d",
            Size {
                scale: 4.0,
                steps: None,
            },
        )
        .unwrap();
        let r = sc.particles.as_ref().unwrap().random.as_ref().unwrap();
        assert_eq!(r.box_max, vec![0.2, 0.2]);
        assert_eq!(r.box_min, vec![0.0, 0.0]);
        assert_eq!(r.diameter, vec![3.0e-4, 4.8e-4]);
    }

    #[test]
    fn a_scale_out_of_range_is_refused() {
        for scale in [0.0, -1.0, f64::NAN, 1e4] {
            let e = scenario_of_size("settle2d", Size { scale, steps: None }).unwrap_err();
            assert!(e.to_string().contains("--scale"), "{e}");
        }
        assert!(scenario_of_size("settle2d", Size::default()).is_ok());
    }
}
