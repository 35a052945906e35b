//! The seepage coupling in a 3D run (issue 17's tunnel segment), on `tests/data/tunnel-3d-small.toml`: about 800
//! bonded spheres around a tunnel along z, servo walls on six sides, excavated and drained on the square-with-
//! tunnel mesh extruded into two layers. The run is the same after a stop and resume and for 1 and 2 threads; its
//! fluid frames are polyhedra whose faces enclose the mesh's cells; its time series and summary speak 3D; the
//! scenario's 3D fluid keys are refused by name where they cannot work.

mod common;
use common::{json, seepdem};
use std::path::{Path, PathBuf};
use std::process::Output;

const SMALL: &str = include_str!("data/tunnel-3d-small.toml");

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(file: &Path, out: &Path, threads: &str, extra: &[&str]) -> Output {
    let o = seepdem()
        .arg("run")
        .arg(file)
        .args(["--quiet", "--threads", threads, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success() || o.status.code() == Some(0),
        "run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn state_hash(out: &Path) -> String {
    json(&out.join("summary.json"))["state_hash"]
        .as_str()
        .unwrap()
        .to_string()
}

#[test]
fn a_coupled_3d_segment_is_the_same_after_a_stop_and_resume_and_for_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "t.toml", SMALL);
    let (one, two, cut) = (dir.path().join("one"), dir.path().join("two"), dir.path().join("cut"));
    run(&file, &one, "1", &[]);
    run(&file, &two, "2", &[]);
    // the excavation (and the coupling) start near cycle 9,200: stop inside the coupled stage, between exchanges
    let o = seepdem()
        .arg("run")
        .arg(&file)
        .args(["--quiet", "--threads", "2", "--stop-at", "10650", "--out"])
        .arg(&cut)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!cut.join("summary.json").exists(), "the stopped run wrote no summary");
    let o = seepdem()
        .args(["resume", "--quiet", "--threads", "1"])
        .arg(&cut)
        .output()
        .unwrap();
    assert!(o.status.success(), "resume: {}", String::from_utf8_lossy(&o.stderr));
    let h = state_hash(&one);
    assert_eq!(h, state_hash(&two), "1 and 2 threads");
    assert_eq!(h, state_hash(&cut), "straight and stopped-and-resumed");
    // the coupling ran: exchanges, a monitor head in [0, 25] m, the segment's drained inflow
    let s = json(&one.join("summary.json"));
    let f = &s["fluid"];
    assert!(f["exchanges"].as_u64().unwrap() >= 20, "{f}");
    let cols: Vec<&str> = f["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    for c in [
        "fluid_force_x_N",
        "fluid_force_y_N",
        "fluid_force_z_N",
        "monitor1_head_m",
    ] {
        assert!(cols.contains(&c), "{cols:?}");
    }
    let last = |name: &str| {
        f["last"][cols.iter().position(|c| *c == name).unwrap()]
            .as_f64()
            .unwrap()
    };
    let head = last("monitor1_head_m");
    assert!(head > 0.0 && head < 25.0, "monitor head {head}");
    assert!(last("tunnel_inflow_m3_per_s") > 0.0);
    assert!(last("damage_max") > 0.0, "the excavation broke bonds near the wall");
    assert_eq!(s["monitors"][0]["point_m"].as_array().unwrap().len(), 3);
    let ts = std::fs::read_to_string(one.join("timeseries.csv")).unwrap();
    assert!(ts.lines().next().unwrap().contains("fluid_force_z_N"));
}

/// The integers of an ASCII `DataArray` called `name`.
fn ascii_array(xml: &str, name: &str) -> Vec<i64> {
    let tag = format!("Name=\"{name}\" format=\"ascii\">");
    let start = xml.find(&tag).unwrap_or_else(|| panic!("no ASCII array {name}")) + tag.len();
    let end = start + xml[start..].find("</DataArray>").unwrap();
    xml[start..end].split_whitespace().map(|v| v.parse().unwrap()).collect()
}

