//! The OpenFOAM and Gmsh users' path of `openfoam-case/README.md`, step by step: the study-geometry templates
//! (`openfoam-case/tunnel-study` for blockMesh, `openfoam-case/gmsh/tunnel-study.geo` for Gmsh; R0 = 10 mm in
//! R = 50 mm at the particles' coordinates, patches `tunnel` and `outer`) meshed by Debian's blockMesh and gmsh,
//! solved alone by `seepdem seepage` against Thiem's closed form, then coupled to the particles of a small tunnel
//! by naming the mesh in `[fluid.mesh]`. Needs OpenFOAM (fails without it unless SEEPDEM_SKIP_OPENFOAM=1) and gmsh
//! (unless SEEPDEM_SKIP_GMSH=1).

mod common;
use common::{json, seepdem};
use std::path::Path;
use std::process::Command;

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

/// `seepdem seepage` on a mesh (`kind`, `path`): steady radial flow between the drained wall and a 25 m head
/// at R; the monitor head at r = 20 mm within 1 % of Thiem's h(r) = h_R ln(r/R0)/ln(R/R0) (R0 = 10 mm, R = 50 mm:
/// the 80 faces of the polygonal circles put the cell-centred head there; measured 0.17 % on the blockMesh case,
/// 0.18 % on the Gmsh mesh).
fn thiem_on(dir: &Path, name: &str, kind: &str, path: &Path) {
    let seepage = dir.join(format!("{name}.toml"));
    std::fs::write(
        &seepage,
        format!(
            "title = \"thiem on {name}\"\nmode = \"steady\"\nmonitor = [[0.03, 0.05]]\n[mesh]\nkind = \"{kind}\"\n\
             path = \"{}\"\n[conductivity]\nuniform = 1e-5\n[boundary]\ntunnel = {{ head = 0.0 }}\nouter = {{ head = 25.0 }}\n",
            path.display()
        ),
    )
    .unwrap();
    let out = dir.join(name);
    let o = seepdem()
        .arg("seepage")
        .arg(&seepage)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
    let s = json(&out.join("summary.json"));
    let h = s["monitor_heads_m"][0].as_f64().unwrap();
    let thiem = 25.0 * (2.0f64).ln() / (5.0f64).ln();
    assert!(
        (h - thiem).abs() < 0.01 * thiem,
        "{name}: head {h} against Thiem's {thiem}"
    );
}

/// The small tunnel's particles coupled to a mesh (`kind`, `path`), the boundary conditions by its patches: 20
/// exchanges, no cell clamped (the rock's porosity everywhere inside the square of discs), a head between the
/// boundaries' at the monitor.
fn coupled_on(dir: &Path, name: &str, kind: &str, path: &Path) {
    let root = env!("CARGO_MANIFEST_DIR");
    let file = format!("{root}/tests/data/tunnel-small.toml");
    let run = dir.join(name);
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
            &format!("fluid.mesh={{ kind = \"{kind}\", path = \"{}\" }}", path.display()),
        ])
        .args([
            "--set",
            "fluid.boundary={ tunnel = { head = 0.0 }, outer = { head = 25.0 } }",
        ])
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
    let s = json(&run.join("summary.json"));
    let f = &s["fluid"];
    assert_eq!(f["exchanges"], 20, "{name}: {f}");
    assert_eq!(f["max_clamped_cells"], 0, "{name}: {f}");
    let head = s["monitors"][0]["last_head_m"].as_f64().unwrap();
    assert!(head > 0.0 && head < 25.0, "{name}: monitor head {head}");
}

#[test]
fn blockmesh_case_to_seepage_and_to_a_coupled_run() {
    if !common::tool_or_skip("blockMesh", "openfoam", "SEEPDEM_SKIP_OPENFOAM") {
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
    thiem_on(dir.path(), "thiem", "polymesh", &case);
    coupled_on(dir.path(), "coupled", "polymesh", &case);
}

/// The Gmsh template in both formats seepdem reads (2.2 and 4.1), as a plane mesh whose physical curves are the
/// patches.
#[test]
fn gmsh_mesh_to_seepage_and_to_a_coupled_run() {
    if !common::tool_or_skip("gmsh", "gmsh", "SEEPDEM_SKIP_GMSH") {
        return;
    }
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let geo = Path::new(root).join("openfoam-case/gmsh/tunnel-study.geo");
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
        thiem_on(dir.path(), &format!("thiem-{format}"), "gmsh", &msh);
    }
    coupled_on(
        dir.path(),
        "coupled",
        "gmsh",
        &dir.path().join("tunnel-study-msh22.msh"),
    );
}
