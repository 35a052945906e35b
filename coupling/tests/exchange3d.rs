//! The exchange in 3D (issue 17 item 3): spheres in hexahedra, warped hexahedra and Gmsh tetrahedra.
//!
//! * point location: every cell centre found in its own cell; random points in a block of warped cells (its
//!   interior points moved, its faces no longer plane) are found in a cell every time, and the share of points
//!   each cell receives matches its volume — the cells' tetrahedra fill the block without gaps or overlaps;
//! * `divided` (CFDEM's 29 points) and `centre`: the porosity of a simple cubic packing, 1 − π/6, in cells of
//!   whole lattice periods, to round-off; the solid volume conserved to round-off on any mesh (points outside the
//!   mesh go to the centre's cell, as CFDEM does); `Us` the solid-weighted velocity; damage per cell;
//! * the forces: the summed seepage force −∫∇p dV over the packed block; CFDEM's `Ksl` summed over the cells
//!   equal to the particles' drag coefficients;
//! * the same bits for 1 and 2 threads.

mod common;

use common::data;
use coupling::exchange::{
    map_particles, map_particles_with, momentum_exchange, particle_forces, particle_forces_with, CellFields,
    ExchangeGeometry, ForceInputs, ForceModel, Locator, MapState, ParticleView, VoidFraction,
};
use coupling::mesh::gmsh::read_msh_3d;
use coupling::mesh::{box_mesh, Mesh3, Vec3};
use std::f64::consts::PI;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// n³ spheres of radius r on a simple cubic lattice of spacing 2r from the origin (ε = 1 − π/6).
fn cubic_packing(n: usize, r: f64) -> Vec<Vec3> {
    let mut pos = Vec::with_capacity(n * n * n);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                pos.push(Vec3::new((2 * i + 1) as f64, (2 * j + 1) as f64, (2 * k + 1) as f64) * r);
            }
        }
    }
    pos
}

struct Particles {
    pos: Vec<Vec3>,
    radius: Vec<f64>,
    vel: Vec<Vec3>,
    bonds0: Vec<u32>,
    bonds: Vec<u32>,
}

impl Particles {
    fn view(&self) -> ParticleView<'_, Vec3> {
        ParticleView {
            pos: &self.pos,
            radius: &self.radius,
            vel: &self.vel,
            bonds0: &self.bonds0,
            bonds: &self.bonds,
        }
    }
}

/// A jittered cubic packing over [0, l]³ with radii from 0.8 to 1 of r, velocities linear in position, every
/// seventh particle with two of its six bonds broken.
fn jittered(n: usize, l: f64, seed: u64) -> Particles {
    let r = l / (2 * n) as f64;
    let mut rng = Lcg(seed);
    let mut pos = cubic_packing(n, r);
    for p in &mut pos {
        *p += Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * (0.3 * r);
    }
    let radius = (0..pos.len()).map(|_| r * (0.8 + 0.2 * rng.next())).collect();
    let vel = pos.iter().map(|p| Vec3::new(p.y, -2.0 * p.x, 0.5 + p.z)).collect();
    let bonds0 = vec![6; pos.len()];
    let bonds = (0..pos.len()).map(|k| if k % 7 == 0 { 4 } else { 6 }).collect();
    Particles {
        pos,
        radius,
        vel,
        bonds0,
        bonds,
    }
}

fn tet_block() -> Mesh3 {
    read_msh_3d(&data("gmsh_4.8.4_3d/block_41.msh")).unwrap()
}

/// A box of n³ hexahedra whose interior points are moved by up to ±`amp` of a cell: its faces are warped (not
/// plane), so its cells are located by their tetrahedra; the box's outer faces stay plane.
fn warped_box(n: usize, amp: f64) -> Mesh3 {
    let m = box_mesh(1.0, 1.0, 1.0, n, n, n).unwrap();
    let h = 1.0 / n as f64;
    let mut rng = Lcg(7);
    let points: Vec<Vec3> = m
        .points
        .iter()
        .map(|p| {
            let inner = (0..3).all(|i| p[i] > 1e-9 && p[i] < 1.0 - 1e-9);
            let d = Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * (2.0 * amp * h);
            if inner {
                p + d
            } else {
                *p
            }
        })
        .collect();
    let faces: Vec<Vec<usize>> = (0..m.n_faces()).map(|f| m.face(f).to_vec()).collect();
    Mesh3::new(
        points,
        &faces,
        m.owner.clone(),
        m.neighbour.clone(),
        m.patches.clone(),
        m.n_cells(),
    )
    .unwrap()
}

