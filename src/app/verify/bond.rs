//! `bond-tension`, `bond-shear`, `bond-bending`: two bonded particles driven kinematically (PFC `ball fix`
//! with a set velocity), in 2D (unit-thickness discs) and 3D, with unequal radii. The bond's stiffness against
//! k̄_nĀ, k̄_sĀ, k̄_nĪ, and its break against pb_ten, pb_coh − σ tan pb_fa and the moment σ̄ = pb_ten predicts.

use super::{Check, Report};
use crate::dem::contact::linear::LinearParams;
use crate::dem::contact::pbond::{section, PbondParams};
use crate::dem::contact::ContactModel;
use crate::dem::math::{Dim, VecN, D2, D3};
use crate::dem::particles::{Fixity, MassConvention, Particles};
use crate::dem::world::{Params, Timestep, World};

const RI: f64 = 0.2e-3;
const RJ: f64 = 0.15e-3;
const DT: f64 = 1e-8;

/// The study's Table 1 micro-parameters.
pub fn table1(mcf: f64) -> ContactModel {
    ContactModel::LinearPbond(
        LinearParams {
            emod: 2e9,
            kratio: 1.5,
            kn_ks: None,
            fric: 0.5,
            dp_nratio: 0.0,
            dp_sratio: 0.0,
            dp_mode: 0,
            lin_mode: 0,
        },
        PbondParams {
            pb_emod: 2e9,
            pb_kratio: 1.5,
            pb_ten: 6e6,
            pb_coh: 3e6,
            pb_fa: 40.0,
            pb_rmul: 1.0,
            pb_mcf: mcf,
            tan_fa: Default::default(),
        },
    )
}

/// Two touching particles along x, bonded, both fixed.
fn bonded_pair<D: Dim>(model: ContactModel) -> World<D> {
    let mut p = Particles::<D>::default();
    p.push(D::V::zero(), RI, 2000.0, MassConvention::Disc);
    let mut x = D::V::zero();
    x.set(0, RI + RJ);
    p.push(x, RJ, 2000.0, MassConvention::Disc);
    for f in &mut p.fixity {
        *f = Fixity {
            translation: true,
            rotation: true,
        };
    }
    let params = Params {
        gravity: D::V::zero(),
        local_damping: 0.0,
        mass_convention: MassConvention::Disc,
        timestep: Timestep::Fixed(DT),
    };
    let mut w = World::new(p, model, params, 1);
    w.set_skin(0.2 * RJ);
    assert_eq!(w.install_bonds(0.0), 1);
    w.prime();
    w
}

fn pb(model: &ContactModel) -> PbondParams {
    model.pbond().unwrap().clone()
}

/// Cycle until the bond breaks; returns the cycle count.
fn until_break<D: Dim>(w: &mut World<D>, max: usize) -> Option<usize> {
    for k in 0..max {
        w.cycle();
        if !w.cracks.is_empty() {
            return Some(k + 1);
        }
    }
    None
}

/// Pure tension. With pb_fa = 0 the bond fails in tension at pb_ten. With Table 1's pb_fa = 40° the shear
/// strength c̄ − σ tan φ̄ falls to zero at σ = c̄/tan φ̄ = 3.58 MPa < pb_ten, so PFC's criterion (and ours)
/// breaks the bond in shear there: checked too, since it decides crack types in the study.
fn tension<D: Dim>(checks: &mut Vec<Check>) {
    let mut model = table1(1.0);
    if let ContactModel::LinearPbond(_, b) = &mut model {
        b.pb_fa = 0.0;
    }
    let b = pb(&model);
    let mut w = bonded_pair::<D>(model);
    let (_, a, _, _) = section(D::N, b.pb_rmul, RJ);
    let kna = b.stiffness(RI + RJ).0 * a;
    let v = 5e-3;
    w.particles.vel[1].set(0, v);
    for _ in 0..1000 {
        w.cycle();
    }
    let stretch = (w.particles.pos[1] - w.particles.pos[0]).norm() - (RI + RJ);
    let f = w.nlist.pairs[0].state.bond.as_ref().unwrap().f_n;
    checks.push(Check::relative(
        format!("{}D normal stiffness k̄nĀ", D::N),
        -f / stretch,
        kna,
        0.001,
    ));
    until_break(&mut w, 1_000_000).expect("bond did not break");
    let stretch = (w.particles.pos[1] - w.particles.pos[0]).norm() - (RI + RJ);
    let c = &w.cracks[0];
    checks.push(Check::relative(
        format!("{}D tensile strength k̄nĀ·Δ/Ā at break vs pb_ten", D::N),
        kna * stretch / a,
        b.pb_ten,
        0.005,
    ));
    checks.push(Check::boolean(format!("{}D crack type is tensile", D::N), c.tensile));
    checks.push(Check::relative(
        format!("{}D released energy ½F²/(k̄nĀ)", D::N),
        c.energy,
        0.5 * (b.pb_ten * a).powi(2) / kna,
        0.01,
    ));
    // Table 1 as given: shear failure under pure tension at c̄/tan φ̄.
    let model = table1(1.0);
    let b = pb(&model);
    let mut w = bonded_pair::<D>(model);
    w.particles.vel[1].set(0, v);
    until_break(&mut w, 1_000_000).expect("bond did not break");
    let stretch = (w.particles.pos[1] - w.particles.pos[0]).norm() - (RI + RJ);
    checks.push(Check::relative(
        format!("{}D Table 1 (φ̄ = 40°): tensile stress at break vs c̄/tan φ̄", D::N),
        kna * stretch / a,
        b.pb_coh / b.pb_fa.to_radians().tan(),
        0.005,
    ));
    checks.push(Check::boolean(
        format!("{}D Table 1: that break is classed shear (τ̄_c ≤ 0)", D::N),
        !w.cracks[0].tensile,
    ));
}

