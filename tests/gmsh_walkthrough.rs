//! The Gmsh user's path of `openfoam-case/README.md`: the study-geometry geometry
//! (`openfoam-case/gmsh/tunnel-study.geo`, R0 = 10 mm in R = 50 mm at the particles' coordinates, patches `tunnel`
//! and `outer` as in the blockMesh template) meshed by Gmsh, solved alone by `seepdem seepage` against Thiem's
//! closed form, then coupled to the particles of a small tunnel by naming the .msh in `[fluid.mesh]`. Needs gmsh
//! (fails without it unless SEEPDEM_SKIP_GMSH=1).

use std::path::Path;
use std::process::Command;

fn seepdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_seepdem"))
}

/// gmsh on PATH, or false where the test may be skipped.
fn have_gmsh() -> bool {
    let have = Command::new("sh")
        .args(["-c", "command -v gmsh"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !have {
        if std::env::var("SEEPDEM_SKIP_GMSH").is_ok_and(|v| v == "1") {
            println!("SKIPPED: gmsh is not on PATH (SEEPDEM_SKIP_GMSH=1)");
            return false;
        }
        panic!("gmsh is not on PATH: apt-get install gmsh (or SEEPDEM_SKIP_GMSH=1 to skip)");
    }
    true
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn gmsh_mesh_to_seepage_and_to_a_coupled_run() {
    if !have_gmsh() {
        return;
    }
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let geo = Path::new(root).join("openfoam-case/gmsh/tunnel-study.geo");

    // both formats seepdem reads, as a plane mesh (the physical curves are the patches)
    for format in ["msh22", "msh41"] {
        let msh = dir.path().join(format!("tunnel-study-{format}.msh"));
        let o = Command::new("gmsh")
            .args(["-2", "-format", format])
            .arg(&geo)
            .arg("-o")
            .arg(&msh)
            .output()
            .unwrap();
        assert!(o.status.success(), "gmsh: {}", String::from_utf8_lossy(&o.stdout));

        // the seepage solver alone: steady radial flow between the drained wall and a 25 m head at R
        let seepage = dir.path().join(format!("thiem-{format}.toml"));
        std::fs::write(
            &seepage,
            format!(
                "title = \"thiem on the gmsh mesh\"\nmode = \"steady\"\nmonitor = [[0.03, 0.05]]\n[mesh]\nkind = \"gmsh\"\n\
                 path = \"{}\"\n[conductivity]\nuniform = 1e-5\n[boundary]\ntunnel = {{ head = 0.0 }}\nouter = {{ head = 25.0 }}\n",
                msh.display()
            ),
        )
        .unwrap();
        let out = dir.path().join(format!("thiem-{format}"));
        let o = seepdem()
            .arg("seepage")
            .arg(&seepage)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = json(&out.join("summary.json"));
        let h = s["monitor_heads_m"][0].as_f64().unwrap();
        // Thiem: h(r) = h_R ln(r/R0)/ln(R/R0) at r = 20 mm, R0 = 10 mm, R = 50 mm; the quadrilaterals of about 80
        // faces on each circle put the head within 1 % of it (0.18 % with Gmsh 4.8.4)
        let thiem = 25.0 * (2.0f64).ln() / (5.0f64).ln();
        assert!(
            (h - thiem).abs() < 0.01 * thiem,
            "{format}: head {h} against Thiem's {thiem}"
        );
    }

    // coupled: the small tunnel's particles on the same mesh, the boundary conditions by its patches
    let msh = dir.path().join("tunnel-study-msh22.msh");
    let file = format!("{root}/tests/data/tunnel-small.toml");
    let run = dir.path().join("coupled");
    let o = seepdem()
        .args(["run", &file, "--quiet", "--threads", "2"])
        .args(["--set", "stage.seat.cycles=2000", "--set", "stage.confine.cycles=2000"])
        .args([
            "--set",
            "stage.excavate.cycles=2000",
            "--set",
            "stage.excavate.min_cycles=0",
        ])
        .args([
            "--set",
            &format!("fluid.mesh={{ kind = \"gmsh\", path = \"{}\" }}", msh.display()),
        ])
        .args([
            "--set",
            "fluid.boundary={ tunnel = { head = 0.0 }, outer = { head = 25.0 } }",
        ])
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json(&run.join("summary.json"));
    let f = &s["fluid"];
    assert_eq!(f["exchanges"], 20, "{f}");
    // the rock's porosity everywhere on the mesh inside the square of discs: no cell clamped
    assert_eq!(f["max_clamped_cells"], 0, "{f}");
    let head = s["monitors"][0]["last_head_m"].as_f64().unwrap();
    assert!(head > 0.0 && head < 25.0, "monitor head {head}");
}
