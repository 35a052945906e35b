//! `ergun`: the Ergun packed bed (issue 17 item 5; coupling::verify::ergun has the reading): the bed of
//! `examples/ergun-bed.toml` settled by the engine with LIGGGHTS' hertz settings, air driven up through it at
//! superficial velocities from a tenth to nine tenths of the minimum fluidisation velocity, the pressure drop
//! between the probes against the drag laws' closed forms and Ergun's equation.

use super::{Check, Report};
use crate::app::scenario::Scenario;
use crate::app::setup;
use crate::dem::math::D3;
use coupling::exchange::{ForceModel, VoidFraction};
use coupling::permeability::Fluid;
use coupling::verify::ergun::{minimum_fluidisation, pressure_drop, Bed};

const FILE: &str = "examples/ergun-bed.toml";

/// Air as the tutorial takes it (ρ = 1.18 kg/m³, μ = 2e-5 Pa·s).
pub const AIR: Fluid = Fluid {
    density: 1.18,
    viscosity: 2e-5,
    gravity: 9.81,
};

/// The settled bed (the world after `examples/ergun-bed.toml`'s stages), the column's side and the particles'
/// density.
pub fn settled_bed() -> anyhow::Result<(crate::dem::world::World<D3>, f64, f64)> {
    let sc = Scenario::parse(include_str!("../../../examples/ergun-bed.toml"), FILE)?;
    let (mut w, mut expansion, _) = setup::build::<D3>(&sc, FILE)?;
    crate::app::run::run_settings(&sc, &mut w);
    w.prime();
    let mut fixes = crate::app::fixes::Fixes::of(&sc, &mut w, expansion.take());
    for k in 0..sc.stages.len() {
        crate::app::run::run_stage_plain(&sc, &mut w, &mut fixes, k)?;
    }
    let side = sc
        .walls
        .as_ref()
        .and_then(|w| w.box_max.as_ref())
        .map(|b| b[0])
        .ok_or_else(|| anyhow::anyhow!("{FILE}: no wall box"))?;
    let density = sc
        .particles
        .as_ref()
        .and_then(|p| p.density)
        .ok_or_else(|| anyhow::anyhow!("{FILE}: no particle density"))?;
    Ok((w, side, density))
}

/// One step of the fluidisation ramp.
#[derive(Clone, Debug)]
pub struct RampStep {
    /// U / U_mf.
    pub ratio: f64,
    /// The rise of the bed's centre of mass at the end of the hold, in particle diameters.
    pub rise: f64,
    /// The column's pressure drop over the second half of the hold (mean), over the bed's buoyant weight per area.
    pub drop: f64,
}

/// The bed's lift-off: the settled bed coupled to the column's fluid (`FluidisedColumn`: an exchange every 100
/// cycles, 5e-4 s, the tutorial's coupling interval), U raised step by step (`ratios` of `umf`), each held for
/// 0.04 s; per step the bed's rise and the column's pressure drop against the bed's buoyant weight per area.
pub fn lift_off(
    w: &mut crate::dem::world::World<D3>,
    side: f64,
    rho_p: f64,
    umf: f64,
    ratios: &[f64],
) -> anyhow::Result<Vec<RampStep>> {
    use coupling::verify::ergun::FluidisedColumn;
    let n = w.particles.len();
    let d = 2.0 * w.particles.radius.iter().sum::<f64>() / n as f64;
    let top = (0..n)
        .map(|k| w.particles.pos[k].z + w.particles.radius[k])
        .fold(0.0, f64::max);
    let weight: f64 = w
        .particles
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * (rho_p - AIR.density) * AIR.gravity)
        .sum::<f64>()
        / (side * side);
    let centre = |w: &crate::dem::world::World<D3>| w.particles.pos.iter().map(|p| p.z).sum::<f64>() / n as f64;
    let z0 = centre(w);
    let mut col = FluidisedColumn::new(side, 2.0 * top, d, ForceModel::ErgunWenYu, VoidFraction::Centre, AIR)
        .map_err(|e| anyhow::anyhow!("ergun: {e}"))?;
    let mut out = vec![];
    let exchanges = 80;
    for &r in ratios {
        let mut drop = 0.0;
        for i in 0..exchanges {
            let f = col
                .exchange(&w.particles.pos, &w.particles.radius, r * umf)
                .map_err(|e| anyhow::anyhow!("ergun: {e}"))?;
            if i >= exchanges / 2 {
                drop += col.drop / (exchanges - exchanges / 2) as f64;
            }
            w.external
                .set("fluid", f.into_iter().enumerate().map(|(i, f)| (i as u32, f)).collect());
            for _ in 0..100 {
                w.cycle();
            }
        }
        out.push(RampStep {
            ratio: r,
            rise: (centre(w) - z0) / d,
            drop: drop / weight,
        });
    }
    Ok(out)
}

