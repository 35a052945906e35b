//! The run driver: a scenario's stages in order, outputs, checkpoints and resume.

use crate::app::calibration::Calibration;
use crate::app::checkpoint::{checkpoint_bytes, load_checkpoint};
pub use crate::app::checkpoint::{read_checkpoint, write_checkpoint, Checkpoint, RunState, CHECKPOINT};
use crate::app::excavation::Excavation;
use crate::app::fixes::Fixes;
use crate::app::output;
use crate::app::scenario::{Scenario, StageSpec};
use crate::app::setup;
use crate::app::support::Support;
use crate::dem::fix::StageClock;
use crate::dem::math::{Dim, VecN, D2, D3};
use crate::dem::walls::Servo;
use crate::dem::world::World;
use crate::fluid::FluidCoupling;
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
    pub calibration: Option<crate::app::calibration::CalibrationSummary>,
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
    pub convergence: Option<crate::app::measure::Convergence>,
    pub damage_zone: Option<crate::app::measure::DamageZone>,
    /// Intact bonds cut by the excavation (removed with the particles; not cracks, not in `bonds_installed`).
    pub bonds_cut: u64,
    /// Cycles over which the removed particles' forces were released (0: all at once).
    pub release_cycles: u64,
}

#[derive(Clone, Debug, Serialize)]
pub struct SupportSummary {
    /// The trigger: cracks since excavation, or "never".
    pub trigger_cracks: crate::app::support::Trigger,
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
pub fn run_file_with(file: &Path, sets: &[crate::app::scenario::Setting], opts: &RunOptions) -> Result<Outcome> {
    let text = std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let name = file.display().to_string();
    let text = crate::app::scenario::with_settings(&text, &name, sets)?;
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
    let fixes = Fixes::of(sc, &mut world, expansion);
    std::fs::write(opts.out.join("scenario.toml"), text)?;
    output::write_paraview_script(&opts.out)?;
    std::fs::write(
        opts.out.join("timeseries.csv"),
        output::timeseries_header(&world, &fixes.columns()) + "\n",
    )?;
    if sc.start_from.is_none() {
        // a generated specimen has no forces yet; a saved one keeps its own (`setup::build`)
        world.prime();
    }
    let state = RunState {
        ts_walls: world.walls.iter().map(|w| w.name.clone()).collect(),
        ..Default::default()
    };
    let mut cp = Checkpoint {
        scenario_file: file.to_string(),
        scenario_text: text.to_string(),
        world,
        state,
        fixes,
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
    setup::check_void_fraction(sc, file, world)?;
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
    let (magic, dim, body) = checkpoint_bytes(&path)?;
    let opts = RunOptions {
        out: dir.to_path_buf(),
        ..opts.clone()
    };
    match dim {
        2 => resume_dim::<D2>(magic, &body, &path, &opts),
        3 => resume_dim::<D3>(magic, &body, &path, &opts),
        d => bail!("{}: unknown dimension {d}", path.display()),
    }
}

fn resume_dim<D: Dim>(magic: [u8; 8], body: &[u8], path: &Path, opts: &RunOptions) -> Result<Outcome> {
    let saved = load_checkpoint::<D>(magic, body, path)?;
    let sc = Scenario::parse(&saved.scenario_text, &saved.scenario_file)?;
    let mut world = saved.world;
    // each fix reads its own section (the fluid rebuilds its solver here)
    let mut fixes = Fixes::of(&sc, &mut world, None);
    fixes
        .restore(&saved.sections, &mut world, saved.legacy)
        .with_context(|| format!("resuming from {}", path.display()))?;
    let mut cp = Checkpoint {
        scenario_file: saved.scenario_file,
        scenario_text: saved.scenario_text,
        world,
        state: saved.state,
        fixes,
    };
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
        kept = output::timeseries_header(&cp.world, &cp.fixes.columns()) + "\n";
    }
    output::write_atomic(&ts, kept.as_bytes())?;
    cp.state.vtk_frames.retain(|(c, _)| *c <= cp.world.cycle);
    drive(&sc, &mut cp, opts)
}

/// Apply a stage's own settings without logging (benchmarks, tests).
pub fn apply_stage<D: Dim>(sc: &Scenario, w: &mut World<D>, stage: &StageSpec) {
    start_stage(sc, w, stage, &|_| {});
}

/// Run stage `k` to its end without any output (benchmark preparation, tests), its fixes acting as in a run.
pub fn run_stage_plain<D: Dim>(sc: &Scenario, w: &mut World<D>, fixes: &mut Fixes<D>, k: usize) -> Result<u64> {
    let stage = &sc.stages[k];
    apply_stage(sc, w, stage);
    let log = |_: String| {};
    let mut clock = StageClock {
        index: k,
        name: &stage.name,
        cycle: 0,
        cycles: stage.cycles,
    };
    fixes.start_stage(w, clock, &log)?;
    while clock.cycle < stage.cycles {
        fixes.pre_cycle(w, clock, &log)?;
        w.cycle();
        clock.cycle += 1;
        if stop_reason(w, fixes, clock.cycle, stage).is_some() {
            break;
        }
        if fixes.post_cycle(w, clock, &log).is_some() {
            break;
        }
    }
    Ok(clock.cycle)
}

/// Why a stage may end now (checked every 50 cycles, after radius expansion and `min_cycles`): the mean
/// unbalanced-force ratio is at most `stop_ratio` and every servo wall is within its tolerance.
/// The VTK frames of this cycle: particles (with the fixes' per-particle fields: the fluid force), bonds, cracks
/// and the fixes' own (the fluid's cells).
fn write_frames<D: Dim>(w: &World<D>, fixes: &Fixes<D>, dir: &Path) -> Result<()> {
    output::write_vtk(w, dir, &fixes.particle_fields(w))?;
    fixes.write_frames(w, dir)
}

fn stop_reason<D: Dim>(w: &World<D>, fixes: &Fixes<D>, stage_cycle: u64, stage: &StageSpec) -> Option<String> {
    let r = stage.stop_ratio?;
    if !stage_cycle.is_multiple_of(50) || fixes.hold_stage() || stage_cycle < stage.min_cycles {
        return None;
    }
    let ratio = w.unbalanced_ratio();
    let tol = stage.servo.as_ref().map(|s| s.tolerance).unwrap_or(f64::INFINITY);
    (ratio <= r && servo_error(w) <= tol).then(|| format!("ratio {ratio:.2e} ≤ {r:e}"))
}

/// A stage's own settings: walls removed, a disc carved, bonds installed, damping, friction, wall motions and
/// servos (the fixes' stage start follows: the excavation, the coupling's start, a test's start).
fn start_stage<D: Dim>(sc: &Scenario, w: &mut World<D>, stage: &StageSpec, log: &dyn Fn(String)) {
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

/// One `timeseries.csv` row: the world's columns, then the fixes'.
fn series_row<D: Dim>(cp: &Checkpoint<D>, stage: &str) -> String {
    output::timeseries_row(&cp.world, &cp.state.ts_walls, stage, &cp.fixes.row(&cp.world))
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

/// The world's settings of a run that the checkpoint does not keep (set again on resume): the spatial sort
/// (`neighbor.sort`), the orientation tracking (`orientation_tracking`) and how often the stiffness sums are formed under a fixed timestep (every `GUARD_EVERY`
/// cycles, when the guard reads them).
pub fn run_settings<D: Dim>(sc: &Scenario, w: &mut World<D>) {
    w.sort = sc.neighbor.sort;
    w.orientation = sc.orientation_tracking;
    w.stiffness_every = GUARD_EVERY;
}

/// One bar per stage (its length the stage's cycle limit, so the eta is the stage's at most), with the stage, its
/// end condition, the cracks and the unbalanced ratio beside it, as PFC's cycle display and LIGGGHTS' thermo output
/// show them; hidden when quiet or when stdout is not a terminal (the same status is then a line every
/// `STATUS_EVERY` output rows).
fn progress_bar(opts: &RunOptions) -> ProgressBar {
    if opts.quiet || !std::io::stdout().is_terminal() {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(1);
    b.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {prefix} {bar:30} {pos}/{len} ({per_sec}, eta {eta}) {msg}",
        )
        .expect("a valid template"),
    );
    b
}

/// The run loop: the stages in order from where the checkpoint stands, each cycle with its fixes, the outputs
/// and the checkpoints; at the end the figures, the events and the summary.
fn drive<D: Dim>(sc: &Scenario, cp: &mut Checkpoint<D>, opts: &RunOptions) -> Result<Outcome> {
    run_settings(sc, &mut cp.world);
    let mut d = Driver::new(sc, opts, cp.state.elapsed_s)?;
    while cp.state.stage < sc.stages.len() {
        if let Some(stopped) = d.stage(cp)? {
            return Ok(stopped);
        }
    }
    d.bar.finish_and_clear();
    d.ts.flush()?;
    let elapsed = d.elapsed();
    finish(sc, cp, &opts.out, opts.threads, elapsed)
}

/// What the run loop carries from stage to stage: the scenario and options, the progress bar, the time series
/// being written and the wall clock.
struct Driver<'a> {
    sc: &'a Scenario,
    opts: &'a RunOptions,
    vtk_dir: PathBuf,
    bar: ProgressBar,
    ts: BufWriter<std::fs::File>,
    t0: std::time::Instant,
    /// The seconds of the runs before this one (a resumed run's).
    elapsed0: f64,
    /// Status lines on stdout (not quiet, stdout not a terminal: no bar to show them).
    plain_status: bool,
}

/// How one cycle of a stage ended: the stage goes on, it ended (why), or the run stops here (interrupted).
enum Step {
    Next,
    Ended(String),
    Interrupted(u64),
}

/// A log line: above the bar, or on stdout when the bar is hidden (output redirected), nothing when quiet.
fn log_line(quiet: bool, bar: &ProgressBar, m: String) {
    match (quiet, bar.is_hidden()) {
        (true, _) => {}
        // a hidden bar drops its println: with the output redirected the log goes to stdout as plain lines
        (false, true) => coupling::outln!("{m}"),
        (false, false) => bar.println(m),
    }
}

/// A stage's clock at `cycle` of stage `k`.
fn clock(k: usize, stage: &StageSpec, cycle: u64) -> StageClock<'_> {
    StageClock {
        index: k,
        name: &stage.name,
        cycle,
        cycles: stage.cycles,
    }
}

