//! `servo`: a 2D bonded specimen (Table 1 micro-parameters, the `biaxial2d` example at 10 mm × 10 mm) taken by
//! PFC's servo rule to σx = 1 MPa, σy = 3 MPa must reach both within 1 % and hold them for 5,000 more cycles.

use super::{Check, Report};
use crate::app::fixes::Fixes;
use crate::app::run::run_stage_plain;
use crate::app::scenario::Scenario;
use crate::app::setup;
use crate::dem::math::D2;

pub fn small_specimen(size: f64) -> Scenario {
    let mut sc = Scenario::parse(
        include_str!("../../../examples/biaxial2d.toml"),
        "examples/biaxial2d.toml",
    )
    .expect("example parses");
    sc.particles.as_mut().unwrap().random.as_mut().unwrap().box_max = vec![size, size];
    sc
}

pub fn report() -> Report {
    let sc = small_specimen(0.01);
    let (mut w, expansion, _) = setup::build::<D2>(&sc, "biaxial2d").expect("builds");
    w.prime();
    let mut fixes = Fixes::of(&sc, &mut w, expansion);
    for k in 0..sc.stages.len() {
        run_stage_plain(&sc, &mut w, &mut fixes, k).expect("a plain specimen's stages run");
    }
    let targets = [1e6, 1e6, 3e6, 3e6];
    let mut checks = vec![];
    for (wall, t) in w.walls.iter().zip(targets) {
        checks.push(Check::relative(
            format!("wall {} stress reached", wall.name),
            wall.stress(),
            t,
            0.01,
        ));
    }
    // hold
    let mut worst = [0.0f64; 4];
    for _ in 0..5000 {
        w.cycle();
        for (k, (wall, t)) in w.walls.iter().zip(targets).enumerate() {
            worst[k] = worst[k].max(((wall.stress() - t) / t).abs());
        }
    }
    for (k, wall) in w.walls.iter().enumerate() {
        checks.push(Check::bound(
            format!(
                "wall {} largest relative stress error over 5,000 held cycles",
                wall.name
            ),
            worst[k],
            0.01,
        ));
    }
    checks.push(Check::boolean(
        "bonds were installed".into(),
        w.bond_count() > w.particles.len(),
    ));
    Report::new("servo", checks)
}
