//! Every `.vtu` seepdem writes opens in VTK's own reader — `vtkXMLUnstructuredGridReader`, the one ParaView
//! uses — and, where it has cells, in an independent one, meshio (Debian's `python3-vtk9` and `python3-meshio`,
//! which `./test.sh` installs when they are missing). meshio reads no grid without cells, not even its own output
//! for an empty mesh, so the empty bond and crack frames before any bond exists are VTK's alone. A coupled run's
//! particle, bond, crack and fluid frames, and `seepdem seepage`'s `fluid.vtu` on a quadrilateral O-grid and on a
//! user's triangular Gmsh mesh: every file read without an error, with the point and cell counts its header
//! declares and every cell array one value per cell, the same in both readers.

mod common;
use common::seepdem;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The Python interpreter that imports vtk and meshio: `SEEPDEM_PYTHON`, else `python3` on the path, else
/// Debian's.
fn python_with_readers() -> String {
    let candidates = std::env::var("SEEPDEM_PYTHON")
        .into_iter()
        .chain(["python3".to_string(), "/usr/bin/python3".to_string()]);
    for py in candidates {
        let ok = Command::new(&py)
            .args(["-c", "import vtk, meshio"])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        if ok {
            return py;
        }
    }
    panic!(
        "no Python with vtk and meshio: ./test.sh installs Debian's python3-vtk9 and python3-meshio (or set \
         SEEPDEM_PYTHON)"
    );
}

const READ: &str = r#"
import json, sys, vtk, meshio
log = vtk.vtkStringOutputWindow()
vtk.vtkOutputWindow.SetInstance(log)
for path in sys.argv[1:]:
    before = len(log.GetOutput())
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    g = r.GetOutput()
    cd = g.GetCellData()
    row = {"path": path, "vtk_errors": log.GetOutput()[before:], "points": g.GetNumberOfPoints(),
           "cells": g.GetNumberOfCells(),
           "cell_data": {cd.GetArrayName(i): cd.GetArray(i).GetNumberOfTuples() for i in range(cd.GetNumberOfArrays())}}
    pd = g.GetPointData()
    sums = {}
    for i in range(pd.GetNumberOfArrays()):
        a = pd.GetArray(i)
        sums[pd.GetArrayName(i)] = [sum(a.GetComponent(t, c) for t in range(a.GetNumberOfTuples()))
                                    for c in range(a.GetNumberOfComponents())]
    row["point_sums"] = sums
    names = [cd.GetArrayName(i) for i in range(cd.GetNumberOfArrays())]
    if "Ksl_kg_per_m3_s" in names:
        # Ksl = eps rho g / K with the scenario's (default) water, 1000 kg/m3 and 9.81 m/s2
        ksl, eps, k = (cd.GetArray(n) for n in ("Ksl_kg_per_m3_s", "voidfraction", "K_m_per_s"))
        row["ksl_error"] = max(abs(ksl.GetValue(c) - eps.GetValue(c) * 1000.0 * 9.81 / k.GetValue(c)) / ksl.GetValue(c)
                               for c in range(g.GetNumberOfCells()))
    if g.GetNumberOfCells() > 0 and g.GetCellType(0) == 42:
        # polyhedra (a 3D fluid mesh): the volume VTK finds inside each cell's faces, summed
        f = vtk.vtkCellSizeFilter()
        f.SetInputData(g)
        f.ComputeVolumeOn()
        f.Update()
        v = f.GetOutput().GetCellData().GetArray("Volume")
        row["volumes"] = [v.GetValue(c) for c in range(g.GetNumberOfCells())]
    if g.GetNumberOfCells() > 0:
        m = meshio.read(path)
        types = {}
        for b in m.cells:
            types[b.type] = types.get(b.type, 0) + len(b.data)
        row["meshio"] = {"points": len(m.points), "cells": types,
                         "cell_data": {k: sum(len(a) for a in v) for k, v in m.cell_data.items()}}
    print(json.dumps(row))
"#;