#[test]
fn the_3d_fluid_frames_are_polyhedra_whose_faces_enclose_the_cells() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "t.toml", SMALL);
    let out = dir.path().join("o");
    run(&file, &out, "2", &[]);
    let frames: Vec<PathBuf> = std::fs::read_dir(out.join("vtk"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("fluid_"))
        .collect();
    assert!(frames.len() >= 2, "{frames:?}");
    let pvd = std::fs::read_to_string(out.join("vtk/fluid.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), frames.len(), "{pvd}");
    // the mesh as the scenario builds it
    let sc: toml::Table = toml::from_str(SMALL).unwrap();
    let spec: seepdem::fluid::MeshSpec = sc["fluid"]["mesh"].clone().try_into().unwrap();
    let mesh = spec.build_3d(Path::new("")).unwrap();
    let n = mesh.n_cells();
    for frame in &frames {
        let xml = std::fs::read_to_string(frame).unwrap();
        assert!(xml.contains(&format!("NumberOfCells=\"{n}\"")), "{}", frame.display());
        let (faces, ends) = (ascii_array(&xml, "faces"), ascii_array(&xml, "faceoffsets"));
        assert_eq!(ends.len(), n);
        let mut k = 0usize;
        for (c, &end) in ends.iter().enumerate() {
            // the cell's faces by their points, each oriented out of the cell: the divergence theorem's volume
            let nf = faces[k] as usize;
            k += 1;
            assert_eq!(nf, mesh.cell_faces(c).len(), "cell {c}");
            let mut vol = 0.0;
            for _ in 0..nf {
                let np = faces[k] as usize;
                let ids: Vec<usize> = faces[k + 1..k + 1 + np].iter().map(|&v| v as usize).collect();
                k += 1 + np;
                let pts: Vec<_> = ids.iter().map(|&i| mesh.points[i]).collect();
                let (centre, area) =
                    coupling::mesh::mesh3::geometry::face_centre_and_area(&pts, &(0..np).collect::<Vec<_>>());
                vol += centre.dot(&area) / 3.0;
            }
            assert_eq!(k as i64, end, "cell {c}'s face stream ends where faceoffsets says");
            let want = mesh.cell_volumes[c];
            assert!(
                (vol - want).abs() <= 1e-12 * want.max(1e-300),
                "cell {c}: faces enclose {vol:e} m³, the cell is {want:e} m³"
            );
        }
        assert_eq!(k, faces.len());
        for field in [
            "head_m",
            "voidfraction",
            "damage",
            "K_m_per_s",
            "Us_m_per_s",
            "seepage_force_N_per_m3",
        ] {
            assert!(
                xml.contains(&format!("Name=\"{field}\"")),
                "{field} in {}",
                frame.display()
            );
        }
    }
}

/// `seepdem check FILE` on `text` with `--set` overrides: its status and its message.
fn check(dir: &Path, text: &str, sets: &[&str]) -> (Option<i32>, String) {
    let file = write(dir, "c.toml", text);
    let mut cmd = seepdem();
    cmd.arg("check").arg(&file);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let o = cmd.output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!text.contains("panicked"), "{text}");
    (o.status.code(), text)
}

#[test]
fn a_3d_runs_fluid_keys_are_refused_by_name_where_they_cannot_work() {
    let dir = tempfile::tempdir().unwrap();
    let (code, text) = check(dir.path(), SMALL, &[]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("m³"), "{text}");
    for (sets, edit, key, says) in [
        (
            vec!["fluid.void_fraction={ model = \"circle\", radius = 0.01 }"],
            None,
            "fluid.void_fraction",
            "a 3D run takes",
        ),
        (
            vec!["fluid.monitor=[[0.016, 0.03]]"],
            None,
            "fluid.monitor[0]",
            "needs [x, y, z]",
        ),
        (
            vec!["fluid.monitor=[[0.016, 0.03, 0.05]]"],
            None,
            "fluid.monitor[0]",
            "lies outside the fluid mesh",
        ),
        (vec!["fluid.mesh.nz=0"], None, "fluid.mesh.nz", "at least 1"),
        (
            vec!["fluid.mesh.depth=-0.01"],
            None,
            "fluid.mesh.depth",
            "must be positive",
        ),
        (
            vec![],
            Some((", depth = 0.012", "")),
            "fluid.mesh.depth",
            "is needed in a 3D run",
        ),
        (
            vec![],
            Some(("front = { no_flux = true }\n", "")),
            "fluid.boundary.front",
            "is missing",
        ),
        (
            vec!["fluid.mesh.n_r=40", "fluid.mesh.n_theta=160"],
            None,
            "fluid.void_fraction",
            "sphere of the mean diameter",
        ),
    ] {
        let text_in = match edit {
            Some((a, b)) => SMALL.replace(a, b),
            None => SMALL.to_string(),
        };
        let (code, text) = check(dir.path(), &text_in, &sets);
        assert_eq!(code, Some(2), "{sets:?} {edit:?}: {text}");
        assert!(text.contains(key) && text.contains(says), "{sets:?} {edit:?}: {text}");
    }
    // a plane run's mesh takes no extrusion keys
    let plane = include_str!("data/tunnel-small.toml");
    let (code, text) = check(dir.path(), plane, &["fluid.mesh.depth=0.01"]);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("fluid.mesh.depth") && text.contains("3D run"), "{text}");
}

