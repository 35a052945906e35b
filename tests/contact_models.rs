//! Closed-form checks of contact-model options that the named verification problems do not cover:
//! PFC linear dashpots, LIGGGHTS rolling friction (cdt), hooke's ktToKnUser, and a wall moved at a set velocity.

use seepdem::app::verify::collision::{collide, material};
use seepdem::dem::contact::granular::GranularParams;
use seepdem::dem::contact::linear::LinearParams;
use seepdem::dem::contact::{hooke, ContactModel};
use seepdem::dem::math::{Vec3, D2, D3};
use seepdem::dem::particles::{MassConvention, Particles};
use seepdem::dem::walls::Wall;
use seepdem::dem::world::{Params, Timestep, World};

/// PFC linear model with a normal dashpot of critical ratio β: e = exp(−πβ/√(1−β²)) (contact ends at zero
/// overlap, the dashpot force is not capped in dp_mode 0). Tolerance 0.5 %.
#[test]
fn linear_dashpot_gives_the_closed_form_restitution() {
    for beta in [0.05, 0.2, 0.4] {
        let model = ContactModel::Linear(LinearParams {
            emod: 1e7,
            kratio: 1.5,
            kn_ks: None,
            fric: 0.0,
            dp_nratio: beta,
            dp_sratio: 0.0,
            dp_mode: 0,
            lin_mode: 0,
        });
        let (e2, _, _, _) = collide::<D2>(model.clone(), 0.5, 1e-7);
        let (e3, _, _, _) = collide::<D3>(model, 0.5, 1e-7);
        let want = (-std::f64::consts::PI * beta / (1.0f64 - beta * beta).sqrt()).exp();
        for e in [e2, e3] {
            assert!(((e - want) / want).abs() < 0.005, "β={beta}: e={e}, closed form {want}");
        }
    }
}

/// PFC linear model in lin_mode 1 (incremental normal force) gives the same elastic bounce as lin_mode 0.
#[test]
fn linear_incremental_mode_is_elastic_like_absolute() {
    let lin = |mode| {
        ContactModel::Linear(LinearParams {
            emod: 1e7,
            kratio: 1.5,
            kn_ks: None,
            fric: 0.0,
            dp_nratio: 0.0,
            dp_sratio: 0.0,
            dp_mode: 0,
            lin_mode: mode,
        })
    };
    let (e0, t0, _, _) = collide::<D3>(lin(0), 0.5, 1e-7);
    let (e1, t1, _, _) = collide::<D3>(lin(1), 0.5, 1e-7);
    assert!((e0 - 1.0).abs() < 1e-3 && (e1 - 1.0).abs() < 1e-3, "{e0} {e1}");
    assert!(((t1 - t0) / t0).abs() < 1e-3);
}

/// PFC's `kn`/`ks` given directly: the linear spring of a head-on collision has the contact duration
/// π√(m*/k_n) of that stiffness (0.5 %), in 2D and 3D, whatever the particles' size; the deformability method's
/// duration for an `emod` with the same k_n at this size is the same (the two are one spring). Δt is at most a
/// 360th of the contact (3.6 µs in 3D).
#[test]
fn linear_kn_ks_gives_the_spring_of_that_stiffness() {
    let kn = 4e6;
    let lin = |emod: f64, kn_ks: Option<[f64; 2]>| {
        ContactModel::Linear(LinearParams {
            emod,
            kratio: 1.5,
            kn_ks,
            fric: 0.0,
            dp_nratio: 0.0,
            dp_sratio: 0.0,
            dp_mode: 0,
            lin_mode: 0,
        })
    };
    let (e2, t2, m2, _) = collide::<D2>(lin(0.0, Some([kn, kn / 1.5])), 0.5, 1e-8);
    let (e3, t3, m3, _) = collide::<D3>(lin(0.0, Some([kn, kn / 1.5])), 0.5, 1e-9);
    for (e, t, m) in [(e2, t2, m2), (e3, t3, m3)] {
        let want = std::f64::consts::PI * (m / kn).sqrt();
        assert!((e - 1.0).abs() < 1e-3, "{e}");
        assert!(
            ((t - want) / want).abs() < 0.005,
            "duration {t} against π√(m*/kn) = {want}"
        );
    }
    // 2D deformability: k_n = A·emod/L = 2r·emod/(2r) = emod for equal discs, so emod = kn is the same spring
    let (_, t_emod, _, _) = collide::<D2>(lin(kn, None), 0.5, 1e-8);
    assert!(((t_emod - t2) / t2).abs() < 1e-6, "{t_emod} vs {t2}");
}

