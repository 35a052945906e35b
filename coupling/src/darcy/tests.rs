//! The solver's tests: exact fields, flux balance and continuity, the kept factorisation, errors, the
//! non-orthogonal correction, transient steps.

use super::*;
use crate::mesh::{annulus, rectangle, square_with_tunnel, RingPlacement, Vec2};

/// The 7-point Laplacian on an n³ grid with weights that vary by face (symmetric: a face's weight depends on its
/// two cells alike) plus `shift` on the diagonal, both triangles, in compressed columns (the factors' and PCG's
/// tests).
pub(super) fn grid_laplacian(n: usize, shift: f64) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let idx = |i: usize, j: usize, k: usize| (k * n + j) * n + i;
    let m = n * n * n;
    let w = |a: usize, b: usize| 1.0 + 0.5 * (((a.min(b) * 7 + a.max(b) * 3) % 11) as f64);
    let (mut offsets, mut rows, mut vals) = (vec![0], vec![], vec![]);
    for a in 0..m {
        let (i, j, k) = (a % n, (a / n) % n, a / (n * n));
        let mut col = vec![];
        let mut d = shift;
        for (di, dj, dk) in [
            (1i64, 0i64, 0i64),
            (0, 1, 0),
            (0, 0, 1),
            (-1, 0, 0),
            (0, -1, 0),
            (0, 0, -1),
        ] {
            let (ii, jj, kk) = (i as i64 + di, j as i64 + dj, k as i64 + dk);
            if ii < 0 || jj < 0 || kk < 0 || ii >= n as i64 || jj >= n as i64 || kk >= n as i64 {
                continue;
            }
            let b = idx(ii as usize, jj as usize, kk as usize);
            col.push((b, -w(a, b)));
            d += w(a, b);
        }
        col.push((a, d));
        col.sort_by_key(|e| e.0);
        rows.extend(col.iter().map(|e| e.0));
        vals.extend(col.iter().map(|e| e.1));
        offsets.push(rows.len());
    }
    (offsets, rows, vals)
}

#[test]
fn linear_head_is_exact_and_flows_balance() {
    // 1D flow in a strip: h linear, exact for the two-point flux to round-off
    let m = rectangle(10.0, 1.0, 20, 3).unwrap();
    let mut s = DarcySolver::new(
        m,
        &[
            ("left", BoundaryCondition::FixedHead(5.0)),
            ("right", BoundaryCondition::FixedHead(1.0)),
            ("bottom", BoundaryCondition::NoFlux),
            ("top", BoundaryCondition::NoFlux),
        ],
        DarcyOptions::default(),
    )
    .unwrap();
    s.set_uniform_conductivity(2e-5).unwrap();
    s.solve_steady().unwrap();
    for (c, h) in s.head().iter().enumerate() {
        let x = s.mesh().cell_centres[c].x;
        assert!((h - (5.0 - 0.4 * x)).abs() < 1e-12);
    }
    // q = -K dh/dx = 0.4 * 2e-5 = 8e-6 m/s through a 1 m high section
    let out = s.patch_outflow("right").unwrap();
    assert!((out - 8e-6).abs() < 1e-17, "{out}");
    assert!((s.patch_outflow("left").unwrap() + 8e-6).abs() < 1e-17);
    for v in s.darcy_velocity() {
        assert!((v.x - 8e-6).abs() < 1e-15 && v.y.abs() < 1e-15);
    }
}

#[test]
fn two_layer_conductivity_is_flux_continuous() {
    // OpenFOAM reference case (openfoam-v1912.md §3): K = 1 for x < 0.5, 0.1 beyond,
    // h = 1 | 0; the interface head is 1/1.1 and the profile piecewise linear.
    let m = rectangle(1.0, 0.01, 100, 1).unwrap();
    let k: Vec<f64> = m
        .cell_centres
        .iter()
        .map(|c| if c.x < 0.5 { 1.0 } else { 0.1 })
        .collect();
    let mut s = DarcySolver::new(
        m,
        &[
            ("left", BoundaryCondition::FixedHead(1.0)),
            ("right", BoundaryCondition::FixedHead(0.0)),
            ("bottom", BoundaryCondition::NoFlux),
            ("top", BoundaryCondition::NoFlux),
        ],
        DarcyOptions::default(),
    )
    .unwrap();
    s.set_conductivity(&k).unwrap();
    s.solve_steady().unwrap();
    let hm = 1.0 / 1.1;
    for (c, h) in s.head().iter().enumerate() {
        let x = s.mesh().cell_centres[c].x;
        let exact = if x < 0.5 {
            1.0 - (1.0 - hm) * x / 0.5
        } else {
            hm * (1.0 - x) / 0.5
        };
        // OpenFOAM reached 4.5e-11 on this case; we require 1e-12
        assert!((h - exact).abs() < 1e-12, "x={x} h={h} exact={exact}");
    }
}

