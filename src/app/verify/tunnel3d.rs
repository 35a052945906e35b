//! `tunnel-3d`: the 3D tunnel segment (`examples/tunnel-3d.toml`, issue 17) — a bonded block of spheres around a
//! cylindrical tunnel under servo stresses on six walls, excavated and drained by the embedded seepage solver on
//! the study's square-with-tunnel mesh extruded along z. What is checked of the coupled run, each against what it
//! must be whatever the packing:
//!
//! * the six servo walls hold the far field (3 MPa) at the end, to the servo's tolerance (1 %);
//! * the damage is the excavation's: every crack since the excavation within the study's damage-zone bound (3 R0);
//! * the seepage solver's water balance on the final state (one more exchange from the checkpoint): the outflow
//!   through every patch and the storage's rate sum to zero (round-off of the tunnel's inflow);
//! * the head obeys the maximum principle: every cell between the tunnel's 0 m and the outer 25 m;
//! * `divided` (CFDEM's 29 points per sphere) conserves the spheres' solid: Σ (1 − ε) V over the cells equals the
//!   volume of the spheres whose centres lie in the mesh (round-off);
//! * the spheres' seepage force points into the drained tunnel (the sum of its radial components is inward).

use super::{Check, Report};
use crate::app::run::{run_file, Outcome, RunOptions};
use crate::dem::fix::Fix;
use crate::dem::math::D3;
use crate::fluid::{exchange_now, FluidCoupling, Runs};
use coupling::exchange::ExchangeGeometry;
use coupling::mesh::FvMesh;

/// The example's scenario, as shipped.
pub const SCENARIO: &str = include_str!("../../../examples/tunnel-3d.toml");

pub fn report() -> anyhow::Result<Report> {
    let dir = tempfile::tempdir()?;
    let file = dir.path().join("tunnel-3d.toml");
    std::fs::write(&file, SCENARIO)?;
    let out = dir.path().join("run");
    let opts = RunOptions {
        out: out.clone(),
        quiet: true,
        stop_at: None,
        stop_before_stage: None,
        threads: rayon::current_num_threads(),
    };
    let Outcome::Finished(s) = run_file(&file, &opts)? else {
        anyhow::bail!("the 3D segment did not finish");
    };
    let sc = crate::app::scenario::Scenario::parse(SCENARIO, "tunnel-3d.toml").map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut checks = vec![];
    anyhow::ensure!(s.walls.len() == 6, "the segment has {} walls, not six", s.walls.len());
    // the far field: the six walls' stresses at the end against the servo's target
    let target = 3e6;
    let worst = s
        .walls
        .iter()
        .map(|w| ((w.stress_pa - target) / target).abs())
        .fold(0.0, f64::max);
    checks.push(Check::bound(
        format!(
            "the six servo walls at the end against 3 MPa: worst relative error ({})",
            s.walls
                .iter()
                .map(|w| format!("{} {:.4} MPa", w.name, w.stress_pa / 1e6))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        worst,
        0.01,
    ));
    let zone = s
        .tunnel
        .as_ref()
        .and_then(|t| t.damage_zone.clone())
        .ok_or_else(|| anyhow::anyhow!("the segment reports no damage zone"))?;
    checks.push(Check::boolean(
        format!(
            "the excavation damaged the rock: {} cracks since the excavation, {} within 3 R0 (R_d/R0 {:.2})",
            zone.cracks, zone.cracks_in_zone, zone.damage_radius_ratio
        ),
        zone.cracks > 0 && zone.cracks_in_zone == zone.cracks,
    ));
    // the final state from its checkpoint, one more exchange over the last interval's fluid time
    let saved = crate::app::checkpoint::read_checkpoint::<D3>(&out.join(crate::app::checkpoint::CHECKPOINT))?;
    let mut world = saved.world;
    let spec = sc.fluid.clone().expect("the example has a [fluid] table");
    let mut fix = FluidCoupling::new(spec.clone(), sc.monitor.drop_fraction);
    let section = saved
        .sections
        .iter()
        .find(|(n, _)| n == FluidCoupling::NAME)
        .map(|(_, b)| b.clone())
        .ok_or_else(|| anyhow::anyhow!("the checkpoint has no fluid section"))?;
    Fix::<D3>::read_restart(&mut fix, &section, &mut world)?;
    let Some(Runs::Space(run)) = fix.run.as_mut() else {
        anyhow::bail!("the checkpoint's coupling is not a started 3D one");
    };
    let dt_cfd = spec.n_cycle as f64 * world.dt * spec.time_scale;
    let before = run.coupler.backend.head();
    let (forces, ex) = exchange_now(run, &world, dt_cfd)?;
    let after = run.coupler.backend.head();
    let mesh = run.coupler.backend.mesh();
    let vol = mesh.cell_volumes();
    let storage: f64 = (0..mesh.n_cells())
        .map(|c| spec.storage * vol[c] * (after[c] - before[c]) / dt_cfd)
        .sum();
    let outflow: f64 = ex.outflow.iter().map(|(_, q)| q).sum();
    let tunnel: f64 = ex.outflow.iter().filter(|(n, _)| n == "tunnel").map(|(_, q)| q).sum();
    checks.push(Check::bound(
        format!(
            "water balance: |Σ patch outflows + storage rate| / tunnel inflow ({tunnel:.4e} m³/s into the tunnel, \
             storage {storage:.3e} m³/s)"
        ),
        (outflow + storage).abs() / tunnel.abs().max(f64::MIN_POSITIVE),
        1e-8,
    ));
    let (lo, hi) = after
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &h| (a.min(h), b.max(h)));
    checks.push(Check::bound(
        format!("maximum principle: heads in [{lo:.6}, {hi:.6}] m against [0, 25] m, overshoot / 25 m"),
        ((-lo).max(hi - 25.0)).max(0.0) / 25.0,
        1e-9,
    ));
    // the solid the void fraction holds against the spheres (centres in the mesh)
    let fields = &run.coupler.fields;
    let solid_cells: f64 = (0..mesh.n_cells())
        .map(|c| (1.0 - fields.porosity[c]) * mesh.bulk_volume(c))
        .sum();
    let p = &world.particles;
    let centre = s.tunnel.as_ref().map_or([0.0; 2], |t| t.center_m);
    let (mut spheres, mut radial) = (0.0, 0.0);
    for (k, x) in p.pos.iter().enumerate() {
        // the spheres whose centres lie in the mesh (the force pass located each)
        if run.coupler.particle_cells[k] == coupling::exchange::NO_CELL {
            continue;
        }
        spheres += coupling::mesh::Mesh3::particle_volume(p.radius[k]);
        let r = coupling::mesh::Vec3::new(x[0] - centre[0], x[1] - centre[1], 0.0);
        radial += forces[k].dot(&r) / r.norm().max(f64::MIN_POSITIVE);
    }
    checks.push(Check::relative(
        format!(
            "divided's solid: Σ (1 − ε) V over {} cells against the spheres' volume ({} clamped cells)",
            mesh.n_cells(),
            ex.clamped
        ),
        solid_cells,
        spheres,
        1e-12,
    ));
    let scale: f64 = forces.iter().map(|f| f.norm()).sum();
    checks.push(Check::boolean(
        format!("the seepage force points into the drained tunnel: Σ F·r̂ = {radial:.4e} N < 0 (Σ|F| {scale:.4e} N)"),
        radial < 0.0,
    ));
    Ok(Report::new("tunnel-3d", checks))
}
