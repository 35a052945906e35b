//! The `seepdem` binary end to end: exit codes, error messages naming key and unit, outputs, resume.

mod common;
use common::seepdem;
use std::path::Path;

const SMALL: &str = r#"
title = "cli test"
dimension = 2
seed = 3
[particles]
density = 2000.0
[particles.random]
box_min = [0.0, 0.0]
box_max = [0.005, 0.005]
diameter = [3.0e-4, 4.8e-4]
porosity = 0.16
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
name = "confine"
cycles = 1500
servo = { stress = [1e6, 2e6], vmax = 0.5 }
[output]
every = 100
vtk_every = 1000
"#;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn fails_with(text: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "bad.toml", text);
    let out_dir = dir.path().join("out");
    let o = seepdem()
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(&out_dir)
        .arg("--quiet")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "'{n}' not in: {err}");
    }
    assert!(!out_dir.exists(), "a failed scenario must write nothing");
}

#[test]
fn unknown_key_exits_2_and_names_it() {
    fails_with(
        &SMALL.replace("pb_fa = 40.0", "pb_fa = 40.0\npb_fricton = 1.0"),
        &["pb_fricton"],
    );
}

#[test]
fn wrong_type_names_key_path_and_unit() {
    fails_with(
        &SMALL.replace("pb_ten = 6e6", "pb_ten = \"6 MPa\""),
        &["contact.pb_ten", "Pa"],
    );
}

#[test]
fn missing_key_is_named() {
    fails_with(&SMALL.replace("pb_coh = 3e6\n", ""), &["contact.pb_coh", "required"]);
}

#[test]
fn negative_radius_is_refused() {
    let t = SMALL.replace("diameter = [3.0e-4, 4.8e-4]", "diameter = [-3.0e-4, 4.8e-4]");
    fails_with(&t, &["particles.random.diameter", "m"]);
}

#[test]
fn unstable_timestep_is_refused() {
    let t = SMALL.replace("[walls]", "[timestep]\nmode = \"fixed\"\ndt = 1e-5\n[walls]");
    fails_with(&t, &["timestep.dt", "unstable"]);
}

#[test]
fn walls_that_do_not_enclose_the_particles_are_refused() {
    let t = SMALL.replace("[walls]", "[walls]\nbox_min = [0.001, 0.0]\nbox_max = [0.005, 0.005]");
    fails_with(&t, &["walls", "does not enclose"]);
}

#[test]
fn check_prints_derived_values() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "ok.toml", SMALL);
    let o = seepdem().arg("check").arg(&f).output().unwrap();
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    for n in ["particles:", "critical timestep", "wall xmin", "stage[2] confine"] {
        assert!(s.contains(n), "{n} not in {s}");
    }
}

#[test]
fn run_writes_every_output_and_resume_matches() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "ok.toml", SMALL);
    let full = dir.path().join("full");
    let o = seepdem()
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            full.to_str().unwrap(),
            "--quiet",
            "--threads",
            "2",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in [
        "summary.json",
        "timeseries.csv",
        "cracks.csv",
        "checkpoint.bin",
        "vtk/particles.pvd",
        "vtk/bonds.pvd",
        "vtk/cracks.pvd",
    ] {
        assert!(full.join(name).exists(), "{name} missing");
    }
    let ts = std::fs::read_to_string(full.join("timeseries.csv")).unwrap();
    assert!(ts.lines().next().unwrap().contains("xmax_stress_Pa"));
    assert!(ts.lines().count() > 20);
    let pvd = std::fs::read_to_string(full.join("vtk/particles.pvd")).unwrap();
    assert!(pvd.contains("particles_000001000.vtu"));
    let s: serde_json::Value = common::json(&full.join("summary.json"));
    assert!(s["bonds_installed"].as_u64().unwrap() > 50);
    // interrupted at 2200, resumed with 1 thread: same final state, same time series
    let part = dir.path().join("part");
    let o = seepdem()
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            part.to_str().unwrap(),
            "--quiet",
            "--stop-at",
            "2200",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(!part.join("summary.json").exists());
    // the same stop as format 3 wrote it (the neighbour list with its index by second particle): the same end
    let v3 = dir.path().join("v3");
    std::fs::create_dir_all(&v3).unwrap();
    for name in ["timeseries.csv", "scenario.toml"] {
        std::fs::copy(part.join(name), v3.join(name)).unwrap();
    }
    let bytes = std::fs::read(part.join("checkpoint.bin")).unwrap();
    let old = seepdem::app::checkpoint::legacy::as_format_3(&bytes).unwrap();
    assert_eq!(&old[..8], b"SEEPDEM3");
    assert!(old.len() > bytes.len(), "format 3 holds the second index");
    std::fs::write(v3.join("checkpoint.bin"), old).unwrap();
    for d in [&part, &v3] {
        let o = seepdem()
            .args(["resume", d.to_str().unwrap(), "--quiet", "--threads", "1"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value = common::json(&d.join("summary.json"));
        assert_eq!(s["state_hash"], r["state_hash"], "{}", d.display());
        assert_eq!(ts, std::fs::read_to_string(d.join("timeseries.csv")).unwrap());
    }
}

#[test]
fn verify_json_is_one_line_with_the_keys() {
    let o = seepdem().args(["verify", "bond-tension", "--json"]).output().unwrap();
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert_eq!(s.trim().lines().count(), 1);
    let v: serde_json::Value = serde_json::from_str(s.trim()).unwrap();
    for k in ["name", "metric", "value", "tolerance", "pass"] {
        assert!(v.get(k).is_some(), "{k}");
    }
    assert_eq!(v["pass"], true);
}

#[test]
fn resume_of_a_folder_without_checkpoint_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let o = seepdem().arg("resume").arg(dir.path()).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("checkpoint.bin"));
}