#[test]
fn every_cell_centre_is_found_in_its_own_cell_3d() {
    for mesh in [
        box_mesh(0.3, 0.2, 0.1, 6, 4, 3).unwrap(),
        warped_box(5, 0.2),
        tet_block(),
    ] {
        let loc = Locator::new(&mesh);
        for c in 0..mesh.n_cells() {
            assert_eq!(loc.locate(mesh.cell_centres[c]), Some(c), "cell {c}");
        }
        assert_eq!(loc.locate(Vec3::new(10.0, 10.0, 10.0)), None);
    }
}

/// Random points in the warped box: each found in a cell that holds it; the number each cell receives over the
/// total against its share of the volume (200,000 points, 125 cells: ±4 standard deviations).
#[test]
fn warped_cells_fill_the_box_without_gaps_and_receive_their_volume_share() {
    let mesh = warped_box(5, 0.2);
    let loc = Locator::new(&mesh);
    let n = 200_000;
    let mut count = vec![0usize; mesh.n_cells()];
    let mut rng = Lcg(99);
    let mut hint = coupling::exchange::NO_CELL;
    for _ in 0..n {
        let p = Vec3::new(rng.next(), rng.next(), rng.next());
        let c = loc.locate_from(p, hint);
        assert_ne!(c, coupling::exchange::NO_CELL, "{p:?} found in no cell");
        assert!(loc.inside(c as usize, p));
        count[c as usize] += 1;
        hint = c;
    }
    for (c, (&hits, &share)) in count.iter().zip(&mesh.cell_volumes).enumerate() {
        let sd = (share * (1.0 - share) / n as f64).sqrt();
        let got = hits as f64 / n as f64;
        assert!(
            (got - share).abs() < 4.0 * sd,
            "cell {c}: {got} of the points, {share} of the volume"
        );
    }
    // the warped cells are located by their tetrahedra, not their (curved) faces' planes
    assert!(mesh.non_orthogonality_deg().iter().any(|a| *a > 5.0));
}

/// CFDEM's 29 points: its two radii, equal shares, the points' centroid at the centre; the counts a dimension
/// does not take are refused with the counts it does.
#[test]
fn divided_has_cfdem_s_29_points_and_refuses_other_counts() {
    let pts = Mesh3::divided_points(29).unwrap();
    assert_eq!(pts.len(), 29);
    let (r1, r2) = ((1.0f64 / 29.0).cbrt(), (15.0f64 / 29.0).cbrt());
    let inner = 0.75 * (r2.powi(4) - r1.powi(4)) / (r2.powi(3) - r1.powi(3));
    let outer = 0.75 * (1.0 - r2.powi(4)) / (1.0 - r2.powi(3));
    assert_eq!(pts.iter().filter(|(_, f)| (*f - inner).abs() < 1e-15).count(), 14);
    assert_eq!(pts.iter().filter(|(_, f)| (*f - outer).abs() < 1e-15).count(), 14);
    let centroid: Vec3 = pts.iter().map(|(d, f)| d * *f).sum();
    assert!(centroid.norm() < 1e-15);
    for (d, _) in &pts[1..] {
        assert!((d.norm() - 1.0).abs() < 1e-15);
    }
    // the points' second moment against the ball's, ⟨r²⟩ = 3/5 (CFDEM's radii are centroids, not r.m.s.)
    let m2: f64 = pts.iter().map(|(_, f)| f * f).sum::<f64>() / 29.0;
    assert!((m2 - 0.6).abs() < 0.02 * 0.6, "{m2}");
    for bad in [0, 2, 19, 30] {
        let e = Mesh3::divided_points(bad).unwrap_err();
        assert!(e.contains("1 + 14n") && e.contains(&bad.to_string()), "{e}");
    }
    assert_eq!(Mesh3::divided_points(15).unwrap().len(), 15);
    assert_eq!(Mesh3::divided_points(1).unwrap().len(), 1);
}

