//! Mesh and field readers: OpenFOAM polyMesh (ASCII, binary), volScalarField / volVectorField
//! (ASCII, binary), Gmsh .msh 2.2 and 4.1 (ASCII, binary). Hand-written files with known
//! geometry, write-then-read round trips, error locations, proptest fuzzing (never a panic), and
//! a comparison with OpenFOAM's own `writeCellCentres` / `writeCellVolumes` when it is installed.

use coupling::mesh::gmsh::{parse_msh, read_msh};
use coupling::mesh::openfoam_format::{
    Format, Location, PatchField, PolyMesh, PolyMeshFiles, ReadError, Values, VolScalarField, VolVectorField,
};
use coupling::mesh::{square_with_tunnel, Mesh, RingPlacement};
use coupling::Vec2;
mod common;
use common::{data, foam_app_available, fuzz_config, mutate, op, run_foam, wm_project_dir};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn close(a: Vec2, b: Vec2, tol: f64) -> bool {
    (a - b).norm() <= tol
}

/// Line (1-based) of the first line of `text` that contains `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).expect(needle) + 1
}

fn check_orientation(m: &Mesh) {
    for f in &m.faces[..m.n_internal_faces] {
        let d = m.cell_centres[f.neighbour.unwrap()] - m.cell_centres[f.owner];
        assert!(d.dot(&f.normal) > 0.0);
        assert!(f.owner < f.neighbour.unwrap());
    }
    for f in &m.faces[m.n_internal_faces..] {
        assert!((f.centre - m.cell_centres[f.owner]).dot(&f.normal) > 0.0);
    }
    assert!(m.max_closure_error() < 1e-14);
}

// ------------------------------------------------------------------------------------------------
// polyMesh
// ------------------------------------------------------------------------------------------------

/// The hand-written 2×2 case: x ∈ {0, 1, 3}, y ∈ {0, 1, 2}, z ∈ {0, 0.5}.
fn check_cavity(pm: &PolyMesh) {
    assert_eq!(pm.points.len(), 18);
    assert_eq!(pm.faces.len(), 20);
    assert_eq!(pm.n_internal_faces(), 4);
    assert_eq!(pm.n_cells, 4);
    assert_eq!(pm.faces[1], vec![3, 12, 13, 4]);
    assert_eq!(pm.neighbour, vec![1, 2, 3, 3]);
    let names: Vec<&str> = pm.patches.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["left", "right", "bottom", "top", "frontAndBack"]);
    assert_eq!(pm.patch("bottom").unwrap().kind, "wall");
    assert_eq!(pm.patch("bottom").unwrap().in_groups, ["wall"]);
    assert_eq!(pm.patch("frontAndBack").unwrap().kind, "empty");
    assert_eq!(pm.patch("frontAndBack").unwrap().start_face, 12);
    assert_eq!(pm.patch("frontAndBack").unwrap().n_faces, 8);

    let (m, map) = pm.to_mesh_2d_with_map().unwrap();
    assert_eq!(m.n_cells(), 4);
    assert_eq!(m.thickness, 0.5);
    let centres = [(0.5, 0.5), (2.0, 0.5), (0.5, 1.5), (2.0, 1.5)];
    for (c, &(x, y)) in centres.iter().enumerate() {
        assert!(
            close(m.cell_centres[c], Vec2::new(x, y), 1e-15),
            "cell {c}: {:?}",
            m.cell_centres[c]
        );
    }
    assert_eq!(m.cell_volumes, vec![0.5, 1.0, 0.5, 1.0]);
    assert_eq!(m.total_volume(), 3.0);
    assert_eq!(m.n_internal_faces, 4);
    let names: Vec<&str> = m.patches.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["left", "right", "bottom", "top"]);
    let want = [
        ("left", Vec2::new(-1.0, 0.0), [0.5, 0.5]),
        ("right", Vec2::new(1.0, 0.0), [0.5, 0.5]),
        ("bottom", Vec2::new(0.0, -1.0), [0.5, 1.0]),
        ("top", Vec2::new(0.0, 1.0), [0.5, 1.0]),
    ];
    for (name, normal, areas) in want {
        let p = &m.patches[m.patch_index(name).unwrap()];
        assert_eq!(p.size, 2);
        let mut a: Vec<f64> = p.faces().map(|f| m.faces[f].area).collect();
        a.sort_by(f64::total_cmp);
        assert_eq!(a, areas, "{name}");
        for f in p.faces() {
            assert!(
                close(m.faces[f].normal, normal, 1e-15),
                "{name}: {:?}",
                m.faces[f].normal
            );
        }
    }
    // internal faces: (0,1) x = 1 normal +x, (0,2) y = 1 normal +y, (1,3) +y, (2,3) +x
    let internal: Vec<(usize, usize, Vec2)> = m.faces[..4]
        .iter()
        .map(|f| (f.owner, f.neighbour.unwrap(), f.normal))
        .collect();
    assert_eq!(
        internal,
        vec![
            (0, 1, Vec2::new(1.0, 0.0)),
            (0, 2, Vec2::new(0.0, 1.0)),
            (1, 3, Vec2::new(0.0, 1.0)),
            (2, 3, Vec2::new(1.0, 0.0)),
        ]
    );
    // every 2D face maps to the polyMesh face at the same place
    for (f, &pf) in map.iter().enumerate() {
        let pts = &pm.faces[pf];
        let c = pts
            .iter()
            .fold(Vec2::zeros(), |s, &p| s + Vec2::new(pm.points[p][0], pm.points[p][1]));
        assert!(close(m.faces[f].centre, c / pts.len() as f64, 1e-15));
    }
    assert_eq!(map[..4], [0, 1, 2, 3]);
    check_orientation(&m);
}

#[test]
fn polymesh_ascii_2x2() {
    let pm = PolyMesh::read_case(&data("cavity2x2")).unwrap();
    check_cavity(&pm);
    let m = coupling::mesh::openfoam_format::read_polymesh_2d(&data("cavity2x2")).unwrap();
    assert_eq!(m.n_cells(), 4);
}

#[test]
fn polymesh_binary_written_and_read_back() {
    let pm = PolyMesh::read_case(&data("cavity2x2")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for format in [Format::Binary, Format::Ascii] {
        let d = dir.path().join(format!("{format:?}"));
        pm.write(&d, format).unwrap();
        let faces = std::fs::read(d.join("faces")).unwrap();
        let points = std::fs::read(d.join("points")).unwrap();
        if format == Format::Binary {
            let has = |b: &[u8], s: &str| b.windows(s.len()).any(|w| w == s.as_bytes());
            assert!(has(&faces, "class       faceCompactList;"));
            assert!(has(&points, "arch        \"LSB;label=32;scalar=64\";"));
            // 18 points × 3 × 8 bytes between `(` and `)`
            let start = points.windows(4).position(|w| w == b"\n18\n").unwrap() + 4;
            assert_eq!(points[start], b'(');
            assert_eq!(points[start + 1 + 18 * 24], b')');
            assert_eq!(
                &points[start + 1 + 24 * 5..start + 1 + 24 * 5 + 8],
                &3.0f64.to_le_bytes()
            );
        }
        let h = coupling::mesh::openfoam_format::parse_header(&faces, "faces").unwrap();
        assert_eq!(h.format, format);
        assert_eq!(
            h.class,
            if format == Format::Binary {
                "faceCompactList"
            } else {
                "faceList"
            }
        );
        assert_eq!((h.object.as_str(), h.label_bytes, h.scalar_bytes), ("faces", 4, 8));
        let back = PolyMesh::read(&d).unwrap();
        assert_eq!(back.points, pm.points);
        assert_eq!(back.faces, pm.faces);
        assert_eq!(back.owner, pm.owner);
        assert_eq!(back.neighbour, pm.neighbour);
        assert_eq!(back.patches, pm.patches);
        check_cavity(&back);
    }
}

#[test]
fn extruded_tunnel_mesh_round_trips_exactly() {
    let m = square_with_tunnel(10.0, 1.0, 6, 32, RingPlacement::FaceCentresOnCircle).unwrap();
    let pm = PolyMesh::extrude(&m, -0.5, "frontAndBack");
    for format in [Format::Binary, Format::Ascii] {
        let files = pm.to_files(format);
        let back = PolyMesh::parse("mem", &files).unwrap();
        assert_eq!(back.points, pm.points);
        let (m2, map) = back.to_mesh_2d_with_map().unwrap();
        assert_eq!(m2.thickness, 1.0);
        assert_eq!(m2.points, m.points);
        // the same polygons (the builder's loops were clockwise and start elsewhere, so the
        // shoelace sums differ in the last bits): centres to 1e-14 of the 10 m size
        for (a, b) in m2.cell_centres.iter().zip(&m.cell_centres) {
            assert!(close(*a, *b, 1e-13), "{a:?} {b:?}");
        }
        for (a, b) in m2.cell_volumes.iter().zip(&m.cell_volumes) {
            assert!((a - b).abs() <= 1e-14 * b, "{a} {b}");
        }
        assert_eq!(m2.n_internal_faces, m.n_internal_faces);
        for (a, b) in m2.faces.iter().zip(&m.faces) {
            assert_eq!((a.owner, a.neighbour, a.patch), (b.owner, b.neighbour, b.patch));
            assert_eq!(a.vertices, b.vertices);
            assert_eq!((a.area, a.normal, a.centre), (b.area, b.normal, b.centre));
        }
        let names: Vec<&str> = m2.patches.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["tunnel", "left", "right", "top", "bottom"]);
        // extrude keeps the face order, so the map is the identity
        assert!(map.iter().enumerate().all(|(i, &f)| i == f));
    }
}