#[test]
fn readme_documents_every_scenario_key() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let keys = seepdem::app::scenario::all_units();
    assert!(
        keys.iter().any(|(k, _)| k == "contact.pb_ten"),
        "the contact styles' keys are listed"
    );
    for (key, _) in keys {
        assert!(readme.contains(&format!("`{key}`")), "README lacks the key `{key}`");
    }
}

/// Every example parses and validates (those that start from a specimen are checked up to the missing file).
#[test]
fn every_example_is_a_valid_scenario() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().map(|e| e != "toml").unwrap_or(true) {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let name = path.file_name().unwrap().to_str().unwrap();
        if name.starts_with("seepage-") {
            // `seepdem seepage` scenarios: the solver alone
            let sc = seepdem::app::seepage::SeepageScenario::parse(&text, name);
            assert!(sc.is_ok(), "{}: {}", path.display(), sc.unwrap_err());
            sc.unwrap().build_mesh(name, path.parent().unwrap()).unwrap();
        } else {
            let sc = seepdem::app::scenario::Scenario::parse(&text, path.to_str().unwrap());
            assert!(sc.is_ok(), "{}: {}", path.display(), sc.unwrap_err());
        }
        n += 1;
    }
    assert!(n >= 18, "{n} examples");
}

/// Regression: timeseries.csv was written through an unflushed buffer, so a running job showed no progress for
/// ~30 rows (minutes on a large model) and looked stalled. Each row must reach the file as it is written: the
/// first time the file holds rows past cycle 0, it holds only a few of them.
#[test]
fn timeseries_rows_reach_the_file_while_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    // ~2,500 discs and a long stage: a row every 200 cycles is far slower than the polling below
    let text = SMALL
        .replace("box_max = [0.005, 0.005]", "box_max = [0.02, 0.02]")
        .replace("cycles = 1500\nservo", "cycles = 100000000\nservo")
        .replace("every = 100\nvtk_every = 1000", "every = 200\nvtk_every = 0");
    let f = write(dir.path(), "long.toml", &text);
    let out = dir.path().join("out");
    let mut child = seepdem()
        .args(["run", f.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .spawn()
        .unwrap();
    let ts = out.join("timeseries.csv");
    let t0 = std::time::Instant::now();
    let rows_seen = loop {
        let text = std::fs::read_to_string(&ts).unwrap_or_default();
        let rows: Vec<&str> = text.lines().skip(1).filter(|l| !l.starts_with("0,")).collect();
        if !rows.is_empty() {
            break rows.len();
        }
        assert!(t0.elapsed().as_secs() < 300, "no row past cycle 0 within 300 s");
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        rows_seen <= 5,
        "{rows_seen} rows appeared at once: the rows are buffered"
    );
}

/// Regression: with stdout redirected (a batch job, `nohup`, a pipe) the progress bar is hidden and its `println`
/// dropped every log line, so a redirected run's log held nothing — not even the stage ends.
#[test]
fn a_redirected_run_still_logs_its_stages() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "ok.toml", SMALL);
    let out = dir.path().join("out");
    let o = seepdem()
        .args(["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log = String::from_utf8_lossy(&o.stdout);
    for stage in ["expand", "bond", "confine"] {
        assert!(
            log.contains(&format!("stage {stage}: ")),
            "no line for stage {stage} in:\n{log}"
        );
    }
    assert!(log.contains("installed"), "no bond installation line in:\n{log}");
}

/// `seepdem check` tells the fluid side: the mesh and its patches with their conditions, Δt_CFD, the intact rock's
/// Kozeny–Carman K, the drainage length and diffusion time, and the particle Reynolds number, with a warning where
/// Darcy's law is out of range (the main job's expected flow has Re ≈ 180).
#[test]
fn check_tells_the_fluid_side() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/tunnel.toml");
    let o = seepdem().args(["check", file]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    for said in [
        "fluid: backend embedded, Transient, mesh square-tunnel with 1600 cells",
        "patch tunnel: 80 faces, head 0 m",
        "patch left: 20 faces, head 25 m",
        "Δt_CFD = 100 × Δt_DEM",
        "warning: fluid: the particle Reynolds number",
    ] {
        assert!(out.contains(said), "{said:?} in\n{out}");
    }
    let number_after = |key: &str| -> f64 {
        let k = out.find(key).unwrap_or_else(|| panic!("{key:?} in\n{out}")) + key.len();
        let s: String = out[k..]
            .chars()
            .take_while(|c| c.is_ascii_digit() || ".e-+".contains(*c))
            .collect();
        s.parse().unwrap_or_else(|_| panic!("a number after {key:?}: {s:?}"))
    };
    // K from the printed porosity and diameter by Kozeny–Carman, ρg/μ · d²ε³/(180(1−ε)²), to the print's rounding
    let (eps, d, k) = (
        number_after("porosity ≈ "),
        number_after("d = "),
        number_after("→ K = "),
    );
    let kc = 1000.0 * 9.81 / 1e-3 * d * d * eps.powi(3) / (180.0 * (1.0 - eps).powi(2));
    assert!((k - kc).abs() < 0.02 * kc, "K {k} against {kc}");
    // the farthest point from a fixed head in the square with the R0 = 10 mm hole (half-width 50 mm): on the
    // diagonal, s − R0 = 0.05 − s/√2 → L = 0.06/(1 + 1/√2) − 0.01 = 25.1 mm; the cells' centres sit a little inside
    let l = number_after("drainage length L = ");
    assert!((l - 0.02515).abs() < 0.05 * 0.02515, "L {l}");
    let t_d = number_after("t_D = L²·S_s/K = ");
    assert!((t_d - l * l * 1e-4 / k).abs() < 1e-3 * t_d, "t_D {t_d}");
    let re = number_after("particle Reynolds number ρ·q·d/μ = ");
    let q = k * 25.0 / l;
    assert!((re - 1000.0 * q * d / 1e-3).abs() < 0.01 * re, "Re {re}");
}

/// With stdout not a terminal a run prints its live status as plain lines, every ten output rows: the stage, its
/// cycles against its limit, the model's cycle, the cracks and the unbalanced ratio (PFC's cycle display,
/// LIGGGHTS' thermo output).
#[test]
fn a_run_prints_its_status_as_lines_to_a_log() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "small.toml", SMALL);
    let o = seepdem()
        .args(["run", "--threads", "1", "--out"])
        .arg(dir.path().join("out"))
        .arg(&f)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    // every = 100: a status line at cycles 1000 (expand, 1000 of its 1500) and 2000 (confine, 500 of 1500)
    for line in [
        "stage expand 1000/1500 cycles: cycle 1000, cracks 0 t / 0 s, ratio ",
        "stage confine 500/1500 cycles: cycle 2000, cracks ",
    ] {
        assert!(out.contains(line), "{line:?} in\n{out}");
    }
}