impl<'a> Driver<'a> {
    fn new(sc: &'a Scenario, opts: &'a RunOptions, elapsed0: f64) -> Result<Self> {
        let out = &opts.out;
        Ok(Driver {
            sc,
            opts,
            vtk_dir: out.join("vtk"),
            bar: progress_bar(opts),
            ts: BufWriter::new(OpenOptions::new().append(true).open(out.join("timeseries.csv"))?),
            t0: std::time::Instant::now(),
            elapsed0,
            plain_status: !opts.quiet && !std::io::stdout().is_terminal(),
        })
    }

    /// The seconds of the whole run up to now.
    fn elapsed(&self) -> f64 {
        self.elapsed0 + self.t0.elapsed().as_secs_f64()
    }

    /// The checkpoint with the time series flushed and the elapsed time brought up to now.
    fn save<D: Dim>(&mut self, cp: &mut Checkpoint<D>) -> Result<()> {
        self.ts.flush()?;
        cp.state.elapsed_s = self.elapsed();
        write_checkpoint(cp, &self.opts.out)
    }

    /// The checkpoint's stage from where it stands to its end; `Some` where the run stops before its end.
    fn stage<D: Dim>(&mut self, cp: &mut Checkpoint<D>) -> Result<Option<Outcome>> {
        let (sc, k) = (self.sc, cp.state.stage);
        let stage = &sc.stages[k];
        if !cp.state.started && self.opts.stop_before_stage.as_deref() == Some(stage.name.as_str()) {
            self.save(cp)?;
            self.bar.finish_and_clear();
            return Ok(Some(Outcome::Interrupted { cycle: cp.world.cycle }));
        }
        if !cp.state.started {
            let (quiet, bar) = (self.opts.quiet, &self.bar);
            let log = |m: String| log_line(quiet, bar, m);
            start_stage(sc, &mut cp.world, stage, &log);
            cp.fixes
                .start_stage(&mut cp.world, clock(k, stage, cp.state.stage_cycle), &log)?;
            cp.state.started = true;
            if cp.world.cycle == 0 {
                write_row(&mut self.ts, series_row(cp, &stage.name))?;
            }
        }
        self.show_stage(cp, k, stage);
        let mut ended_by = "cycles".to_string();
        while cp.state.stage_cycle < stage.cycles {
            match self.cycle(cp, k, stage)? {
                Step::Next => {}
                Step::Ended(why) => {
                    ended_by = why;
                    break;
                }
                Step::Interrupted(c) => return Ok(Some(Outcome::Interrupted { cycle: c })),
            }
        }
        let (quiet, bar) = (self.opts.quiet, &self.bar);
        let log = |m: String| log_line(quiet, bar, m);
        end_stage(sc, cp, &mut self.ts, &self.vtk_dir, ended_by, &log)?;
        self.save(cp)?;
        Ok(None)
    }

