//! Damage and permeability per cell from a bonded 3D assembly (issue 17 item 3): a cube of spheres on a simple
//! cubic lattice, bonded with PFC3D's parallel bond (the study's Table 1), pulled apart along z until bonds break,
//! then mapped onto a box of hexahedra by the 3D exchange. Checked against the engine's own record of the
//! breaks: every broken bond is counted at both its particles (Σ over cells of installed − intact = 2 × cracks),
//! the cells with damage are exactly those holding a broken bond's particle, and the permeability of each cell
//! carries the damage factor exp(βD) of the study's law.

use coupling::exchange::{map_particles, Locator, ParticleView, VoidFraction};
use coupling::mesh::{box_mesh, Vec3};
use coupling::KozenyCarman;
use seepdem::app::verify::bond::table1;
use seepdem::dem::math::D3;
use seepdem::dem::particles::{Fixity, MassConvention, Particles};
use seepdem::dem::world::{Params, Timestep, World};
use std::collections::HashMap;

#[test]
fn damage_per_cell_counts_the_broken_bonds_of_a_bonded_3d_block() {
    let (n, r) = (8usize, 0.5e-3);
    let mut p = Particles::<D3>::default();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let x = Vec3::new((2 * i + 1) as f64, (2 * j + 1) as f64, (2 * k + 1) as f64) * r;
                p.push(x, r, 2650.0, MassConvention::Sphere);
            }
        }
    }
    let side = 2.0 * r * n as f64;
    // the bottom layer held, the top layer pulled up at 0.05 m/s (PFC's `ball fix` with a set velocity)
    for k in 0..p.len() {
        let z = p.pos[k][2];
        if z < 2.0 * r || z > side - 2.0 * r {
            p.fixity[k] = Fixity {
                translation: true,
                rotation: true,
            };
            if z > side - 2.0 * r {
                p.vel[k] = Vec3::new(0.0, 0.0, 0.05);
            }
        }
    }
    let params = Params {
        gravity: Vec3::zeros(),
        local_damping: 0.7,
        mass_convention: MassConvention::Sphere,
        timestep: Timestep::Auto { safety: 0.8 },
    };
    let mut w = World::new(p, table1(1.0), params, 1);
    w.set_skin(0.2 * r);
    let installed = w.install_bonds(1e-9);
    // 3 n²(n − 1) lattice neighbours
    assert_eq!(installed, 3 * n * n * (n - 1));
    w.prime();
    let mut cycles = 0;
    while w.cracks.len() < 30 && cycles < 200_000 {
        w.cycle();
        cycles += 1;
    }
    let cracks = w.cracks.len();
    assert!(cracks >= 30, "{cracks} cracks after {cycles} cycles");

    let pos: Vec<Vec3> = w.particles.pos.clone();
    let vel: Vec<Vec3> = w.particles.vel.clone();
    let bonds = w.bonds_per_particle();
    let view = ParticleView {
        pos: &pos,
        radius: &w.particles.radius,
        vel: &vel,
        bonds0: &w.bonds0,
        bonds: &bonds,
    };
    // cells of 2 × 2 × 2 lattice periods, a layer of cells beyond the stretched top
    let mesh = box_mesh(side, side, side * 1.25, 4, 4, 5).unwrap();
    let loc = Locator::new(&mesh);
    let f = map_particles(&mesh, &loc, &VoidFraction::Centre, view, None).unwrap();
    let mut installed_per_cell = vec![0.0; mesh.n_cells()];
    for k in 0..pos.len() {
        installed_per_cell[loc.locate(pos[k]).expect("every particle is in the mesh")] += w.bonds0[k] as f64;
    }
    let broken: f64 = (0..mesh.n_cells()).map(|c| f.damage[c] * installed_per_cell[c]).sum();
    assert!(
        (broken - 2.0 * cracks as f64).abs() < 1e-9,
        "{broken} broken bond ends counted, {cracks} cracks"
    );
    // the cells holding a broken bond's particle, from the engine's crack records
    let index: HashMap<u32, usize> = w.particles.id.iter().enumerate().map(|(k, &id)| (id, k)).collect();
    let mut damaged = vec![false; mesh.n_cells()];
    for c in &w.cracks {
        for id in [c.id_i, c.id_j] {
            damaged[loc.locate(pos[index[&id]]).unwrap()] = true;
        }
    }
    for (c, &hit) in damaged.iter().enumerate() {
        assert_eq!(f.damage[c] > 0.0, hit, "cell {c}: D = {}", f.damage[c]);
    }
    assert!(damaged.iter().any(|d| *d) && damaged.iter().any(|d| !*d));
    // the study's law: k(ε, D) = k_KC(ε) exp(βD), cell by cell
    let kc = KozenyCarman::new(2.0 * r).with_beta(5.0);
    let fluid = coupling::Fluid::default();
    let (k, _) = kc.conductivity_field(&f.porosity, &f.damage, &fluid).unwrap();
    let undamaged = vec![0.0; mesh.n_cells()];
    let (k0, _) = kc.conductivity_field(&f.porosity, &undamaged, &fluid).unwrap();
    for c in 0..mesh.n_cells() {
        let want = (5.0 * f.damage[c]).exp();
        assert!(((k[c] / k0[c]) - want).abs() < 1e-12 * want, "cell {c}");
    }
}