/// CFDEM's name for the exchange interval, `couplingInterval`, is accepted for `fluid.n_cycle`.
#[test]
fn cfdem_coupling_interval_names_the_exchange_interval() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tunnel-small.toml"))
        .unwrap()
        .replace("n_cycle = 100", "couplingInterval = 50");
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "cfdem.toml", &text);
    let o = seepdem().arg("check").arg(&f).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("exchange every 50 cycles"), "{out}");
}

/// `seepdem init KIND FILE` writes a starting scenario that `check` (or, for the seepage kind, `seepage`) takes as
/// it is, the same text on stdout without FILE, and never overwrites a file.
#[test]
fn init_writes_starting_scenarios_that_check_accepts() {
    let dir = tempfile::tempdir().unwrap();
    for kind in [
        "tunnel",
        "tunnel-quick",
        "specimen",
        "uniaxial",
        "seepage",
        "settle3d",
        "tunnel-3d",
    ] {
        let f = dir.path().join(format!("{kind}.toml"));
        let o = seepdem().args(["init", kind]).arg(&f).output().unwrap();
        assert!(o.status.success(), "{kind}: {}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(&f).unwrap();
        assert!(
            text.starts_with(&format!("# Written by `seepdem init {kind}`")),
            "{kind}"
        );
        let piped = seepdem().args(["init", kind]).output().unwrap();
        assert!(
            String::from_utf8_lossy(&piped.stdout).ends_with(&text[text.find('\n').unwrap()..]),
            "{kind}"
        );
        let o = if kind == "seepage" {
            seepdem()
                .arg("seepage")
                .arg(&f)
                .arg("--out")
                .arg(dir.path().join("s"))
                .output()
                .unwrap()
        } else {
            seepdem().arg("check").arg(&f).output().unwrap()
        };
        assert!(o.status.success(), "{kind}: {}", String::from_utf8_lossy(&o.stderr));
        let again = seepdem().args(["init", kind]).arg(&f).output().unwrap();
        assert_eq!(again.status.code(), Some(1), "{kind}: an existing file is refused");
        assert_eq!(std::fs::read_to_string(&f).unwrap(), text, "{kind}: left as it was");
    }
}

/// `[particles] read_data`: the start state `seepdem bench --write-data` writes for LIGGGHTS, read back as
/// LAMMPS' `read_data` reads it, is the generated start state to the bit — the same state hash after 200 cycles of
/// the peers' settling benchmarks, in 3D and in 2D (spheres in a plane). A data file with an atom out of the
/// plane of a 2D scenario, or the density given twice, is an error naming the key.
#[test]
fn read_data_starts_from_the_state_bench_writes() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    for case in ["settle3d", "settle2d"] {
        let data = dir.path().join(format!("{case}.data"));
        let o = seepdem()
            .args(["bench", case, "--write-data"])
            .arg(&data)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(format!("{root}/examples/{case}.toml")).unwrap();
        let mut sc: toml::Table = toml::from_str(&text).unwrap();
        let generated = write(dir.path(), &format!("{case}-generated.toml"), &text);
        let p = sc["particles"].as_table_mut().unwrap();
        p.remove("density");
        p.remove("lattice");
        p.insert("read_data".into(), toml::Value::String(data.display().to_string()));
        let from_data = write(dir.path(), &format!("{case}-data.toml"), &toml::to_string(&sc).unwrap());
        let mut hashes = vec![];
        for (name, file) in [("generated", &generated), ("data", &from_data)] {
            let out = dir.path().join(format!("{case}-{name}"));
            let o = seepdem()
                .arg("run")
                .arg(file)
                .args([
                    "--quiet",
                    "--set",
                    "stage.settle.cycles=200",
                    "--set",
                    "output.vtk_every=0",
                    "--out",
                ])
                .arg(&out)
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{case} {name}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let s: serde_json::Value = common::json(&out.join("summary.json"));
            assert_eq!(s["cycles"], 200);
            hashes.push(s["state_hash"].clone());
        }
        assert_eq!(hashes[0], hashes[1], "{case}");
        if case == "settle2d" {
            // an atom out of the plane
            let t = std::fs::read_to_string(&data).unwrap();
            let line = t.lines().position(|l| l.starts_with("1 1 ")).unwrap();
            let bad: Vec<String> = t
                .lines()
                .enumerate()
                .map(|(k, l)| {
                    if k == line {
                        format!("{} 1e-3", l.rsplit_once(' ').unwrap().0)
                    } else {
                        l.into()
                    }
                })
                .collect();
            let bad_data = dir.path().join("bad.data");
            std::fs::write(&bad_data, bad.join("\n")).unwrap();
            let s = std::fs::read_to_string(&from_data)
                .unwrap()
                .replace(&data.display().to_string(), &bad_data.display().to_string());
            let f = write(dir.path(), "bad.toml", &s);
            let o = seepdem().arg("check").arg(&f).output().unwrap();
            assert_eq!(o.status.code(), Some(2));
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(
                err.contains("particles.read_data") && err.contains("z = 0.001"),
                "{err}"
            );
            // the density from the scenario as well as from the file
            let f = write(
                dir.path(),
                "twice.toml",
                &std::fs::read_to_string(&from_data)
                    .unwrap()
                    .replace("[particles]\n", "[particles]\ndensity = 2500.0\n"),
            );
            let o = seepdem().arg("check").arg(&f).output().unwrap();
            assert_eq!(o.status.code(), Some(2));
            assert!(String::from_utf8_lossy(&o.stderr).contains("particles.density"));
        }
    }
}