#[test]
fn factorisation_is_reused() {
    let m = annulus(1.0, 10.0, 20, 32, RingPlacement::VerticesOnCircle).unwrap();
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("outer", BoundaryCondition::FixedHead(25.0)),
    ];
    let mut s = DarcySolver::new(m, &bcs, DarcyOptions::default()).unwrap();
    s.solve_steady().unwrap();
    assert_eq!(s.factorisation_counts(), (1, 1, 1));
    let h1 = s.head().to_vec();
    let q1 = s.patch_outflow("tunnel").unwrap();
    // doubling K: new numeric factorisation, same symbolic; same head, double flow
    s.set_uniform_conductivity(2.0).unwrap();
    s.solve_steady().unwrap();
    assert_eq!(s.factorisation_counts(), (1, 2, 2));
    for (a, b) in h1.iter().zip(s.head()) {
        assert!((a - b).abs() < 1e-12);
    }
    let q2 = s.patch_outflow("tunnel").unwrap();
    assert!((q2 / q1 - 2.0).abs() < 1e-12);
    // boundary value change: right-hand side only
    s.set_boundary("outer", BoundaryCondition::FixedHead(50.0)).unwrap();
    s.solve_steady().unwrap();
    assert_eq!(s.factorisation_counts(), (1, 2, 3));
    assert!((s.patch_outflow("tunnel").unwrap() / q1 - 4.0).abs() < 1e-12);
    // transient steps with one dt: one numeric factorisation for all of them
    for _ in 0..3 {
        s.step(0.1).unwrap();
    }
    assert_eq!(s.factorisation_counts(), (1, 3, 6));
    s.step(0.2).unwrap();
    assert_eq!(s.factorisation_counts(), (1, 4, 7));
    // the fill of the RCM-ordered factor stays near the band: ≤ n × (n_θ + 2)
    assert!(s.factor_nnz().unwrap() <= 640 * 34);
}

#[test]
fn errors_are_reported() {
    let m = annulus(1.0, 10.0, 4, 8, RingPlacement::VerticesOnCircle).unwrap();
    let r = DarcySolver::new(
        m.clone(),
        &[("tunnel", BoundaryCondition::FixedHead(0.0))],
        DarcyOptions::default(),
    );
    assert!(matches!(r, Err(CouplingError::MissingBoundaryCondition(p)) if p == "outer"));
    let r = DarcySolver::new(
        m.clone(),
        &[("wall", BoundaryCondition::NoFlux)],
        DarcyOptions::default(),
    );
    assert!(matches!(r, Err(CouplingError::UnknownPatch(_))));
    let mut s = DarcySolver::new(
        m,
        &[
            ("tunnel", BoundaryCondition::NoFlux),
            ("outer", BoundaryCondition::FixedFlux(1.0)),
        ],
        DarcyOptions::default(),
    )
    .unwrap();
    assert!(matches!(s.solve_steady(), Err(CouplingError::NoFixedHead)));
    assert!(s.set_uniform_conductivity(-1.0).is_err());
    assert!(s.set_conductivity(&[1.0; 3]).is_err());
    // transient with only flux boundaries is well posed: storage fills up
    // inflow 1 m/s over the outer perimeter; after 1 s the stored volume equals the inflow
    s.step(1.0).unwrap();
    let perim: f64 = s.mesh().patches[1].faces().map(|f| s.mesh().faces[f].area).sum();
    let stored: f64 = s.head().iter().zip(&s.mesh().cell_volumes).map(|(h, v)| h * v).sum();
    assert!((stored - perim).abs() / perim < 1e-12);
}

