//! The OpenFOAM user's path of `openfoam-case/README.md`, step by step: the study-geometry template
//! (`openfoam-case/tunnel-study`, R0 = 10 mm in R = 50 mm at the particles' coordinates) meshed by Debian's
//! blockMesh, solved alone by `seepdem seepage` against Thiem's closed form, then coupled to the particles of a
//! small tunnel by naming the case in `[fluid.mesh]`. Needs OpenFOAM (fails without it unless
//! SEEPDEM_SKIP_OPENFOAM=1).

use std::path::Path;
use std::process::Command;

fn seepdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_seepdem"))
}

/// blockMesh on PATH, or None where the test may be skipped.
fn have_blockmesh() -> bool {
    let have = Command::new("sh")
        .args(["-c", "command -v blockMesh"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !have {
        if std::env::var("SEEPDEM_SKIP_OPENFOAM").is_ok_and(|v| v == "1") {
            println!("SKIPPED: blockMesh is not on PATH (SEEPDEM_SKIP_OPENFOAM=1)");
            return false;
        }
        panic!("blockMesh is not on PATH: apt-get install openfoam (or SEEPDEM_SKIP_OPENFOAM=1 to skip)");
    }
    true
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn blockmesh_case_to_seepage_and_to_a_coupled_run() {
    if !have_blockmesh() {
        return;
    }
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("mycase");
    copy_dir(&Path::new(root).join("openfoam-case/tunnel-study"), &case);
    // `blockMesh -case` needs Debian's WM_PROJECT_DIR (the README says so)
    let wm = std::env::var("WM_PROJECT_DIR").unwrap_or_else(|_| "/usr/share/openfoam".into());
    let o = Command::new("blockMesh")
        .arg("-case")
        .arg(&case)
        .env("WM_PROJECT_DIR", &wm)
        .output()
        .unwrap();
    assert!(o.status.success(), "blockMesh: {}", String::from_utf8_lossy(&o.stdout));

    // the seepage solver alone: steady radial flow between the drained wall and a 25 m head at R
    let seepage = dir.path().join("thiem.toml");
    std::fs::write(
        &seepage,
        format!(
            "title = \"thiem on the blockMesh case\"\nmode = \"steady\"\nmonitor = [[0.03, 0.05]]\n[mesh]\nkind = \"polymesh\"\n\
             path = \"{}\"\n[conductivity]\nuniform = 1e-5\n[boundary]\ntunnel = {{ head = 0.0 }}\nouter = {{ head = 25.0 }}\n",
            case.display()
        ),
    )
    .unwrap();
    let out = dir.path().join("thiem");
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
    // Thiem: h(r) = h_R ln(r/R0)/ln(R/R0) at r = 20 mm, R0 = 10 mm, R = 50 mm; the 80 faces of the polygonal
    // circles and 20 graded rings put the cell-centred head within 1 % of it
    let thiem = 25.0 * (2.0f64).ln() / (5.0f64).ln();
    assert!((h - thiem).abs() < 0.01 * thiem, "head {h} against Thiem's {thiem}");

    // coupled: the small tunnel's particles on the same mesh, the boundary conditions by its patches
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
            &format!("fluid.mesh={{ kind = \"polymesh\", path = \"{}\" }}", case.display()),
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
    // the rock's porosity everywhere on the O-grid inside the square of discs: no cell clamped
    assert_eq!(f["max_clamped_cells"], 0, "{f}");
    let head = s["monitors"][0]["last_head_m"].as_f64().unwrap();
    assert!(head > 0.0 && head < 25.0, "monitor head {head}");
}
