//! `seepdem seepage`: the solver alone from a scenario file, checked against Thiem through the command line.

use std::path::Path;
use std::process::{Command, Output};

fn seepdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_seepdem"))
}

/// `seepdem seepage FILE --out OUT`.
fn seepage(file: &Path, out: &Path) -> Output {
    seepdem()
        .arg("seepage")
        .arg(file)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

const ANNULUS: &str = r#"
title = "thiem through the command line"
mode = "steady"
monitor = [[3.0, 0.0]]
[mesh]
kind = "annulus"
r0 = 1.0
re = 10.0
n_r = 60
n_theta = 96
[conductivity]
uniform = 1e-5
[boundary]
tunnel = { head = 0.0 }
outer = { head = 25.0 }
"#;

#[test]
fn steady_annulus_matches_thiem() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("a.toml");
    std::fs::write(&f, ANNULUS).unwrap();
    let out = dir.path().join("out");
    let o = seepage(&f, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = summary(&out);
    // inflow 2πKΔH/ln(Re/R0) per metre (0.1 %); head at r = 3: 25 ln 3 / ln 10 (1e-3 of the range)
    let q = s["outflow_m3_per_s"]["tunnel"].as_f64().unwrap();
    let want = 2.0 * std::f64::consts::PI * 1e-5 * 25.0 / 10f64.ln();
    assert!(((q - want) / want).abs() < 1e-3, "{q} vs {want}");
    let h = s["monitor_heads_m"][0].as_f64().unwrap();
    assert!((h - 25.0 * 3f64.ln() / 10f64.ln()).abs() < 0.025, "{h}");
    for f in ["cells.csv", "fluid.vtu", "timeseries.csv"] {
        assert!(out.join(f).exists(), "{f}");
    }
}

#[test]
fn transient_expression_run_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    // a halo expression in r, transient from a dry start: the monitor head rises step by step
    let t = ANNULUS
        .replace(
            "mode = \"steady\"",
            "mode = \"transient\"\ndt = 0.5\nsteps = 20\nstorage = 1e-4",
        )
        .replace(
            "uniform = 1e-5",
            "expression = \"1e-5 * (1 + 9 * exp(-(r - 1.0) / 0.5))\"",
        );
    let f = dir.path().join("t.toml");
    std::fs::write(&f, &t).unwrap();
    let out = dir.path().join("t");
    let o = seepage(&f, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let h: Vec<f64> = ts
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(h.len(), 20);
    assert!(h.windows(2).all(|w| w[1] >= w[0]), "{h:?}");
    // a broken expression and a missing patch are scenario errors naming the key
    for (bad, key) in [
        (
            t.replace("exp(-(r - 1.0) / 0.5)", "exp(-(r - 1.0) / "),
            "conductivity.expression",
        ),
        (t.replace("outer = { head = 25.0 }", ""), "boundary.outer"),
    ] {
        let f = dir.path().join("bad.toml");
        std::fs::write(&f, bad).unwrap();
        let o = seepage(&f, &dir.path().join("bad"));
        assert_eq!(o.status.code(), Some(2));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(key),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

/// `mesh.kind = "gmsh"` and `"polymesh"`: the user's own mesh files (a one-layer Gmsh extrusion of a tunnel in a
/// square, and blockMesh's v1912 output), solved steady: the patch flows balance to round-off and the cells are the
/// file's.
#[test]
fn own_mesh_files_gmsh_and_polymesh() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "gmsh",
            format!("{root}/coupling/tests/data/gmsh_4.8.4_extruded/tunnel_prism_22.msh"),
            136,
            "tunnel = { head = 0.0 }\nleft = { head = 10.0 }\nright = { head = 10.0 }\ntop = { head = 10.0 }\nbottom = { no_flux = true }",
        ),
        (
            "polymesh",
            format!("{root}/coupling/tests/data/blockmesh_v1912_ascii"),
            0,
            "left = { head = 10.0 }\nright = { head = 0.0 }\ntop = { no_flux = true }\nbottom = { no_flux = true }",
        ),
    ];
    for (kind, path, cells, bcs) in cases {
        let f = dir.path().join(format!("{kind}.toml"));
        std::fs::write(
            &f,
            format!(
                "title = \"own mesh\"\nmode = \"steady\"\n[mesh]\nkind = \"{kind}\"\npath = \"{path}\"\n[conductivity]\nuniform = 1e-5\n[boundary]\n{bcs}\n"
            ),
        )
        .unwrap();
        let out = dir.path().join(kind);
        let o = seepage(&f, &out);
        assert!(o.status.success(), "{kind}: {}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value = summary(&out);
        if cells > 0 {
            assert_eq!(s["cells"], cells, "{kind}");
        }
        let flows: Vec<f64> = s["outflow_m3_per_s"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let scale = flows.iter().map(|q| q.abs()).fold(0.0, f64::max);
        assert!(scale > 0.0, "{kind}: water flows");
        assert!(flows.iter().sum::<f64>().abs() < 1e-9 * scale, "{kind}: {flows:?}");
    }
    // a missing file is named with its key
    let f = dir.path().join("bad.toml");
    std::fs::write(
        &f,
        "title = \"x\"\nmode = \"steady\"\n[mesh]\nkind = \"gmsh\"\npath = \"nowhere.msh\"\n[conductivity]\nuniform = 1e-5\n[boundary]\n",
    )
    .unwrap();
    let o = seepage(&f, &dir.path().join("bad"));
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("mesh.path") && err.contains("nowhere.msh"), "{err}");
}
