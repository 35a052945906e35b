//! The Darcy solver on 3D meshes: what the closed-form studies (`coupling::verify::three_d`, run by the
//! app's `tests/verify.rs`) do not pin down — OpenFOAM's `empty` patches, the one-layer case with ordinary
//! impermeable front and back patches, and a linear head beside impermeable walls of tetrahedra.
//! The tetrahedra are Gmsh's (test.sh installs it; SEEPDEM_SKIP_GMSH=1 skips those tests where it is missing).

use coupling::darcy::{BoundaryCondition, DarcyOptions, DarcySolver, GradientScheme};
use coupling::mesh::{extrude, square_with_tunnel, FvMesh, RingPlacement};
use coupling::verify::three_d::{gmsh_available, gmsh_mesh, one_layer, BAR_GEO};
use coupling::CouplingError;

fn gmsh_or_skip() -> bool {
    if gmsh_available() {
        return true;
    }
    if std::env::var("SEEPDEM_SKIP_GMSH").is_ok_and(|v| v == "1") {
        println!("SKIPPED: gmsh is not on PATH (SEEPDEM_SKIP_GMSH=1)");
        return false;
    }
    panic!("gmsh is not on PATH: apt-get install gmsh (or SEEPDEM_SKIP_GMSH=1 to skip)");
}

fn tunnel_bcs() -> Vec<(&'static str, BoundaryCondition)> {
    vec![
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("left", BoundaryCondition::FixedHead(25.0)),
        ("right", BoundaryCondition::NoFlux),
        ("top", BoundaryCondition::FixedFlux(1e-7)),
        ("bottom", BoundaryCondition::NoFlux),
    ]
}

#[test]
fn the_plane_mesh_is_the_one_layer_case_of_the_3d_solver() {
    // steady, K over two decades, front and back `empty`: the same heads and outflows to round-off
    let o = one_layer(24, 48).unwrap();
    assert!(o.head_difference <= 1e-12, "{o:?}");
    assert!(o.outflow_difference <= 1e-12, "{o:?}");
    assert_eq!(o.linear_solves[0], o.linear_solves[1]);
}

#[test]
fn impermeable_front_and_back_give_the_plane_solution_in_transient_steps_too() {
    // the front and back as ordinary patches with NoFlux (not `empty`), both gradient schemes, flux and
    // impermeable sides, ten transient steps
    for gradient in [GradientScheme::LeastSquares, GradientScheme::Gauss] {
        let m2 = square_with_tunnel(10.0, 1.0, 12, 24, RingPlacement::FaceCentresOnCircle).unwrap();
        let m3 = extrude(&m2, 0.0, m2.thickness, 1, "back", "front").unwrap();
        let n = m2.n_cells();
        let opts = DarcyOptions {
            gradient,
            ..DarcyOptions::default()
        };
        let mut bcs3 = tunnel_bcs();
        bcs3.push(("back", BoundaryCondition::NoFlux));
        bcs3.push(("front", BoundaryCondition::NoFlux));
        let mut s2 = DarcySolver::new(m2, &tunnel_bcs(), opts).unwrap();
        let mut s3 = DarcySolver::new(m3, &bcs3, opts).unwrap();
        for s in [&mut s2 as &mut dyn Solver, &mut s3] {
            s.setup(n);
        }
        for _ in 0..10 {
            s2.step(200.0).unwrap();
            s3.step(200.0).unwrap();
        }
        let d = s2
            .head()
            .iter()
            .zip(s3.head())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d <= 1e-9 * 25.0, "{gradient:?}: heads differ by {d:e} m");
        let q2 = s2.patch_outflow("tunnel").unwrap();
        let q3 = s3.patch_outflow("tunnel").unwrap();
        assert!(
            (q2 - q3).abs() <= 1e-9 * q2.abs(),
            "{gradient:?}: tunnel outflow {q2:e} vs {q3:e}"
        );
        assert!(s3.patch_outflow("front").unwrap() == 0.0);
    }
}

