//! `seepdem seepage`: the solver alone from a scenario file, checked against Thiem through the command line.

mod common;
use common::seepdem;
use std::path::Path;
use std::process::Output;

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
    common::json(&out.join("summary.json"))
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

/// erfc from Numerical Recipes' Chebyshev fit (fractional error below 1.2e-7), for the closed form below.
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.26551223
        + t * (1.00002368
            + t * (0.37409196
                + t * (0.09678418
                    + t * (-0.18628806
                        + t * (0.27886807
                            + t * (-1.13520398 + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// A head that varies in time (`head_table`, OpenFOAM's `uniformFixedValue` table): a ramp h(0, t) = A·t on a
/// long column from a dry start against Carslaw & Jaeger's closed form (§2.5, surface value proportional to t):
/// h(x, t) = 4At·i²erfc(x / 2√(Dt)), i²erfc z = ¼[(1 + 2z²) erfc z − (2/√π) z e^(−z²)], D = K/S_s. Within 0.1 % of the
/// wall's head at three depths (measured ≤ 0.05 %); the same run with a constant head is far from it. A table whose times go back is
/// an error naming the key.
#[test]
fn a_head_table_ramp_matches_the_closed_form() {
    let (a, d, t_end): (f64, f64, f64) = (1.0, 1e-3, 10.0);
    let depths = [0.05, 0.1, 0.2];
    let scenario = |left: &str| {
        format!(
            "title = \"ramp\"\nmode = \"transient\"\ndt = 0.05\nsteps = 200\nstorage = 1e-3\nmonitor = [{}]\n\
             [mesh]\nkind = \"rectangle\"\nlx = 1.0\nly = 0.01\nnx = 400\nny = 1\n[conductivity]\nuniform = 1e-6\n\
             [boundary]\nleft = {left}\nright = {{ no_flux = true }}\ntop = {{ no_flux = true }}\nbottom = {{ no_flux = true }}\n",
            depths.iter().map(|x| format!("[{x}, 0.005]")).collect::<Vec<_>>().join(", ")
        )
    };
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, left: &str| -> Vec<f64> {
        let f = dir.path().join(format!("{name}.toml"));
        std::fs::write(&f, scenario(left)).unwrap();
        let out = dir.path().join(name);
        let o = seepage(&f, &out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = summary(&out);
        (0..depths.len())
            .map(|k| s["monitor_heads_m"][k].as_f64().unwrap())
            .collect()
    };
    let i2erfc =
        |z: f64| 0.25 * ((1.0 + 2.0 * z * z) * erfc(z) - 2.0 / std::f64::consts::PI.sqrt() * z * (-z * z).exp());
    let exact: Vec<f64> = depths
        .iter()
        .map(|x| 4.0 * a * t_end * i2erfc(x / (2.0 * (d * t_end).sqrt())))
        .collect();
    let ramp = run("ramp", "{ head_table = [[0.0, 0.0], [100.0, 100.0]] }");
    for (k, (h, e)) in ramp.iter().zip(&exact).enumerate() {
        println!("x = {} m: {h:.4} m against {e:.4} m", depths[k]);
        assert!((h - e).abs() < 1e-3 * a * t_end, "x = {}: {h} vs {e}", depths[k]);
    }
    // a constant head of the ramp's final value is not the ramp
    let constant = run("constant", "{ head = 10.0 }");
    assert!(
        (constant[1] - exact[1]).abs() > 0.1 * a * t_end,
        "{constant:?} vs {exact:?}"
    );
    // times that go back
    let f = dir.path().join("bad.toml");
    std::fs::write(&f, scenario("{ head_table = [[0.0, 0.0], [5.0, 1.0], [4.0, 2.0]] }")).unwrap();
    let o = seepage(&f, &dir.path().join("bad"));
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("boundary.left") && err.contains("times must increase"),
        "{err}"
    );
}