fn shear<D: Dim>(checks: &mut Vec<Check>) {
    let model = table1(1.0);
    let b = pb(&model);
    let mut w = bonded_pair::<D>(model);
    let (_, a, _, _) = section(D::N, b.pb_rmul, RJ);
    let (kn, ks) = b.stiffness(RI + RJ);
    // Preload: compress to σ0 = 2 MPa, then hold.
    let sigma0 = 2e6;
    let push_cycles = 4000;
    let closing = sigma0 / kn / (push_cycles as f64 * DT);
    w.particles.vel[1].set(0, -closing);
    for _ in 0..push_cycles {
        w.cycle();
    }
    w.particles.vel[1].set(0, 0.0);
    let f_pre = w.nlist.pairs[0].state.bond.as_ref().unwrap().f_n;
    checks.push(Check::relative(
        format!("{}D preload σ0", D::N),
        f_pre / a,
        sigma0,
        0.001,
    ));
    let y0 = w.particles.pos[1].get(1);
    let v = 2e-2;
    w.particles.vel[1].set(1, v);
    for _ in 0..1000 {
        w.cycle();
    }
    let s = w.particles.pos[1].get(1) - y0;
    let fs = w.nlist.pairs[0].state.bond.as_ref().unwrap().f_s.norm();
    checks.push(Check::relative(
        format!("{}D shear stiffness k̄sĀ", D::N),
        fs / s,
        ks * a,
        0.001,
    ));
    until_break(&mut w, 1_000_000).expect("bond did not break");
    let s = w.particles.pos[1].get(1) - y0;
    let c = &w.cracks[0];
    let tau_c = b.pb_coh + sigma0 * b.pb_fa.to_radians().tan();
    checks.push(Check::relative(
        format!("{}D shear strength k̄s·s at break vs pb_coh − σ tan pb_fa", D::N),
        ks * s,
        tau_c,
        0.005,
    ));
    checks.push(Check::boolean(format!("{}D crack type is shear", D::N), !c.tensile));
}

fn bending<D: Dim>(checks: &mut Vec<Check>, mcf: f64) {
    let model = table1(mcf);
    let b = pb(&model);
    let mut w = bonded_pair::<D>(model);
    let (rb, _, i, _) = section(D::N, b.pb_rmul, RJ);
    let kni = b.stiffness(RI + RJ).0 * i;
    // Counter-rotate: no relative motion at the contact point, pure bending.
    let omega = 5.0;
    let axis = if D::N == 2 { 0 } else { 2 };
    w.particles.omega[0].set(axis, -omega);
    w.particles.omega[1].set(axis, omega);
    for _ in 0..1000 {
        w.cycle();
    }
    let theta = 2.0 * omega * w.time;
    let m = w.nlist.pairs[0].state.bond.as_ref().unwrap().m_b.norm();
    checks.push(Check::relative(
        format!("{}D β̄={mcf} bending stiffness k̄nĪ", D::N),
        m / theta,
        kni,
        0.001,
    ));
    until_break(&mut w, 1_000_000).expect("bond did not break");
    let theta = 2.0 * omega * w.time;
    let c = &w.cracks[0];
    checks.push(Check::relative(
        format!("{}D β̄={mcf} break moment k̄nĪ·θ vs σ̄_c Ī/(β̄R̄)", D::N),
        kni * theta,
        b.pb_ten * i / (mcf * rb),
        0.005,
    ));
    checks.push(Check::boolean(
        format!("{}D β̄={mcf} crack type is tensile", D::N),
        c.tensile,
    ));
}

pub fn tension_report() -> Report {
    let mut c = vec![];
    tension::<D2>(&mut c);
    tension::<D3>(&mut c);
    Report::new("bond-tension", c)
}

pub fn shear_report() -> Report {
    let mut c = vec![];
    shear::<D2>(&mut c);
    shear::<D3>(&mut c);
    Report::new("bond-shear", c)
}

pub fn bending_report() -> Report {
    let mut c = vec![];
    for mcf in [1.0, 0.6] {
        bending::<D2>(&mut c, mcf);
        bending::<D3>(&mut c, mcf);
    }
    Report::new("bond-bending", c)
}