#[test]
fn a_coupled_3d_segment_on_openfoam_matches_the_embedded_solver_with_its_schemes() {
    if !common::tool_or_skip("laplacianFoam", "openfoam", "SEEPDEM_SKIP_OPENFOAM") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "t.toml", SMALL);
    // the coupled stage shortened to 1,000 cycles (ten exchanges), the embedded solver with laplacianFoam's schemes
    // against stock laplacianFoam restarted per interval on the same 3D case
    let short = [
        "--set",
        "stage.excavate.cycles=1000",
        "--set",
        "fluid.schemes=\"openfoam\"",
    ];
    let (emb, foam) = (dir.path().join("emb"), dir.path().join("foam"));
    run(&file, &emb, "2", &short);
    let mut with_foam = short.to_vec();
    with_foam.extend(["--set", "fluid.backend=\"restart\""]);
    run(&file, &foam, "2", &with_foam);
    let last = |out: &Path| {
        let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
        let header: Vec<String> = ts.lines().next().unwrap().split(',').map(String::from).collect();
        let row: Vec<String> = ts.lines().last().unwrap().split(',').map(String::from).collect();
        move |col: &str| -> f64 { row[header.iter().position(|h| h == col).unwrap()].parse().unwrap() }
    };
    let (a, b) = (last(&emb), last(&foam));
    assert_eq!(a("exchanges"), b("exchanges"));
    assert!(a("exchanges") >= 10.0);
    // heads of the same K fields, solved by two codes: within 1e-6 of the 25 m range (the particles see forces that
    // differ in the last bits, so the fields drift apart by no more than that)
    let dh = (a("monitor1_head_m") - b("monitor1_head_m")).abs() / 25.0;
    assert!(
        dh < 1e-6,
        "monitor head {} vs {} m",
        a("monitor1_head_m"),
        b("monitor1_head_m")
    );
    let (qa, qb) = (a("tunnel_inflow_m3_per_s"), b("tunnel_inflow_m3_per_s"));
    assert!((qa - qb).abs() < 1e-6 * qa.abs(), "inflow {qa} vs {qb}");
}

#[test]
fn a_3d_polymesh_case_runs_the_segment_as_the_built_in_mesh_does() {
    // the built-in extruded mesh written as an OpenFOAM case (binary: the points' bits kept) and read back by
    // `kind = "polymesh"` in the 3D run: the same cells, so the same run to the bit
    let dir = tempfile::tempdir().unwrap();
    let sc: toml::Table = toml::from_str(SMALL).unwrap();
    let spec: seepdem::fluid::MeshSpec = sc["fluid"]["mesh"].clone().try_into().unwrap();
    let mesh = spec.build_3d(Path::new("")).unwrap();
    let case = dir.path().join("segment-case");
    mesh.to_polymesh()
        .write(
            &case.join("constant/polyMesh"),
            coupling::mesh::openfoam_format::Format::Binary,
        )
        .unwrap();
    let file = write(dir.path(), "t.toml", SMALL);
    let short = ["--set", "stage.excavate.cycles=1000"];
    let (built, read) = (dir.path().join("built"), dir.path().join("read"));
    run(&file, &built, "2", &short);
    let mesh_key = format!("fluid.mesh={{ kind = \"polymesh\", path = \"{}\" }}", case.display());
    let mut with_case = short.to_vec();
    with_case.extend(["--set", &mesh_key]);
    run(&file, &read, "2", &with_case);
    assert_eq!(state_hash(&built), state_hash(&read));
    let ts = |out: &Path| std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert_eq!(ts(&built), ts(&read), "the same time series, heads and forces");
}
