//! From a scenario to a ready world: particles (lattice or random specimen), walls, timestep checks.

use crate::app::scenario::{Scenario, ScenarioError, BOX_SIDES};
use crate::dem::math::{Dim, VecN};
use crate::dem::particles::{MassConvention, Particles};
use crate::dem::walls::{update_box_areas, Wall};
use crate::dem::world::{Params, Timestep, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub use crate::app::expansion::Expansion;

/// Warnings found while building (e.g. a fixed timestep above 20 % of the reference time).
pub type Warnings = Vec<String>;

pub fn vec_of<D: Dim>(v: &[f64]) -> D::V {
    D::V::from_slice(v)
}

/// Build the world of a scenario: a generated specimen, or a saved one (`start_from`).
pub fn build<D: Dim>(sc: &Scenario, file: &str) -> Result<(World<D>, Option<Expansion>, Warnings), ScenarioError> {
    let (mut world, expansion) = match (&sc.start_from, &sc.particles) {
        (Some(path), _) if !std::path::Path::new(path).exists() => {
            // validate what does not need the specimen, then say how to make it
            check_fluid(sc, file)?;
            return Err(sc.err(file, "start_from", missing_specimen(path)));
        }
        (Some(path), _) => (load_specimen::<D>(sc, file, path)?, None),
        (None, Some(ps)) => generate::<D>(sc, file, ps)?,
        (None, None) => unreachable!("validated: particles or start_from"),
    };
    let warnings = check_timestep(sc, file, &mut world)?;
    check_fluid(sc, file)?;
    Ok((world, expansion, warnings))
}

/// What to say when `start_from` names a checkpoint that is not there yet: the run folder it belongs to, and the
/// scenario that makes it where the folder's name is one of `examples/` (the examples' order: specimen, then the
/// schemes that start from it).
fn missing_specimen(path: &str) -> String {
    let p = std::path::Path::new(path);
    let run = p.parent().filter(|d| !d.as_os_str().is_empty());
    let hint = run
        .and_then(|d| d.file_name())
        .map(|n| std::path::Path::new("examples").join(n).with_extension("toml"))
        .filter(|e| e.is_file())
        .map(|e| {
            format!(
                ": make it first with `seepdem run {} --out {}`",
                e.display(),
                run.unwrap().display()
            )
        })
        .unwrap_or_else(|| {
            format!(
                ": run the scenario that writes {} first",
                run.map(|d| d.display().to_string()).unwrap_or_else(|| path.to_string())
            )
        });
    format!(
        "{path} does not exist yet{hint}; everything else in this scenario that can be checked without the specimen is valid"
    )
}

/// A specimen saved by an earlier run: its particles, bonds, contacts and walls, with this scenario's contact
/// model, damping, gravity and timestep. Its crack catalogue is cleared: cracks count from here.
///
/// With the checkpoint's own contact model and timestep the run continues the saved trajectory: the last cycle's
/// applied forces and Δt are kept, as `seepdem resume` keeps them, so a scenario split at a stage boundary ends
/// where the one-scenario run ends, to the bit. A different contact model or timestep makes the saved forces
/// stale: the forces are then evaluated afresh at the saved positions (and a fixed Δt takes effect at once).
fn load_specimen<D: Dim>(sc: &Scenario, file: &str, path: &str) -> Result<World<D>, ScenarioError> {
    let fail = |m: String| sc.err(file, "start_from", m);
    let cp =
        crate::app::checkpoint::read_checkpoint::<D>(std::path::Path::new(path)).map_err(|e| fail(format!("{e:#}")))?;
    let mut w = cp.world;
    let saved_model = bincode::serialize(&w.model).ok();
    let saved_timestep = w.params.timestep.clone();
    w.model = sc.contact_model(file)?;
    w.model.prepare();
    w.params.local_damping = sc.damping.local;
    if let Some(g) = &sc.gravity {
        w.params.gravity = vec_of::<D>(g);
    }
    w.params.timestep = timestep_of(sc);
    w.cracks.clear();
    w.broken = [0, 0];
    w.energy = Default::default();
    w.after_load();
    w.refresh_bounds();
    let same_model = saved_model.is_some() && bincode::serialize(&w.model).ok() == saved_model;
    if !same_model || w.params.timestep != saved_timestep {
        if let Timestep::Fixed(dt) = w.params.timestep {
            w.dt = dt;
        }
        w.prime();
    }
    Ok(w)
}

fn timestep_of(sc: &Scenario) -> Timestep {
    match &sc.timestep {
        crate::app::scenario::TimestepSpec::Fixed(f) => Timestep::Fixed(f.dt),
        crate::app::scenario::TimestepSpec::Auto(a) => Timestep::Auto { safety: a.safety },
    }
}

fn generate<D: Dim>(
    sc: &Scenario,
    file: &str,
    ps: &crate::app::scenario::ParticlesSpec,
) -> Result<(World<D>, Option<Expansion>), ScenarioError> {
    let model = sc.contact_model(file)?;
    let conv = ps.mass_convention;
    // validated: a generator has its density (a data file gives each atom's)
    let density = ps.density.unwrap_or(0.0);
    let mut rng = ChaCha8Rng::seed_from_u64(sc.seed);
    let mut expansion = None;
    let (p, box_lo, box_hi) = if let Some(path) = &ps.read_data {
        from_data_file::<D>(sc, file, path, conv)?
    } else if let Some(l) = &ps.lattice {
        lattice::<D>(l, density, conv, &mut rng)
    } else {
        let (p, ex, lo, hi) = random::<D>(
            ps.random.as_ref().expect("validated: one generator"),
            density,
            conv,
            &mut rng,
        );
        expansion = Some(ex);
        (p, lo, hi)
    };
    let gravity = sc.gravity.as_ref().map(|g| vec_of::<D>(g)).unwrap_or(D::V::zero());
    let timestep = timestep_of(sc);
    let params = Params {
        gravity,
        local_damping: sc.damping.local,
        mass_convention: conv,
        timestep: timestep.clone(),
    };
    let mut world = World::new(p, model, params, sc.seed);
    let skin = ps.skin.unwrap_or(0.2 * world.particles.min_radius());
    world.set_skin(skin);
    if let Some(ws) = &sc.walls {
        add_walls(sc, file, ws, &mut world, &box_lo, &box_hi)?;
    }
    Ok((world, expansion))
}

/// Generated particles and the box they fill (lower and upper corners).
type Generated<D> = (Particles<D>, Vec<f64>, Vec<f64>);

/// A LAMMPS/LIGGGHTS start state (`particles.read_data`), in the order of its atom ids, and its box.
fn from_data_file<D: Dim>(
    sc: &Scenario,
    file: &str,
    path: &str,
    conv: MassConvention,
) -> Result<Generated<D>, ScenarioError> {
    let n = D::N;
    let mut p = Particles::<D>::default();
    // a LAMMPS/LIGGGHTS start state, in the order of its atom ids
    let fail = |m: String| sc.err(file, "particles.read_data", m);
    let data = crate::app::read_data::read(std::path::Path::new(path)).map_err(fail)?;
    if data.atoms.len() as f64 > crate::app::scenario::MAX_PARTICLES {
        return Err(fail(format!(
            "{} atoms: more than the {} particles a run takes",
            data.atoms.len(),
            crate::app::scenario::MAX_PARTICLES
        )));
    }
    for a in &data.atoms {
        if n == 2 && a.pos[2] != 0.0 {
            return Err(fail(format!(
                "{path}: atom {} is at z = {} in a 2D scenario (LAMMPS' 2D atoms lie at z = 0)",
                a.id, a.pos[2]
            )));
        }
        let k = p.push(vec_of::<D>(&a.pos[..n]), 0.5 * a.diameter, a.density, conv);
        p.vel[k] = vec_of::<D>(&a.vel[..n]);
        p.omega[k] = if n == 2 {
            D::A::from_slice(&a.omega[2..])
        } else {
            D::A::from_slice(&a.omega)
        };
    }
    Ok((p, data.lo[..n].to_vec(), data.hi[..n].to_vec()))
}

/// A lattice of equal spheres (discs), jittered by `jitter` per axis, and its box.
fn lattice<D: Dim>(
    l: &crate::app::scenario::LatticeSpec,
    density: f64,
    conv: MassConvention,
    rng: &mut ChaCha8Rng,
) -> Generated<D> {
    let n = D::N;
    let mut p = Particles::<D>::default();
    let origin = l.origin.clone().unwrap_or(vec![0.0; n]);
    let total: usize = l.counts.iter().product();
    for k in 0..total {
        let mut rem = k;
        let mut x = D::V::zero();
        for (a, (&count, &o)) in l.counts.iter().zip(&origin).enumerate() {
            let c = rem % count;
            rem /= count;
            x.set(a, o + (c as f64 + 0.5) * l.spacing);
        }
        for a in 0..n {
            let j = if l.jitter > 0.0 {
                rng.gen_range(-l.jitter..=l.jitter)
            } else {
                0.0
            };
            x.set(a, x.get(a) + j);
        }
        p.push(x, l.radius, density, conv);
    }
    let hi = (0..n).map(|a| origin[a] + l.counts[a] as f64 * l.spacing).collect();
    (p, origin, hi)
}

/// A random specimen: diameters drawn until the solid fills (1 − porosity) of the box, centres placed at random
/// with radii at `initial_scale` of their final value (radius expansion grows them), numbered in spatial order.
fn random<D: Dim>(
    r: &crate::app::scenario::RandomSpec,
    density: f64,
    conv: MassConvention,
    rng: &mut ChaCha8Rng,
) -> (Particles<D>, Expansion, Vec<f64>, Vec<f64>) {
    let n = D::N;
    let mut p = Particles::<D>::default();
    let (dmin, dmax) = (r.diameter[0], r.diameter[1]);
    let vol: f64 = (0..n).map(|a| r.box_max[a] - r.box_min[a]).product();
    // Draw diameters until the solid volume reaches (1 − porosity) of the box.
    let target = (1.0 - r.porosity) * vol;
    let mut solid = 0.0;
    let mut radii = vec![];
    while solid < target {
        let d = if dmax > dmin { rng.gen_range(dmin..dmax) } else { dmin };
        solid += if n == 2 {
            std::f64::consts::PI / 4.0 * d * d
        } else {
            std::f64::consts::PI / 6.0 * d * d * d
        };
        radii.push(0.5 * d);
    }
    let mut placed: Vec<(D::V, f64)> = radii
        .iter()
        .map(|&rad| {
            let mut x = D::V::zero();
            for a in 0..n {
                let lo = r.box_min[a] + rad * r.initial_scale;
                let hi = r.box_max[a] - rad * r.initial_scale;
                x.set(a, rng.gen_range(lo..hi));
            }
            (x, rad)
        })
        .collect();
    // Number particles in spatial order (rows of cells one largest diameter high, as a lattice is), so that
    // neighbours are close in memory: the pair kernel then reads particle data from cache.
    let h = dmax;
    let key = |x: &D::V| -> Vec<i64> {
        (0..n)
            .rev()
            .map(|a| ((x.get(a) - r.box_min[a]) / h).floor() as i64)
            .collect()
    };
    placed.sort_by(|a, b| key(&a.0).cmp(&key(&b.0)).then(a.0.get(0).total_cmp(&b.0.get(0))));
    for (x, rad) in &placed {
        p.push(*x, rad * r.initial_scale, density, conv);
    }
    let expansion = Expansion {
        final_radius: placed.iter().map(|p| p.1).collect(),
        initial_scale: r.initial_scale,
    };
    (p, expansion, r.box_min.clone(), r.box_max.clone())
}

/// Walls: a box (the scenario's box, else the generator's) minus its open sides, then the extra planes; every
/// particle must lie inside every wall.
fn add_walls<D: Dim>(
    sc: &Scenario,
    file: &str,
    ws: &crate::app::scenario::WallsSpec,
    world: &mut World<D>,
    box_lo: &[f64],
    box_hi: &[f64],
) -> Result<(), ScenarioError> {
    let n = D::N;
    if let Some(mu) = ws.friction {
        if mu.is_nan() || mu < 0.0 {
            return Err(sc.err(file, "walls.friction", format!("must be ≥ 0, got {mu}")));
        }
    }
    world.wall_friction = ws.friction;
    let lo = ws.box_min.clone().unwrap_or(box_lo.to_vec());
    let hi = ws.box_max.clone().unwrap_or(box_hi.to_vec());
    for a in 0..n {
        for (side, is_max) in [(2 * a, false), (2 * a + 1, true)] {
            let name = BOX_SIDES[side];
            if ws.open.iter().any(|o| o == name) {
                continue;
            }
            let mut pt = D::V::zero();
            let mut nr = D::V::zero();
            pt.set(a, if is_max { hi[a] } else { lo[a] });
            nr.set(a, if is_max { -1.0 } else { 1.0 });
            let mut w = Wall::new(name, pt, nr);
            w.box_side = Some((a, is_max));
            world.walls.push(w);
        }
    }
    for pl in &ws.plane {
        let mut w = Wall::new(&pl.name, vec_of::<D>(&pl.point), vec_of::<D>(&pl.normal));
        if let Some(v) = &pl.velocity {
            w.vel = vec_of::<D>(v);
        }
        world.walls.push(w);
    }
    update_box_areas(&mut world.walls);
    // Every particle must lie inside every wall.
    for (k, w) in world.walls.iter().enumerate() {
        let outside = world
            .particles
            .pos
            .iter()
            .zip(&world.particles.radius)
            .position(|(x, _)| w.distance(x) < 0.0);
        if let Some(i) = outside {
            let path = if w.box_side.is_some() {
                "walls.box_min".to_string()
            } else {
                format!(
                    "walls.plane[{}]",
                    k - world.walls.iter().filter(|w| w.box_side.is_some()).count()
                )
            };
            return Err(sc.err(
                file,
                &path,
                format!(
                    "wall \"{}\" does not enclose the particles: particle {} at {:?} lies outside it",
                    w.name,
                    i,
                    world.particles.pos[i].to_vec()
                ),
            ));
        }
    }
    Ok(())
}

/// A fixed timestep is refused when surely unstable and warned about above 20 % of the reference time.
fn check_timestep<D: Dim>(sc: &Scenario, file: &str, world: &mut World<D>) -> Result<Warnings, ScenarioError> {
    let timestep = world.params.timestep.clone();
    let mut warnings = vec![];
    if let Timestep::Fixed(dt) = timestep {
        let single = world.single_contact_dt();
        // Verlet is unstable for ω·Δt > 2 even on a single contact.
        if dt > 2.0 * single {
            return Err(sc.err(
                file,
                "timestep.dt",
                format!(
                    "Δt = {dt:e} s is unstable: one contact of the smallest particle needs Δt < 2√(m/k) = {:e} s",
                    2.0 * single
                ),
            ));
        }
        if let Some(tr) = world.rayleigh_time() {
            if dt > tr {
                return Err(sc.err(
                    file,
                    "timestep.dt",
                    format!("Δt = {dt:e} s exceeds the Rayleigh time {tr:e} s: unstable"),
                ));
            }
            if dt > 0.2 * tr {
                warnings.push(format!(
                    "timestep.dt = {dt:e} s is {:.0} % of the Rayleigh time {tr:e} s (LIGGGHTS advises ≤ 10–20 %)",
                    100.0 * dt / tr
                ));
            }
        } else {
            let duration = std::f64::consts::PI * single;
            if dt > 0.2 * duration {
                warnings.push(format!(
                    "timestep.dt = {dt:e} s is {:.0} % of the contact duration π√(m/k) = {duration:e} s (advised ≤ 20 %)",
                    100.0 * dt / duration
                ));
            }
        }
    }
    Ok(warnings)
}

/// The `[fluid]` table's checks (`fluid::check_spec`) as scenario errors.
pub fn check_fluid(sc: &Scenario, file: &str) -> Result<(), ScenarioError> {
    match &sc.fluid {
        Some(f) => crate::fluid::check_spec(f, sc.dimension as usize).map_err(|(key, m)| sc.err(file, &key, m)),
        None => Ok(()),
    }
}

/// The void-fraction model against the particles (`fluid::check_void_fraction`) as a scenario error: the
/// particles' final mean diameter is the generator's where it says it, else the specimen's.
pub fn check_void_fraction<D: Dim>(sc: &Scenario, file: &str, w: &World<D>) -> Result<(), ScenarioError> {
    let Some(f) = &sc.fluid else { return Ok(()) };
    let ps = sc.particles.as_ref();
    let d = if let Some(r) = ps.and_then(|p| p.random.as_ref()) {
        Some(0.5 * (r.diameter[0] + r.diameter[1]))
    } else {
        ps.and_then(|p| p.lattice.as_ref()).map(|l| 2.0 * l.radius)
    };
    crate::fluid::check_void_fraction(f, d, w).map_err(|(key, m)| sc.err(file, &key, m))
}

/// What `seepdem check` says of the fluid side (`fluid::describe`), with the cycles of the stages from the
/// coupling's start on.
pub fn describe_fluid<D: Dim>(
    sc: &Scenario,
    w: &World<D>,
    radii: &[f64],
    dt_dem: f64,
) -> anyhow::Result<(Vec<String>, Vec<String>)> {
    let Some(spec) = &sc.fluid else {
        return Ok((vec![], vec![]));
    };
    let coupled: u64 = sc
        .stages
        .iter()
        .skip_while(|st| st.name != spec.start_stage && !st.name.starts_with(&format!("{}:", spec.start_stage)))
        .map(|st| st.cycles)
        .sum();
    crate::fluid::describe(spec, w, radii, dt_dem, coupled)
}