#[test]
fn non_orthogonal_mesh_linear_field_recovered() {
    // h = 3 + 0.5 x − 0.2 y is reproduced on the skewed square O-grid when the corrector
    // (with least-squares gradients, exact for linear fields) runs on every face.
    let m = square_with_tunnel(10.0, 1.0, 16, 32, RingPlacement::VerticesOnCircle).unwrap();
    let exact = |p: Vec2| 3.0 + 0.5 * p.x - 0.2 * p.y;
    let opts = DarcyOptions {
        gradient: GradientScheme::LeastSquares,
        correct_boundary: true,
        ..DarcyOptions::default()
    };
    let h: Vec<f64> = m.cell_centres.iter().map(|c| exact(*c)).collect();
    let bcs: Vec<(&str, BoundaryCondition)> = m
        .patches
        .iter()
        .map(|p| (p.name.as_str(), BoundaryCondition::NoFlux))
        .collect();
    let mut s = DarcySolver::new(m.clone(), &bcs, opts).unwrap();
    s.set_head(&h).unwrap();
    // cells that touch the boundary see the no-flux condition in their gradient: skip them
    let mut interior = vec![true; m.n_cells()];
    for f in &m.faces[m.n_internal_faces..] {
        interior[f.owner] = false;
    }
    let mut checked = 0;
    for (c, g) in s.gradient().iter().enumerate() {
        if interior[c] {
            // least squares is exact for a linear field (tolerance 1e-9)
            assert!((g.x - 0.5).abs() < 1e-9 && (g.y + 0.2).abs() < 1e-9, "cell {c}: {g:?}");
            checked += 1;
        }
    }
    assert!(checked > m.n_cells() / 2);
    let q = s.face_discharge();
    // face discharge equals −∇h·n A exactly for a linear field once corrected
    for (fi, f) in m.faces[..m.n_internal_faces].iter().enumerate() {
        if !(interior[f.owner] && interior[f.neighbour.unwrap()]) {
            continue;
        }
        let want = -(0.5 * f.normal.x - 0.2 * f.normal.y) * f.area;
        assert!((q[fi] - want).abs() < 1e-9 * f.area, "face {fi}");
    }
    // without the correction the two-point flux alone is wrong on this mesh
    let two_point: f64 = m.faces[..m.n_internal_faces]
        .iter()
        .map(|f| {
            let d = m.cell_centres[f.neighbour.unwrap()] - m.cell_centres[f.owner];
            let tp = (exact(m.cell_centres[f.neighbour.unwrap()]) - exact(m.cell_centres[f.owner])) / f.normal.dot(&d);
            (tp - (0.5 * f.normal.x - 0.2 * f.normal.y)).abs()
        })
        .fold(0.0, f64::max);
    assert!(two_point > 1e-2, "{two_point}");
}

#[test]
fn transient_conserves_mass_and_reaches_steady_on_skewed_mesh() {
    let m = square_with_tunnel(10.0, 1.0, 12, 32, RingPlacement::FaceCentresOnCircle).unwrap();
    let n = m.n_cells();
    let vol = m.cell_volumes.clone();
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("left", BoundaryCondition::FixedHead(25.0)),
        ("right", BoundaryCondition::FixedHead(25.0)),
        ("top", BoundaryCondition::FixedHead(25.0)),
        ("bottom", BoundaryCondition::NoFlux),
    ];
    let mut steady = DarcySolver::new(m.clone(), &bcs, DarcyOptions::default()).unwrap();
    steady.solve_steady().unwrap();
    let mut s = DarcySolver::new(m, &bcs, DarcyOptions::default()).unwrap();
    let ss = 1e-2;
    s.set_storage(&vec![ss; n]).unwrap();
    let dt = 0.5;
    for step in 0..400 {
        let h0 = s.head().to_vec();
        s.step(dt).unwrap();
        if step < 5 {
            // storage change = net inflow over the step (the corrector tolerance, 1e-9 m,
            // bounds the imbalance)
            let stored: f64 = s
                .head()
                .iter()
                .zip(&h0)
                .zip(&vol)
                .map(|((h1, h0), v)| ss * v * (h1 - h0) / dt)
                .sum();
            let out: f64 = s.patch_outflows().iter().map(|(_, q)| q).sum();
            assert!((stored + out).abs() < 1e-7 * out.abs().max(1.0), "{stored} {out}");
        }
    }
    let err = max_abs_diff(s.head(), steady.head());
    // after 200 s (many diffusion times, D = 100 m²/s over 10 m) the transient is steady;
    // each solution is within ρ/(1 − ρ) · tolerance · range of the corrected fixed point
    // (ρ ≈ 0.6 per sweep here), so the two agree to a few times tolerance × 25 m
    let tol = DarcyOptions::default().non_orth_tolerance * 25.0;
    assert!(err < 3.0 * tol, "{err} (tolerance {tol} m)");
}

