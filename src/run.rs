//! The run driver: a scenario's stages in order, outputs, checkpoints and resume.

use crate::checkpoint::{checkpoint_bytes, load_checkpoint};
pub use crate::checkpoint::{read_checkpoint, write_checkpoint, Checkpoint, ExcavationState, RunState, CHECKPOINT};
use crate::math::{Dim, VecN, D2, D3};
use crate::output;
use crate::scenario::{Scenario, StageSpec};
use crate::setup;
use crate::walls::Servo;
use crate::world::World;
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::fs::OpenOptions;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};

#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out: PathBuf,
    pub quiet: bool,
    /// Stop (with a checkpoint) once the world reaches this cycle, as if interrupted.
    pub stop_at: Option<u64>,
    /// Worker threads the run uses (reported in the summary).
    pub threads: usize,
    /// Stop (with a checkpoint) just before the stage of this name starts (the shared prefix of a study).
    pub stop_before_stage: Option<String>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub title: String,
    pub scenario: String,
    pub dimension: usize,
    pub contact_model: String,
    pub particles: usize,
    pub cycles: u64,
    pub time_s: f64,
    pub dt_s: f64,
    pub finished: bool,
    pub state_hash: String,
    pub bonds_installed: u64,
    pub bonds_intact: usize,
    pub cracks_total: u64,
    pub cracks_tensile: u64,
    pub cracks_shear: u64,
    pub kinetic_energy_j: f64,
    pub strain_energy_j: f64,
    pub damping_work_j: f64,
    pub crack_energy_j: f64,
    pub unbalanced_ratio: f64,
    pub walls: Vec<WallSummary>,
    pub stages: Vec<StageSummary>,
    /// The opening and its damage zone (after an `excavate` stage).
    pub tunnel: Option<TunnelSummary>,
    /// The seepage coupling (with a `[fluid]` table).
    pub fluid: Option<FluidSummary>,
    /// A calibration test's results (with a `[calibration]` table).
    pub calibration: Option<crate::calibration::CalibrationSummary>,
    /// The tunnel support (with a `[support]` table).
    pub support: Option<SupportSummary>,
    /// Per monitor point: its maximum head and the cycle at which it dropped (with a `[fluid]` table).
    pub monitors: Vec<MonitorSummary>,
    pub neighbor_builds: u64,
    pub threads: usize,
    pub wall_clock_s: f64,
    pub units: &'static str,
}