#[test]
fn inconsistent_polymesh_struct_is_an_error() {
    let good = PolyMesh::read_case(&data("cavity2x2")).unwrap();
    let mut a = good.clone();
    a.faces[3][0] = 1000;
    let mut b = good.clone();
    b.owner.pop();
    let mut c = good.clone();
    c.patches[1].n_faces = 3;
    let mut d = good.clone();
    d.n_cells = 2;
    let mut e = good.clone();
    e.n_cells = usize::MAX;
    for pm in [a, b, c, d, e] {
        let e = pm.to_mesh_2d().unwrap_err();
        assert_eq!(e.location, Location::Whole);
    }
}

#[test]
fn polymesh_in_the_xz_plane() {
    // swap y and z: the empty planes are normal to y, the mesh uses (x, z)
    let mut pm = PolyMesh::read_case(&data("cavity2x2")).unwrap();
    for p in pm.points.iter_mut() {
        p.swap(1, 2);
    }
    let m = pm.to_mesh_2d().unwrap();
    assert_eq!(m.thickness, 0.5);
    assert!(close(m.cell_centres[1], Vec2::new(2.0, 0.5), 1e-15));
    assert!(close(m.cell_centres[2], Vec2::new(0.5, 1.5), 1e-15));
    assert_eq!(m.total_volume(), 3.0);
}

fn cavity_files() -> PolyMeshFiles {
    let d = data("cavity2x2/constant/polyMesh");
    let r = |n: &str| std::fs::read(d.join(n)).unwrap();
    PolyMeshFiles {
        points: r("points"),
        faces: r("faces"),
        owner: r("owner"),
        neighbour: r("neighbour"),
        boundary: r("boundary"),
    }
}

/// The non-compact binary `faceList` (each face a binary label list), as other OpenFOAM versions
/// write it, and 64-bit labels.
#[test]
fn binary_face_list_and_label64() {
    let ok = cavity_files();
    let pm = PolyMesh::parse("c", &ok).unwrap();
    for label_bytes in [4usize, 8] {
        let arch = if label_bytes == 4 { "label=32" } else { "label=64" };
        let mut faces = format!(
            "FoamFile {{ version 2.0; format binary; class faceList; arch \"LSB;{arch};scalar=64\"; object faces; }}\n\n20\n(\n"
        )
        .into_bytes();
        for f in &pm.faces {
            faces.extend_from_slice(format!("{}\n(", f.len()).as_bytes());
            for &p in f {
                if label_bytes == 4 {
                    faces.extend_from_slice(&(p as i32).to_le_bytes());
                } else {
                    faces.extend_from_slice(&(p as i64).to_le_bytes());
                }
            }
            faces.extend_from_slice(b")\n");
        }
        faces.extend_from_slice(b")\n");
        let files = PolyMeshFiles { faces, ..ok.clone() };
        let back = PolyMesh::parse("c", &files).unwrap();
        assert_eq!(back.faces, pm.faces);
    }
}

fn replace(b: &[u8], from: &str, to: &str) -> Vec<u8> {
    String::from_utf8(b.to_vec())
        .unwrap()
        .replacen(from, to, 1)
        .into_bytes()
}

#[test]
fn polymesh_errors_name_file_and_line() {
    let ok = cavity_files();
    let text = |b: &[u8]| String::from_utf8(b.to_vec()).unwrap();

    // a point label out of range, on the line of that face
    let mut f = ok.clone();
    f.faces = replace(&ok.faces, "4(4 7 16 13)", "4(4 7 99 13)");
    let e = PolyMesh::parse("case", &f).unwrap_err();
    assert_eq!(e.file, "case/faces");
    assert_eq!(e.location, Location::Line(line_of(&text(&f.faces), "4(4 7 99 13)")));
    assert!(e.message.contains("99"), "{e}");

    // a bad token in the points
    let mut f = ok.clone();
    f.points = replace(&ok.points, "(3 1 0)", "(3 one 0)");
    let e = PolyMesh::parse("case", &f).unwrap_err();
    assert_eq!(e.file, "case/points");
    assert_eq!(e.location, Location::Line(line_of(&text(&f.points), "(3 one 0)")));
    assert!(e.to_string().starts_with("case/points:"), "{e}");

    // owner list of the wrong length: the line where the list starts
    let mut f = ok.clone();
    f.owner = replace(&ok.owner, "20\n(\n0\n", "19\n(\n");
    let e = PolyMesh::parse("case", &f).unwrap_err();
    assert_eq!(e.file, "case/owner");
    assert_eq!(e.location, Location::Line(line_of(&text(&f.owner), "19")));

    // a cell label beyond the face count, and a cell without faces
    let mut f = ok.clone();
    f.owner = replace(&ok.owner, "\n3\n)", "\n2147483000\n)");
    let e = PolyMesh::parse("case", &f).unwrap_err();
    assert_eq!(
        e.location,
        Location::Line(line_of(&text(&f.owner), "2147483000")),
        "{e}"
    );
    let mut f = ok.clone();
    f.owner = replace(&ok.owner, "\n3\n)", "\n7\n)");
    let e = PolyMesh::parse("case", &f).unwrap_err();
    assert!(e.message.contains("cell 4 has no faces"), "{e}");

    // patches that do not cover the boundary
    let mut f = ok.clone();
    f.boundary = replace(&ok.boundary, "startFace       10;", "startFace       11;");
    let e = PolyMesh::parse("case", &f).unwrap_err();
    assert_eq!(e.file, "case/boundary");
    assert_eq!(e.location, Location::Line(line_of(&text(&f.boundary), "    top")));

    // an unterminated list
    let mut f = ok.clone();
    f.neighbour = replace(&ok.neighbour, "4(1 2 3 3)", "4(1 2 3");
    let e = PolyMesh::parse("case", &f).unwrap_err();
    assert_eq!(e.file, "case/neighbour");
    assert!(matches!(e.location, Location::Line(_)));

    // not 2D: no empty patch
    let mut f = ok.clone();
    f.boundary = replace(&ok.boundary, "type            empty;", "type            patch;");
    let e = PolyMesh::parse("case", &f).unwrap().to_mesh_2d().unwrap_err();
    assert!(e.message.contains("no `empty` patch"), "{e}");

    // binary: a truncated block is reported by byte offset
    let pm = PolyMesh::parse("case", &ok).unwrap();
    let mut b = pm.to_files(Format::Binary);
    let n = b.points.len();
    b.points.truncate(n - 120);
    let e = PolyMesh::parse("bin", &b).unwrap_err();
    assert_eq!(e.file, "bin/points");
    assert!(matches!(e.location, Location::Byte(_)), "{e}");
    assert!(e.to_string().contains("(byte "), "{e}");

    // a missing file
    let e = PolyMesh::read(&data("no-such-case")).unwrap_err();
    assert!(e.file.ends_with("points"));
    assert_eq!(e.location, Location::Whole);
    assert!(e.message.contains("cannot read"));
}

// ------------------------------------------------------------------------------------------------
// fields
// ------------------------------------------------------------------------------------------------