/// max |a − b| over the cells.
fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// The FiPy benchmark's conditions on the square tunnel mesh: 25 m on the four sides, the wall drained.
fn drained_tunnel() -> Vec<(&'static str, BoundaryCondition)> {
    ["left", "right", "top", "bottom", "tunnel"]
        .iter()
        .map(|p| {
            (
                *p,
                BoundaryCondition::FixedHead(if *p == "tunnel" { 0.0 } else { 25.0 }),
            )
        })
        .collect()
}

#[test]
fn step_tolerance_keeps_the_iteration_error_a_small_part_of_the_time_error() {
    // the FiPy benchmark's problem on a coarser mesh of the same square (43° skew at the corners)
    let m = square_with_tunnel(0.05, 0.01, 20, 64, RingPlacement::FaceCentresOnCircle).unwrap();
    let n = m.n_cells();
    let bcs = drained_tunnel();
    let run = |step_tolerance: f64, sub: usize| {
        let opts = DarcyOptions {
            step_tolerance,
            ..DarcyOptions::default()
        };
        let mut s = DarcySolver::new(m.clone(), &bcs, opts).unwrap();
        s.set_uniform_conductivity(1e-6).unwrap();
        s.set_storage(&vec![1e-4; n]).unwrap();
        s.set_head(&vec![0.0; n]).unwrap();
        let (mut heads, mut solves) = (vec![], 0);
        for _ in 0..30 {
            for _ in 0..sub {
                solves += s.step(0.005 / sub as f64).unwrap().linear_solves;
            }
            heads.push(s.head().to_vec());
        }
        (heads, solves)
    };
    let (tight, tight_solves) = run(0.0, 1);
    let (halved, _) = run(0.0, 2);
    let (relaxed, relaxed_solves) = run(DarcyOptions::default().step_tolerance, 1);
    for step in 0..30 {
        let time_error = max_abs_diff(&tight[step], &halved[step]);
        let iteration_error = max_abs_diff(&relaxed[step], &tight[step]);
        // measured on the 20,480-cell mesh: 2 % of the time error at the first step, 0.5 % at the fifth,
        // 0.07 % at the twentieth; 5 % here on every step
        assert!(
            iteration_error <= 0.05 * time_error,
            "step {}: iteration error {iteration_error:e} m against the time error {time_error:e} m",
            step + 1
        );
    }
    assert!(
        relaxed_solves < tight_solves,
        "{relaxed_solves} solves against {tight_solves}"
    );
}

#[test]
fn a_kept_factor_converges_to_the_refactored_solution_and_restores_bit_for_bit() {
    let m = square_with_tunnel(0.05, 0.01, 12, 48, RingPlacement::FaceCentresOnCircle).unwrap();
    let n = m.n_cells();
    let bcs = drained_tunnel();
    // K drifts by up to 4 % per interval in a band of cells, as damage grows near a tunnel wall
    let k_at = |i: usize| -> Vec<f64> {
        (0..n)
            .map(|c| 1e-6 * (1.0 + 0.04 * i as f64 * ((c % 7) as f64 / 6.0)))
            .collect()
    };
    let solver = |refactor_tolerance: f64| {
        // converged to the head-range tolerance (the step tolerance would stop both early, at different heads)
        let opts = DarcyOptions {
            refactor_tolerance,
            step_tolerance: 0.0,
            ..DarcyOptions::default()
        };
        let mut s = DarcySolver::new(m.clone(), &bcs, opts).unwrap();
        s.set_storage(&vec![1e-4; n]).unwrap();
        s.set_head(&vec![0.0; n]).unwrap();
        s
    };
    let (mut kept, mut fresh) = (solver(0.1), solver(0.0));
    let mut heads = vec![];
    for i in 0..4 {
        for s in [&mut kept, &mut fresh] {
            s.set_conductivity(&k_at(i)).unwrap();
            s.step(0.005).unwrap();
        }
        heads.push(kept.head().to_vec());
        // the same solution to the corrector tolerance (1e-6 of the 25 m range, a few sweeps' worth)
        let d = max_abs_diff(kept.head(), fresh.head());
        assert!(d < 5e-5, "interval {i}: kept and refactored differ by {d:e} m");
    }
    // K went from 1 to 1.12: within 10 % until the last interval, so one factorisation served three
    assert_eq!(
        kept.factorisation_counts().1,
        2,
        "numeric factorisations with the factor kept"
    );
    assert_eq!(fresh.factorisation_counts().1, 4);
    // a resumed solver: the head and the factor's origin of interval 2, then interval 3 again, to the bit
    let (kf, dtf) = {
        let mut again = solver(0.1);
        for i in 0..3 {
            again.set_conductivity(&k_at(i)).unwrap();
            again.step(0.005).unwrap();
        }
        assert_eq!(again.head(), heads[2].as_slice());
        let (k, dt) = again.factor_origin();
        (k.to_vec(), dt)
    };
    assert_eq!(dtf, Some(0.005));
    let mut resumed = solver(0.1);
    resumed.set_head(&heads[2]).unwrap();
    resumed.set_conductivity(&k_at(2)).unwrap();
    resumed.restore_factor(&kf, dtf).unwrap();
    resumed.set_conductivity(&k_at(3)).unwrap();
    resumed.step(0.005).unwrap();
    assert_eq!(resumed.head(), heads[3].as_slice(), "resumed interval 3");
    assert!(
        resumed.restore_factor(&kf[1..], dtf).is_err(),
        "a factor K of the wrong length"
    );
}