fn map(mesh: &Mesh3, model: &VoidFraction, p: &Particles) -> CellFields<Vec3> {
    map_particles(mesh, &Locator::new(mesh), model, p.view(), None).unwrap()
}

/// 40³ spheres in 4³ cells of 10 lattice periods: `centre` and `divided` give 1 − π/6 in every cell to
/// round-off (no sphere crosses a face of these cells); `Us` a uniform velocity; damage 1/12 (every other particle
/// lost one of its six bonds).
#[test]
fn a_cubic_packing_has_the_porosity_of_the_lattice_3d() {
    let r = 1e-3;
    let n = 40;
    let pos = cubic_packing(n, r);
    let np = pos.len();
    let p = Particles {
        pos,
        radius: vec![r; np],
        vel: vec![Vec3::new(1.0, -2.0, 0.5); np],
        bonds0: vec![6; np],
        bonds: (0..np).map(|k| if k % 2 == 0 { 5 } else { 6 }).collect(),
    };
    let mesh = box_mesh(0.08, 0.08, 0.08, 4, 4, 4).unwrap();
    let want = 1.0 - PI / 6.0;
    for model in [VoidFraction::Centre, VoidFraction::Divided { points: None }] {
        let f = map(&mesh, &model, &p);
        for c in 0..mesh.n_cells() {
            assert!(
                (f.porosity[c] - want).abs() < 1e-12,
                "{model:?} cell {c}: {}",
                f.porosity[c]
            );
            assert!((f.us[c] - Vec3::new(1.0, -2.0, 0.5)).norm() < 1e-12);
            // every other particle lost one of its six bonds: D = 1/12
            assert!((f.damage[c] - 1.0 / 12.0).abs() < 1e-12, "{}", f.damage[c]);
        }
    }
}

/// On meshes whose cells cut the particles anywhere (tetrahedra, warped hexahedra), every particle centred in
/// the mesh puts its whole volume in (Σ (1 − ε) V = Σ V_p to round-off), and `Us` is the solid-weighted mean:
/// Σ Us (1 − ε) V = Σ v V_p.
#[test]
fn divided_conserves_the_solid_and_its_momentum_on_any_mesh() {
    for (mesh, p) in [
        (warped_box(6, 0.2), jittered(24, 1.0, 3)),
        (tet_block(), block_packing()),
    ] {
        let loc = Locator::new(&mesh);
        let inside: Vec<usize> = (0..p.pos.len()).filter(|&k| loc.locate(p.pos[k]).is_some()).collect();
        assert!(inside.len() > 1000);
        let solid: f64 = inside.iter().map(|&k| Mesh3::particle_volume(p.radius[k])).sum();
        let momentum: Vec3 = inside
            .iter()
            .map(|&k| p.vel[k] * Mesh3::particle_volume(p.radius[k]))
            .sum();
        for model in [
            VoidFraction::Divided { points: None },
            VoidFraction::Divided { points: Some(15) },
            VoidFraction::Centre,
        ] {
            let f = map(&mesh, &model, &p);
            let got: f64 = (0..mesh.n_cells())
                .map(|c| (1.0 - f.porosity[c]) * mesh.cell_volumes[c])
                .sum();
            assert!(((got - solid) / solid).abs() < 1e-12, "{model:?}: {got} vs {solid}");
            let mom: Vec3 = (0..mesh.n_cells())
                .map(|c| f.us[c] * ((1.0 - f.porosity[c]) * mesh.cell_volumes[c]))
                .sum();
            assert!(
                (mom - momentum).norm() < 1e-10 * momentum.norm(),
                "{model:?}: {mom} vs {momentum}"
            );
        }
    }
}

