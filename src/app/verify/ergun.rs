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

/// The settled bed's sphere centres and radii, and the column's side.
pub fn settled_bed() -> anyhow::Result<(Vec<coupling::mesh::Vec3>, Vec<f64>, f64, f64)> {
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
    Ok((w.particles.pos.clone(), w.particles.radius.clone(), side, density))
}

pub fn report() -> anyhow::Result<Report> {
    let (pos, radius, side, rho_p) = settled_bed()?;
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
    for (name, model) in [
        ("ergun-wen-yu", ForceModel::ErgunWenYu),
        ("koch-hill", ForceModel::KochHill),
        ("di-felice", ForceModel::DiFelice),
    ] {
        // centre: each particle's volume in its own layer, so the layers' Ksl is (1 − ε)β exactly and the drop is
        // the law's series sum to the Picard tolerance
        let run = pressure_drop(&bed, &model, &VoidFraction::Centre, &AIR, &velocities).map_err(err)?;
        let worst = run
            .points
            .iter()
            .map(|p| ((p.simulated - p.law) / p.law).abs())
            .fold(0.0, f64::max);
        checks.push(Check::bound(
            format!(
                "{name}, centre: worst |Δp/L − the law's closed form over the layers| / closed form, U = 0.1–0.9 U_mf"
            ),
            worst,
            1e-9,
        ));
        // divided (CFDEM's 29 points, as the tutorial): a sphere's parts in a neighbouring layer carry its own
        // layer's β
        let run =
            pressure_drop(&bed, &model, &VoidFraction::Divided { points: None }, &AIR, &velocities).map_err(err)?;
        let worst = run
            .points
            .iter()
            .map(|p| ((p.simulated - p.law) / p.law).abs())
            .fold(0.0, f64::max);
        checks.push(Check::bound(
            format!("{name}, divided: worst |Δp/L − the law's closed form over the layers| / closed form"),
            worst,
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
    Ok(Report::new("ergun", checks))
}