#[test]
fn a_kept_factor_converges_on_an_orthogonal_mesh_too() {
    // no non-orthogonal correction to sweep for: the kept factor's defect correction still has to converge
    let m = rectangle(1.0, 1.0, 12, 12).unwrap();
    let n = m.n_cells();
    let bcs = [
        ("left", BoundaryCondition::FixedHead(10.0)),
        ("right", BoundaryCondition::FixedHead(0.0)),
        ("top", BoundaryCondition::NoFlux),
        ("bottom", BoundaryCondition::NoFlux),
    ];
    let k1: Vec<f64> = (0..n).map(|c| 1e-5 * (1.0 + 0.05 * (c % 3) as f64)).collect();
    let mut kept = DarcySolver::new(m.clone(), &bcs, DarcyOptions::default()).unwrap();
    kept.set_conductivity(&vec![1e-5; n]).unwrap();
    kept.solve_steady().unwrap();
    kept.set_conductivity(&k1).unwrap();
    let report = kept.solve_steady().unwrap();
    assert_eq!(kept.factorisation_counts().1, 1, "the factor was kept");
    assert!(report.linear_solves > 1, "defect-correction sweeps ran");
    let mut fresh = DarcySolver::new(m, &bcs, DarcyOptions::default()).unwrap();
    fresh.set_conductivity(&k1).unwrap();
    fresh.solve_steady().unwrap();
    let d = max_abs_diff(kept.head(), fresh.head());
    assert!(
        d < 1e-4,
        "kept and fresh factors differ by {d:e} m (tolerance 1e-6 of 10 m, a few sweeps' worth)"
    );
}

#[test]
fn a_first_steady_solve_corrects_from_the_initial_head_as_laplacianfoam_does() {
    // laplacianFoam's first non-orthogonal correction comes from the gradient of the initial field with its boundary
    // values. A new solver had a zero gradient until a head was set, so its first steady solve on a non-orthogonal
    // mesh was corrected from nothing: 1.8e-3 of the range off laplacianFoam on tetrahedra (openfoam-thiem-3d).
    let bcs = drained_tunnel();
    let mesh = square_with_tunnel(10.0, 1.0, 12, 24, RingPlacement::VerticesOnCircle).unwrap();
    let opts = DarcyOptions {
        n_non_orth_correctors: 0,
        ..DarcyOptions::openfoam()
    };
    let mut fresh = DarcySolver::new(mesh.clone(), &bcs, opts).unwrap();
    let mut set = DarcySolver::new(mesh, &bcs, opts).unwrap();
    set.set_head(&vec![0.0; set.mesh().n_cells()]).unwrap();
    fresh.solve_steady().unwrap();
    set.solve_steady().unwrap();
    assert_eq!(fresh.head(), set.head());
}

