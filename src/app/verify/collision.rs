//! `collision-hooke`, `collision-hertz`: head-on pairs of spheres (3D) and of discs (2D) with LIGGGHTS' styles.
//! Restitution = separation speed / approach speed against coefficientRestitution; contact duration against the
//! closed forms (hooke: π/√(k_n/m* − (γ_n/2m*)²); hertz, undamped: 2.87 (m*²/(R* Y*² v))^(1/5)).

use super::{Check, Report};
use crate::dem::contact::granular::GranularParams;
use crate::dem::contact::{hertz, hooke, ContactModel};
use crate::dem::math::{Dim, VecN, D2, D3};
use crate::dem::particles::{MassConvention, Particles};
use crate::dem::world::{Params, Timestep, World};

pub fn material(e: f64) -> GranularParams {
    GranularParams {
        youngsModulus: 5e6,
        poissonsRatio: 0.3,
        coefficientRestitution: e,
        coefficientFriction: 0.5,
        characteristicVelocity: 1.0,
        coefficientRollingFriction: 0.0,
        tangential_damping: true,
        limit_force: false,
        kt_to_kn_user: false,
        derived: [0.0; 3],
    }
}

/// Collide two equal particles head-on at relative speed `v`; returns (restitution, contact duration, m*, R*).
pub fn collide<D: Dim>(model: ContactModel, v: f64, dt: f64) -> (f64, f64, f64, f64) {
    let r = 1e-3;
    let mut p = Particles::<D>::default();
    let mut x = D::V::zero();
    p.push(x, r, 2500.0, MassConvention::Disc);
    x.set(0, 2.0 * r + 1e-6);
    p.push(x, r, 2500.0, MassConvention::Disc);
    p.vel[0].set(0, 0.5 * v);
    p.vel[1].set(0, -0.5 * v);
    let m_eff = 0.5 * p.mass[0];
    let params = Params {
        gravity: D::V::zero(),
        local_damping: 0.0,
        mass_convention: MassConvention::Disc,
        timestep: Timestep::Fixed(dt),
    };
    let mut w = World::new(p, model, params, 1);
    w.set_skin(0.1 * r);
    w.prime();
    let (mut t_in, mut t_out) = (None, None);
    for _ in 0..10_000_000 {
        w.cycle();
        let gap = (w.particles.pos[1] - w.particles.pos[0]).norm() - 2.0 * r;
        if gap < 0.0 && t_in.is_none() {
            // linear interpolation of the crossing inside the last step
            let vrel = (w.particles.vel[1] - w.particles.vel[0]).get(0);
            t_in = Some(w.time + gap / vrel);
        }
        if gap >= 0.0 && t_in.is_some() {
            let vrel = (w.particles.vel[1] - w.particles.vel[0]).get(0);
            t_out = Some(w.time - gap / vrel);
            break;
        }
    }
    let vrel = (w.particles.vel[1] - w.particles.vel[0]).get(0);
    let e = vrel / v;
    let tc = t_out.expect("contact did not end") - t_in.expect("no contact");
    (e, tc, m_eff, 0.5 * r)
}

fn push(checks: &mut Vec<Check>, metric: String, got: f64, want: f64, tol: f64) {
    checks.push(Check::relative(metric, got, want, tol));
}

pub fn hooke_report() -> Report {
    let mut checks = vec![];
    for e in [0.3, 0.5, 0.9] {
        let g = material(e);
        for dim in [2, 3] {
            let (m_eff, r_eff) = if dim == 3 {
                (0.5 * 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9, 0.5e-3)
            } else {
                (0.5 * 2500.0 * std::f64::consts::PI * 1e-6, 0.5e-3)
            };
            let [kn, _, gn, _] = hooke::coefficients(&g, r_eff, m_eff);
            let w0 = kn / m_eff - (gn / (2.0 * m_eff)).powi(2);
            let tc_closed = std::f64::consts::PI / w0.sqrt();
            let dt = tc_closed / 2000.0;
            let model = ContactModel::Hooke(g.clone());
            let (er, tc, _, _) = if dim == 3 {
                collide::<D3>(model, 1.0, dt)
            } else {
                collide::<D2>(model, 1.0, dt)
            };
            push(&mut checks, format!("{dim}D e={e}: restitution"), er, e, 0.005);
            push(
                &mut checks,
                format!("{dim}D e={e}: contact duration"),
                tc,
                tc_closed,
                0.02,
            );
        }
    }
    Report::new("collision-hooke", checks)
}

pub fn hertz_report() -> Report {
    let mut checks = vec![];
    for dim in [2, 3] {
        // Undamped: the Hertz duration closed form.
        let g = material(1.0);
        let v = 1.0;
        let (m_eff, r_eff) = if dim == 3 {
            (0.5 * 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9, 0.5e-3)
        } else {
            (0.5 * 2500.0 * std::f64::consts::PI * 1e-6, 0.5e-3)
        };
        let tc_closed = hertz::contact_time(&g, r_eff, m_eff, v);
        let dt = tc_closed / 4000.0;
        let run = |g: GranularParams| {
            if dim == 3 {
                collide::<D3>(ContactModel::Hertz(g), v, dt)
            } else {
                collide::<D2>(ContactModel::Hertz(g), v, dt)
            }
        };
        let (e1, tc, _, _) = run(g);
        push(
            &mut checks,
            format!("{dim}D undamped: contact duration"),
            tc,
            tc_closed,
            0.02,
        );
        push(&mut checks, format!("{dim}D undamped: restitution"), e1, 1.0, 0.005);
        for e in [0.5, 0.9] {
            let (er, _, _, _) = run(material(e));
            push(&mut checks, format!("{dim}D e={e}: restitution"), er, e, 0.005);
        }
    }
    Report::new("collision-hertz", checks)
}