/// A checkpoint keeps the linear parameters in the layout saved specimens have (`kn`/`ks` flagged in
/// `lin_mode`): both ways of giving the stiffness round-trip, and a specimen saved before `kn`/`ks` existed
/// (the seven fields alone) reads as the deformability method.
#[test]
fn linear_parameters_keep_the_checkpoint_layout() {
    let p = |kn_ks: Option<[f64; 2]>| LinearParams {
        emod: if kn_ks.is_some() { 0.0 } else { 2e9 },
        kratio: if kn_ks.is_some() { 0.0 } else { 1.5 },
        kn_ks,
        fric: 0.5,
        dp_nratio: 0.1,
        dp_sratio: 0.0,
        dp_mode: 1,
        lin_mode: 1,
    };
    for v in [p(None), p(Some([3e8, 1e8]))] {
        let bytes = bincode::serialize(&v).unwrap();
        assert_eq!(bytes.len(), 5 * 8 + 2, "the saved layout: five numbers and two bytes");
        let back: LinearParams = bincode::deserialize(&bytes).unwrap();
        assert_eq!(back, v);
    }
    let old = bincode::serialize(&(2e9f64, 1.5f64, 0.5f64, 0.1f64, 0.0f64, 1u8, 1u8)).unwrap();
    let read: LinearParams = bincode::deserialize(&old).unwrap();
    assert_eq!(read, p(None));
}

/// ktToKnUser: k_t = 2/7 k_n.
#[test]
fn hooke_kt_to_kn_user() {
    let mut g = material(0.5);
    let [kn, kt, _, _] = hooke::coefficients(&g, 5e-4, 1e-5);
    assert_eq!(kn, kt);
    g.kt_to_kn_user = true;
    let [kn2, kt2, _, _] = hooke::coefficients(&g, 5e-4, 1e-5);
    assert!((kt2 - 2.0 / 7.0 * kn2).abs() < 1e-12 * kn2);
}

fn sphere_on_floor(model: ContactModel, v0: f64, cycles: usize, dt: f64) -> World<D3> {
    let r = 1e-3;
    let mut p = Particles::<D3>::default();
    p.push(Vec3::new(0.0, 0.0, r), r, 2500.0, MassConvention::Sphere);
    let params = Params {
        gravity: Vec3::new(0.0, 0.0, -9.81),
        local_damping: 0.0,
        mass_convention: MassConvention::Sphere,
        timestep: Timestep::Fixed(dt),
    };
    let mut w = World::new(p, model, params, 1);
    w.set_skin(0.2 * r);
    w.walls
        .push(Wall::new("floor", Vec3::zeros(), Vec3::new(0.0, 0.0, 1.0)));
    w.prime();
    // settle at rest, then roll
    for _ in 0..cycles {
        w.cycle();
    }
    w.particles.vel[0] = Vec3::new(v0, 0.0, w.particles.vel[0][2]);
    w.particles.omega[0] = Vec3::new(0.0, v0 / r, 0.0);
    w
}

/// `rolling_friction cdt`: a sphere rolling on a floor feels M_r = μ_r k_n δ R* = μ_r m g R (static overlap);
/// rolling without slip, (I + mR²) dω/dt = −M_r, so v falls at μ_r g R·m/(1.4 m R) = μ_r g / 1.4. Tolerance 2 %.
#[test]
fn rolling_friction_cdt_decelerates_at_the_closed_form_rate() {
    let mut g: GranularParams = material(0.3);
    g.coefficientRollingFriction = 0.05;
    let dt = 2e-6;
    let mut w = sphere_on_floor(ContactModel::Hertz(g), 0.05, 20_000, dt);
    let v0 = w.particles.vel[0][0];
    let steps = 20_000;
    for _ in 0..steps {
        w.cycle();
    }
    let v1 = w.particles.vel[0][0];
    let decel = (v0 - v1) / (steps as f64 * dt);
    let want = 0.05 * 9.81 / 1.4;
    assert!(
        ((decel - want) / want).abs() < 0.02,
        "deceleration {decel}, closed form {want}"
    );
    // and it still rolls (ω R = v)
    let wr = w.particles.omega[0][1] * 1e-3;
    assert!(((wr - v1) / v1).abs() < 0.01, "ωR {wr} v {v1}");
}