/// The study's square with its tunnel extruded into layers (non-orthogonal hexahedra), a K that varies by cell and
/// a storage term: PCG/DIC (the Krylov solver `Auto` turns to when the factor would not fit) solves it as the
/// supernodal factor does, steady and transient, with the same correctors; `Auto` stays direct at this size.
#[test]
fn pcg_solves_a_3d_mesh_as_the_direct_factor_does_steady_and_transient() {
    let mesh =
        crate::mesh::square_with_tunnel_3d(10.0, 1.0, 10, 32, RingPlacement::FaceCentresOnCircle, 4.0, 4).unwrap();
    let n = mesh.n_cells();
    let mut bcs = drained_tunnel();
    bcs.push(("back", BoundaryCondition::NoFlux));
    bcs.push(("front", BoundaryCondition::FixedFlux(1e-7)));
    let k: Vec<f64> = (0..n)
        .map(|c| 1e-6 * (1.0 + 9.0 * ((c * 37) % 17) as f64 / 16.0))
        .collect();
    let solver = |kind: LinearSolver| {
        let opts = DarcyOptions {
            linear_solver: kind,
            ..DarcyOptions::default()
        };
        let mut s = DarcySolver::new(mesh.clone(), &bcs, opts).unwrap();
        s.set_conductivity(&k).unwrap();
        s
    };
    let (mut direct, mut krylov) = (solver(LinearSolver::Auto), solver(LinearSolver::Pcg));
    direct.solve_steady().unwrap();
    krylov.solve_steady().unwrap();
    assert_eq!(direct.linear_solver_used(), Some(LinearSolver::Supernodal));
    assert_eq!(krylov.linear_solver_used(), Some(LinearSolver::Pcg));
    let err = max_abs_diff(direct.head(), krylov.head());
    assert!(err < 1e-9 * 25.0, "steady: {err} m");
    let (qd, qk) = (
        direct.patch_outflow("tunnel").unwrap(),
        krylov.patch_outflow("tunnel").unwrap(),
    );
    assert!((qd - qk).abs() < 1e-9 * qd.abs(), "tunnel inflow {qd} vs {qk}");
    for s in [&mut direct, &mut krylov] {
        s.set_storage(&vec![1e-4; n]).unwrap();
        s.set_head(&vec![0.0; n]).unwrap();
        for _ in 0..3 {
            s.step(0.5).unwrap();
        }
    }
    let err = max_abs_diff(direct.head(), krylov.head());
    assert!(err < 1e-9 * 25.0, "transient: {err} m");
}

/// `Auto` in 3D keeps the supernodal factor while its values fit the limit and turns to PCG beyond it (the
/// limit's size is measured by the symbolic factorisation alone); in the plane it is the simplicial factor.
#[test]
fn auto_turns_to_pcg_where_the_direct_factor_would_not_fit() {
    let mesh = crate::mesh::box_mesh(1.0, 1.0, 1.0, 6, 6, 6).unwrap();
    let bcs: Vec<(&str, BoundaryCondition)> = vec![
        ("left", BoundaryCondition::FixedHead(1.0)),
        ("right", BoundaryCondition::FixedHead(0.0)),
        ("bottom", BoundaryCondition::NoFlux),
        ("top", BoundaryCondition::NoFlux),
        ("back", BoundaryCondition::NoFlux),
        ("front", BoundaryCondition::NoFlux),
    ];
    let s = DarcySolver::new(mesh, &bcs, DarcyOptions::default()).unwrap();
    let (offsets, rows) = (&s.pattern_offsets, &s.pattern_rows);
    let n = offsets.len() - 1;
    let fits = Factor::symbolic(LinearSolver::Auto, 3, n, offsets, rows, DIRECT_LIMIT_BYTES).unwrap();
    assert_eq!(fits.kind(), LinearSolver::Supernodal);
    let needed = 8 * fits.nnz();
    let over = Factor::symbolic(LinearSolver::Auto, 3, n, offsets, rows, needed - 1).unwrap();
    assert_eq!(over.kind(), LinearSolver::Pcg);
    let at = Factor::symbolic(LinearSolver::Auto, 3, n, offsets, rows, needed).unwrap();
    assert_eq!(at.kind(), LinearSolver::Supernodal);
    let plane = Factor::symbolic(LinearSolver::Auto, 2, n, offsets, rows, 0).unwrap();
    assert_eq!(plane.kind(), LinearSolver::Simplicial);
}