    /// The bar set for stage `k`: its length, where it stands, the stage and its end condition.
    fn show_stage<D: Dim>(&self, cp: &Checkpoint<D>, k: usize, stage: &StageSpec) {
        self.bar.set_length(stage.cycles.max(1));
        self.bar.set_position(cp.state.stage_cycle);
        self.bar.set_prefix(format!(
            "stage {}/{} {}{}",
            k + 1,
            self.sc.stages.len(),
            stage.name,
            stage
                .stop_ratio
                .map(|r| format!(" (until ratio ≤ {r:e})"))
                .unwrap_or_default()
        ));
        self.bar.set_message(status(cp));
    }

    /// One cycle of stage `k` with its fixes, the stability guard, the outputs, the stage's stopping rules and
    /// the checkpoints.
    fn cycle<D: Dim>(&mut self, cp: &mut Checkpoint<D>, k: usize, stage: &StageSpec) -> Result<Step> {
        let out = &self.opts.out;
        let (quiet, bar) = (self.opts.quiet, &self.bar);
        let log = |m: String| log_line(quiet, bar, m);
        if let Err(e) = cp
            .fixes
            .pre_cycle(&mut cp.world, clock(k, stage, cp.state.stage_cycle), &log)
        {
            self.save(cp)?;
            self.bar.finish_and_clear();
            return Err(e.context(format!(
                "the run stopped at cycle {}; its checkpoint is intact ({}): `seepdem resume` retries",
                cp.world.cycle,
                out.join(CHECKPOINT).display()
            )));
        }
        cp.world.cycle();
        cp.state.stage_cycle += 1;
        let c = cp.world.cycle;
        if c.is_multiple_of(GUARD_EVERY) {
            if let Some(why) = cp.world.blow_up() {
                self.ts.flush()?;
                self.bar.finish_and_clear();
                return Err(unstable(out, c, &stage.name, &why));
            }
        }
        cycle_outputs(
            self.sc,
            cp,
            &mut self.ts,
            &self.bar,
            &self.vtk_dir,
            stage,
            self.plain_status,
        )?;
        if let Some(why) = stop_reason(&cp.world, &cp.fixes, cp.state.stage_cycle, stage) {
            return Ok(Step::Ended(why));
        }
        let (quiet, bar) = (self.opts.quiet, &self.bar);
        let log = |m: String| log_line(quiet, bar, m);
        if let Some(why) = cp
            .fixes
            .post_cycle(&mut cp.world, clock(k, stage, cp.state.stage_cycle), &log)
        {
            return Ok(Step::Ended(why));
        }
        let interrupt = self.opts.stop_at == Some(c);
        let every = self.sc.output.checkpoint_every;
        if interrupt || (every > 0 && c.is_multiple_of(every)) {
            self.save(cp)?;
        }
        if interrupt {
            self.bar.finish_and_clear();
            return Ok(Step::Interrupted(c));
        }
        Ok(Step::Next)
    }
}