#[test]
fn scalar_field_forms() {
    let path = data("cavity2x2/0/T");
    let t = VolScalarField::read(&path).unwrap();
    assert_eq!(t.object, "T");
    assert_eq!(t.location.as_deref(), Some("0"));
    assert_eq!(t.dimensions, [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    assert_eq!(t.internal, Values::NonUniform(vec![0.117074042672, 1.5, -2e-05, 3.0]));
    assert_eq!(t.patch("left"), Some(&PatchField::FixedValue(Values::Uniform(10.0))));
    assert_eq!(
        t.patch("right"),
        Some(&PatchField::FixedValue(Values::NonUniform(vec![1.25, 2.5])))
    );
    assert_eq!(t.patch("bottom"), Some(&PatchField::ZeroGradient));
    assert_eq!(
        t.patch("top"),
        Some(&PatchField::FixedGradient {
            gradient: Values::Uniform(-0.5),
            value: None
        })
    );
    assert_eq!(t.patch("frontAndBack"), Some(&PatchField::Empty));
    assert_eq!(t.internal.expand(4), vec![0.117074042672, 1.5, -2e-05, 3.0]);

    // size checks against the mesh
    let pm = PolyMesh::read_case(&data("cavity2x2")).unwrap();
    let sizes: Vec<(&str, usize)> = pm.patches.iter().map(|p| (p.name.as_str(), p.n_faces)).collect();
    VolScalarField::read_checked(&path, pm.n_cells, &sizes).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let e = VolScalarField::read_checked(&path, 5, &sizes).unwrap_err();
    assert_eq!(e.location, Location::Line(line_of(&text, "internalField")));
    assert!(e.message.contains("4 values for 5 cells"), "{e}");
    let e = VolScalarField::read_checked(&path, 4, &[("right", 3)]).unwrap_err();
    assert_eq!(e.location, Location::Line(line_of(&text, "    right")));
}

#[test]
fn vector_field_forms() {
    let u = VolVectorField::read(&data("cavity2x2/0/U")).unwrap();
    assert_eq!(u.dimensions, [0.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(u.internal, Values::Uniform([0.0, 0.0, 0.0]));
    assert_eq!(
        u.patch("left"),
        Some(&PatchField::Calculated(Values::NonUniform(vec![
            [1.0, 0.0, 0.0],
            [1.0, 0.5, 0.0]
        ])))
    );
    assert_eq!(
        u.patch("right"),
        Some(&PatchField::FixedValue(Values::Uniform([0.0, -1e-3, 0.0])))
    );
    assert_eq!(u.patch("(bottom|top)"), Some(&PatchField::ZeroGradient));
    assert_eq!(u.boundary.len(), 4);
    // a vector file is not a scalar field
    let e = VolScalarField::read(&data("cavity2x2/0/U")).unwrap_err();
    assert!(e.message.contains("volVectorField"), "{e}");
}

fn bits_s(v: &Values<f64>) -> Vec<u64> {
    match v {
        Values::Uniform(x) => vec![x.to_bits()],
        Values::NonUniform(l) => l.iter().map(|x| x.to_bits()).collect(),
    }
}

fn awkward() -> Vec<f64> {
    vec![
        1.0 / 3.0,
        -0.0,
        0.0,
        5e-324,
        2.2250738585072014e-308,
        1e300,
        -1.7976931348623157e308,
        std::f64::consts::PI,
        1e-7,
        123456789.12345679,
        -2e-05,
        0.1 + 0.2,
    ]
}

#[test]
fn scalar_field_round_trip_is_bit_exact() {
    let vals = awkward();
    let mut f = VolScalarField::new(
        "K",
        [0.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0],
        Values::NonUniform(vals.clone()),
    );
    f.location = Some("0.25".into());
    f.boundary = vec![
        ("tunnel".into(), PatchField::FixedValue(Values::Uniform(1.0 / 7.0))),
        (
            "outer".into(),
            PatchField::FixedValue(Values::NonUniform(vals[..3].to_vec())),
        ),
        ("wall".into(), PatchField::ZeroGradient),
        (
            "side".into(),
            PatchField::Calculated(Values::NonUniform(vals[3..].to_vec())),
        ),
        ("none".into(), PatchField::Calculated(Values::NonUniform(Vec::new()))),
        (
            "inlet".into(),
            PatchField::FixedGradient {
                gradient: Values::NonUniform(vals[5..8].to_vec()),
                value: Some(Values::Uniform(-3.5e-9)),
            },
        ),
        (
            "misc".into(),
            PatchField::Other {
                kind: "inletOutlet".into(),
                value: Some(Values::Uniform(2.0)),
            },
        ),
        ("(front|back)".into(), PatchField::Empty),
        ("frontAndBack".into(), PatchField::Empty),
    ];
    for format in [Format::Ascii, Format::Binary] {
        let bytes = f.to_bytes(format);
        let back = VolScalarField::parse(&bytes, "K").unwrap();
        assert_eq!(back.object, "K");
        assert_eq!(back.location.as_deref(), Some("0.25"));
        assert_eq!(back.dimensions, f.dimensions);
        assert_eq!(bits_s(&back.internal), bits_s(&f.internal), "{format:?}");
        assert_eq!(back.boundary.len(), f.boundary.len());
        for ((n1, p1), (n2, p2)) in back.boundary.iter().zip(&f.boundary) {
            assert_eq!(n1, n2);
            assert_eq!(p1.kind(), p2.kind());
            assert_eq!(p1.value().map(bits_s), p2.value().map(bits_s), "{n1} {format:?}");
        }
        assert_eq!(back.patch("inlet"), f.patch("inlet"));
        if format == Format::Binary {
            let has = |s: &[u8]| bytes.windows(s.len()).any(|w| w == s);
            assert!(has(b"arch        \"LSB;label=32;scalar=64\";"));
            // the internal list is raw little-endian f64
            let mut raw = b"nonuniform List<scalar> \n12\n(".to_vec();
            raw.extend(vals.iter().flat_map(|v| v.to_le_bytes()));
            raw.extend_from_slice(b");");
            assert!(has(&raw));
        }
        // and the writer's output reads back through the file system too
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("K");
        f.write(&p, format).unwrap();
        assert_eq!(bits_s(&VolScalarField::read(&p).unwrap().internal), bits_s(&f.internal));
    }
}

#[test]
fn vector_field_round_trip_is_bit_exact() {
    let a = awkward();
    let vals: Vec<[f64; 3]> = (0..a.len())
        .map(|i| [a[i], a[(i + 1) % a.len()], a[(i + 5) % a.len()]])
        .collect();
    let mut f = VolVectorField::new(
        "U",
        [0.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0],
        Values::NonUniform(vals.clone()),
    );
    f.boundary = vec![
        (
            "tunnel".into(),
            PatchField::FixedValue(Values::Uniform([1.0 / 3.0, -0.0, 1e-300])),
        ),
        (
            "outer".into(),
            PatchField::Calculated(Values::NonUniform(vals[..4].to_vec())),
        ),
        ("frontAndBack".into(), PatchField::Empty),
    ];
    let flat = |v: &Values<[f64; 3]>| -> Vec<u64> {
        match v {
            Values::Uniform(x) => x.iter().map(|c| c.to_bits()).collect(),
            Values::NonUniform(l) => l.iter().flatten().map(|c| c.to_bits()).collect(),
        }
    };
    for format in [Format::Ascii, Format::Binary] {
        let back = VolVectorField::parse(&f.to_bytes(format), "U").unwrap();
        assert_eq!(flat(&back.internal), flat(&f.internal));
        for ((n1, p1), (n2, p2)) in back.boundary.iter().zip(&f.boundary) {
            assert_eq!((n1, p1.kind()), (n2, p2.kind()));
            assert_eq!(p1.value().map(flat), p2.value().map(flat));
        }
    }
}

/// A binary field laid out byte for byte as the reference (§6) says v1912 writes it, built
/// here without the crate's writer.
#[test]
fn binary_field_as_v1912_writes_it() {
    let mut b = b"FoamFile\n{\n    version     2.0;\n    format      binary;\n    arch        \"LSB;label=32;scalar=64\";\n    class       volScalarField;\n    location    \"3\";\n    object      T;\n}\n\ndimensions      [0 0 0 0 0 0 0];\n\n\ninternalField   nonuniform List<scalar> \n3\n(".to_vec();
    for v in [0.5f64, -1.25, 1e-12] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(b");\n\nboundaryField\n{\n    tunnel\n    {\n        type            calculated;\n        value           nonuniform List<scalar> \n2\n(");
    for v in [7.0f64, 8.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(b");\n    }\n    wall\n    {\n        type            calculated;\n        value           nonuniform 0;\n    }\n    outer\n    {\n        type            inletOutlet;\n        inletValue      nonuniform List<scalar> \n1\n(");
    b.extend_from_slice(&b"(;)}{{\"\"//"[..8]);
    b.extend_from_slice(b");\n        value           uniform 10;\n    }\n    frontAndBack\n    {\n        type            empty;\n    }\n}\n\n\n// ************************************************************************* //\n");
    let t = VolScalarField::parse(&b, "3/T").unwrap();
    assert_eq!(t.internal, Values::NonUniform(vec![0.5, -1.25, 1e-12]));
    assert_eq!(
        t.patch("tunnel"),
        Some(&PatchField::Calculated(Values::NonUniform(vec![7.0, 8.0])))
    );
    assert_eq!(
        t.patch("wall"),
        Some(&PatchField::Calculated(Values::NonUniform(vec![])))
    );
    // the unknown entry's binary list (bytes that look like punctuation) is skipped by its size
    assert_eq!(
        t.patch("outer"),
        Some(&PatchField::Other {
            kind: "inletOutlet".into(),
            value: Some(Values::Uniform(10.0))
        })
    );
    assert_eq!(t.patch("frontAndBack"), Some(&PatchField::Empty));
    // truncating inside the internal list: an error at a byte offset
    let e = VolScalarField::parse(&b[..b.len() / 2], "3/T").unwrap_err();
    assert!(matches!(e.location, Location::Byte(_)), "{e}");
}

#[test]
fn field_errors_name_file_and_line() {
    let base = std::fs::read_to_string(data("cavity2x2/0/T")).unwrap();
    let cases = [
        (base.replacen("2e-05\n3\n)", "2e-05\nx\n)", 1), "x", "expected a number"),
        (
            base.replacen("value uniform 10;", "value $internalField;", 1),
            "$internalField",
            "not supported",
        ),
        (
            base.replacen("List<scalar> 2(1.25 2.5)", "List<vector> 2((1 2 3) (4 5 6))", 1),
            "List<vector>",
            "List<vector>",
        ),
        (
            base.replacen("[0 0 0 1 0 0 0]", "[0 0 1 0]", 1),
            "[0 0 1 0]",
            "dimension exponents",
        ),
    ];
    for (text, needle, msg) in &cases {
        let e = VolScalarField::parse(text.as_bytes(), "0/T").unwrap_err();
        assert_eq!(e.file, "0/T");
        let want = text
            .lines()
            .position(|l| if *needle == "x" { l == "x" } else { l.contains(needle) })
            .unwrap()
            + 1;
        assert_eq!(e.location, Location::Line(want), "{e}");
        assert!(e.message.contains(msg), "{e}");
    }
    // a fixedValue without a value
    let text = base.replacen(
        "left { type fixedValue; value uniform 10; }",
        "left { type fixedValue; }",
        1,
    );
    let e = VolScalarField::parse(text.as_bytes(), "0/T").unwrap_err();
    assert!(e.message.contains("has no `value`"), "{e}");
    assert_eq!(e.location, Location::Line(line_of(&text, "left {")));
    // an unterminated comment
    let e = VolScalarField::parse(b"FoamFile { format ascii; }\n\n/* open", "f").unwrap_err();
    assert_eq!(e.location, Location::Line(3));
}

// ------------------------------------------------------------------------------------------------
// Gmsh
// ------------------------------------------------------------------------------------------------

#[test]
fn gmsh_22_two_triangles() {
    let m = read_msh(&data("two_triangles_22.msh"), 2.0).unwrap();
    // node 9 is unused, the duplicate triangle (second physical surface) merged
    assert_eq!(m.points.len(), 4);
    assert_eq!(m.n_cells(), 2);
    assert!(close(m.cell_centres[0], Vec2::new(2.0 / 3.0, 1.0 / 3.0), 1e-15));
    assert!(close(m.cell_centres[1], Vec2::new(1.0 / 3.0, 2.0 / 3.0), 1e-15));
    assert_eq!(m.cell_volumes, vec![1.0, 1.0]);
    let names: Vec<&str> = m.patches.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["bottom", "right", "top", "defaultFaces"]);
    assert!(m.patches.iter().all(|p| p.size == 1));
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let diag = &m.faces[0];
    assert_eq!((diag.owner, diag.neighbour), (0, Some(1)));
    assert!(close(diag.normal, Vec2::new(-s, s), 1e-15));
    assert!((diag.area - 2.0 * 2f64.sqrt()).abs() < 1e-15);
    let normal = |name: &str| m.faces[m.patches[m.patch_index(name).unwrap()].start].normal;
    assert!(close(normal("bottom"), Vec2::new(0.0, -1.0), 1e-15));
    assert!(close(normal("right"), Vec2::new(1.0, 0.0), 1e-15));
    assert!(close(normal("top"), Vec2::new(0.0, 1.0), 1e-15));
    assert!(close(normal("defaultFaces"), Vec2::new(-1.0, 0.0), 1e-15));
    check_orientation(&m);
}

fn check_square_hole(m: &Mesh) {
    assert_eq!(m.n_cells(), 8);
    assert_eq!(m.points.len(), 16);
    let want: Vec<Vec2> = (0..3)
        .flat_map(|j| (0..3).map(move |i| (i, j)))
        .filter(|&(i, j)| (i, j) != (1, 1))
        .map(|(i, j)| Vec2::new(i as f64 + 0.5, j as f64 + 0.5))
        .collect();
    assert_eq!(m.cell_centres, want);
    assert_eq!(m.cell_volumes, vec![1.0; 8]);
    let names: Vec<&str> = m.patches.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["outer", "hole"]);
    assert_eq!((m.patches[0].size, m.patches[1].size), (12, 4));
    assert_eq!(m.n_internal_faces, 8);
    let c = Vec2::new(1.5, 1.5);
    for f in m.patches[0].faces() {
        assert!((m.faces[f].centre - c).dot(&m.faces[f].normal) > 0.0);
    }
    for f in m.patches[1].faces() {
        // out of the domain = into the hole, towards its centre
        let d = c - m.faces[f].centre;
        assert!(close(m.faces[f].normal, d / d.norm(), 1e-15));
        assert_eq!(m.faces[f].area, 1.0);
    }
    check_orientation(m);
}

#[test]
fn gmsh_square_with_hole_22_41_ascii_and_binary() {
    let m22 = read_msh(&data("square_hole_22.msh"), 1.0).unwrap();
    let m41 = read_msh(&data("square_hole_41.msh"), 1.0).unwrap();
    let m41b = read_msh(&data("square_hole_41_binary.msh"), 1.0).unwrap();
    for m in [&m22, &m41, &m41b] {
        check_square_hole(m);
    }
    assert_eq!(m41.points, m41b.points);
    assert_eq!(m41.cell_vertices, m41b.cell_vertices);
}

#[test]
fn gmsh_errors_name_file_and_line() {
    let base = std::fs::read_to_string(data("square_hole_22.msh")).unwrap();
    let cases = [
        ("136 1 1 0", "136 1 1 0.5", "not plane"),
        ("18 3 2 3 3", "18 9 2 3 3", "second-order"),
        ("143 2 1 0", "143 2 one 0", "expected y"),
        ("18 3 2 3 3", "18 4 2 3 3", "only one-layer extrusions"),
        ("$EndNodes", "$EndNodez", "$EndNodes"),
    ];
    for (from, to, msg) in cases {
        assert!(base.contains(from), "{from}");
        let text = base.replacen(from, to, 1);
        let e = parse_msh(text.as_bytes(), "m.msh", 1.0).unwrap_err();
        assert_eq!(e.file, "m.msh");
        assert!(e.message.contains(msg), "{e}");
        assert_eq!(e.location, Location::Line(line_of(&text, to)), "{e}");
    }
    // an unknown node, and a degenerate quad, named at their element's line
    let line = base.lines().find(|l| l.starts_with("20 3 ")).unwrap();
    let g: Vec<&str> = line.split(' ').collect();
    let bad = format!(
        "{} {} {} {} {} 999 {} {} {}",
        g[0], g[1], g[2], g[3], g[4], g[6], g[7], g[8]
    );
    let text = base.replacen(line, &bad, 1);
    let e = parse_msh(text.as_bytes(), "m.msh", 1.0).unwrap_err();
    assert!(e.message.contains("unknown node 999"), "{e}");
    assert_eq!(e.location, Location::Line(line_of(&text, &bad)));
    let flat = format!(
        "{} {} {} {} {} {} {} {} {}",
        g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[5], g[6]
    );
    let text = base.replacen(line, &flat, 1);
    let e = parse_msh(text.as_bytes(), "m.msh", 1.0).unwrap_err();
    assert_eq!(e.location, Location::Line(line_of(&text, &flat)), "{e}");
    // binary: truncated data is reported by byte offset
    let b = std::fs::read(data("square_hole_41_binary.msh")).unwrap();
    let e = parse_msh(&b[..b.len() - 200], "b.msh", 1.0).unwrap_err();
    assert!(matches!(e.location, Location::Byte(_)), "{e}");
    // no $MeshFormat
    let e = parse_msh(b"", "e.msh", 1.0).unwrap_err();
    assert!(e.message.contains("MeshFormat"), "{e}");
    // bad thickness
    assert!(parse_msh(base.as_bytes(), "m.msh", 0.0).is_err());
}

// ------------------------------------------------------------------------------------------------
// fuzzing: mutated and truncated files give Ok or Err, never a panic
// ------------------------------------------------------------------------------------------------

const TOKENS: &[&str] = &[
    "999999999999",
    "-1",
    "0",
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ";",
    "\"",
    "/*",
    "//",
    "nan",
    "inf",
    "1e308",
    "List<scalar>",
    "List<vector>",
    "nonuniform",
    "uniform",
    "$End",
    "$Nodes",
    "\n",
    " ",
    "4294967296",
    "3{0}",
    "binary",
    "faceCompactList",
    "empty",
];

fn mesh_sources() -> Vec<PolyMeshFiles> {
    let a = cavity_files();
    let pm = PolyMesh::parse("c", &a).unwrap();
    let d = data("blockmesh_v1912_binary/constant/polyMesh");
    let r = |n: &str| std::fs::read(d.join(n)).unwrap();
    let real = PolyMeshFiles {
        points: r("points"),
        faces: r("faces"),
        owner: r("owner"),
        neighbour: r("neighbour"),
        boundary: r("boundary"),
    };
    vec![a, pm.to_files(Format::Binary), real]
}

fn field_sources() -> Vec<Vec<u8>> {
    let t = VolScalarField::read(&data("cavity2x2/0/T")).unwrap();
    let u = VolVectorField::read(&data("cavity2x2/0/U")).unwrap();
    vec![
        std::fs::read(data("cavity2x2/0/T")).unwrap(),
        std::fs::read(data("cavity2x2/0/U")).unwrap(),
        t.to_bytes(Format::Binary),
        u.to_bytes(Format::Binary),
        std::fs::read(data("blockmesh_v1912_binary/0/C")).unwrap(),
        std::fs::read(data("blockmesh_v1912_binary/0/V")).unwrap(),
    ]
}

fn msh_sources() -> Vec<Vec<u8>> {
    [
        "two_triangles_22.msh",
        "square_hole_22.msh",
        "square_hole_41.msh",
        "square_hole_41_binary.msh",
        "gmsh_4.8.4/holeq_41_bin.msh",
        "gmsh_4.8.4_extruded/tunnel_prism_22.msh",
        "gmsh_4.8.4_extruded/tunnel_hex_41.msh",
        "gmsh_4.8.4_extruded/tunnel_hex_41_bin.msh",
        "gmsh_4.8.4_extruded/tunnel_prism_41_bin.msh",
    ]
    .iter()
    .map(|f| std::fs::read(data(f)).unwrap())
    .collect()
}

proptest! {
    #![proptest_config(fuzz_config())]

    #[test]
    fn fuzz_polymesh(src in 0usize..3, file in 0usize..5, ops in prop::collection::vec(op(TOKENS.len()), 1..6)) {
        let mut f = mesh_sources().swap_remove(src);
        let target = match file {
            0 => &mut f.points,
            1 => &mut f.faces,
            2 => &mut f.owner,
            3 => &mut f.neighbour,
            _ => &mut f.boundary,
        };
        *target = mutate(target, &ops, TOKENS);
        if let Ok(pm) = PolyMesh::parse("fuzz", &f) {
            let _ = pm.to_mesh_2d_with_map();
        }
    }

    #[test]
    fn fuzz_fields(src in 0usize..6, ops in prop::collection::vec(op(TOKENS.len()), 1..6)) {
        let b = mutate(&field_sources()[src], &ops, TOKENS);
        let _ = VolScalarField::parse(&b, "fuzz");
        let _ = VolVectorField::parse(&b, "fuzz");
        let _ = VolScalarField::parse_checked(&b, "fuzz", 4, &[("right", 2), ("left", 2)]);
        let _ = VolVectorField::parse_checked(&b, "fuzz", 4, &[("left", 2)]);
    }

    #[test]
    fn fuzz_gmsh(src in 0usize..9, ops in prop::collection::vec(op(TOKENS.len()), 1..6)) {
        let b = mutate(&msh_sources()[src], &ops, TOKENS);
        let _ = parse_msh(&b, "fuzz", 1.0);
    }

    /// Extruded meshes with words swapped for other words of the same file (node tags, element
    /// types, coordinates, z levels): well-formed files that reach the extrusion checks.
    #[test]
    fn fuzz_gmsh_extruded_words(
        src in 0usize..3,
        edits in prop::collection::vec((any::<usize>(), any::<usize>(), any::<usize>()), 1..6),
    ) {
        let f = ["tunnel_prism_22.msh", "tunnel_hex_22.msh", "tunnel_hex_41.msh"][src];
        let text = std::fs::read_to_string(ext(f)).unwrap();
        let mut lines: Vec<Vec<&str>> = text.lines().map(|l| l.split_whitespace().collect()).collect();
        let words: Vec<&str> = text.split_whitespace().collect();
        for (l, k, w) in edits {
            let line = &mut lines[l % text.lines().count()];
            if !line.is_empty() {
                let k = k % line.len();
                line[k] = words[w % words.len()];
            }
        }
        let b: Vec<String> = lines.iter().map(|l| l.join(" ")).collect();
        let _ = parse_msh(b.join("\n").as_bytes(), "fuzz", 1.0);
    }
}

/// `N{v}` lists: expanded for plain values, refused for faces, and bounded in total, so nested or
/// repeated uniform lists in a small file cannot exhaust memory (found by the long fuzz run).
#[test]
fn uniform_lists_are_bounded() {
    let mut f = cavity_files();
    f.neighbour = replace(&f.neighbour, "4(1 2 3 3)", "4{3}");
    let pm = PolyMesh::parse("c", &f).unwrap();
    assert_eq!(pm.neighbour, vec![3; 4]);
    // a valid list, but not this mesh's topology
    assert!(pm.to_mesh_2d().is_err());
    let mut f = cavity_files();
    f.faces = replace(&f.faces, "20\n(", "20{4(0 1 2 3)}\n//");
    let e = PolyMesh::parse("c", &f).unwrap_err();
    assert!(e.message.contains("expected `(`"), "{e}");
    let mut f = cavity_files();
    f.owner = replace(&f.owner, "20\n(", "999999999{0}\n//(");
    let e = PolyMesh::parse("c", &f).unwrap_err();
    assert!(e.message.contains("implausibly large"), "{e}");
    let t = VolScalarField::parse(b"FoamFile { class volScalarField; }\ndimensions [0 0 0 0 0 0 0];\ninternalField nonuniform List<scalar> 5{2.5};\nboundaryField { }\n", "t").unwrap();
    assert_eq!(t.internal, Values::NonUniform(vec![2.5; 5]));
}

/// Errors are values, not panics, for arbitrary bytes too.
#[test]
fn arbitrary_bytes_are_errors() {
    let junk: &[&[u8]] = &[
        b"",
        b"(",
        b"FoamFile {",
        b"FoamFile { format binary; }\n3\n(",
        b"\xff\xfe",
        b"$MeshFormat\n4.1 1 8\n",
    ];
    for j in junk {
        let files = PolyMeshFiles {
            points: j.to_vec(),
            ..PolyMeshFiles::default()
        };
        assert!(PolyMesh::parse("junk", &files).is_err());
        assert!(VolScalarField::parse(j, "junk").is_err());
        let e: ReadError = parse_msh(j, "junk", 1.0).unwrap_err();
        assert_eq!(e.file, "junk");
    }
}

// ------------------------------------------------------------------------------------------------
// against OpenFOAM itself
// ------------------------------------------------------------------------------------------------

/// Our 2D mesh of the skewed, graded 7 × 5 blockMesh case against OpenFOAM's `C` and `V`.
fn compare_with_foam_output(case: &Path, format: &str) {
    let pm = PolyMesh::read_case(case).unwrap();
    let faces = std::fs::read(case.join("constant/polyMesh/faces")).unwrap();
    let compact = faces.windows(15).any(|w| w == b"faceCompactList");
    assert_eq!(
        compact,
        format == "binary",
        "v1912 writes faceCompactList exactly for binary"
    );
    let (m, map) = pm.to_mesh_2d_with_map().unwrap();
    assert_eq!(m.n_cells(), 35);
    // blockMesh interpolates the block's vertices: the planes sit within an ulp of z = -0.25, 0.5
    assert!((m.thickness - 0.75).abs() < 1e-14, "{}", m.thickness);
    let sizes: Vec<(&str, usize)> = pm.patches.iter().map(|p| (p.name.as_str(), p.n_faces)).collect();
    let c = VolVectorField::read_checked(&case.join("0/C"), pm.n_cells, &sizes).unwrap();
    let v = VolScalarField::read_checked(&case.join("0/V"), pm.n_cells, &sizes).unwrap();
    let cc = c.internal.expand(35);
    let vv = v.internal.expand(35);
    let mut max_dc: f64 = 0.0;
    let mut max_dv: f64 = 0.0;
    for i in 0..35 {
        max_dc = max_dc.max((m.cell_centres[i] - Vec2::new(cc[i][0], cc[i][1])).norm());
        assert!((cc[i][2] - 0.125).abs() < 1e-12);
        max_dv = max_dv.max((m.cell_volumes[i] - vv[i]).abs() / vv[i]);
    }
    println!("{format}: max |ΔC| = {max_dc:.2e} m, max |ΔV|/V = {max_dv:.2e}");
    assert!(max_dc < 1e-12, "{max_dc}");
    assert!(max_dv < 1e-12, "{max_dv}");
    // patch values of C are the face centres
    for p in &m.patches {
        let pp = pm.patch(&p.name).unwrap();
        let vals = c.patch(&p.name).and_then(|f| f.value()).unwrap().expand(pp.n_faces);
        for f in p.faces() {
            let fc = vals[map[f] - pp.start_face];
            assert!((m.faces[f].centre - Vec2::new(fc[0], fc[1])).norm() < 1e-12);
        }
    }
    assert_eq!(c.patch("frontAndBack"), Some(&PatchField::Empty));
}

/// The same comparison on real v1912 output stored in tests/data (blockMesh, then
/// `postProcess -func writeCellCentres` and `writeCellVolumes`, writePrecision 17), so it runs
/// without OpenFOAM too. The ASCII and binary meshes are the same to the bit.
#[test]
fn real_v1912_output_ascii_and_binary() {
    for format in ["ascii", "binary"] {
        compare_with_foam_output(&data(&format!("blockmesh_v1912_{format}")), format);
    }
    let a = PolyMesh::read_case(&data("blockmesh_v1912_ascii")).unwrap();
    let b = PolyMesh::read_case(&data("blockmesh_v1912_binary")).unwrap();
    assert_eq!(a.points, b.points);
    assert_eq!(
        (&a.faces, &a.owner, &a.neighbour, &a.patches),
        (&b.faces, &b.owner, &b.neighbour, &b.patches)
    );
    // and our binary writer reproduces v1912's binary mesh files byte for byte after the header
    let ours = b.to_files(Format::Binary);
    for (name, mine) in [("points", &ours.points), ("faces", &ours.faces), ("owner", &ours.owner)] {
        let theirs = std::fs::read(data("blockmesh_v1912_binary/constant/polyMesh").join(name)).unwrap();
        // the data between the header's `// * * * … //` line and the closing `// *** … //` line
        let body = |x: &[u8]| -> Vec<u8> {
            let start = x.windows(4).position(|w| w == b"* //").unwrap() + 4;
            let end = x.windows(9).rposition(|w| w == b"// ******").unwrap();
            x[start..end].trim_ascii().to_vec()
        };
        assert_eq!(body(mine), body(&theirs), "{name}");
    }
}

/// A skewed, graded one-block 2D mesh from blockMesh: our centres and volumes against
/// `writeCellCentres` / `writeCellVolumes`, with the mesh and the fields in ASCII and in binary.
/// Fails with the reason when OpenFOAM is not installed, unless `SEEPDEM_SKIP_OPENFOAM=1` says to skip.
#[test]
fn against_openfoam_write_cell_centres_and_volumes() {
    if let Err(why) = foam_app_available("blockMesh") {
        if std::env::var("SEEPDEM_SKIP_OPENFOAM").is_ok_and(|v| v == "1") {
            println!("SKIPPED against_openfoam_write_cell_centres_and_volumes (SEEPDEM_SKIP_OPENFOAM=1): {why}");
            return;
        }
        panic!("OpenFOAM is required: {why} (apt-get install openfoam; SEEPDEM_SKIP_OPENFOAM=1 skips this test)");
    }
    for format in ["ascii", "binary"] {
        let dir = tempfile::tempdir().unwrap();
        let case = dir.path();
        std::fs::create_dir_all(case.join("system")).unwrap();
        std::fs::create_dir_all(case.join("constant")).unwrap();
        std::fs::create_dir_all(case.join("0")).unwrap();
        let head = |class: &str, obj: &str| {
            format!("FoamFile {{ version 2.0; format ascii; class {class}; object {obj}; }}\n")
        };
        std::fs::write(
            case.join("system/controlDict"),
            head("dictionary", "controlDict")
                + &format!(
                    "application laplacianFoam; startFrom startTime; startTime 0; stopAt endTime; endTime 1;\n\
                     deltaT 1; writeControl timeStep; writeInterval 1; writeFormat {format};\n\
                     writePrecision 17; writeCompression off; timeFormat general; timePrecision 6;\n"
                ),
        )
        .unwrap();
        std::fs::write(case.join("system/fvSchemes"), head("dictionary", "fvSchemes") + "ddtSchemes { default Euler; } gradSchemes { default Gauss linear; } divSchemes { default none; } laplacianSchemes { default Gauss linear corrected; } interpolationSchemes { default linear; } snGradSchemes { default corrected; }\n").unwrap();
        std::fs::write(
            case.join("system/fvSolution"),
            head("dictionary", "fvSolution") + "solvers { }\n",
        )
        .unwrap();
        std::fs::write(
            case.join("system/blockMeshDict"),
            head("dictionary", "blockMeshDict")
                + "scale 1;\n\
                   vertices ( (0 0 -0.25) (3 0.2 -0.25) (2.6 2.1 -0.25) (0.3 1.7 -0.25)\n\
                              (0 0 0.5) (3 0.2 0.5) (2.6 2.1 0.5) (0.3 1.7 0.5) );\n\
                   blocks ( hex (0 1 2 3 4 5 6 7) (7 5 1) simpleGrading (3 0.5 1) );\n\
                   edges ( );\n\
                   boundary (\n\
                     left { type patch; faces ((0 4 7 3)); }\n\
                     right { type patch; faces ((1 2 6 5)); }\n\
                     bottom { type wall; faces ((0 1 5 4)); }\n\
                     top { type patch; faces ((3 7 6 2)); }\n\
                     frontAndBack { type empty; faces ((0 3 2 1) (4 5 6 7)); }\n\
                   );\n",
        )
        .unwrap();
        run_foam(case, "blockMesh", &[]);
        run_foam(case, "postProcess", &["-func", "writeCellCentres", "-time", "0"]);
        run_foam(case, "postProcess", &["-func", "writeCellVolumes", "-time", "0"]);

        compare_with_foam_output(case, format);
    }
}

/// Every polyMesh reader entry point also works from a written case directory.
#[test]
fn read_case_from_written_directory() {
    let m = square_with_tunnel(10.0, 1.0, 3, 16, RingPlacement::VerticesOnCircle).unwrap();
    let dir = tempfile::tempdir().unwrap();
    PolyMesh::extrude(&m, 0.0, "frontAndBack")
        .write(&dir.path().join("constant/polyMesh"), Format::Binary)
        .unwrap();
    let back = coupling::mesh::openfoam_format::read_polymesh_2d(dir.path()).unwrap();
    assert_eq!(back.n_cells(), 48);
    assert_eq!(back.points, m.points);
    for (a, b) in back.cell_centres.iter().zip(&m.cell_centres) {
        assert!(close(*a, *b, 1e-13));
    }
    assert!((back.total_volume() - m.total_volume()).abs() < 1e-12);
}

/// Real Gmsh 4.8.4 output (tests/data/gmsh_4.8.4): a 4 m square with a polygonal tunnel of
/// radius 0.5 m, triangles and recombined quadrilaterals, in 2.2, 4.1 ASCII and 4.1 binary.
#[test]
fn real_gmsh_484_output() {
    let read = |f: &str| read_msh(&data(&format!("gmsh_4.8.4/{f}")), 1.0).unwrap();
    let tri = [read("hole_22.msh"), read("hole_41.msh"), read("hole_41_bin.msh")];
    let quad = [read("holeq_22.msh"), read("holeq_41_bin.msh")];
    for (m, quads) in tri.iter().map(|m| (m, false)).chain(quad.iter().map(|m| (m, true))) {
        assert!(m.cell_vertices.iter().all(|c| c.len() == if quads { 4 } else { 3 }));
        let names: Vec<&str> = m.patches.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["bottom", "right", "top", "left", "tunnel"]);
        // the square's sides are 4 m long and their normals are the axes
        for (name, n) in [
            ("bottom", (0.0, -1.0)),
            ("right", (1.0, 0.0)),
            ("top", (0.0, 1.0)),
            ("left", (-1.0, 0.0)),
        ] {
            let p = &m.patches[m.patch_index(name).unwrap()];
            let len: f64 = p.faces().map(|f| m.faces[f].area).sum();
            assert!((len - 4.0).abs() < 1e-12, "{name}: {len}");
            assert!(p.faces().all(|f| close(m.faces[f].normal, Vec2::new(n.0, n.1), 1e-12)));
        }
        // the tunnel: vertices on r = 0.5, normals towards the centre, area = square − polygon
        let t = &m.patches[m.patch_index("tunnel").unwrap()];
        let mut hole_area = 0.0;
        for f in t.faces() {
            let [a, b] = m.faces[f].vertices;
            let (pa, pb) = (m.points[a], m.points[b]);
            assert!((pa.norm() - 0.5).abs() < 1e-12 && (pb.norm() - 0.5).abs() < 1e-12);
            assert!(m.faces[f].normal.dot(&m.faces[f].centre) < 0.0);
            hole_area += 0.5 * (pa.x * pb.y - pa.y * pb.x).abs();
        }
        assert!(hole_area < std::f64::consts::PI * 0.25 && hole_area > 0.97 * std::f64::consts::PI * 0.25);
        assert!(
            (m.total_volume() - (16.0 - hole_area)).abs() < 1e-12,
            "{}",
            m.total_volume()
        );
        check_orientation(m);
    }
    // the three files of one mesh agree
    for m in &tri[1..] {
        assert_eq!(m.n_cells(), tri[0].n_cells());
        assert_eq!(m.cell_vertices, tri[0].cell_vertices);
        for (a, b) in m.cell_centres.iter().zip(&tri[0].cell_centres) {
            assert!(close(*a, *b, 1e-14));
        }
    }
    // Gmsh's ASCII has 16 significant digits, its binary the full double
    for (a, b) in tri[1].points.iter().zip(&tri[2].points) {
        assert!(close(*a, *b, 1e-15));
    }
    assert_eq!(quad[0].n_cells(), 194);
    assert_eq!(quad[0].cell_vertices, quad[1].cell_vertices);
}

// ------------------------------------------------------------------------------------------------
// Gmsh one-layer extrusions (tests/data/gmsh_4.8.4_extruded)
// ------------------------------------------------------------------------------------------------

fn ext(f: &str) -> PathBuf {
    data(&format!("gmsh_4.8.4_extruded/{f}"))
}

fn patch_sizes(m: &Mesh) -> Vec<(&str, usize)> {
    m.patches.iter().map(|p| (p.name.as_str(), p.size)).collect()
}

/// `a` and `b` are the same mesh: cells, centres and face centres to 1e-12 relative (of the
/// coordinates' size, here 2 m), volumes and face areas to 1e-12 relative, the same patches.
fn same_mesh(a: &Mesh, b: &Mesh) {
    assert_eq!(a.n_cells(), b.n_cells());
    assert_eq!(patch_sizes(a), patch_sizes(b));
    assert_eq!(a.n_internal_faces, b.n_internal_faces);
    let scale = 2.0;
    for c in 0..a.n_cells() {
        assert_eq!(a.cell_vertices[c].len(), b.cell_vertices[c].len());
        assert!(close(a.cell_centres[c], b.cell_centres[c], 1e-12 * scale), "cell {c}");
        let (va, vb) = (a.cell_volumes[c], b.cell_volumes[c]);
        assert!((va - vb).abs() <= 1e-12 * vb, "cell {c}: {va} {vb}");
    }
    for (fa, fb) in a.faces.iter().zip(&b.faces) {
        assert_eq!((fa.owner, fa.neighbour, fa.patch), (fb.owner, fb.neighbour, fb.patch));
        assert!(close(fa.centre, fb.centre, 1e-12 * scale));
        assert!((fa.area - fb.area).abs() <= 1e-12 * fb.area);
        assert!(close(fa.normal, fb.normal, 1e-12));
    }
}

/// One-layer extrusions of the tunnel square (prisms from triangles, hexahedra from recombined
/// quadrilaterals), in 2.2, 4.1 and binary 4.1: the same mesh as the plane 2D mesh of the same
/// surface, with the extrusion depth as thickness and the side surfaces as patches.
#[test]
fn gmsh_extruded_prisms_and_hexahedra() {
    for (kind, n_cells, depth, names) in [
        ("prism", 136, 0.3, ["bottom", "right", "top", "left", "tunnel"]),
        ("hex", 96, 0.25, ["bottom", "right", "top", "tunnel", "defaultFaces"]),
    ] {
        // the thickness argument is for plane meshes only: an extruded mesh has its own
        let m = read_msh(&ext(&format!("tunnel_{kind}_22.msh")), 1.0).unwrap();
        assert!((m.thickness - depth).abs() < 1e-15, "{kind}: {}", m.thickness);
        let plane = read_msh(&ext(&format!("tunnel_{kind}_plane_22.msh")), m.thickness).unwrap();
        assert_eq!(m.n_cells(), n_cells);
        let want = if kind == "prism" { 3 } else { 4 };
        assert!(m.cell_vertices.iter().all(|c| c.len() == want));
        let got: Vec<&str> = m.patches.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(got, names, "{kind}");
        same_mesh(&m, &plane);
        // the same points; Gmsh numbers the tunnel's nodes the other way round in the extrusion
        let sorted = |m: &Mesh| {
            let mut p: Vec<[f64; 2]> = m.points.iter().map(|p| [p.x, p.y]).collect();
            p.sort_by(|a, b| a.partial_cmp(b).unwrap());
            p
        };
        assert_eq!(sorted(&m), sorted(&plane));
        check_orientation(&m);
        let total: f64 = m.cell_volumes.iter().sum();
        assert!((total - plane.total_volume()).abs() <= 1e-12 * total);
        for f in [format!("tunnel_{kind}_41.msh"), format!("tunnel_{kind}_41_bin.msh")] {
            let other = read_msh(&ext(&f), 7.0).unwrap();
            same_mesh(&other, &m);
            assert_eq!(other.cell_vertices, m.cell_vertices, "{f}");
            assert!((other.thickness - m.thickness).abs() < 1e-15, "{f}");
        }
    }
}

/// The first line (1-based) for which `f` holds.
fn first_line(text: &str, f: impl Fn(&[&str]) -> bool) -> usize {
    let at = text.lines().position(|l| f(&l.split_whitespace().collect::<Vec<_>>()));
    at.expect("a matching line") + 1
}

/// What the reader refuses, named by file and line: two cell layers (the first node between the
/// levels), tetrahedra, second-order hexahedra, a slanted extrusion (the first element).
#[test]
fn gmsh_extrusions_refused_with_file_and_line() {
    // the first line of `section` whose words satisfy the test
    type Words = fn(&[&str]) -> bool;
    let cases: [(&str, &str, &str, Words); 5] = [
        ("two_layers_22.msh", "lies on neither z level", "Nodes", |w| {
            w.len() == 4 && w[3] == "0.05"
        }),
        ("two_layers_41.msh", "lies on neither z level", "Nodes", |w| {
            w.len() == 3 && w[2] == "0.05"
        }),
        (
            "tets_22.msh",
            "only one-layer extrusions of triangles or quadrilaterals",
            "Elements",
            |w| w.len() > 2 && w[1] == "4",
        ),
        ("hex_order2_22.msh", "second-order", "Elements", |w| {
            w.len() > 2 && w[1] != "15"
        }),
        ("tilted_22.msh", "not extruded straight along z", "Elements", |w| {
            w.len() > 2 && w[1] == "5"
        }),
    ];
    for (file, msg, section, words) in cases {
        let path = ext(file);
        let text = std::fs::read_to_string(&path).unwrap();
        let start = line_of(&text, &format!("${section}"));
        let rest: Vec<&str> = text.lines().skip(start).collect();
        let line = start + first_line(&rest.join("\n"), words);
        let e = read_msh(&path, 1.0).unwrap_err();
        println!("{e}");
        assert_eq!(e.file, path.display().to_string());
        assert!(e.message.contains(msg), "{e}");
        assert_eq!(e.location, Location::Line(line), "{e}");
    }
    // the second-order file's hexahedra are refused too, not only its faces (the element count
    // is left too large: the first hexahedron fails before it matters)
    let path = ext("hex_order2_22.msh");
    let text = std::fs::read_to_string(&path).unwrap();
    let hexes: String = text
        .lines()
        .filter(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            !(w.len() > 2 && w[1] == "10")
        })
        .collect::<Vec<_>>()
        .join("\n");
    let e = parse_msh(hexes.as_bytes(), "o2.msh", 1.0).unwrap_err();
    assert!(e.message.contains("element type 12: second-order"), "{e}");
    assert_eq!(
        e.location,
        Location::Line(first_line(&hexes, |w| w.len() > 2 && w[1] == "12"))
    );
}

/// Side faces that are not the quadrilateral between two lower and two upper nodes, a hexahedron
/// not between the two levels, an unknown node: errors at the element's line.
#[test]
fn gmsh_extruded_face_errors() {
    let base = std::fs::read_to_string(ext("tunnel_hex_22.msh")).unwrap();
    let lines: Vec<&str> = base.lines().skip_while(|l| *l != "$Elements").collect();
    // a side quadrilateral of `bottom` (physical 2): its nodes are lower, lower, upper, upper
    let side = *lines
        .iter()
        .find(|l| l.split_whitespace().nth(1) == Some("3") && l.split_whitespace().nth(3) == Some("2"))
        .unwrap();
    let w: Vec<&str> = side.split_whitespace().collect();
    let (head, n) = (w[..5].join(" "), &w[5..]);
    let hex = *lines.iter().find(|l| l.split_whitespace().nth(1) == Some("5")).unwrap();
    let h: Vec<&str> = hex.split_whitespace().collect();
    let (hhead, hn) = (h[..5].join(" "), &h[5..]);
    let cases = [
        // lower nodes diagonal
        (
            side,
            format!("{head} {} {} {} {}", n[0], n[2], n[1], n[3]),
            "neither a side face",
        ),
        // a triangle across the two levels
        (
            side,
            format!("{} 2 {} {} {} {}", w[0], w[2..5].join(" "), n[0], n[1], n[2]),
            "a triangle with",
        ),
        // a side face's upper edge shifted along the boundary: not vertical
        (
            side,
            format!("{head} {} {} {} {}", n[0], n[1], n[3], n[2]),
            "not extruded straight",
        ),
        // a tangled hexahedron: its lower nodes are not one of its faces
        (
            hex,
            format!(
                "{hhead} {} {} {} {} {} {} {} {}",
                hn[0], hn[1], hn[4], hn[3], hn[2], hn[5], hn[6], hn[7]
            ),
            "does not have one face on each z level",
        ),
        (
            hex,
            format!(
                "{hhead} {} {} {} {} {} {} {} 99999",
                hn[0], hn[1], hn[2], hn[3], hn[4], hn[5], hn[6]
            ),
            "unknown node 99999",
        ),
    ];
    for (from, to, msg) in cases {
        let text = base.replacen(from, &to, 1);
        let e = match parse_msh(text.as_bytes(), "x.msh", 1.0) {
            Ok(_) => panic!("{from} -> {to}: read"),
            Err(e) => e,
        };
        assert!(e.message.contains(msg), "{to}: {e}");
        assert_eq!(e.location, Location::Line(line_of(&text, &to)), "{e}");
    }
    // a hexahedron numbered from another face (its local face 0 1 5 4 on the lower level) is read
    let rotated = format!(
        "{hhead} {} {} {} {} {} {} {} {}",
        hn[0], hn[1], hn[5], hn[4], hn[3], hn[2], hn[6], hn[7]
    );
    let m = parse_msh(base.replacen(hex, &rotated, 1).as_bytes(), "r.msh", 1.0).unwrap();
    same_mesh(&m, &read_msh(&ext("tunnel_hex_22.msh"), 1.0).unwrap());
    // without its physical side surfaces (their physical tag 0) every boundary edge is
    // `defaultFaces`; without the front/back surface nothing changes
    let unphysical = |drop: &dyn Fn(&str) -> bool| -> String {
        let body: Vec<String> = base
            .lines()
            .map(|l| {
                let mut w: Vec<&str> = l.split_whitespace().collect();
                if w.len() > 8 && w[1] == "3" && drop(w[3]) {
                    w[3] = "0";
                }
                w.join(" ")
            })
            .collect();
        body.join("\n")
    };
    let m = parse_msh(unphysical(&|p| p != "1").as_bytes(), "s.msh", 1.0).unwrap();
    assert_eq!(patch_sizes(&m), [("defaultFaces", 40)]);
    let m0 = read_msh(&ext("tunnel_hex_22.msh"), 1.0).unwrap();
    let m = parse_msh(unphysical(&|p| p == "1").as_bytes(), "s.msh", 1.0).unwrap();
    same_mesh(&m, &m0);
}

fn gmsh_to_foam_available() -> Result<(), String> {
    match std::process::Command::new("gmshToFoam")
        .arg("-help")
        .env("WM_PROJECT_DIR", wm_project_dir())
        .output()
    {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!(
            "`gmshToFoam -help` failed: {}",
            String::from_utf8_lossy(&o.stderr)
        )),
        Err(e) => Err(format!(
            "`gmshToFoam` not found ({e}); install with `apt-get install -y openfoam`"
        )),
    }
}