/// Spheres over the Gmsh block (its bounding box, the tunnel's hole included: the particles centred in the hole
/// or outside count in no cell).
fn block_packing() -> Particles {
    let mesh = tet_block();
    let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    for p in &mesh.points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let n = 20;
    let mut p = jittered(n, 1.0, 11);
    let ext = hi - lo;
    for x in &mut p.pos {
        *x = lo + x.component_mul(&ext);
    }
    let scale = ext.min();
    for r in &mut p.radius {
        *r *= scale;
    }
    p
}

/// Under a uniform head gradient the summed seepage force is −∇p × (solid volume)/(1 − ε) = −∫∇p dV over the
/// cells the packing fills (the centre model, cells of whole lattice periods).
#[test]
fn summed_seepage_force_is_the_pressure_gradient_over_the_block_3d() {
    let r = 1e-3;
    let pos = cubic_packing(20, r);
    let np = pos.len();
    let p = Particles {
        pos,
        radius: vec![r; np],
        vel: vec![Vec3::zeros(); np],
        bonds0: vec![0; np],
        bonds: vec![0; np],
    };
    let mesh = box_mesh(0.04, 0.04, 0.04, 4, 4, 4).unwrap();
    let loc = Locator::new(&mesh);
    for model in [VoidFraction::Centre, VoidFraction::Divided { points: None }] {
        let cells = map_particles(&mesh, &loc, &model, p.view(), None).unwrap();
        let gh = vec![Vec3::new(0.3, -0.1, 0.2); mesh.n_cells()];
        let q = vec![Vec3::zeros(); mesh.n_cells()];
        let fin = ForceInputs {
            rho: 1000.0,
            mu: 1e-3,
            g: 9.81,
            grad_h: &gh,
            darcy: &q,
            porosity: &cells.porosity,
            eps_min: 0.05,
            eps_max: 0.95,
        };
        let f = particle_forces(&mesh, &loc, &ForceModel::Seepage, p.view(), fin);
        let total: Vec3 = f.iter().sum();
        let want = -Vec3::new(0.3, -0.1, 0.2) * (1000.0 * 9.81 * mesh.total_volume());
        assert!(
            (total - want).norm() < 1e-12 * want.norm(),
            "{model:?}: {total} vs {want}"
        );
    }
}

/// CFDEM's Ksl: the drag coefficients spread over the cells by the same shares as the volume, so Σ Ksl V over
/// the cells is Σ β V_p over the particles; each force is its coefficient times the relative velocity.
#[test]
fn ksl_sums_the_particles_drag_coefficients() {
    let mesh = tet_block();
    let mut p = block_packing();
    p.vel.iter_mut().for_each(|v| *v = Vec3::zeros());
    let loc = Locator::new(&mesh);
    let mut state = MapState::default();
    let model = VoidFraction::Divided { points: None };
    let cells = map_particles_with(&mesh, &loc, &model, p.view(), None, &mut state).unwrap();
    let q: Vec<Vec3> = (0..mesh.n_cells())
        .map(|c| Vec3::new(1e-3, 0.0, -2e-3) * (1.0 + c as f64 * 1e-4))
        .collect();
    let gh = vec![Vec3::zeros(); mesh.n_cells()];
    for force in [ForceModel::ErgunWenYu, ForceModel::KochHill, ForceModel::DiFelice] {
        let fin = ForceInputs {
            rho: 1000.0,
            mu: 1e-3,
            g: 9.81,
            grad_h: &gh,
            darcy: &q,
            porosity: &cells.porosity,
            eps_min: 0.05,
            eps_max: 0.95,
        };
        let mut hints = vec![];
        let fc = particle_forces_with(&mesh, &loc, &force, p.view(), fin, &mut hints);
        let coef: Vec<f64> = fc.iter().map(|(_, b)| *b).collect();
        let ksl = momentum_exchange(&mesh, &state, &coef);
        let got: f64 = ksl.iter().zip(&mesh.cell_volumes).map(|(k, v)| k * v).sum();
        let want: f64 = coef.iter().sum();
        assert!(
            want > 0.0 && ((got - want) / want).abs() < 1e-12,
            "{force:?}: {got} vs {want}"
        );
        // the force is the coefficient times the relative velocity (the particles are at rest here: U_r = q/ε)
        for (k, (f, b)) in fc.iter().enumerate() {
            if *b > 0.0 {
                let c = hints[k] as usize;
                assert!(
                    (f / *b).norm() > 0.0 && f.normalize().dot(&q[c].normalize()) > 0.99,
                    "particle {k}"
                );
            }
        }
    }
}