/// The error of a model that became unstable at cycle `c`, saying what is kept.
fn unstable(out: &Path, c: u64, stage: &str, why: &str) -> anyhow::Error {
    let kept = if out.join(CHECKPOINT).is_file() {
        format!("{} holds the last good state", out.join(CHECKPOINT).display())
    } else {
        "no checkpoint had been written yet".into()
    };
    anyhow::anyhow!(
        "the model became unstable at cycle {c} (stage {stage}): {why}. The run stopped there; {kept}, and \
         timeseries.csv holds its rows up to then"
    )
}

/// After a cycle: the time-series row every `output.every` cycles (with a status line every `STATUS_EVERY` rows
/// when `status_lines`: no bar shows), the bar's status every 500 cycles, the VTK frames every `vtk_every`.
fn cycle_outputs<D: Dim>(
    sc: &Scenario,
    cp: &mut Checkpoint<D>,
    ts: &mut impl Write,
    bar: &ProgressBar,
    vtk_dir: &Path,
    stage: &StageSpec,
    status_lines: bool,
) -> Result<()> {
    let c = cp.world.cycle;
    let every = sc.output.every;
    if c.is_multiple_of(every) {
        write_row(ts, series_row(cp, &stage.name))?;
        if status_lines && (c / every).is_multiple_of(STATUS_EVERY) {
            coupling::outln!(
                "stage {} {}/{} cycles: {}",
                stage.name,
                cp.state.stage_cycle,
                stage.cycles,
                status(cp)
            );
        }
    }
    // the status string (and its unbalanced-ratio reduction) only for a bar that shows
    if c.is_multiple_of(500) && !bar.is_hidden() {
        bar.set_position(cp.state.stage_cycle);
        bar.set_message(status(cp));
    }
    if sc.output.vtk_every > 0 && c.is_multiple_of(sc.output.vtk_every) {
        write_frames(&cp.world, &cp.fixes, vtk_dir)?;
        cp.state.vtk_frames.push((c, cp.world.time));
    }
    Ok(())
}