/// Read each file with VTK and meshio.
fn read_all(files: &[PathBuf]) -> Vec<serde_json::Value> {
    let o = Command::new(python_with_readers())
        .args(["-c", READ])
        .args(files)
        .output()
        .unwrap();
    assert!(o.status.success(), "readers: {}", String::from_utf8_lossy(&o.stderr));
    let rows: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), files.len());
    rows
}

/// Check one read file: no reader error, the counts its XML header declares, every array one value per cell, and
/// meshio's reading the same as VTK's.
fn check(row: &serde_json::Value) {
    let path = Path::new(row["path"].as_str().unwrap());
    assert_eq!(row["vtk_errors"], "", "{}", path.display());
    let xml = std::fs::read_to_string(path).unwrap();
    let attr = |name: &str| -> u64 {
        let key = format!("{name}=\"");
        let k = xml
            .find(&key)
            .unwrap_or_else(|| panic!("{} has no {name}", path.display()))
            + key.len();
        xml[k..].split('"').next().unwrap().parse().unwrap()
    };
    let cells = row["cells"].as_u64().unwrap();
    assert_eq!(
        row["points"].as_u64().unwrap(),
        attr("NumberOfPoints"),
        "{}",
        path.display()
    );
    assert_eq!(cells, attr("NumberOfCells"), "{}", path.display());
    for (name, len) in row["cell_data"].as_object().unwrap() {
        assert_eq!(len.as_u64().unwrap(), cells, "{name} in {}", path.display());
    }
    if cells > 0 {
        let m = &row["meshio"];
        assert_eq!(m["points"], row["points"], "{}", path.display());
        let n: u64 = m["cells"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_u64().unwrap())
            .sum();
        assert_eq!(n, cells, "{}", path.display());
        assert_eq!(m["cell_data"], row["cell_data"], "{}", path.display());
    }
}

fn vtu_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "vtu"))
        .collect();
    v.sort();
    v
}

/// The file name of a read frame.
fn frame_name(r: &serde_json::Value) -> String {
    Path::new(r["path"].as_str().unwrap())
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned()
}

/// The per-particle fluid force of the last exchange in the run's last particle frame sums to the time series'
/// total fluid force, component by component (`columns`; the same forces, summed in another order).
fn forces_sum_to_the_time_series(rows: &[serde_json::Value], out: &Path, columns: &[&str]) {
    let last = rows.iter().rfind(|r| frame_name(r).starts_with("particles_")).unwrap();
    let sum = &last["point_sums"]["fluid_force_N"];
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let header: Vec<&str> = ts.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = ts.lines().last().unwrap().split(',').collect();
    for (k, col) in columns.iter().enumerate() {
        let want: f64 = row[header.iter().position(|h| h == col).unwrap()].parse().unwrap();
        let got = sum[k].as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-9 * want.abs().max(1e-3),
            "{col}: VTU sum {got}, time series {want}"
        );
    }
}