/// The mapping and the forces on the tetrahedra give the same bits with 1 and 2 threads.
#[test]
fn the_3d_exchange_is_the_same_for_1_and_2_threads() {
    let mesh = tet_block();
    let p = block_packing();
    let run = || {
        let loc = Locator::new(&mesh);
        let mut state = MapState::default();
        let cells = map_particles_with(
            &mesh,
            &loc,
            &VoidFraction::Divided { points: None },
            p.view(),
            None,
            &mut state,
        )
        .unwrap();
        let q: Vec<Vec3> = (0..mesh.n_cells())
            .map(|c| Vec3::new(1e-3, 2e-4 * (c % 7) as f64, -2e-3))
            .collect();
        let fin = ForceInputs {
            rho: 1000.0,
            mu: 1e-3,
            g: 9.81,
            grad_h: &q,
            darcy: &q,
            porosity: &cells.porosity,
            eps_min: 0.05,
            eps_max: 0.95,
        };
        let fc = particle_forces_with(&mesh, &loc, &ForceModel::DiFelice, p.view(), fin, &mut vec![]);
        let coef: Vec<f64> = fc.iter().map(|(_, b)| *b).collect();
        (
            cells.porosity,
            cells.us,
            cells.damage,
            fc,
            momentum_exchange(&mesh, &state, &coef),
        )
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(run);
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(run);
    assert!(one == two);
}

/// The circle model is the plane study's measurement circle: a 3D mesh refuses it by name.
#[test]
fn a_3d_mesh_refuses_the_circle_model() {
    let mesh = box_mesh(0.04, 0.04, 0.04, 2, 2, 2).unwrap();
    let p = jittered(4, 0.04, 1);
    let e = map_particles(
        &mesh,
        &Locator::new(&mesh),
        &VoidFraction::Circle { radius: 0.01 },
        p.view(),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("circle") && e.contains("divided"), "{e}");
    let e = map_particles(
        &mesh,
        &Locator::new(&mesh),
        &VoidFraction::Divided { points: Some(19) },
        p.view(),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("fluid.void_fraction") && e.contains("1 + 14n"), "{e}");
}

/// `divided` looks for each satellite point first in its cell of the last mapping: a mapping after the particles
/// moved, from the kept state, is the same to the bit as one from a fresh state (warped cells, tested by their
/// tetrahedra; particles moved across cells, some satellites leaving the box).
#[test]
fn divided_from_the_last_mappings_satellite_cells_is_the_fresh_mapping() {
    let mesh = warped_box(8, 0.25);
    let loc = Locator::new(&mesh);
    let model = VoidFraction::Divided { points: None };
    let mut p = jittered(12, 1.0, 3);
    let mut kept = MapState::default();
    map_particles_with(&mesh, &loc, &model, p.view(), None, &mut kept).unwrap();
    assert!(kept.satellite_cells.iter().any(|&c| c != coupling::exchange::NO_CELL));
    let mut rng = Lcg(11);
    for _ in 0..3 {
        for x in &mut p.pos {
            *x += Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * 0.05;
        }
        let a = map_particles_with(&mesh, &loc, &model, p.view(), None, &mut kept).unwrap();
        let b = map_particles_with(&mesh, &loc, &model, p.view(), None, &mut MapState::default()).unwrap();
        assert_eq!(a.porosity, b.porosity);
        assert_eq!(a.damage, b.damage);
        assert_eq!(a.us, b.us);
    }
}