pub fn report() -> anyhow::Result<Report> {
    let (mut w, side, rho_p) = settled_bed()?;
    let (pos, radius) = (w.particles.pos.clone(), w.particles.radius.clone());
    let bed = Bed {
        pos: &pos,
        radius: &radius,
        side,
    };
    let d = 2.0 * radius.iter().sum::<f64>() / radius.len() as f64;
    let err = |e: coupling::CouplingError| anyhow::anyhow!("ergun: {e}");
    let mut checks = vec![];
    // the bed's porosity from the centre model first, then U_mf at it
    let probe = pressure_drop(&bed, &ForceModel::ErgunWenYu, &VoidFraction::Centre, &AIR, &[]).map_err(err)?;
    let umf = minimum_fluidisation(probe.porosity, d, rho_p, &AIR);
    let velocities: Vec<f64> = (1..=9).map(|k| 0.1 * k as f64 * umf).collect();
    checks.push(Check::boolean(
        format!(
            "the settled bed's porosity between the probes, {:.4} (centre model; the tutorial's bed 0.451), lies in \
             a random packing's range 0.36–0.48",
            probe.porosity
        ),
        (0.36..=0.48).contains(&probe.porosity),
    ));
    // the worst relative difference of the simulated drop from the law's closed form over the layers
    let worst = |run: &coupling::verify::ergun::ErgunRun| {
        run.points
            .iter()
            .map(|p| ((p.simulated - p.law) / p.law).abs())
            .fold(0.0, f64::max)
    };
    for (name, model) in [
        ("ergun-wen-yu", ForceModel::ErgunWenYu),
        ("koch-hill", ForceModel::KochHill),
        ("di-felice", ForceModel::DiFelice),
    ] {
        // centre: each particle's volume in its own layer, so the layers' Ksl is (1 − ε)β exactly and the drop is
        // the law's series sum to the Picard tolerance
        let run = pressure_drop(&bed, &model, &VoidFraction::Centre, &AIR, &velocities).map_err(err)?;
        checks.push(Check::bound(
            format!(
                "{name}, centre: worst |Δp/L − the law's closed form over the layers| / closed form, U = 0.1–0.9 U_mf"
            ),
            worst(&run),
            1e-9,
        ));
        // divided (CFDEM's 29 points, as the tutorial): a sphere's parts in a neighbouring layer carry its own
        // layer's β
        let run =
            pressure_drop(&bed, &model, &VoidFraction::Divided { points: None }, &AIR, &velocities).map_err(err)?;
        checks.push(Check::bound(
            format!("{name}, divided: worst |Δp/L − the law's closed form over the layers| / closed form"),
            worst(&run),
            0.01,
        ));
        if name == "ergun-wen-yu" {
            for p in &run.points {
                checks.push(Check::relative(
                    format!(
                        "ergun-wen-yu, divided, U = {:.3} m/s (Re {:.1}): Δp/L against Ergun at the bed's mean porosity {:.4}",
                        p.superficial, p.reynolds, run.porosity
                    ),
                    p.simulated,
                    p.ergun_mean,
                    0.03,
                ));
            }
        }
    }
    // the whole bed's mean porosity (its solid over the column up to its top) and Ergun's U_mf at it
    let top = (0..pos.len()).map(|k| pos[k].z + radius[k]).fold(0.0, f64::max);
    let solid: f64 = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let bed_eps = 1.0 - solid / (side * side * top);
    let umf_bed = minimum_fluidisation(bed_eps, d, rho_p, &AIR);
    let ratios = [0.6, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4];
    let steps = lift_off(&mut w, side, rho_p, umf_bed, &ratios)?;
    let at = |r: f64| steps.iter().find(|s| (s.ratio - r).abs() < 1e-9).expect("a ramp step");
    let packed = steps
        .iter()
        .filter(|s| s.ratio <= 0.9)
        .map(|s| s.rise)
        .fold(0.0, f64::max);
    checks.push(Check::bound(
        format!(
            "below U_mf (0.6–0.9 U_mf, U_mf = {umf_bed:.3} m/s from Ergun at the whole bed's porosity {bed_eps:.4}): \
             the bed stays packed, its centre of mass rising less than a tenth of a diameter (in diameters)"
        ),
        packed,
        0.1,
    ));
    checks.push(Check::relative(
        "at U_mf: the column's pressure drop against the bed's buoyant weight per area (the drop carries the weight)"
            .into(),
        at(1.0).drop,
        1.0,
        0.02,
    ));
    checks.push(Check::boolean(
        format!(
            "lift-off by the first step above U_mf: at 1.1 U_mf the bed has risen {:.2} d (more than half a diameter)",
            at(1.1).rise
        ),
        at(1.1).rise > 0.5,
    ));
    let plateau = steps
        .iter()
        .filter(|s| s.ratio >= 1.2)
        .map(|s| (s.drop - 1.0).abs())
        .fold(0.0, f64::max);
    checks.push(Check::bound(
        "fluidised (1.2–1.4 U_mf): the drop levels at the bed's buoyant weight, worst |Δp A/W' − 1| (the bed still \
         expanding at the end of each 0.04 s hold)"
            .into(),
        plateau,
        0.1,
    ));
    for s in &steps {
        checks.push(Check::bound(
            format!(
                "fluidisation curve, U = {:.2} U_mf ({:.3} m/s): rise {:.3} d; the drop over the weight, |Δp A/W' − 1| (reported)",
                s.ratio,
                s.ratio * umf_bed,
                s.rise
            ),
            (s.drop - 1.0).abs(),
            f64::INFINITY,
        ));
    }
    Ok(Report::new("ergun", checks))
}
