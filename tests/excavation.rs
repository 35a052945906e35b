//! A shared specimen and an excavation that starts from it (the quick variant of the study's model): stresses
//! reached, no particle left in the tunnel, far-field stresses kept, tunnel measures written.

mod common;
use common::{json, seepdem};

#[test]
fn specimen_then_excavation_from_it() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let spec = dir.path().join("specimen");
    let o = seepdem()
        .args([
            "run",
            &format!("{root}/examples/specimen-quick.toml"),
            "--quiet",
            "--out",
        ])
        .arg(&spec)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json(&spec.join("summary.json"));
    // seated at 0.1 MPa on every wall (the seating stage ends by its cycle count, within 15 %), not yet bonded
    let walls: Vec<f64> = s["walls"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["stress_pa"].as_f64().unwrap())
        .collect();
    for st in &walls {
        assert!((st - 1e5).abs() / 1e5 < 0.15, "{walls:?}");
    }
    assert_eq!(s["bonds_installed"], 0, "the specimen is bonded by the schemes");
    let n = s["particles"].as_f64().unwrap();
    // measurement circles (Love–Weber average of f ⊗ l) recover the walls' mean stress inside the specimen: the
    // mean over the grid within 10 % at this low seating stress, no mean shear
    let csv = std::fs::read_to_string(spec.join("figures/stress_circles.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() > 100);
    let mean = |k: usize| rows.iter().map(|r| r[k]).sum::<f64>() / rows.len() as f64;
    let (wx, wy) = (0.5 * (walls[0] + walls[1]), 0.5 * (walls[2] + walls[3]));
    assert!(
        (mean(2) - wx).abs() / wx < 0.1,
        "mean σxx {} against the walls' {wx}",
        mean(2)
    );
    assert!(
        (mean(3) - wy).abs() / wy < 0.1,
        "mean σyy {} against the walls' {wy}",
        mean(3)
    );
    assert!(mean(4).abs() / wx < 0.1, "mean σxy {}", mean(4));

    // the excavation scenario, pointed at this specimen
    let text = std::fs::read_to_string(format!("{root}/examples/excavation-quick.toml"))
        .unwrap()
        .replace(
            "runs/specimen-quick/checkpoint.bin",
            spec.join("checkpoint.bin").to_str().unwrap(),
        );
    let file = dir.path().join("exc.toml");
    std::fs::write(&file, text).unwrap();
    let exc = dir.path().join("exc");
    let o = seepdem()
        .arg("run")
        .arg(&file)
        .arg("--quiet")
        .arg("--out")
        .arg(&exc)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e = json(&exc.join("summary.json"));
    let t = &e["tunnel"];
    let removed = t["particles_removed"].as_u64().unwrap();
    // the tunnel holds π R0² / (100 mm)² = 3.1 % of the model area: about that share of the discs goes
    assert!(
        (removed as f64 - 0.0314 * n).abs() < 0.01 * n,
        "removed {removed} of {n}"
    );
    assert_eq!(e["particles"].as_u64().unwrap() + removed, n as u64);
    // bonded at the in-situ stress: a bonded assembly has a mean bond coordination above 3 (2D), and the bonds
    // the excavation cut are not among the installed ones
    let kept = e["particles"].as_f64().unwrap();
    assert!(
        2.0 * e["bonds_installed"].as_f64().unwrap() / kept > 3.0,
        "{}",
        e["bonds_installed"]
    );
    assert!(t["bonds_cut"].as_u64().unwrap() > 0);
    let stages: Vec<&str> = e["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(stages, ["in-situ:mean", "in-situ:bond", "in-situ", "excavate"]);
    assert!(t["surface_particles"].as_u64().unwrap() > 10);
    for w in e["walls"].as_array().unwrap() {
        let st = w["stress_pa"].as_f64().unwrap();
        assert!((st - 3e6).abs() / 3e6 < 0.01, "far-field stress not kept: {w}");
    }
    let conv = t["convergence_m"].as_f64().unwrap();
    assert!(conv.is_finite() && conv > 0.0, "the wall moves inward: {conv}");
    assert_eq!(t["damage_zone"]["crack_sector_counts"].as_array().unwrap().len(), 36);
    for f in [
        "crack_map",
        "force_chains",
        "stress_cross",
        "cracks_vs_cycle",
        "crack_rose",
    ] {
        let png = std::fs::read(exc.join(format!("figures/{f}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{f}");
    }
    // no particle centre inside the tunnel: read the last VTK frame's points
    let vtu = std::fs::read_dir(exc.join("vtk"))
        .unwrap()
        .map(|d| d.unwrap().path())
        .filter(|p| {
            p.file_name().unwrap().to_str().unwrap().starts_with("particles_") && p.extension().unwrap() == "vtu"
        })
        .max()
        .unwrap();
    let xml = std::fs::read_to_string(&vtu).unwrap();
    assert!(
        xml.contains(&format!("NumberOfPoints=\"{}\"", e["particles"])),
        "the last frame holds every particle"
    );
    // Excavation itself leaves no particle centre inside the circle (later, loose particles the unloading frees
    // may move into the opening, as spalling does).
    let mut cp = seepdem::app::run::read_checkpoint::<seepdem::dem::math::D2>(&spec.join("checkpoint.bin")).unwrap();
    let before = cp.world.particles.len();
    let (gone, t) = seepdem::app::excavation::excavate(&mut cp.world, [0.05, 0.05], 0.01);
    let gone = gone.particles;
    assert_eq!(gone as u64, removed);
    assert_eq!(cp.world.particles.len() + gone, before);
    for x in &cp.world.particles.pos {
        let d = ((x[0] - 0.05).powi(2) + (x[1] - 0.05).powi(2)).sqrt();
        assert!(d >= 0.01, "a particle centre at {d} m from the tunnel centre");
    }
    // the surface set: every particle the circle cuts, none that it does not
    let p = &cp.world.particles;
    for a in 0..p.len() {
        let d = ((p.pos[a][0] - 0.05).powi(2) + (p.pos[a][1] - 0.05).powi(2)).sqrt();
        assert_eq!(t.surface_ids.contains(&p.id[a]), d - p.radius[a] < 0.01);
    }
}

#[test]
fn start_from_a_missing_specimen_is_a_scenario_error() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/examples/excavation-quick.toml"))
        .unwrap()
        .replace("runs/specimen-quick/checkpoint.bin", "/nonexistent/checkpoint.bin");
    let file = dir.path().join("exc.toml");
    std::fs::write(&file, text).unwrap();
    let o = seepdem()
        .arg("run")
        .arg(&file)
        .arg("--quiet")
        .arg("--out")
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("start_from") && err.contains("/nonexistent/checkpoint.bin"),
        "{err}"
    );
    assert!(!dir.path().join("o").exists());
}

/// Regression (excavation-cut bonds counted as damage): deleting the discs inside R0 cut the bonds they shared
/// with the rock, and those bond-ends stayed in the kept discs' installed counts, so D = 1 − b/b0 and
/// `bonds_installed` read every cut bond as a crack. After an excavation each kept disc's installed minus intact
/// bonds is exactly its own cracks.
#[test]
fn excavation_cut_bonds_are_not_damage() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("small.toml");
    std::fs::write(
        &file,
        r#"title = "small bonded box"
dimension = 2
seed = 7
[particles]
density = 2000.0
[particles.random]
box_min = [0.0, 0.0]
box_max = [0.03, 0.03]
diameter = [1.5e-3, 2.4e-3]
porosity = 0.16
initial_scale = 0.5
[contact]
model = "linear-pbond"
emod = 2e9
kratio = 1.5
fric = 0.5
pb_emod = 2e9
pb_kratio = 1.5
pb_ten = 6e6
pb_coh = 3e6
pb_fa = 40.0
[damping]
local = 0.7
[walls]
friction = 0.0
[[stage]]
name = "expand"
cycles = 1500
radius_expansion = true
friction = 0.0
[[stage]]
name = "bond"
cycles = 0
install_bonds = { gap = 0.0 }
[[stage]]
name = "settle"
cycles = 300
"#,
    )
    .unwrap();
    let out = dir.path().join("small");
    let o = seepdem()
        .arg("run")
        .arg(&file)
        .arg("--quiet")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut cp = seepdem::app::run::read_checkpoint::<seepdem::dem::math::D2>(&out.join("checkpoint.bin")).unwrap();
    let intact_before = cp.world.bond_count();
    let forces = cp.world.forces_of_removed(&cp.world.inside([0.015, 0.015], 0.006));
    let (gone, _) = seepdem::app::excavation::excavate(&mut cp.world, [0.015, 0.015], 0.006);
    assert!(gone.particles > 10 && gone.bonds_cut > 10, "{gone:?}");
    let w = &cp.world;
    // the cut bonds left the model: what is intact now is what was intact, less the cut and those inside
    assert!(w.bond_count() + gone.bonds_cut <= intact_before);
    let intact = w.bonds_per_particle();
    for ((&id, &b0), &now) in w.particles.id.iter().zip(&w.bonds0).zip(&intact) {
        let own = w.cracks.iter().filter(|c| c.id_i == id || c.id_j == id).count() as u32;
        assert_eq!(b0 - now, own, "disc {id}: installed {b0} intact {now} but {own} cracks");
    }
    // so a disc without cracks has no damage, however many of its bonds the excavation cut
    let damage = w.damage_per_particle();
    for (a, d) in damage.iter().enumerate() {
        let id = w.particles.id[a];
        if !w.cracks.iter().any(|c| c.id_i == id || c.id_j == id) {
            assert_eq!(*d, 0.0, "disc {id}");
        }
    }
    // relaxation: the removed discs' forces on the rock go on as external forces and fall linearly to zero
    let w2 = &mut cp.world;
    assert!(!forces.is_empty());
    let c0 = w2.cycle;
    // the excavation fix's buffer, summed by the world into ext_force at each cycle's start
    let mut rel = seepdem::app::release::ReleaseState::begin::<seepdem::dem::math::D2>(&forces, c0, 10);
    w2.external.set("excavation", rel.forces_now(w2));
    w2.external.sum_into(&mut w2.particles.ext_force);
    let ext = |w: &seepdem::dem::world::World<seepdem::dem::math::D2>, id: u32| {
        let a = w.particles.index_of(id).unwrap();
        w.particles.ext_force[a]
    };
    for (id, f) in &forces {
        assert!((ext(w2, *id) - f).norm() <= 1e-12 * f.norm(), "disc {id}");
    }
    for k in 1..=12u64 {
        if rel.step(w2) {
            w2.external.set("excavation", rel.forces_now(w2));
        }
        w2.cycle();
        let share = (1.0 - k as f64 / 10.0).max(0.0);
        for (id, f) in &forces {
            assert!(
                (ext(w2, *id) - f * share).norm() <= 1e-9 * f.norm(),
                "cycle {k}: disc {id} carries {:?}, expected {share} × {f:?}",
                ext(w2, *id)
            );
        }
    }
    assert!(!rel.active());
}

/// An excavation by relaxation stopped half-way through its release and resumed ends in the uninterrupted run's
/// state: the release's factor and forces travel in the checkpoint.
#[test]
fn a_relaxed_excavation_resumes_bit_identical() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sweep-small.toml");
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &std::path::Path, extra: &[&str]| {
        let o = seepdem()
            .args(["run", file, "--quiet", "--threads", "1"])
            .args(["--set", "stage.excavate.excavate.release_cycles=1000", "--out"])
            .arg(out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let whole = dir.path().join("whole");
    run(&whole, &[]);
    let parts = dir.path().join("parts");
    // the excavation is at cycle 4500: stop 400 cycles into the 1,000-cycle release
    run(&parts, &["--stop-at", "4900"]);
    let o = seepdem()
        .arg("resume")
        .arg(&parts)
        .args(["--quiet", "--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let hash = |d: &std::path::Path| {
        json(&d.join("summary.json"))["state_hash"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert_eq!(hash(&whole), hash(&parts));
    assert_eq!(json(&whole.join("summary.json"))["tunnel"]["release_cycles"], 1000);
}

/// A scenario split at a stage boundary — the first part saved, the second started from its checkpoint with
/// `start_from` — ends where the one-scenario run ends, to the bit: the saved specimen keeps its last forces and
/// Δt instead of being primed afresh (found at full size, where 93 cracks from the saved in-situ state stood
/// against 105 from one scenario).
#[test]
fn start_from_continues_the_trajectory_bit_for_bit() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tunnel-small.toml");
    let whole: toml::Table = std::fs::read_to_string(file).unwrap().parse().unwrap();
    let stages = whole["stage"].as_array().unwrap().clone();
    let cut = stages
        .iter()
        .position(|s| s["name"].as_str() == Some("excavate"))
        .unwrap();
    let mut first = whole.clone();
    first.remove("fluid");
    first.insert("stage".into(), toml::Value::Array(stages[..cut].to_vec()));
    let dir = tempfile::tempdir().unwrap();
    let saved = dir.path().join("first");
    let mut second = whole.clone();
    for key in ["particles", "walls"] {
        second.remove(key);
    }
    let checkpoint = saved.join("checkpoint.bin").display().to_string();
    second.insert("start_from".into(), toml::Value::String(checkpoint));
    second.insert("stage".into(), toml::Value::Array(stages[cut..].to_vec()));
    let run = |text: String, name: &str| {
        let scenario = dir.path().join(format!("{name}.toml"));
        std::fs::write(&scenario, text).unwrap();
        let out = dir.path().join(name);
        let o = seepdem()
            .arg("run")
            .arg(&scenario)
            .args(["--quiet", "--threads", "2", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        json(&out.join("summary.json"))
    };
    let one = run(whole.to_string(), "whole");
    run(first.to_string(), "first");
    let split = run(second.to_string(), "second");
    assert_eq!(one["state_hash"], split["state_hash"]);
    assert_eq!(one["cycles"], split["cycles"]);
}

/// A saved specimen run on with a fixed Δt steps at that Δt from its first cycle (it kept the saved automatic Δt
/// while the forces were primed and the fixed one never took effect).
#[test]
fn a_fixed_timestep_applies_to_a_saved_specimen() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("specimen");
    let text = String::from(
        "dimension = 2\nseed = 3\n[particles]\ndensity = 2600.0\n[particles.random]\nbox_min = [0.0, 0.0]\n\
         box_max = [0.02, 0.02]\ndiameter = [1.5e-3, 2.4e-3]\nporosity = 0.2\n[contact]\nmodel = \"linear\"\n\
         emod = 1e8\nkratio = 1.5\nfric = 0.5\n[[stage]]\nname = \"settle\"\ncycles = 300\n",
    );
    let scenario = dir.path().join("specimen.toml");
    std::fs::write(&scenario, text).unwrap();
    let o = seepdem()
        .arg("run")
        .arg(&scenario)
        .args(["--quiet", "--out"])
        .arg(&spec)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let auto = json(&spec.join("summary.json"))["dt_s"].as_f64().unwrap();
    let fixed = 0.5 * auto;
    let next = format!(
        "dimension = 2\nstart_from = \"{}\"\n[contact]\nmodel = \"linear\"\nemod = 1e8\nkratio = 1.5\nfric = 0.5\n\
         [timestep]\nmode = \"fixed\"\ndt = {fixed:e}\n[[stage]]\nname = \"on\"\ncycles = 10\n",
        spec.join("checkpoint.bin").display()
    );
    let scenario = dir.path().join("next.toml");
    std::fs::write(&scenario, next).unwrap();
    let out = dir.path().join("next");
    let o = seepdem()
        .arg("run")
        .arg(&scenario)
        .args(["--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["dt_s"].as_f64().unwrap(), fixed);
}