/// OpenFOAM's own conversion of the extruded Gmsh meshes: `gmshToFoam` (v1912 reads msh 2.2),
/// the front/back patches set to `empty` as a user does, then our polyMesh reader: the same
/// cells, centres, volumes, patch names and sizes (and face centres) as our Gmsh reader gives.
/// Skipped, with the reason printed, when OpenFOAM is not installed (set
/// `SEEPDEM_REQUIRE_OPENFOAM=1` to make that a failure).
#[test]
fn extruded_gmsh_against_gmsh_to_foam() {
    if let Err(why) = gmsh_to_foam_available() {
        if std::env::var("SEEPDEM_REQUIRE_OPENFOAM").is_ok_and(|v| v == "1") {
            panic!("OpenFOAM is required: {why}");
        }
        println!("SKIPPED extruded_gmsh_against_gmsh_to_foam: {why}");
        return;
    }
    for (file, empties) in [
        ("tunnel_prism_22.msh", &["front", "back"][..]),
        ("tunnel_hex_22.msh", &["frontAndBack"][..]),
    ] {
        let ours = read_msh(&ext(file), 1.0).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let case = dir.path();
        std::fs::create_dir_all(case.join("system")).unwrap();
        std::fs::write(
            case.join("system/controlDict"),
            "FoamFile { version 2.0; format ascii; class dictionary; object controlDict; }\n\
             application laplacianFoam; startFrom startTime; startTime 0; stopAt endTime; endTime 1;\n\
             deltaT 1; writeControl timeStep; writeInterval 1; writeFormat ascii; writePrecision 17;\n",
        )
        .unwrap();
        let out = std::process::Command::new("gmshToFoam")
            .arg("-case")
            .arg(case)
            .arg(ext(file))
            .env("WM_PROJECT_DIR", wm_project_dir())
            .env("USER", std::env::var("USER").unwrap_or_else(|_| "seepdem".into()))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "gmshToFoam failed:\n{}",
            String::from_utf8_lossy(&out.stdout)
        );
        // gmshToFoam makes every physical surface a `patch`: front and back become `empty`
        let bpath = case.join("constant/polyMesh/boundary");
        let mut boundary = std::fs::read_to_string(&bpath).unwrap();
        for name in empties {
            let at = boundary.find(&format!("\n    {name}\n")).expect(name);
            let t = at + boundary[at..].find("patch;").unwrap();
            boundary.replace_range(t..t + 6, "empty;");
        }
        std::fs::write(&bpath, boundary).unwrap();
        let pm = PolyMesh::read_case(case).unwrap();
        let theirs = pm.to_mesh_2d().unwrap();
        assert_eq!(theirs.n_cells(), ours.n_cells(), "{file}");
        assert!((theirs.thickness - ours.thickness).abs() < 1e-15, "{file}");
        // gmshToFoam keeps the cell order of the file
        let mut max_dc: f64 = 0.0;
        let mut max_dv: f64 = 0.0;
        for c in 0..ours.n_cells() {
            max_dc = max_dc.max((theirs.cell_centres[c] - ours.cell_centres[c]).norm());
            max_dv = max_dv.max((theirs.cell_volumes[c] - ours.cell_volumes[c]).abs() / ours.cell_volumes[c]);
        }
        println!("{file}: max |ΔC| = {max_dc:.2e} m, max |ΔV|/V = {max_dv:.2e}");
        assert!(max_dc < 1e-12 * 2.0 && max_dv < 1e-12, "{file}");
        let mut a = patch_sizes(&ours);
        let mut b = patch_sizes(&theirs);
        a.sort();
        b.sort();
        assert_eq!(a, b, "{file}");
        for p in &ours.patches {
            let q = &theirs.patches[theirs.patch_index(&p.name).unwrap()];
            let centres = |m: &Mesh, p: &coupling::mesh::Patch| {
                let mut c: Vec<[f64; 2]> = p.faces().map(|f| [m.faces[f].centre.x, m.faces[f].centre.y]).collect();
                c.sort_by(|x, y| x.partial_cmp(y).unwrap());
                c
            };
            for (x, y) in centres(&ours, p).iter().zip(&centres(&theirs, q)) {
                assert!(
                    close(Vec2::new(x[0], x[1]), Vec2::new(y[0], y[1]), 2e-12),
                    "{file} {}",
                    p.name
                );
            }
        }
    }
}