#[derive(Clone, Debug, Serialize)]
pub struct WallSummary {
    pub name: String,
    pub stress_pa: f64,
    pub position_m: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct FluidSummary {
    pub backend: String,
    pub mode: coupling::coupler::Mode,
    pub n_cycle: u64,
    /// Fluid seconds per DEM second: fluid times below are in this scaled time (1 = physical).
    pub time_scale: f64,
    pub exchanges: u64,
    pub fluid_time_s: f64,
    pub monitor_points_m: Vec<Vec<f64>>,
    /// The last exchange's cells: fluid time, exchanges, monitor heads (m), tunnel inflow (m³/s per m),
    /// summed fluid force x, y (N per m), clamped cells — as in timeseries.csv, as numbers (null where empty).
    pub last: Vec<Option<f64>>,
    pub columns: Vec<String>,
    pub max_clamped_cells: usize,
    /// Wall-clock seconds in exchanges and in the coupled cycles, and their ratio (the coupling overhead).
    pub exchange_seconds: f64,
    /// `exchange_seconds` by part: map (particle view, porosity, damage, K), solve, forces (and monitors, patch
    /// flows).
    pub exchange_seconds_by_part: coupling::coupler::ExchangeSeconds,
    pub coupled_seconds: f64,
    pub coupling_overhead: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct TunnelSummary {
    pub center_m: [f64; 2],
    pub r0_m: f64,
    pub excavated_at_cycle: u64,
    pub particles_removed: usize,
    pub surface_particles: usize,
    /// Mean inward radial displacement of the surface particles (m).
    pub convergence_m: Option<f64>,
    /// The same as a distribution: median, 10–90 % range and the named outliers (a detached disc drifting into
    /// the opening moves the mean, not the median).
    pub convergence: Option<crate::measure::Convergence>,
    pub damage_zone: Option<crate::measure::DamageZone>,
    /// Intact bonds cut by the excavation (removed with the particles; not cracks, not in `bonds_installed`).
    pub bonds_cut: u64,
    /// Cycles over which the removed particles' forces were released (0: all at once).
    pub release_cycles: u64,
}

#[derive(Clone, Debug, Serialize)]
pub struct SupportSummary {
    /// The trigger: cracks since excavation, or "never".
    pub trigger_cracks: crate::support::Trigger,
    pub pressure_pa: Option<f64>,
    pub force_n_per_m: Option<f64>,
    /// The cycle the support switched on (it acts from the next cycle on); None if it never did.
    pub switched_on_at_cycle: Option<u64>,
    /// Cracks since excavation, and in all, at that cycle.
    pub cracks_at_switch: Option<u64>,
    pub cracks_total_at_switch: Option<u64>,
    pub supported_particles_at_switch: Option<usize>,
    /// At the end: supported particles and Σ|F| of the support (N per metre).
    pub supported_particles: usize,
    pub support_force_total_n_per_m: f64,
    /// Surface-set changes since excavation: particles that left (detached, or moved inward more than their
    /// radius) and particles that joined (exposed behind them).
    pub surface_left: usize,
    pub surface_joined: u64,
    pub surface_members: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct MonitorSummary {
    pub point_m: Vec<f64>,
    pub max_head_m: Option<f64>,
    pub max_head_cycle: Option<u64>,
    /// The first exchange after the maximum where the head is below `drop_fraction` × the maximum.
    pub head_drop_cycle: Option<u64>,
    pub drop_fraction: f64,
    /// The head at the last exchange (m).
    pub last_head_m: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct StageSummary {
    pub name: String,
    pub cycles: u64,
    pub ended_by: String,
}

pub enum Outcome {
    Finished(Box<Summary>),
    Interrupted { cycle: u64 },
}

/// Start a run of a scenario file into `opts.out`.
pub fn run_file(file: &Path, opts: &RunOptions) -> Result<Outcome> {
    run_file_with(file, &[], opts)
}

/// Start a run of a scenario file with `--set` overrides applied; the run folder's `scenario.toml` is the
/// overridden text (it names the settings in its header), so a resume or a rerun of it is the same run.
pub fn run_file_with(file: &Path, sets: &[crate::scenario::Setting], opts: &RunOptions) -> Result<Outcome> {
    let text = std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let name = file.display().to_string();
    let text = crate::scenario::with_settings(&text, &name, sets)?;
    let sc = Scenario::parse(&text, &name)?;
    match sc.dimension {
        2 => start::<D2>(&sc, &text, &name, opts),
        _ => start::<D3>(&sc, &text, &name, opts),
    }
}

fn start<D: Dim>(sc: &Scenario, text: &str, file: &str, opts: &RunOptions) -> Result<Outcome> {
    // Build and validate everything before anything is written.
    let (mut world, expansion, warnings) = setup::build::<D>(sc, file)?;
    preflight(sc, file, &world)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let _lock = output::lock_folder(&opts.out)?;
    std::fs::write(opts.out.join("scenario.toml"), text)?;
    output::write_paraview_script(&opts.out)?;
    std::fs::write(
        opts.out.join("timeseries.csv"),
        output::timeseries_header(&world, &extra_header(sc)) + "\n",
    )?;
    if sc.start_from.is_none() {
        // a generated specimen has no forces yet; a saved one keeps its own (`setup::build`)
        world.prime();
    }
    let state = RunState {
        expansion,
        ts_walls: world.walls.iter().map(|w| w.name.clone()).collect(),
        ..Default::default()
    };
    let mut cp = Checkpoint {
        scenario_file: file.to_string(),
        scenario_text: text.to_string(),
        world,
        state,
    };
    drive(sc, &mut cp, opts)
}

/// The checks of a scenario against its built model (walls named in stages, the calibration's platens, the
/// excavations inside the model), run by `seepdem check` and by a run before it writes anything.
pub fn preflight<D: Dim>(sc: &Scenario, file: &str, world: &World<D>) -> Result<()> {
    for (k, st) in sc.stages.iter().enumerate() {
        for name in st.wall_velocity.keys() {
            if !world.walls.iter().any(|w| &w.name == name) {
                return Err(sc
                    .err(
                        file,
                        &format!("stage[{k}].wall_velocity.{name}"),
                        "no wall has this name",
                    )
                    .into());
            }
        }
        for (m, name) in st.remove_walls.iter().enumerate() {
            if !world.walls.iter().any(|w| &w.name == name) {
                let path = format!("stage[{k}].remove_walls[{m}]");
                return Err(sc.err(file, &path, format!("no wall is named \"{name}\"")).into());
            }
        }
    }
    check_excavations(sc, file, world)?;
    crate::fluid::check_void_fraction(sc, file, world)?;
    if sc.calibration.is_some() {
        for name in ["ymin", "ymax"] {
            if !world.walls.iter().any(|w| w.name == name && w.box_side.is_some()) {
                return Err(sc
                    .err(
                        file,
                        "calibration",
                        format!("the platens are the box walls ymin and ymax; there is no box wall \"{name}\""),
                    )
                    .into());
            }
        }
    }
    Ok(())
}

/// Every excavation must cut the model: its centre inside the particles' bounding box and its radius smaller than
/// half the box's smallest side; otherwise it removes nothing or everything.
fn check_excavations<D: Dim>(sc: &Scenario, file: &str, world: &World<D>) -> Result<()> {
    let p = &world.particles;
    if p.is_empty() {
        return Ok(());
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for x in &p.pos {
        for a in 0..2 {
            lo[a] = lo[a].min(x.get(a));
            hi[a] = hi[a].max(x.get(a));
        }
    }
    let half = 0.5 * (hi[0] - lo[0]).min(hi[1] - lo[1]);
    for (k, st) in sc.stages.iter().enumerate() {
        if let Some((what, c, r)) = st.excavate.as_ref().map(|x| ("excavate", &x.center, x.radius)) {
            let inside = (0..2).all(|a| c[a] >= lo[a] && c[a] <= hi[a]);
            if !inside || r >= half {
                return Err(sc
                    .err(
                        file,
                        &format!("stage[{k}].{what}"),
                        format!(
                            "centre {c:?}, radius {r} m does not cut the model: its particles span [{:.4e}, {:.4e}] × \
                             [{:.4e}, {:.4e}] m; the centre must lie inside and the radius be below half the smallest \
                             side ({half:.4e} m)",
                            lo[0], hi[0], lo[1], hi[1]
                        ),
                    )
                    .into());
            }
        }
    }
    Ok(())
}

/// Continue a run from `dir/checkpoint.bin`.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<Outcome> {
    let path = dir.join(CHECKPOINT);
    if !path.is_file() {
        bail!(
            "{} holds no checkpoint to resume ({} is missing)",
            dir.display(),
            path.display()
        );
    }
    let _lock = output::lock_folder(dir)?;
    let (dim, body) = checkpoint_bytes(&path)?;
    let opts = RunOptions {
        out: dir.to_path_buf(),
        ..opts.clone()
    };
    match dim {
        2 => resume_dim::<D2>(&body, &path, &opts),
        3 => resume_dim::<D3>(&body, &path, &opts),
        d => bail!("{}: unknown dimension {d}", path.display()),
    }
}

fn resume_dim<D: Dim>(body: &[u8], path: &Path, opts: &RunOptions) -> Result<Outcome> {
    let mut cp: Checkpoint<D> = load_checkpoint(body, path)?;
    let sc = Scenario::parse(&cp.scenario_text, &cp.scenario_file)?;
    // Keep the time series up to the checkpoint's cycle.
    let ts = opts.out.join("timeseries.csv");
    let old = std::fs::read_to_string(&ts).unwrap_or_default();
    let mut kept = String::new();
    for (k, line) in old.lines().enumerate() {
        let cycle: Option<u64> = line.split(',').next().and_then(|c| c.parse().ok());
        if k == 0 || cycle.map(|c| c <= cp.world.cycle).unwrap_or(false) {
            kept += line;
            kept.push('\n');
        }
    }
    if kept.is_empty() {
        kept = output::timeseries_header(&cp.world, &extra_header(&sc)) + "\n";
    }
    output::write_atomic(&ts, kept.as_bytes())?;
    cp.state.vtk_frames.retain(|(c, _)| *c <= cp.world.cycle);
    drive(&sc, &mut cp, opts)
}

/// Apply a stage's settings without logging (benchmarks, tests).
pub fn apply_stage<D: Dim>(sc: &Scenario, w: &mut World<D>, stage: &StageSpec) {
    start_stage(sc, w, &mut RunState::default(), stage, &|_| {});
}

/// Run one stage to its end without any output (benchmark preparation, tests).
pub fn run_stage_plain<D: Dim>(sc: &Scenario, w: &mut World<D>, st: &mut RunState, stage: &StageSpec) -> u64 {
    apply_stage(sc, w, stage);
    st.stage_cycle = 0;
    while st.stage_cycle < stage.cycles {
        if stage.radius_expansion {
            expand(w, st, stage.cycles);
        }
        w.cycle();
        st.stage_cycle += 1;
        if stop_reason(w, st, stage).is_some() {
            break;
        }
    }
    st.stage_cycle
}

/// Why a stage may end now (checked every 50 cycles, after radius expansion and `min_cycles`): the mean
/// unbalanced-force ratio is at most `stop_ratio` and every servo wall is within its tolerance.
/// The VTK frames of this cycle: particles (with the fluid force per particle when coupled), bonds, cracks and
/// the fluid's cells.
fn write_frames<D: Dim>(w: &World<D>, fluid: Option<&crate::fluid::FluidRun>, dir: &Path) -> Result<()> {
    let extra = fluid
        .map(|r| crate::fluid::particle_force_field(r, w))
        .unwrap_or_default();
    output::write_vtk(w, dir, &extra)?;
    if let Some(run) = fluid {
        crate::fluid::write_vtk(run, w.cycle, dir)?;
    }
    Ok(())
}

/// Radius expansion at the stage's current cycle (`expansion.rs`).
fn expand<D: Dim>(w: &mut World<D>, st: &mut RunState, stage_cycles: u64) {
    crate::expansion::step(w, &mut st.expansion, st.stage_cycle, stage_cycles);
}

fn stop_reason<D: Dim>(w: &World<D>, st: &RunState, stage: &StageSpec) -> Option<String> {
    let r = stage.stop_ratio?;
    if !st.stage_cycle.is_multiple_of(50) || st.expansion.is_some() || st.stage_cycle < stage.min_cycles {
        return None;
    }
    let ratio = w.unbalanced_ratio();
    let tol = stage.servo.as_ref().map(|s| s.tolerance).unwrap_or(f64::INFINITY);
    (ratio <= r && servo_error(w) <= tol).then(|| format!("ratio {ratio:.2e} ≤ {r:e}"))
}

fn start_stage<D: Dim>(sc: &Scenario, w: &mut World<D>, st: &mut RunState, stage: &StageSpec, log: &dyn Fn(String)) {
    if !stage.remove_walls.is_empty() {
        w.walls.retain(|wall| !stage.remove_walls.contains(&wall.name));
        log(format!("stage {}: removed walls {:?}", stage.name, stage.remove_walls));
    }
    if let Some(x) = &stage.carve {
        let n = w.carve([x.center[0], x.center[1]], x.radius);
        log(format!(
            "stage {}: carved a disc of radius {:e} m at {:?}: {n} particles outside it removed",
            stage.name, x.radius, x.center
        ));
    }
    if let Some(x) = &stage.excavate {
        let c = [x.center[0], x.center[1]];
        // the forces to release are those of the particles about to go, evaluated before they do
        let forces = if x.release_cycles > 0 {
            w.forces_of_removed(&w.inside(c, x.radius))
        } else {
            vec![]
        };
        let gone = w.excavate(c, x.radius);
        let surface = w.tunnel.as_ref().map(|t| t.surface_ids.len()).unwrap_or(0);
        log(format!(
            "stage {}: excavated {} particles inside R0 = {:e} m at {:?} ({} bonds cut with them, not counted as \
             damage); {surface} surface particles",
            stage.name, gone.particles, x.radius, x.center, gone.bonds_cut
        ));
        st.excavation.bonds_cut = gone.bonds_cut as u64;
        st.excavation.release = crate::release::ReleaseState::begin(w, &forces, w.cycle, x.release_cycles);
        if x.release_cycles > 0 {
            log(format!(
                "stage {}: the removed particles' forces on {} particles (Σ|F| = {:.4e} N/m) released over {} cycles",
                stage.name,
                forces.len(),
                st.excavation.release.total_force(),
                x.release_cycles
            ));
        }
    }
    if let Some(b) = &stage.install_bonds {
        let n = w.install_bonds(b.gap);
        log(format!(
            "stage {}: installed {n} parallel bonds (gap ≤ {:e} m)",
            stage.name, b.gap
        ));
    }
    w.params.local_damping = stage.local_damping.unwrap_or(sc.damping.local);
    let base = sc.contact_model("").expect("validated").friction();
    w.model.set_friction(stage.friction.unwrap_or(base));
    let planes = sc.walls.as_ref().map(|ws| ws.plane.clone()).unwrap_or_default();
    for wall in &mut w.walls {
        wall.servo = None;
        wall.vel = planes
            .iter()
            .find(|p| p.name == wall.name)
            .and_then(|p| p.velocity.as_ref())
            .map(|v| D::V::from_slice(v))
            .unwrap_or(D::V::zero());
        if let (Some(sv), Some((axis, _))) = (&stage.servo, wall.box_side) {
            wall.servo = Some(Servo {
                stress: sv.stress[axis],
                gain: sv.gain,
                vmax: sv.vmax,
            });
        }
        if let Some(v) = stage.wall_velocity.get(&wall.name) {
            wall.vel = D::V::from_slice(v);
        }
    }
}

/// Time-series columns after the walls': the fluid's, then the calibration test's.
fn extra_header(sc: &Scenario) -> Vec<String> {
    let mut h = sc.fluid.as_ref().map(crate::fluid::header).unwrap_or_default();
    if sc.calibration.is_some() {
        h.extend(crate::calibration::header());
    }
    if sc.support.is_some() {
        h.extend([
            "support_on".into(),
            "supported_particles".into(),
            "support_force_N".into(),
        ]);
    }
    h
}

/// One `timeseries.csv` row: the world's columns, then the coupling's, calibration's and support's.
fn series_row<D: Dim>(sc: &Scenario, cp: &Checkpoint<D>, stage: &str) -> String {
    output::timeseries_row(
        &cp.world,
        &cp.state.ts_walls,
        stage,
        &extra_row(sc, &cp.state, &cp.world),
    )
}

fn extra_row<D: Dim>(sc: &Scenario, st: &RunState, w: &World<D>) -> Vec<String> {
    let mut r = sc
        .fluid
        .as_ref()
        .map(|f| crate::fluid::row(f, &st.fluid))
        .unwrap_or_default();
    if let Some(c) = &sc.calibration {
        r.extend(crate::calibration::row(c, &st.calib, w));
    }
    if sc.support.is_some() {
        let s = &st.support;
        r.extend([
            (s.on as u8).to_string(),
            s.supported().to_string(),
            format!("{:.9e}", s.total_force),
        ]);
    }
    r
}

/// Relative error of the worst servo wall (0 without servo).
pub fn servo_error<D: Dim>(w: &World<D>) -> f64 {
    w.walls
        .iter()
        .filter_map(|wall| {
            let s = wall.servo.as_ref()?;
            Some(((wall.stress() - s.stress) / s.stress.max(1e-300)).abs())
        })
        .fold(0.0, f64::max)
}

/// Append one row to timeseries.csv and flush it, so that a running job's progress can be followed
/// (`tail -f`) row by row.
fn write_row(ts: &mut impl Write, mut row: String) -> std::io::Result<()> {
    row.push('\n');
    ts.write_all(row.as_bytes())?;
    ts.flush()
}

/// Cycles between the run loop's stability checks ([`World::blow_up`]).
pub const GUARD_EVERY: u64 = 100;

fn drive<D: Dim>(sc: &Scenario, cp: &mut Checkpoint<D>, opts: &RunOptions) -> Result<Outcome> {
    let t0 = std::time::Instant::now();
    let elapsed0 = cp.state.elapsed_s;
    let out = &opts.out;
    let vtk_dir = out.join("vtk");
    // one bar per stage (its length the stage's cycle limit, so the eta is the stage's at most), with the
    // stage, its end condition, the cracks and the unbalanced ratio beside it, as PFC's cycle display and
    // LIGGGHTS' thermo output show them; with stdout not a terminal the same status is a line every
    // `STATUS_EVERY` output rows
    let terminal = std::io::stdout().is_terminal();
    let bar = if opts.quiet || !terminal {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(1);
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {prefix} {bar:30} {pos}/{len} ({per_sec}, eta {eta}) {msg}",
            )
            .unwrap(),
        );
        b
    };
    let quiet = opts.quiet;
    let log = |m: String| match (quiet, bar.is_hidden()) {
        (true, _) => {}
        // a hidden bar drops its println: with the output redirected the log goes to stdout as plain lines
        (false, true) => coupling::outln!("{m}"),
        (false, false) => bar.println(m),
    };
    let mut ts = BufWriter::new(OpenOptions::new().append(true).open(out.join("timeseries.csv"))?);
    let mut fluid = if cp.state.fluid.started {
        let mut run = crate::fluid::build(sc, &cp.world, &cp.state.fluid)?;
        if let Some((k, dt)) = &cp.state.fluid_factor {
            run.coupler
                .backend
                .restore_kept_factor(k, *dt)
                .context("rebuilding the seepage solver's factorisation from the checkpoint")?;
        }
        Some(run)
    } else {
        None
    };
    let every = sc.output.every;
    while cp.state.stage < sc.stages.len() {
        let stage = &sc.stages[cp.state.stage];
        if !cp.state.started && opts.stop_before_stage.as_deref() == Some(stage.name.as_str()) {
            ts.flush()?;
            cp.state.elapsed_s = elapsed0 + t0.elapsed().as_secs_f64();
            write_checkpoint(cp, out)?;
            bar.finish_and_clear();
            return Ok(Outcome::Interrupted { cycle: cp.world.cycle });
        }
        if !cp.state.started {
            start_stage(sc, &mut cp.world, &mut cp.state, stage, &log);
            cp.state.started = true;
            if let Some(c) = sc.calibration.as_ref().filter(|c| c.stage == stage.name) {
                cp.state.calib.begin(&cp.world);
                log(format!(
                    "stage {}: {:?} test starts: width {:.4e} m, height {:.4e} m, {} particles in the lateral-strain fit",
                    stage.name,
                    c.test,
                    cp.state.calib.w0,
                    cp.state.calib.h0,
                    cp.state.calib.gauge_ids.len()
                ));
            }
            if let Some(spec) = &sc.fluid {
                if spec.start_stage == stage.name && !cp.state.fluid.started {
                    cp.state.fluid.started = true;
                    cp.state.fluid.start_cycle = cp.world.cycle;
                    cp.state.fluid.last_time = cp.world.time;
                    fluid = Some(crate::fluid::build(sc, &cp.world, &cp.state.fluid)?);
                    log(format!(
                        "stage {}: seepage coupling starts ({}, {:?}, Δt_CFD = {} cycles × Δt_DEM × time_scale {})",
                        stage.name, spec.backend, spec.mode, spec.n_cycle, spec.time_scale
                    ));
                }
            }
            if cp.world.cycle == 0 {
                write_row(&mut ts, series_row(sc, cp, &stage.name))?;
            }
        }
        bar.set_length(stage.cycles.max(1));
        bar.set_position(cp.state.stage_cycle);
        bar.set_prefix(format!(
            "stage {}/{} {}{}",
            cp.state.stage + 1,
            sc.stages.len(),
            stage.name,
            stage
                .stop_ratio
                .map(|r| format!(" (until ratio ≤ {r:e})"))
                .unwrap_or_default()
        ));
        bar.set_message(status(cp, fluid.is_some()));
        let mut ended_by = "cycles".to_string();
        while cp.state.stage_cycle < stage.cycles {
            if stage.radius_expansion {
                expand(&mut cp.world, &mut cp.state, stage.cycles);
            }
            let coupled_t0 = fluid.as_ref().map(|_| std::time::Instant::now());
            cp.state.excavation.release.step(&mut cp.world);
            if let Some(sp) = &sc.support {
                let was_on = cp.state.support.on;
                crate::support::step(sp, &mut cp.state.support, &mut cp.world);
                if cp.state.support.on && !was_on {
                    log(format!(
                        "support on at cycle {} ({} cracks since excavation, trigger {}): {} particles, Σ|F| = {:.4e} N/m",
                        cp.world.cycle,
                        cp.state.support.cracks_at_on.unwrap_or(0),
                        sp.trigger_cracks,
                        cp.state.support.supported(),
                        cp.state.support.total_force
                    ));
                }
            }
            if let (Some(spec), Some(run)) = (&sc.fluid, fluid.as_mut()) {
                // fluid first (the study's order), then the particles run N_cycle cycles with its forces
                match crate::fluid::maybe_exchange(spec, run, &mut cp.state.fluid, &mut cp.world) {
                    Err(e) => {
                        ts.flush()?;
                        write_checkpoint(cp, out)?;
                        return Err(e.context(format!(
                            "the run stopped at cycle {}; its checkpoint is intact ({}): `seepdem resume` retries",
                            cp.world.cycle,
                            out.join(CHECKPOINT).display()
                        )));
                    }
                    Ok(true) => {
                        cp.state.fluid_factor = run.coupler.backend.kept_factor();
                        // the exchange set ext_force to the fluid's forces: the support adds on top
                        crate::support::after_exchange(&cp.state.support, &mut cp.world);
                        cp.state.excavation.release.after_exchange(&mut cp.world);
                        if let Some(ex) = &run.last {
                            let m = &mut cp.state.monitors;
                            m.resize(ex.monitor_heads.len(), Default::default());
                            for (t, h) in m.iter_mut().zip(&ex.monitor_heads) {
                                if let Some(h) = h {
                                    t.push(cp.world.cycle, *h, sc.monitor.drop_fraction);
                                }
                            }
                        }
                    }
                    Ok(false) => {}
                }
            }
            cp.world.cycle();
            if let Some(t) = coupled_t0 {
                cp.state.fluid.coupled_s += t.elapsed().as_secs_f64();
            }
            cp.state.stage_cycle += 1;
            let c = cp.world.cycle;
            if c.is_multiple_of(GUARD_EVERY) {
                if let Some(why) = cp.world.blow_up() {
                    ts.flush()?;
                    bar.finish_and_clear();
                    let kept = if out.join(CHECKPOINT).is_file() {
                        format!("{} holds the last good state", out.join(CHECKPOINT).display())
                    } else {
                        "no checkpoint had been written yet".into()
                    };
                    bail!(
                        "the model became unstable at cycle {c} (stage {}): {why}. The run stopped there; {kept}, and \
                         timeseries.csv holds its rows up to then",
                        stage.name
                    );
                }
            }
            if c.is_multiple_of(every) {
                write_row(&mut ts, series_row(sc, cp, &stage.name))?;
                if !quiet && !terminal && (c / every).is_multiple_of(STATUS_EVERY) {
                    coupling::outln!(
                        "stage {} {}/{} cycles: {}",
                        stage.name,
                        cp.state.stage_cycle,
                        stage.cycles,
                        status(cp, fluid.is_some())
                    );
                }
            }
            // the status string (and its unbalanced-ratio reduction) only for a bar that shows
            if c.is_multiple_of(500) && !bar.is_hidden() {
                bar.set_position(cp.state.stage_cycle);
                bar.set_message(status(cp, fluid.is_some()));
            }
            if sc.output.vtk_every > 0 && c.is_multiple_of(sc.output.vtk_every) {
                write_frames(&cp.world, fluid.as_ref(), &vtk_dir)?;
                cp.state.vtk_frames.push((c, cp.world.time));
            }
            if let Some(why) = stop_reason(&cp.world, &cp.state, stage) {
                ended_by = why;
                break;
            }
            if let Some(c) = sc.calibration.as_ref().filter(|c| c.stage == stage.name) {
                if let Some(why) = cp.state.calib.step(c, &cp.world) {
                    ended_by = why;
                    break;
                }
            }
            let interrupt = opts.stop_at == Some(c);
            if interrupt || (sc.output.checkpoint_every > 0 && c.is_multiple_of(sc.output.checkpoint_every)) {
                ts.flush()?;
                cp.state.elapsed_s = elapsed0 + t0.elapsed().as_secs_f64();
                write_checkpoint(cp, out)?;
            }
            if interrupt {
                bar.finish_and_clear();
                return Ok(Outcome::Interrupted { cycle: c });
            }
        }
        let c = cp.world.cycle;
        if !c.is_multiple_of(every) {
            write_row(&mut ts, series_row(sc, cp, &stage.name))?;
        }
        log(format!(
            "stage {}: {} cycles, ended by {ended_by}; cracks {} tensile / {} shear, ratio {:.2e}{}",
            stage.name,
            cp.state.stage_cycle,
            cp.world.broken[0],
            cp.world.broken[1],
            cp.world.unbalanced_ratio(),
            cp.world
                .walls
                .iter()
                .filter(|w| w.servo.is_some())
                .map(|w| format!(", {} {:.4e} Pa", w.name, w.stress()))
                .collect::<String>()
        ));
        cp.state
            .stages_done
            .push((stage.name.clone(), cp.state.stage_cycle, ended_by));
        write_frames(&cp.world, fluid.as_ref(), &vtk_dir)?;
        if cp.state.vtk_frames.last().map(|f| f.0) != Some(c) {
            cp.state.vtk_frames.push((c, cp.world.time));
        }
        cp.state.stage += 1;
        cp.state.stage_cycle = 0;
        cp.state.started = false;
        ts.flush()?;
        cp.state.elapsed_s = elapsed0 + t0.elapsed().as_secs_f64();
        write_checkpoint(cp, out)?;
    }
    bar.finish_and_clear();
    ts.flush()?;
    output::write_pvd(&vtk_dir, &cp.state.vtk_frames)?;
    crate::figures::write_all(&cp.world, &out.join("figures"))?;
    // the run's history against cycle (PFC's history plots), from its time series
    let history = std::fs::read_to_string(out.join("timeseries.csv"))?;
    std::fs::create_dir_all(out.join("figures"))?;
    crate::figures::history(&history, &out.join("figures").join("timeseries.png"))?;
    if let Some(c) = &sc.calibration {
        crate::figures::calibration_curve(c, &cp.state.calib, &out.join("figures"))?;
    }
    if let Some(run) = &fluid {
        crate::figures::fluid_maps(&cp.world, run, &out.join("figures"))?;
    }
    output::write_atomic(&out.join("events.csv"), output::events_csv(&cp.world).as_bytes())?;
    cp.state.elapsed_s = elapsed0 + t0.elapsed().as_secs_f64();
    let s = summary(sc, cp, opts.threads);
    output::write_json(&out.join("summary.json"), &s)?;
    Ok(Outcome::Finished(Box::new(s)))
}

/// The damage zone's radial bound (R0) of the scenario's excavation.
pub fn zone_radius(sc: &Scenario) -> f64 {
    sc.stages
        .iter()
        .find_map(|s| s.excavate.as_ref())
        .map(|x| x.zone_radius)
        .unwrap_or(3.0)
}

/// Output rows between two status lines when stdout is not a terminal.
const STATUS_EVERY: u64 = 10;

/// The live status of a run: the model's cycle, cracks, unbalanced ratio and, coupled, the monitor heads.
fn status<D: Dim>(cp: &Checkpoint<D>, coupled: bool) -> String {
    let w = &cp.world;
    let mut s = format!(
        "cycle {}, cracks {} t / {} s, ratio {:.2e}",
        w.cycle,
        w.broken[0],
        w.broken[1],
        w.unbalanced_ratio()
    );
    if coupled {
        for k in 0..cp.state.monitors.len() {
            if let Some(h) = cp.state.fluid.monitor_head(k) {
                s += &format!(", head{} {h:.2} m", k + 1);
            }
        }
    }
    s
}

/// Radius expansion: radii grow linearly from their initial scale to their final value over the first 80 %
/// of the stage's cycles (mass follows the radius at constant density), then the assembly settles.
pub fn summary<D: Dim>(sc: &Scenario, cp: &Checkpoint<D>, threads: usize) -> Summary {
    let w = &cp.world;
    Summary {
        title: sc.title.clone(),
        scenario: cp.scenario_file.clone(),
        dimension: D::N,
        contact_model: w.model.name().to_string(),
        particles: w.particles.len(),
        cycles: w.cycle,
        time_s: w.time,
        dt_s: w.dt,
        finished: cp.state.stage >= sc.stages.len(),
        state_hash: format!("{:016x}", w.state_hash()),
        bonds_installed: w.bonds0.iter().map(|&b| b as u64).sum::<u64>() / 2,
        bonds_intact: w.bond_count(),
        cracks_total: w.broken[0] + w.broken[1],
        cracks_tensile: w.broken[0],
        cracks_shear: w.broken[1],
        kinetic_energy_j: w.particles.kinetic_energy(),
        strain_energy_j: w.strain_energy(),
        damping_work_j: w.energy.damping,
        crack_energy_j: w.energy.cracks,
        unbalanced_ratio: w.unbalanced_ratio(),
        walls: w
            .walls
            .iter()
            .map(|wl| WallSummary {
                name: wl.name.clone(),
                stress_pa: wl.stress(),
                position_m: wl.point.to_vec(),
            })
            .collect(),
        stages: cp
            .state
            .stages_done
            .iter()
            .map(|(n, c, e)| StageSummary {
                name: n.clone(),
                cycles: *c,
                ended_by: e.clone(),
            })
            .collect(),
        tunnel: w.tunnel.as_ref().map(|t| TunnelSummary {
            center_m: t.center,
            r0_m: t.r0,
            excavated_at_cycle: t.cycle,
            particles_removed: t.removed,
            surface_particles: t.surface_ids.len(),
            convergence_m: w.convergence(),
            convergence: w.convergence_stats(),
            damage_zone: w.damage_zone(zone_radius(sc)),
            bonds_cut: cp.state.excavation.bonds_cut,
            release_cycles: cp.state.excavation.release.cycles,
        }),
        fluid: sc.fluid.as_ref().map(|f| FluidSummary {
            backend: f.backend.to_string(),
            mode: f.mode,
            n_cycle: f.n_cycle,
            time_scale: f.time_scale,
            exchanges: cp.state.fluid.exchanges,
            fluid_time_s: cp.state.fluid.fluid_time,
            monitor_points_m: f.monitor.clone(),
            last: cp.state.fluid.last_row.iter().map(|v| v.parse().ok()).collect(),
            columns: crate::fluid::header(f),
            max_clamped_cells: cp.state.fluid.clamped_max,
            exchange_seconds: cp.state.fluid.exchange_s,
            exchange_seconds_by_part: cp.state.fluid.exchange_parts_s,
            coupled_seconds: cp.state.fluid.coupled_s,
            coupling_overhead: cp.state.fluid.exchange_s / cp.state.fluid.coupled_s.max(1e-300),
        }),
        calibration: sc
            .calibration
            .as_ref()
            .filter(|_| cp.state.calib.started)
            .map(|c| crate::calibration::summary(c, &cp.state.calib, closing_speed(sc, c))),
        support: sc.support.as_ref().map(|sp| {
            let s = &cp.state.support;
            SupportSummary {
                trigger_cracks: sp.trigger_cracks,
                pressure_pa: sp.pressure,
                force_n_per_m: sp.force,
                switched_on_at_cycle: s.on_cycle,
                cracks_at_switch: s.cracks_at_on,
                cracks_total_at_switch: s.cracks_total_at_on,
                supported_particles_at_switch: s.supported_at_on,
                supported_particles: s.supported(),
                support_force_total_n_per_m: s.total_force,
                surface_left: s.departed.len(),
                surface_joined: s.joined,
                surface_members: s.members.len(),
            }
        }),
        monitors: sc
            .fluid
            .as_ref()
            .map(|f| {
                f.monitor
                    .iter()
                    .enumerate()
                    .map(|(k, p)| {
                        let t = cp.state.monitors.get(k).cloned().unwrap_or_default();
                        MonitorSummary {
                            point_m: p.clone(),
                            max_head_m: t.max_head,
                            max_head_cycle: t.max_cycle,
                            head_drop_cycle: t.drop_cycle,
                            drop_fraction: sc.monitor.drop_fraction,
                            last_head_m: cp.state.fluid.monitor_head(k),
                        }
                    })
                    .collect()
            })
            .unwrap_or_default(),
        neighbor_builds: w.nlist.builds,
        threads,
        wall_clock_s: cp.state.elapsed_s,
        units: "SI; stresses positive in compression; 2D quantities per metre of thickness",
    }
}

/// The platens' closing speed in a calibration's loading stage: ymin's upward plus ymax's downward speed (m/s).
fn closing_speed(sc: &Scenario, c: &crate::calibration::CalibrationSpec) -> f64 {
    let Some(st) = sc.stages.iter().find(|s| s.name == c.stage) else {
        return 0.0;
    };
    let vy = |name: &str| {
        st.wall_velocity
            .get(name)
            .and_then(|v| v.get(1).copied())
            .unwrap_or(0.0)
    };
    vy("ymin") - vy("ymax")
}