/// A wall moved at a set velocity travels v·t and pushes the particle in front of it.
#[test]
fn wall_moved_at_a_set_velocity() {
    let g = material(0.5);
    let mut w = sphere_on_floor(ContactModel::Hooke(g), 0.0, 100, 1e-6);
    let mut side = Wall::new("pusher", Vec3::new(-1.05e-3, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0));
    side.vel = Vec3::new(0.01, 0.0, 0.0);
    w.walls.push(side);
    w.rebuild(0.0);
    let t0 = w.time;
    for _ in 0..20_000 {
        w.cycle();
    }
    let pusher = &w.walls[1];
    let travelled = pusher.point[0] + 1.05e-3;
    assert!((travelled - 0.01 * (w.time - t0)).abs() < 1e-12);
    assert!(w.particles.pos[0][0] > 0.5 * travelled, "the particle was pushed");
}

/// Orientation tracking (`orientation_tracking`, PFC's `model orientation-tracking`): a free sphere spinning at a
/// constant ω turns through |ω| t about ω's axis (closed form; the explicit renormalised step's error at
/// ω Δt = 1e-4 is far below the 1e-9 rad tolerance); tracking changes no other bit of the state; the
/// particles' frame carries the orientation only when it is tracked; and the scenario key reaches the world.
#[test]
fn orientation_tracking_turns_with_the_spin_and_changes_nothing_else() {
    let spinning = |track: bool| {
        let mut p = Particles::<D3>::default();
        // a free sphere, and two that meet at 0.01 m/s (friction turns their spins)
        p.push(Vec3::new(-0.01, 0.0, 0.0), 1e-3, 2500.0, MassConvention::Sphere);
        p.push(Vec3::zeros(), 1e-3, 2500.0, MassConvention::Sphere);
        p.push(Vec3::new(2.1e-3, 2e-4, 0.0), 1e-3, 2500.0, MassConvention::Sphere);
        let params = Params {
            gravity: Vec3::zeros(),
            local_damping: 0.0,
            mass_convention: MassConvention::Sphere,
            timestep: Timestep::Fixed(1e-5),
        };
        let mut w = World::new(p, ContactModel::Hertz(material(0.3)), params, 1);
        w.orientation = track;
        w.particles.omega[0] = Vec3::new(3.0, 0.0, 4.0);
        w.particles.omega[1] = Vec3::new(0.0, 10.0, 0.0);
        w.particles.vel[2] = Vec3::new(-0.01, 0.0, 0.0);
        w.prime();
        for _ in 0..2000 {
            w.cycle();
        }
        w
    };
    let (on, off) = (spinning(true), spinning(false));
    assert!(on.particles.omega[2].norm() > 0.0, "the two spheres met");
    assert_eq!(on.state_hash(), off.state_hash());
    assert_eq!(off.particles.orient[0], nalgebra::UnitQuaternion::identity());
    // the free sphere: |ω| = 5 rad/s about (0.6, 0, 0.8) for 2000 × 1e-5 s
    let t = on.time;
    let rv = on.particles.orient[0].scaled_axis();
    let want = Vec3::new(0.6, 0.0, 0.8) * (5.0 * t);
    assert!(
        (rv - want).norm() < 1e-9,
        "rotation vector {rv:?}, closed form {want:?}"
    );
    // the frames
    let dir = tempfile::tempdir().unwrap();
    for (w, sub) in [(&on, "on"), (&off, "off")] {
        let files = seepdem::app::output::write_vtk(w, &dir.path().join(sub), &[]).unwrap();
        let text = String::from_utf8_lossy(&std::fs::read(&files[0].1).unwrap()).into_owned();
        assert_eq!(text.contains("Name=\"orientation\""), sub == "on", "{sub}");
    }
    // the key
    let text = "title = \"t\"\ndimension = 3\norientation_tracking = true\n[particles]\ndensity = 2500.0\n\
                [particles.lattice]\ncounts = [2, 2, 2]\nspacing = 2e-3\nradius = 1e-3\n[contact]\nmodel = \"hertz\"\n\
                youngsModulus = 5e6\npoissonsRatio = 0.45\ncoefficientRestitution = 0.3\ncoefficientFriction = 0.5\n\
                [[stage]]\nname = \"s\"\ncycles = 1\n";
    let sc = seepdem::app::scenario::Scenario::parse(text, "t").unwrap();
    let mut w = spinning(false);
    seepdem::app::run::run_settings(&sc, &mut w);
    assert!(w.orientation);
}