/// A hand-written mixed extrusion: a hexahedron numbered clockwise from above and a prism
/// numbered from its upper face, z from 0 to 0.5, one physical side surface.
#[test]
fn gmsh_mixed_prism_and_hexahedron() {
    let text = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n\
                $PhysicalNames\n2\n2 7 \"slope\"\n3 8 \"v\"\n$EndPhysicalNames\n\
                $Nodes\n10\n\
                1 0 0 0\n2 1 0 0\n3 1 1 0\n4 0 1 0\n5 2 0 0\n\
                11 0 0 0.5\n12 1 0 0.5\n13 1 1 0.5\n14 0 1 0.5\n15 2 0 0.5\n$EndNodes\n\
                $Elements\n3\n\
                1 5 2 8 1 1 4 3 2 11 14 13 12\n\
                2 6 2 8 1 12 15 13 2 5 3\n\
                3 3 2 7 2 5 3 13 15\n$EndElements\n";
    let m = parse_msh(text.as_bytes(), "mixed.msh", 1.0).unwrap();
    assert_eq!(m.thickness, 0.5);
    assert_eq!(m.n_cells(), 2);
    assert_eq!(m.cell_vertices[0].len(), 4);
    assert_eq!(m.cell_vertices[1].len(), 3);
    assert_eq!(m.cell_volumes, vec![0.5, 0.25]);
    assert!(close(m.cell_centres[0], Vec2::new(0.5, 0.5), 1e-15));
    assert!(close(m.cell_centres[1], Vec2::new(4.0 / 3.0, 1.0 / 3.0), 1e-15));
    assert_eq!(patch_sizes(&m), [("slope", 1), ("defaultFaces", 4)]);
    let slope = &m.faces[m.patches[0].start];
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert!(close(slope.normal, Vec2::new(s, s), 1e-15));
    assert!((slope.area - 0.5 * 2f64.sqrt()).abs() < 1e-15);
    check_orientation(&m);
}
