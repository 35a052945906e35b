//! The same particles give the same cell fields on any copy of a mesh: the built-in square with its tunnel
//! against the same cells written and read back as an OpenFOAM polyMesh and as a Gmsh 2.2 file, to round-off; and
//! a user's mesh smaller than the assembly (the O-grid scaled to the study, R0 = 10 mm in R = 50 mm, inside the
//! 100 mm square of discs) reads the porosity of the rock it covers, never a negative one (the discs outside the
//! mesh added their solid to circles measured only inside it: ε down to −0.49 where the rock's is 0.14).

use coupling::exchange::{map_particles, CellFields, Locator, ParticleView, VoidFraction};
use coupling::mesh::file::read_mesh_file;
use coupling::mesh::openfoam_format::{Format, PolyMesh};
use coupling::mesh::{annulus, square_with_tunnel, Mesh, RingPlacement};
use coupling::{coupler::translated, exchange::circle_domain_areas, Vec2};
use std::fmt::Write as _;

/// A jittered square packing of discs over [0, 0.1]², porosity about 0.2, with a few bonds broken.
fn packing() -> (Vec<Vec2>, Vec<f64>, Vec<u32>, Vec<u32>) {
    let (n, r) = (60usize, 0.1 / 120.0);
    let (mut pos, mut radius) = (vec![], vec![]);
    let mut state = 12345u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..n {
        for j in 0..n {
            let jitter = Vec2::new(next() - 0.5, next() - 0.5) * (0.2 * r);
            pos.push(Vec2::new((2 * i + 1) as f64 * r, (2 * j + 1) as f64 * r) + jitter);
            radius.push(r * (0.9 + 0.1 * next()));
        }
    }
    let bonds0 = vec![4; pos.len()];
    let bonds = (0..pos.len()).map(|k| if k % 7 == 0 { 2 } else { 4 }).collect();
    (pos, radius, bonds0, bonds)
}

fn fields(mesh: &Mesh, model: &VoidFraction) -> CellFields {
    let (pos, radius, bonds0, bonds) = packing();
    let vel = vec![Vec2::zeros(); pos.len()];
    let view = ParticleView {
        pos: &pos,
        radius: &radius,
        vel: &vel,
        bonds0: &bonds0,
        bonds: &bonds,
    };
    let areas = match model {
        VoidFraction::Circle { radius } => Some(circle_domain_areas(mesh, *radius)),
        _ => None,
    };
    map_particles(mesh, &Locator::new(mesh), model, view, areas.as_deref()).unwrap()
}

/// The mesh as a Gmsh 2.2 ASCII file: its points, each patch's faces as lines of a named physical curve, its cells
/// as triangles or quadrilaterals of one physical surface.
fn gmsh_text(mesh: &Mesh) -> String {
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n");
    let _ = writeln!(s, "{}", mesh.patches.len() + 1);
    for (k, p) in mesh.patches.iter().enumerate() {
        let _ = writeln!(s, "1 {} \"{}\"", k + 1, p.name);
    }
    let _ = writeln!(
        s,
        "2 {} \"rock\"\n$EndPhysicalNames\n$Nodes\n{}",
        mesh.patches.len() + 1,
        mesh.points.len()
    );
    for (k, p) in mesh.points.iter().enumerate() {
        let _ = writeln!(s, "{} {:.17e} {:.17e} 0", k + 1, p.x, p.y);
    }
    let faces: usize = mesh.patches.iter().map(|p| p.size).sum();
    let _ = writeln!(s, "$EndNodes\n$Elements\n{}", faces + mesh.n_cells());
    let mut id = 0;
    for (k, p) in mesh.patches.iter().enumerate() {
        for f in p.faces() {
            id += 1;
            let [a, b] = mesh.faces[f].vertices;
            let _ = writeln!(s, "{id} 1 2 {} {} {} {}", k + 1, k + 1, a + 1, b + 1);
        }
    }
    let tag = mesh.patches.len() + 1;
    for c in &mesh.cell_vertices {
        id += 1;
        let kind = if c.len() == 3 { 2 } else { 3 };
        let nodes: Vec<String> = c.iter().map(|v| (v + 1).to_string()).collect();
        let _ = writeln!(s, "{id} {kind} 2 {tag} {tag} {}", nodes.join(" "));
    }
    s + "$EndElements\n"
}

/// Each cell of `a` against the cell of `b` at the same centre.
fn same_fields(a_mesh: &Mesh, a: &CellFields, b_mesh: &Mesh, b: &CellFields, what: &str) {
    assert_eq!(a_mesh.n_cells(), b_mesh.n_cells(), "{what}");
    let loc = Locator::new(b_mesh);
    for c in 0..a_mesh.n_cells() {
        let d = loc.locate(a_mesh.cell_centres[c]).unwrap();
        assert!(
            (a_mesh.cell_centres[c] - b_mesh.cell_centres[d]).norm() < 1e-12,
            "{what}: cell {c}"
        );
        assert!(
            (a.porosity[c] - b.porosity[d]).abs() < 1e-12,
            "{what}: porosity of cell {c}"
        );
        assert!((a.damage[c] - b.damage[d]).abs() < 1e-12, "{what}: damage of cell {c}");
    }
}

#[test]
fn the_same_mesh_read_as_polymesh_and_gmsh_gives_the_same_fields() {
    let built = translated(
        square_with_tunnel(0.05, 0.01, 12, 48, RingPlacement::FaceCentresOnCircle).unwrap(),
        Vec2::new(0.05, 0.05),
    );
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case");
    PolyMesh::extrude(&built, 0.0, "frontAndBack")
        .write(&case.join("constant/polyMesh"), Format::Ascii)
        .unwrap();
    let msh = dir.path().join("mesh.msh");
    std::fs::write(&msh, gmsh_text(&built)).unwrap();
    let copies = [
        ("polyMesh", read_mesh_file(&case).unwrap()),
        ("Gmsh", read_mesh_file(&msh).unwrap()),
    ];
    for model in [
        VoidFraction::Circle { radius: 0.004 },
        VoidFraction::Divided { points: None },
    ] {
        let here = fields(&built, &model);
        for (what, mesh) in &copies {
            same_fields(
                &built,
                &here,
                mesh,
                &fields(mesh, &model),
                &format!("{what}, {model:?}"),
            );
        }
    }
}

#[test]
fn a_mesh_smaller_than_the_assembly_reads_the_porosity_of_the_rock_it_covers() {
    // the O-grid scaled to the study inside the 100 mm square of discs
    let mesh = translated(
        annulus(0.01, 0.05, 20, 80, RingPlacement::FaceCentresOnCircle).unwrap(),
        Vec2::new(0.05, 0.05),
    );
    let (pos, radius, ..) = packing();
    let rock = 1.0 - radius.iter().map(|r| std::f64::consts::PI * r * r).sum::<f64>() / 0.01;
    let f = fields(&mesh, &VoidFraction::Circle { radius: 0.004 });
    let (lo, hi) = f
        .porosity
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &e| (a.min(e), b.max(e)));
    // every circle, the ones reaching past the outer circle and into the hole included, reads the rock's
    // porosity within the scatter of the few discs in a clipped circle (a disc centred in the mesh counts
    // whole), and on average the rock's
    let mean = f.porosity.iter().sum::<f64>() / f.porosity.len() as f64;
    assert!(
        lo > rock - 0.1 && hi < rock + 0.1,
        "porosity {lo} – {hi} against the rock's {rock}"
    );
    assert!(
        (mean - rock).abs() < 0.01,
        "mean porosity {mean} against the rock's {rock}"
    );
    assert!(pos.len() > 3000);
}