/// The small coupled tunnel, shortened, with a VTK frame every 2,000 cycles, in `dir/run`.
fn small_coupled_run(dir: &Path) -> PathBuf {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tunnel-small.toml");
    let out = dir.join("run");
    let o = seepdem()
        .args(["run", file, "--quiet", "--threads", "2"])
        .args(["--set", "stage.seat.cycles=2000", "--set", "stage.confine.cycles=2000"])
        .args([
            "--set",
            "stage.excavate.cycles=1000",
            "--set",
            "stage.excavate.min_cycles=0",
        ])
        .args(["--set", "output.vtk_every=2000", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

#[test]
fn every_vtu_of_a_coupled_run_opens_in_vtk_and_meshio() {
    let dir = tempfile::tempdir().unwrap();
    let out = small_coupled_run(dir.path());
    let files = vtu_files(&out.join("vtk"));
    let rows = read_all(&files);
    let name = frame_name;
    for r in &rows {
        check(r);
    }
    // the kinds a user opens: particles, bonds (an empty frame before the bonding), cracks, and the fluid's cells
    for kind in ["particles_", "bonds_", "cracks_", "fluid_"] {
        assert!(rows.iter().any(|r| name(r).starts_with(kind)), "{kind} in {files:?}");
    }
    assert!(
        rows.iter().any(|r| name(r).starts_with("bonds_") && r["cells"] == 0),
        "an empty bond frame (before the bonding) is among them"
    );
    let fluid = rows.iter().find(|r| name(r).starts_with("fluid_")).unwrap();
    // the square-tunnel O-grid (n_r = 20, n_theta = 80): quadrilaterals, read as such
    assert_eq!(fluid["meshio"]["cells"]["quad"], 1600);
    for field in ["head_m", "K_m_per_s", "voidfraction", "damage", "Ksl_kg_per_m3_s"] {
        assert_eq!(fluid["cell_data"][field], 1600, "{field}");
    }
    // CFDEM's momentum-exchange coefficient, Ksl = ε ρg / K, in every cell of every fluid frame (round-off)
    for r in rows.iter().filter(|r| name(r).starts_with("fluid_")) {
        assert!(
            r["ksl_error"].as_f64().unwrap() < 1e-12,
            "{}: {}",
            name(r),
            r["ksl_error"]
        );
    }
    // the per-particle fluid force of the last exchange in the last particle frame: its sum is the time
    // series' total fluid force (the same forces, summed in another order)
    forces_sum_to_the_time_series(&rows, &out, &["fluid_force_x_N", "fluid_force_y_N"]);
    // the frames before the coupling starts have no fluid force
    let first = rows.iter().find(|r| name(r).starts_with("particles_")).unwrap();
    assert!(first["point_sums"].get("fluid_force_N").is_none(), "{}", name(first));
}

#[test]
fn every_vtu_of_a_coupled_3d_segment_opens_in_vtk_and_meshio() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tunnel-3d-small.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = seepdem()
        .args(["run", file, "--quiet", "--threads", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let files = vtu_files(&out.join("vtk"));
    let rows = read_all(&files);
    let name = frame_name;
    for r in &rows {
        check(r);
    }
    // the segment's mesh as the scenario builds it: its polyhedra, their volumes as VTK finds them in the faces
    let sc: toml::Table = toml::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
    let spec: seepdem::fluid::MeshSpec = sc["fluid"]["mesh"].clone().try_into().unwrap();
    let mesh = spec.build_3d(Path::new("")).unwrap();
    let fluid: Vec<&serde_json::Value> = rows.iter().filter(|r| name(r).starts_with("fluid_")).collect();
    assert!(fluid.len() >= 2, "{files:?}");
    for r in &fluid {
        // extruded quadrilaterals: polyhedra of eight points, as meshio groups them
        assert_eq!(
            r["meshio"]["cells"]["polyhedron8"],
            mesh.n_cells() as u64,
            "{}",
            name(r)
        );
        let vols = r["volumes"].as_array().unwrap();
        for (c, v) in vols.iter().enumerate() {
            let (got, want) = (v.as_f64().unwrap(), mesh.cell_volumes[c]);
            assert!(
                (got - want).abs() <= 1e-9 * want,
                "{}: cell {c} {got:e} vs {want:e} m³",
                name(r)
            );
        }
        for field in [
            "head_m",
            "K_m_per_s",
            "voidfraction",
            "damage",
            "Ksl_kg_per_m3_s",
            "Us_m_per_s",
        ] {
            assert_eq!(r["cell_data"][field], mesh.n_cells() as u64, "{field}");
        }
        assert!(
            r["ksl_error"].as_f64().unwrap() < 1e-12,
            "{}: {}",
            name(r),
            r["ksl_error"]
        );
    }
    // the spheres' fluid force in the last particle frame sums to the time series' force, all three components
    forces_sum_to_the_time_series(&rows, &out, &["fluid_force_x_N", "fluid_force_y_N", "fluid_force_z_N"]);
}

#[test]
fn the_seepage_solvers_vtu_opens_in_vtk_and_meshio_on_quads_and_triangles() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let own = dir.path().join("gmsh.toml");
    std::fs::write(
        &own,
        format!(
            "title = \"own mesh\"\nmode = \"steady\"\n[mesh]\nkind = \"gmsh\"\npath = \"{root}/coupling/tests/data/gmsh_4.8.4/hole_41.msh\"\n\
             [conductivity]\nuniform = 1e-5\n[boundary]\nleft = {{ head = 10.0 }}\nright = {{ head = 10.0 }}\ntop = {{ head = 10.0 }}\nbottom = {{ head = 10.0 }}\ntunnel = {{ head = 0.0 }}\n"
        ),
    )
    .unwrap();
    let mut files = vec![];
    for (name, scenario) in [
        ("halo", PathBuf::from(format!("{root}/examples/seepage-halo.toml"))),
        ("gmsh", own),
    ] {
        let out = dir.path().join(name);
        let o = seepdem()
            .arg("seepage")
            .arg(&scenario)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        files.push(out.join("fluid.vtu"));
    }
    let rows = read_all(&files);
    for r in &rows {
        check(r);
        assert!(r["cell_data"]["head_m"].as_u64().unwrap() > 0);
    }
    assert_eq!(rows[0]["meshio"]["cells"]["quad"], 40 * 160);
    assert!(
        rows[1]["meshio"]["cells"]["triangle"].as_u64().is_some_and(|n| n > 0),
        "{}",
        rows[1]
    );
}

/// Every run folder holds `view-in-paraview.py`, which ParaView's own Python opens: `--check` loads each series
/// of the run (without rendering, so without a display) and reports as many time steps as its `.pvd` lists and
/// the arrays a user colours by — the per-particle fluid force and CFDEM's Ksl among them; `--screenshot` draws
/// the view under a virtual X server. A folder without VTK series is a one-line error with exit status 2.
#[test]
fn the_run_folders_paraview_script_opens_every_series() {
    if !common::tool_or_skip("pvpython", "paraview", "SEEPDEM_SKIP_PARAVIEW") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = small_coupled_run(dir.path());
    let script = out.join("view-in-paraview.py");
    let o = Command::new("pvpython").arg(&script).arg("--check").output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    for (series, arrays) in [
        ("particles", &["damage", "radius", "fluid_force_N"][..]),
        ("bonds", &["bond_normal_force_N"][..]),
        ("cracks", &["type_1tensile_2shear"][..]),
        ("fluid", &["head_m", "voidfraction", "Ksl_kg_per_m3_s"][..]),
    ] {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(&format!("{series}:")))
            .unwrap_or_else(|| panic!("no {series} line in {stdout}"));
        let pvd = std::fs::read_to_string(out.join(format!("vtk/{series}.pvd"))).unwrap();
        let frames = pvd.matches("<DataSet ").count();
        assert!(
            line.contains(&format!(": {frames} time steps")),
            "{line} ({frames} frames)"
        );
        for a in arrays {
            assert!(line.contains(a), "{a} in {line}");
        }
    }
    // a picture of the last step, drawn under a virtual X server (Debian's ParaView renders through X only; the
    // 24-bit screen is needed, xvfb-run's default 8-bit one fails): a PNG of the asked size
    let png = dir.path().join("view.png");
    let shot = || {
        Command::new("xvfb-run")
            .args(["-a", "-s", "-screen 0 1600x1200x24", "pvpython"])
            .arg(&script)
            .arg("--screenshot")
            .arg(&png)
            .args(["--size", "800x600"])
            .output()
            .expect("xvfb-run (apt-get install xvfb; ./test.sh installs it)")
    };
    let mut o = shot();
    if !o.status.success() {
        // xvfb-run's server start can race on a loaded machine ("bad X server connection"): once more
        o = shot();
    }
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let be = |k: usize| u32::from_be_bytes(bytes[k..k + 4].try_into().unwrap());
    assert_eq!((be(16), be(20)), (800, 600), "the IHDR size");
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = Command::new("pvpython")
        .arg(&script)
        .arg(&empty)
        .arg("--check")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.lines().count() == 1 && err.contains("vtk"), "{err}");
}
