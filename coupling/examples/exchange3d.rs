//! The 3D exchange's cost per particle (issue 17 item 6): one mapping (`divided` with CFDEM's 29 points, and
//! `centre`) and one force pass (Di Felice drag, with Ksl) per call, the particles jiggled between calls as a
//! quasi-static assembly's are, each particle looked for in its cell of the last call. Spheres on a jittered cubic
//! lattice, cells of about three diameters (CFDEMcoupling's usual rule of thumb), on hexahedra with plane faces
//! (located by their face planes) and on the same box with its interior points moved (warped faces: located by
//! tetrahedra); the plane's `divided` (19 points per disc) on the same counts beside them. 1 and 2 threads.
//!     cargo run --release -p coupling --example exchange3d -- [calls] [particles per side, 3D]
use coupling::exchange::{
    map_particles_with, momentum_exchange, particle_forces_with, ExchangeMesh, ForceInputs, ForceModel, Locator,
    MapState, ParticleView, VoidFraction,
};
use coupling::mesh::{box_mesh, rectangle, FvVector, Mesh3, Vec2, Vec3};
use std::time::Instant;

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

fn warped(m: &Mesh3, amp: f64, h: f64) -> Mesh3 {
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

/// Seconds per call of the mapping by `model` and of the forces, over `calls` calls after a first one.
fn time<M: ExchangeMesh>(mesh: &M, model: &VoidFraction, pos: &mut [M::V], radius: &[f64], calls: usize) -> (f64, f64) {
    let loc = Locator::new(mesh);
    let n = pos.len();
    let vel = vec![M::V::zeros(); n];
    let b = vec![4u32; n];
    let q = vec![M::V::axis(0, 1e-3); mesh.n_cells()];
    let mut state = MapState::default();
    let mut hints = vec![];
    let (mut t_map, mut t_force) = (0.0, 0.0);
    let mut check = 0.0;
    for it in 0..=calls {
        for (k, p) in pos.iter_mut().enumerate() {
            *p += M::V::axis((k + it) % M::V::DIM, 1e-9 * (((k * 7 + it) % 5) as f64 - 2.0));
        }
        let view = ParticleView {
            pos,
            radius,
            vel: &vel,
            bonds0: &b,
            bonds: &b,
        };
        let t0 = Instant::now();
        let f = map_particles_with(mesh, &loc, model, view, None, &mut state).unwrap();
        let t1 = Instant::now();
        let fin = ForceInputs {
            rho: 1000.0,
            mu: 1e-3,
            g: 9.81,
            grad_h: &q,
            darcy: &q,
            porosity: &f.porosity,
            eps_min: 0.05,
            eps_max: 0.95,
        };
        let fc = particle_forces_with(mesh, &loc, &ForceModel::DiFelice, view, fin, &mut hints);
        let coef: Vec<f64> = fc.iter().map(|(_, b)| *b).collect();
        let ksl = momentum_exchange(mesh, &state, &coef);
        let t2 = Instant::now();
        check += f.porosity[0] + ksl[0];
        if it > 0 {
            t_map += (t1 - t0).as_secs_f64();
            t_force += (t2 - t1).as_secs_f64();
        }
    }
    assert!(check.is_finite());
    (t_map / calls as f64, t_force / calls as f64)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let calls: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let side: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(30);
    let mut rng = Lcg(1);
    // 3D: side³ spheres of diameter 1/side in the unit cube, cells of three diameters
    let d = 1.0 / side as f64;
    let mut pos3 = vec![];
    for i in 0..side {
        for j in 0..side {
            for k in 0..side {
                let x = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * d;
                pos3.push(x + Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * (0.2 * d));
            }
        }
    }
    let rad3: Vec<f64> = (0..pos3.len()).map(|_| 0.5 * d * (0.8 + 0.2 * rng.next())).collect();
    let nc = (side / 3).max(1);
    let hex = box_mesh(1.0, 1.0, 1.0, nc, nc, nc).unwrap();
    let warp = warped(&hex, 0.2, 1.0 / nc as f64);
    // 2D: the same number of discs in the unit square, cells of three diameters
    let s2 = (pos3.len() as f64).sqrt().round() as usize;
    let d2 = 1.0 / s2 as f64;
    let mut pos2 = vec![];
    for i in 0..s2 {
        for j in 0..s2 {
            let x = Vec2::new(i as f64 + 0.5, j as f64 + 0.5) * d2;
            pos2.push(x + Vec2::new(rng.next() - 0.5, rng.next() - 0.5) * (0.2 * d2));
        }
    }
    let rad2: Vec<f64> = (0..pos2.len()).map(|_| 0.5 * d2 * (0.8 + 0.2 * rng.next())).collect();
    let n2 = (s2 / 3).max(1);
    let plane = rectangle(1.0, 1.0, n2, n2).unwrap();
    println!("| case | particles | cells | threads | map (ms) | map (µs/particle) | forces + Ksl (ms) | forces (µs/particle) |");
    println!("|---|---|---|---|---|---|---|---|");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let row = |name: &str, n: usize, cells: usize, (m, f): (f64, f64)| {
                println!(
                    "| {name} | {n} | {cells} | {threads} | {:.2} | {:.3} | {:.2} | {:.3} |",
                    1e3 * m,
                    1e6 * m / n as f64,
                    1e3 * f,
                    1e6 * f / n as f64
                );
            };
            let divided = VoidFraction::Divided { points: None };
            let n3 = pos3.len();
            row(
                "3D hexahedra, divided (29)",
                n3,
                hex.n_cells(),
                time(&hex, &divided, &mut pos3.clone(), &rad3, calls),
            );
            row(
                "3D hexahedra, centre",
                n3,
                hex.n_cells(),
                time(&hex, &VoidFraction::Centre, &mut pos3.clone(), &rad3, calls),
            );
            row(
                "3D warped hexahedra (tetrahedra), divided (29)",
                n3,
                warp.n_cells(),
                time(&warp, &divided, &mut pos3.clone(), &rad3, calls),
            );
            row(
                "3D warped hexahedra (tetrahedra), centre",
                n3,
                warp.n_cells(),
                time(&warp, &VoidFraction::Centre, &mut pos3.clone(), &rad3, calls),
            );
            row(
                "plane quadrilaterals, divided (19)",
                pos2.len(),
                plane.n_cells(),
                time(&plane, &divided, &mut pos2.clone(), &rad2, calls),
            );
        });
    }
}
