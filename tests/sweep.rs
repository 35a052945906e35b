//! `seepdem study sweep`: every combination runs, each scheme is the run that `seepdem run --set` gives, a sweep
//! run again resumes instead of repeating, and a setting that names nothing is a scenario error before any run.

mod common;
use common::{json, seepdem};
use std::path::Path;

fn sweep(file: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    seepdem()
        .args(["study", "sweep", file, "--threads", "2"])
        .args([
            "--set",
            "stage.in-situ.install_bonds.at=start,end",
            "--noise",
            "seed=7,8",
            "--out",
        ])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_sweep_runs_every_combination_resumes_and_equals_single_runs() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sweep-small.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let o = sweep(file, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names = [
        "at=start__seed=7",
        "at=start__seed=8",
        "at=end__seed=7",
        "at=end__seed=8",
    ];
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    for (line, name) in csv.lines().skip(1).zip(names) {
        assert!(line.starts_with(name), "{line}");
    }
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.contains("## Against the study's claims") && md.contains("Noise floor"),
        "{md}"
    );
    let rep = json(&out.join("sweep.json"));
    assert_eq!(rep["rows"].as_array().unwrap().len(), 4);
    assert_eq!(rep["noise_floor"].as_array().unwrap().len(), 2);
    assert!(out.join("figures/crack_maps.png").is_file());
    // a scheme is the run `seepdem run FILE --set …` gives, to the bit
    let single = dir.path().join("single");
    let o = seepdem()
        .args(["run", file, "--quiet", "--threads", "1"])
        .args([
            "--set",
            "stage.in-situ.install_bonds.at=end",
            "--set",
            "seed=8",
            "--out",
        ])
        .arg(&single)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let hash = |d: &Path| {
        json(&d.join("summary.json"))["state_hash"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert_eq!(hash(&single), hash(&out.join("at=end__seed=8")));
    // bonded at the end of the in-situ loading: no bond sees that loading, so none breaks before the excavation
    let row = &rep["rows"][3];
    assert_eq!(row["cracks_before_excavation"], 0, "{row}");
    // run again: nothing to do; with one summary gone, that scheme resumes from its checkpoint to the same state
    let before = hash(&out.join("at=start__seed=7"));
    std::fs::remove_file(out.join("at=start__seed=7/summary.json")).unwrap();
    let o = sweep(file, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("(1 to run, 3 done before), 1 resumed"), "{said}");
    assert_eq!(hash(&out.join("at=start__seed=7")), before);
}

#[test]
fn a_sweep_setting_that_names_nothing_is_refused_before_any_run() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sweep-small.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let o = seepdem()
        .args(["study", "sweep", file, "--set", "stage.relax.cycles=1,2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("stage.relax.cycles") && err.contains("no member named"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written");
}

/// Regression (a noise key that moved the tunnel but not the fluid mesh's drained hole): the shifted schemes
/// drained inside the rock, silently. A square-tunnel mesh whose hole is not the excavation is refused; moving
/// both with one `+`-joined key is accepted.
#[test]
fn a_fluid_hole_away_from_the_excavation_is_refused() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tunnel-small.toml");
    let o = seepdem()
        .args([
            "check",
            file,
            "--set",
            "stage.excavate.excavate.center=[0.0515, 0.0485]",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("fluid.mesh.center") && err.contains("is not the excavation"),
        "{err}"
    );
    let o = seepdem()
        .args(["check", file])
        .args(["--set", "stage.excavate.excavate.center=[0.0515, 0.0485]"])
        .args(["--set", "fluid.mesh.center=[0.0515, 0.0485]"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