/// A stage's end: its last row and frames, its log line and record; the next stage is due.
fn end_stage<D: Dim>(
    sc: &Scenario,
    cp: &mut Checkpoint<D>,
    ts: &mut impl Write,
    vtk_dir: &Path,
    ended_by: String,
    log: &dyn Fn(String),
) -> Result<()> {
    let stage = &sc.stages[cp.state.stage];
    let c = cp.world.cycle;
    if !c.is_multiple_of(sc.output.every) {
        write_row(ts, series_row(cp, &stage.name))?;
    }
    let w = &cp.world;
    log(format!(
        "stage {}: {} cycles, ended by {ended_by}; cracks {} tensile / {} shear, ratio {:.2e}{}",
        stage.name,
        cp.state.stage_cycle,
        w.broken[0],
        w.broken[1],
        w.unbalanced_ratio(),
        w.walls
            .iter()
            .filter(|w| w.servo.is_some())
            .map(|w| format!(", {} {:.4e} Pa", w.name, w.stress()))
            .collect::<String>()
    ));
    cp.state
        .stages_done
        .push((stage.name.clone(), cp.state.stage_cycle, ended_by));
    write_frames(&cp.world, &cp.fixes, vtk_dir)?;
    if cp.state.vtk_frames.last().map(|f| f.0) != Some(c) {
        cp.state.vtk_frames.push((c, cp.world.time));
    }
    cp.state.stage += 1;
    cp.state.stage_cycle = 0;
    cp.state.started = false;
    Ok(())
}

