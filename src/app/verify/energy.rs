//! `energy`: an undamped, frictionless elastic gas (LIGGGHTS `hooke` with e = 1, μ = 0) of 1,000 spheres in a
//! closed box of elastic walls, 100,000 cycles. Kinetic plus elastic contact energy is conserved by velocity
//! Verlet up to a bounded O(Δt²) oscillation: the drift |E_end − E_0|/E_0 must stay below 1e-4.

use super::{Check, Report};
use crate::dem::contact::{hooke, ContactModel};
use crate::dem::math::{Vec3, D3};
use crate::dem::particles::{MassConvention, Particles};
use crate::dem::walls::Wall;
use crate::dem::world::{Params, Timestep, World};
use rand::{Rng, SeedableRng};

pub fn gas(cycles: u64) -> (f64, f64, f64) {
    let r = 1e-3;
    let spacing = 4.0 * r;
    let n = 10;
    let mut p = Particles::<D3>::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for k in 0..n * n * n {
        let (i, j, l) = (k % n, (k / n) % n, k / (n * n));
        let x = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, l as f64 + 0.5) * spacing;
        let a = p.push(x, r, 2500.0, MassConvention::Sphere);
        p.vel[a] = Vec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
    }
    let mut g = super::collision::material(1.0);
    g.coefficientFriction = 0.0;
    let m_eff = 0.5 * p.mass[0];
    let [kn, _, _, _] = hooke::coefficients(&g, 0.5 * r, m_eff);
    let t_contact = std::f64::consts::PI * (m_eff / kn).sqrt();
    let params = Params {
        gravity: Vec3::zeros(),
        local_damping: 0.0,
        mass_convention: MassConvention::Sphere,
        timestep: Timestep::Fixed(t_contact / 100.0),
    };
    let mut w = World::new(p, ContactModel::Hooke(g), params, 1);
    w.set_skin(0.5 * r);
    let side = n as f64 * spacing;
    for a in 0..3 {
        for (is_max, v) in [(false, 0.0), (true, side)] {
            let mut pt = Vec3::zeros();
            pt[a] = v;
            let mut nr = Vec3::zeros();
            nr[a] = if is_max { -1.0 } else { 1.0 };
            w.walls.push(Wall::new(&format!("w{a}{is_max}"), pt, nr));
        }
    }
    w.prime();
    let e0 = w.particles.kinetic_energy() + w.strain_energy();
    let mut worst: f64 = 0.0;
    for k in 0..cycles {
        w.cycle();
        if k % 1000 == 999 {
            let e = w.particles.kinetic_energy() + w.strain_energy();
            worst = worst.max(((e - e0) / e0).abs());
        }
    }
    let e1 = w.particles.kinetic_energy() + w.strain_energy();
    (((e1 - e0) / e0).abs(), worst, w.contact_count() as f64)
}

pub fn report() -> Report {
    let (drift, worst, _) = gas(100_000);
    Report::new(
        "energy",
        vec![
            Check::bound(
                "relative energy drift |E_end − E_0|/E_0 after 100,000 cycles".into(),
                drift,
                1e-4,
            ),
            Check::bound(
                "largest relative energy error sampled every 1,000 cycles".into(),
                worst,
                1e-4,
            ),
        ],
    )
}