/// What both solvers of the transient comparison are set up with.
trait Solver {
    fn setup(&mut self, n: usize);
}
impl<M: FvMesh> Solver for DarcySolver<M> {
    fn setup(&mut self, n: usize) {
        let k: Vec<f64> = (0..n).map(|c| 1e-6 * (1.0 + (c % 7) as f64)).collect();
        self.set_conductivity(&k).unwrap();
        self.set_storage(&vec![1e-4; n]).unwrap();
        self.set_head(&vec![10.0; n]).unwrap();
    }
}

#[test]
fn an_empty_patch_takes_no_boundary_condition_and_refuses_one() {
    let m2 = square_with_tunnel(10.0, 1.0, 8, 16, RingPlacement::FaceCentresOnCircle).unwrap();
    let mut m3 = extrude(&m2, 0.0, 1.0, 1, "back", "front").unwrap();
    for p in m3.patches.iter_mut().filter(|p| p.name == "back" || p.name == "front") {
        p.kind = "empty".into();
    }
    // none needed
    let mut s = DarcySolver::new(m3.clone(), &tunnel_bcs(), DarcyOptions::default()).unwrap();
    s.solve_steady().unwrap();
    assert_eq!(s.patch_outflow("back").unwrap(), 0.0);
    // none taken, at construction or later, with the patch named
    let mut bcs = tunnel_bcs();
    bcs.push(("front", BoundaryCondition::NoFlux));
    match DarcySolver::new(m3, &bcs, DarcyOptions::default()) {
        Err(CouplingError::EmptyPatch(p)) => assert_eq!(p, "front"),
        other => panic!("expected EmptyPatch, got {:?}", other.err()),
    }
    let e = s.set_boundary("back", BoundaryCondition::FixedHead(1.0)).unwrap_err();
    assert!(
        e.to_string().contains("`back`") && e.to_string().contains("empty"),
        "{e}"
    );
}

#[test]
fn a_no_flux_wall_beside_tetrahedra_keeps_a_linear_head_exact() {
    // h = 1 − x along a bar of tetrahedra with impermeable sides: every scheme here is exact for a linear
    // head. The least-squares gradient once read an impermeable face's head as the cell's own, though the face
    // centre lies beside the cell centre along x: this linear head was 2.7e-3 off, and a transient run on a thin
    // bar 5e-3.
    if !gmsh_or_skip() {
        return;
    }
    let m = gmsh_mesh(BAR_GEO, &[("f", 0.05)]).unwrap();
    for (sides, label) in [
        (BoundaryCondition::NoFlux, "no flux"),
        (BoundaryCondition::FixedFlux(0.0), "zero flux"),
    ] {
        let bcs = [
            ("left", BoundaryCondition::FixedHead(1.0)),
            ("right", BoundaryCondition::FixedHead(0.0)),
            ("sides", sides),
        ];
        // the deferred correction iterated to round-off (the default stops at 1e-6 of the range)
        let opts = DarcyOptions {
            non_orth_tolerance: 1e-13,
            n_non_orth_correctors: 200,
            ..DarcyOptions::default()
        };
        let mut s = DarcySolver::new(m.clone(), &bcs, opts).unwrap();
        s.solve_steady().unwrap();
        let worst = (0..s.mesh().n_cells())
            .map(|c| (s.head()[c] - (1.0 - s.mesh().cell_centre(c).x)).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1e-10, "{label}: linear head off by {worst:e}");
        let gx = s.gradient().iter().map(|g| (g.x + 1.0).abs()).fold(0.0, f64::max);
        assert!(gx <= 1e-8, "{label}: gradient off by {gx:e}");
        // the wall rows change with the condition's kind: a fixed head on the sides and back to no flux
        s.set_boundary("sides", BoundaryCondition::FixedHead(0.5)).unwrap();
        s.solve_steady().unwrap();
        s.set_boundary("sides", sides).unwrap();
        s.solve_steady().unwrap();
        let again = (0..s.mesh().n_cells())
            .map(|c| (s.head()[c] - (1.0 - s.mesh().cell_centre(c).x)).abs())
            .fold(0.0, f64::max);
        assert!(again <= 1e-10, "{label}: after the kind changed back, off by {again:e}");
    }
}