/// The end of a run: the frame index, the figures (the world's, the history, the fixes'), the events and the
/// summary.
fn finish<D: Dim>(sc: &Scenario, cp: &mut Checkpoint<D>, out: &Path, threads: usize, elapsed: f64) -> Result<Outcome> {
    let vtk_dir = out.join("vtk");
    output::write_pvd(&vtk_dir, &cp.state.vtk_frames)?;
    let figures = out.join("figures");
    let tunnel = cp.fixes.tunnel();
    crate::app::figures::write_all(&cp.world, tunnel, &figures)?;
    // the run's history against cycle (PFC's history plots), from its time series
    let history = std::fs::read_to_string(out.join("timeseries.csv"))?;
    std::fs::create_dir_all(&figures)?;
    crate::app::figures::history(&history, &figures.join("timeseries.png"))?;
    cp.fixes.write_figures(&cp.world, &figures)?;
    if let Some(run) = cp.fixes.get::<FluidCoupling>().and_then(|f| f.plane_run()) {
        crate::app::figures::fluid_maps(&cp.world, tunnel, run, &figures)?;
    }
    output::write_atomic(&out.join("events.csv"), output::events_csv(&cp.world).as_bytes())?;
    cp.state.elapsed_s = elapsed;
    let s = summary(sc, cp, threads);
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
fn status<D: Dim>(cp: &Checkpoint<D>) -> String {
    let w = &cp.world;
    format!(
        "cycle {}, cracks {} t / {} s, ratio {:.2e}{}",
        w.cycle,
        w.broken[0],
        w.broken[1],
        w.unbalanced_ratio(),
        cp.fixes.status()
    )
}

/// The run's summary (`summary.json`): the world's state, the stages and each fix's record.
pub fn summary<D: Dim>(sc: &Scenario, cp: &Checkpoint<D>, threads: usize) -> Summary {
    let w = &cp.world;
    let excavation = cp.fixes.get::<Excavation>();
    let fluid = cp.fixes.get::<FluidCoupling>();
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
        tunnel: excavation.and_then(|x| tunnel_summary(sc, x, w)),
        fluid: fluid.map(|f| fluid_summary(f, D::N)),
        calibration: cp.fixes.get::<Calibration>().and_then(|c| c.summary()),
        support: cp.fixes.get::<Support>().map(support_summary),
        monitors: fluid.map(|fl| monitor_summaries(sc, fl)).unwrap_or_default(),
        neighbor_builds: w.nlist.builds,
        threads,
        wall_clock_s: cp.state.elapsed_s,
        units: "SI; stresses positive in compression; 2D quantities per metre of thickness",
    }
}

/// The summary's tunnel section: none before the excavation.
fn tunnel_summary<D: Dim>(sc: &Scenario, x: &Excavation, w: &World<D>) -> Option<TunnelSummary> {
    let t = x.tunnel()?;
    Some(TunnelSummary {
        center_m: t.center,
        r0_m: t.r0,
        excavated_at_cycle: t.cycle,
        particles_removed: t.removed,
        surface_particles: t.surface_ids.len(),
        convergence_m: t.convergence(w),
        convergence: t.convergence_stats(w),
        damage_zone: Some(t.damage_zone(w, zone_radius(sc))),
        bonds_cut: x.state.bonds_cut,
        release_cycles: x.state.release.cycles,
    })
}

/// The summary's fluid section: the coupling's settings, its exchanges and their cost.
fn fluid_summary(fl: &FluidCoupling, sc_dimension: usize) -> FluidSummary {
    let (f, st) = (fl.spec(), fl.state());
    FluidSummary {
        backend: f.backend.to_string(),
        mode: f.mode,
        n_cycle: f.n_cycle,
        time_scale: f.time_scale,
        exchanges: st.exchanges,
        fluid_time_s: st.fluid_time,
        monitor_points_m: f.monitor.clone(),
        last: st.last_row.iter().map(|v| v.parse().ok()).collect(),
        columns: crate::fluid::header(f, sc_dimension),
        max_clamped_cells: st.clamped_max,
        exchange_seconds: st.exchange_s,
        exchange_seconds_by_part: st.exchange_parts_s,
        coupled_seconds: st.coupled_s,
        coupling_overhead: st.exchange_s / st.coupled_s.max(1e-300),
    }
}

/// The summary's support section: the trigger, the switch-on and the supported surface.
fn support_summary(sp: &Support) -> SupportSummary {
    let (s, spec) = (&sp.state, sp.spec());
    SupportSummary {
        trigger_cracks: spec.trigger_cracks,
        pressure_pa: spec.pressure,
        force_n_per_m: spec.force,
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
}

/// The summary's monitor points: each one's head record.
fn monitor_summaries(sc: &Scenario, fl: &FluidCoupling) -> Vec<MonitorSummary> {
    fl.spec()
        .monitor
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let t = fl.section.monitors.get(k).cloned().unwrap_or_default();
            MonitorSummary {
                point_m: p.clone(),
                max_head_m: t.max_head,
                max_head_cycle: t.max_cycle,
                head_drop_cycle: t.drop_cycle,
                drop_fraction: sc.monitor.drop_fraction,
                last_head_m: fl.state().monitor_head(k),
            }
        })
        .collect()
}
