use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use seepdem::app::run::{self, Outcome, RunOptions};
use seepdem::app::scenario::{Scenario, ScenarioError};
use seepdem::dem::math::{Dim, VecN, D2, D3};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "seepdem",
    version,
    about = "Bonded-particle DEM for rock around tunnels, coupled to seepage"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// How a run executes (shared by `run` and `resume`).
#[derive(clap::Args)]
struct Exec {
    /// Worker threads (results are identical for any count).
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// No progress bar or stage messages.
    #[arg(long)]
    quiet: bool,
    /// Stop with a checkpoint when this cycle is reached, as if interrupted (continue with `seepdem resume`).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    stop_at: Option<u64>,
}

impl Exec {
    fn options(&self, out: &Path) -> RunOptions {
        RunOptions {
            out: out.to_path_buf(),
            quiet: self.quiet,
            stop_at: self.stop_at,
            stop_before_stage: None,
            threads: threads(self.threads),
        }
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario file.
    Run {
        /// The scenario file (TOML; README, "Scenario files").
        file: PathBuf,
        /// Output folder (default: runs/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scenario key, KEY=VALUE in TOML syntax (repeatable): `--set damping.local=0.05`,
        /// `--set stage.excavate.excavate.release_cycles=5000`, `--set stage.in-situ.servo.stress=[3e6,1e6]`
        /// (stages by name or index). The run folder's scenario.toml records the result.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<seepdem::app::scenario::Setting>,
        #[command(flatten)]
        exec: Exec,
    },
    /// Write a commented starting scenario of a kind (the shipped example it is), to FILE or stdout.
    Init {
        /// What to start from: tunnel (the main job: specimen, in-situ state, excavation and transient seepage in
        /// one file), tunnel-quick (the same on discs five times larger, 30 s), specimen (the study's full-size
        /// specimen), uniaxial (the calibration test), seepage (the seepage solver alone), settle3d (LIGGGHTS'
        /// benchmark of spheres settling, hertz).
        #[arg(value_parser = init_names())]
        kind: String,
        /// Where to write it (refused if it exists); stdout without it.
        file: Option<PathBuf>,
    },
    /// Validate a scenario and print the derived values.
    Check {
        /// The scenario file to validate.
        file: PathBuf,
        /// Override a scenario key, as `run --set` does (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<seepdem::app::scenario::Setting>,
    },
    /// Run the embedded seepage solver alone on a seepage scenario (mesh, boundary conditions, K, S_s, steps).
    Seepage {
        /// The seepage scenario file (README, "Commands": `seepdem seepage`).
        file: PathBuf,
        /// Output folder (default: runs/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Continue a run from its folder's checkpoint.
    Resume {
        /// A run folder holding `checkpoint.bin` (the `--out` of an interrupted run).
        dir: PathBuf,
        #[command(flatten)]
        exec: Exec,
    },
    /// Run a study: several schemes of one scenario from one shared specimen, side by side.
    Study {
        #[command(subcommand)]
        study: StudyCmd,
    },
    /// Run a verification problem (`all` for every one).
    Verify {
        /// The problem (README, "Verification"), or `all`.
        #[arg(value_parser = verify_names())]
        name: String,
        /// One JSON line: name, metric, value, tolerance, pass.
        #[arg(long)]
        json: bool,
    },
    /// Run a benchmark case.
    Bench {
        /// The case (README, "Benchmarks"): the peers' settling and bonded benchmarks.
        #[arg(value_parser = bench_names())]
        name: String,
        /// One JSON line: the case, particles, steps, seconds, particle-steps per second, peak memory, heights and energies.
        #[arg(long)]
        json: bool,
        /// Worker threads (default: all cores).
        #[arg(long, value_parser = parse_threads)]
        threads: Option<usize>,
        /// Write the start state as a LAMMPS/LIGGGHTS data file and exit (for the peers' side of the benchmark).
        #[arg(long)]
        write_data: Option<PathBuf>,
        /// Grow the case to about this many times its particles at the same packing and height (settle3d 5: 100k
        /// spheres, 25: 500k; bonded2d 4: 280k discs), to see the cost per particle-step as the work grows.
        #[arg(long, default_value_t = 1.0)]
        scale: f64,
        /// Cycles of the timed stage (default: the case's own).
        #[arg(long)]
        steps: Option<u64>,
    },
}

#[derive(Subcommand)]
enum StudyCmd {
    /// The study's §3.4: support switched on at 0, 50, 100, 150 cracks since excavation, or never.
    SupportTiming(SupportTimingArgs),
    /// A parameter sweep: the scenario once per combination of the `--set` lists, side by side (resumable),
    /// and sweep.md: each run against the study's claims, with the noise floor of `--noise`.
    Sweep(SweepArgs),
    /// The whole study (Figs. 5–14, quick variants) from examples/, and study.md: each claim beside the number.
    Paper(PaperArgs),
    /// The support trigger that minimises the final damage: a bracketing search over integer triggers, every
    /// scheme from one shared specimen.
    SupportSearch(SupportSearchArgs),
}

#[derive(clap::Args)]
struct SupportTimingArgs {
    /// A scenario with a `[support]` table and an `excavate` stage (examples/support.toml).
    file: PathBuf,
    /// Output folder (default: runs/<scenario name>-support-timing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The triggers, comma separated: crack counts or `never` (default 0,50,100,150,never).
    #[arg(long, value_delimiter = ',')]
    triggers: Option<Vec<seepdem::app::support::Trigger>>,
    /// Cores to use in all (default: all); each scheme gets threads / jobs.
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// Schemes run at once (default: min(schemes, threads)).
    #[arg(long)]
    jobs: Option<usize>,
    /// No progress output; the summary lines only.
    #[arg(long)]
    quiet: bool,
}

#[derive(clap::Args)]
struct SweepArgs {
    /// The scenario whose keys the sweep sets (e.g. examples/tunnel.toml).
    file: PathBuf,
    /// A key and its values, KEY=V1,V2,… in TOML syntax (repeatable; every combination runs):
    /// `--set stage.in-situ.install_bonds.at=start,isotropic-mean,end`,
    /// `--set stage.excavate.local_damping=0.7,0.05`.
    #[arg(long = "set", value_name = "KEY=V1,V2")]
    sets: Vec<seepdem::app::sweep::SweepKey>,
    /// A key whose values should not matter (another packing, the tunnel shifted by a few discs): the
    /// innermost dimension, whose spread is the noise floor of every comparison.
    #[arg(long, value_name = "KEY=V1,V2")]
    noise: Option<seepdem::app::sweep::SweepKey>,
    /// Output folder (default: runs/<scenario name>-sweep).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Cores to use in all (default: all); each scheme gets threads / jobs.
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// Schemes run at once (default: min(schemes, threads)).
    #[arg(long)]
    jobs: Option<usize>,
    /// No progress output; the summary lines only.
    #[arg(long)]
    quiet: bool,
}

#[derive(clap::Args)]
struct PaperArgs {
    /// Output folder of the runs (default: runs/study-paper).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Where study.md and its small figures go (default: the output folder; `--docs docs` for the repository's).
    #[arg(long)]
    docs: Option<PathBuf>,
    /// Cores to use in all (default: all).
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// Runs at once (default: the cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// No progress output; the summary lines only.
    #[arg(long)]
    quiet: bool,
}

#[derive(clap::Args)]
struct SupportSearchArgs {
    /// A scenario with a `[support]` table and an `excavate` stage (examples/support.toml).
    file: PathBuf,
    /// What to minimise: cracks (since excavation), damage_radius (R_d/R0), inflow (m³/s per metre),
    /// convergence (m).
    #[arg(long, default_value = "cracks")]
    objective: seepdem::app::study::Objective,
    /// The triggers searched, LO,HI (default: 0 to the unsupported run's final cracks since excavation).
    #[arg(long, value_delimiter = ',', num_args = 1)]
    range: Option<Vec<u64>>,
    /// Stop when the best trigger's evaluated neighbours are at most this many cracks away.
    #[arg(long, default_value_t = 1)]
    tolerance: u64,
    /// Runs in all, "never" and the range's ends included.
    #[arg(long, default_value_t = 16)]
    max_runs: usize,
    /// Output folder (default: runs/<scenario name>-support-search).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Cores to use in all (default: all); each scheme gets threads / jobs.
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// New triggers per search round, run side by side (default: min(threads, 4)).
    #[arg(long)]
    jobs: Option<usize>,
    /// No progress output; the summary lines only.
    #[arg(long)]
    quiet: bool,
}

/// `seepdem verify`'s names, listed in `--help` and checked by clap.
fn verify_names() -> clap::builder::PossibleValuesParser {
    let mut v: Vec<&'static str> = seepdem::app::verify::NAMES.to_vec();
    v.push("all");
    clap::builder::PossibleValuesParser::new(v)
}

/// `seepdem init`'s kinds: the shipped examples a scenario starts from, each complete and commented.
const INIT_KINDS: [(&str, &str); 7] = [
    ("tunnel", include_str!("../examples/tunnel.toml")),
    ("tunnel-quick", include_str!("../examples/tunnel-quick.toml")),
    ("specimen", include_str!("../examples/specimen.toml")),
    ("uniaxial", include_str!("../examples/uniaxial.toml")),
    ("seepage", include_str!("../examples/seepage-halo.toml")),
    ("settle3d", include_str!("../examples/settle3d.toml")),
    ("tunnel-3d", include_str!("../examples/tunnel-3d.toml")),
];

fn init_names() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(INIT_KINDS.iter().map(|(n, _)| *n))
}

/// `seepdem init KIND [FILE]`: the example with a first line that says where it came from and how to run it.
fn init(kind: &str, file: Option<&std::path::Path>) -> Result<()> {
    let (_, text) = INIT_KINDS
        .iter()
        .find(|(n, _)| *n == kind)
        .with_context(|| format!("no scenario kind `{kind}`"))?;
    let run = if kind == "seepage" { "seepage" } else { "run" };
    let name = file
        .map(|f| f.display().to_string())
        .unwrap_or_else(|| format!("{kind}.toml"));
    let header = format!(
        "# Written by `seepdem init {kind}` from the shipped example; edit it, check it with `seepdem check {name}`, run it \
         with `seepdem {run} {name}`.\n"
    );
    let out = header + text;
    match file {
        Some(f) => {
            let mut w = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(f)
                .with_context(|| format!("writing {} (an existing file is never overwritten)", f.display()))?;
            std::io::Write::write_all(&mut w, out.as_bytes())?;
            coupling::outln!("wrote {} ({kind})", f.display());
        }
        None => coupling::out!("{out}"),
    }
    Ok(())
}

/// `seepdem bench`'s cases.
fn bench_names() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(seepdem::app::bench::CASES.iter().map(|(n, _)| *n))
}

/// The most worker threads any command accepts: far beyond any machine's cores, far below what would exhaust the
/// operating system's thread limit before the first cycle.
const MAX_THREADS: usize = 1024;

/// `--threads N`: a count from 1 to [`MAX_THREADS`], refused before any file is written.
fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|_| format!("`{s}` is not a thread count"))?;
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    if n == 0 || n > MAX_THREADS {
        return Err(format!(
            "{n} worker threads: give 1 to {MAX_THREADS} (this machine has {cores} cores)"
        ));
    }
    Ok(n)
}

fn threads(n: Option<usize>) -> usize {
    let n = n.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    let _ = rayon::ThreadPoolBuilder::new().num_threads(n).build_global();
    n
}

fn report(outcome: Outcome, out: &Path, quiet: bool) {
    match outcome {
        Outcome::Finished(s) => {
            if !quiet {
                coupling::outln!(
                    "finished: {} cycles, {} particles, cracks {} ({} tensile, {} shear), outputs in {}",
                    s.cycles,
                    s.particles,
                    s.cracks_total,
                    s.cracks_tensile,
                    s.cracks_shear,
                    out.display()
                );
                if let Some(t) = &s.tunnel {
                    print_tunnel(t, &s.monitors);
                }
                if let Some(f) = &s.fluid {
                    print_fluid(f, s.dimension);
                }
                if let Some(c) = &s.calibration {
                    print_calibration(c);
                }
            }
        }
        Outcome::Interrupted { cycle } => {
            coupling::outln!("stopped at cycle {cycle}; checkpoint in {}", out.display());
        }
    }
}

/// The tunnel's headline: the damage zone around it and the head at the monitor points.
fn print_tunnel(t: &seepdem::app::run::TunnelSummary, monitors: &[seepdem::app::run::MonitorSummary]) {
    if let Some(z) = &t.damage_zone {
        coupling::outln!(
            "tunnel: {} cracks since excavation, {} within {} R0 ({} tensile / {} shear), R_d/R0 {:.2} (95 %), \
             connected to the wall {} to {:.2} R0, shape {}{}; {} in the box's boundary layer; {} bonds cut",
            z.cracks,
            z.cracks_in_zone,
            z.zone_radius_ratio,
            z.tensile_in_zone,
            z.shear_in_zone,
            z.damage_radius_ratio,
            z.connected_cracks,
            z.connected_radius_ratio,
            z.shape,
            z.localisation_angle_deg
                .map(|a| format!(" (lobe at {a:.0}° from +x)"))
                .unwrap_or_default(),
            z.boundary_layer_cracks,
            t.bonds_cut
        );
    }
    if let Some(c) = &t.convergence {
        coupling::outln!(
            "convergence: median {:.1} µm (10–90 %: {:.1} – {:.1} µm), mean {:.1} µm over {} wall particles{}",
            c.median_m * 1e6,
            c.p10_m * 1e6,
            c.p90_m * 1e6,
            c.mean_m * 1e6,
            c.particles,
            if c.outliers.is_empty() {
                String::new()
            } else {
                format!(
                    "; outliers {} ({:.0} % of the summed displacement)",
                    c.outliers
                        .iter()
                        .map(|(id, d)| format!("{id}: {:.1} µm", d * 1e6))
                        .collect::<Vec<_>>()
                        .join(", "),
                    100.0 * c.outlier_share
                )
            }
        );
    }
    for m in monitors {
        let point: Vec<String> = m.point_m.iter().map(|x| format!("{x:.4}")).collect();
        coupling::outln!(
            "monitor ({}) m: head {} m at the end, max {} m{}",
            point.join(", "),
            m.last_head_m.map(|h| format!("{h:.3}")).unwrap_or_else(|| "—".into()),
            m.max_head_m.map(|h| format!("{h:.3}")).unwrap_or_else(|| "—".into()),
            m.head_drop_cycle
                .map(|c| format!(", dropped below {} × max at cycle {c}", m.drop_fraction))
                .unwrap_or_default()
        );
    }
}

/// The seepage at the last exchange: the tunnel's inflow and how far the damage raised the permeability.
fn print_fluid(f: &seepdem::app::run::FluidSummary, dimension: usize) {
    let last = |name: &str| {
        let k = f.columns.iter().position(|c| c == name)?;
        f.last.get(k).copied().flatten()
    };
    // a plane run's inflow is per metre of thickness, a 3D run's the mesh's own
    let per = if dimension == 2 { " per metre" } else { "" };
    if let (Some(q), Some(d), Some(g)) = (
        last("tunnel_inflow_m3_per_s"),
        last("damage_max"),
        last("permeability_gain_max"),
    ) {
        coupling::outln!(
            "seepage: tunnel inflow {q:.3e} m³/s{per} after {} exchanges; the most damaged cell D = {d:.3}, \
             its permeability × {g:.2} (exp(βD))",
            f.exchanges
        );
    }
}

fn print_calibration(c: &seepdem::app::calibration::CalibrationSummary) {
    let mpa = |x: f64| x / 1e6;
    let opt = |x: Option<f64>, scale: f64, digits: usize| {
        x.map(|v| format!("{:.digits$}", v / scale))
            .unwrap_or_else(|| "—".into())
    };
    coupling::outln!(
        "calibration ({:?}): specimen {:.2} mm × {:.2} mm × 1 m, closing speed {:e} m/s (strain rate {:.3e} /s)",
        c.test,
        1e3 * c.width_m,
        1e3 * c.height_m,
        c.platen_closing_speed_m_per_s,
        c.strain_rate_per_s
    );
    if let Some(u) = &c.uniaxial {
        coupling::outln!(
            "  UCS {:.3} MPa at ε_a {:.4} %; E50 tangent {} GPa, secant {} GPa; ν50 tangent {}, secant {}; \
             cracks at peak {} tensile / {} shear",
            mpa(u.ucs_pa),
            100.0 * u.axial_strain_at_peak,
            opt(u.young_modulus_tangent_pa, 1e9, 3),
            opt(u.young_modulus_secant_pa, 1e9, 3),
            opt(u.poisson_ratio_tangent, 1.0, 3),
            opt(u.poisson_ratio_secant, 1.0, 3),
            u.cracks_tensile_at_peak,
            u.cracks_shear_at_peak
        );
    }
    if let Some(b) = &c.brazilian {
        coupling::outln!(
            "  peak force {:.4e} N/m, σ_t = 2F/(πDt) = {:.4} MPa; cracks at peak {} tensile / {} shear",
            b.peak_force_n_per_m,
            mpa(b.tensile_strength_pa),
            b.cracks_tensile_at_peak,
            b.cracks_shear_at_peak
        );
    }
    coupling::outln!(
        "  cracks at the end: {} tensile / {} shear",
        c.cracks_tensile_end,
        c.cracks_shear_end
    );
}

fn check(file: &Path, sets: &[seepdem::app::scenario::Setting]) -> Result<()> {
    let text = std::fs::read_to_string(file)?;
    let name = file.display().to_string();
    let text = seepdem::app::scenario::with_settings(&text, &name, sets)?;
    let sc = Scenario::parse(&text, &name)?;
    match sc.dimension {
        2 => check_dim::<D2>(&sc, &name),
        _ => check_dim::<D3>(&sc, &name),
    }
}

/// `seepdem check` in `D` dimensions: the specimen built and preflighted, then what it holds and will run.
fn check_dim<D: Dim>(sc: &Scenario, file: &str) -> Result<()> {
    let (mut w, expansion, warnings) = seepdem::app::setup::build::<D>(sc, file)?;
    run::preflight(sc, file, &w)?;
    let (rmin, mmin) = say_particles(sc, file, &w, expansion.as_ref());
    say_contacts(&w, rmin, mmin);
    w.prime();
    say_timestep_and_walls(&w);
    say_stages(sc);
    let radii = match &expansion {
        Some(ex) => ex.final_radius.clone(),
        None => w.particles.radius.clone(),
    };
    let (fluid, fluid_warnings) = seepdem::app::setup::describe_fluid(sc, &w, &radii, w.dt)?;
    for line in fluid {
        coupling::outln!("  {line}");
    }
    for wmsg in warnings.iter().chain(&fluid_warnings) {
        coupling::outln!("  warning: {wmsg}");
    }
    Ok(())
}

/// `seepdem check`'s opening lines: the scenario, its dimension, the particles' count, radii and smallest mass;
/// returns the smallest radius and mass.
fn say_particles<D: Dim>(
    sc: &Scenario,
    file: &str,
    w: &seepdem::dem::world::World<D>,
    expansion: Option<&seepdem::app::expansion::Expansion>,
) -> (f64, f64) {
    let p = &w.particles;
    coupling::outln!("scenario {file}: OK");
    coupling::outln!("  title: {}", sc.title);
    coupling::outln!(
        "  dimension: {}D ({:?} mass convention)",
        D::N,
        w.params.mass_convention
    );
    coupling::outln!("  particles: {}", p.len());
    let (rmin, rmax) = (p.min_radius(), p.max_radius());
    if let Some(ex) = expansion {
        let fmin = ex.final_radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let fmax = ex.final_radius.iter().cloned().fold(0.0, f64::max);
        coupling::outln!(
            "  radius: {fmin:.4e} – {fmax:.4e} m after expansion (starts at × {})",
            ex.initial_scale
        );
    } else {
        coupling::outln!("  radius: {rmin:.4e} – {rmax:.4e} m");
    }
    let mmin = p.mass.iter().cloned().fold(f64::INFINITY, f64::min);
    coupling::outln!(
        "  mass: smallest {mmin:.4e} kg{}",
        if D::N == 2 {
            " (per metre of thickness for discs)"
        } else {
            ""
        }
    );
    (rmin, mmin)
}

/// `seepdem check`'s contact lines: the model, the smallest pair's stiffness (radius `r`, mass `mmin`) and bond,
/// the critical timestep and the Rayleigh time.
fn say_contacts<D: Dim>(w: &seepdem::dem::world::World<D>, r: f64, mmin: f64) {
    coupling::outln!("  contact model: {}", w.model.name());
    let k = w.model.single_stiffness(D::N, 0.5 * r, 0.5 * mmin, r, 2.0 * r);
    coupling::outln!("  single-contact normal stiffness (smallest pair): {k:.4e} N/m");
    if let Some(b) = w.model.pbond() {
        let (rb, a, i, _) = seepdem::dem::contact::pbond::section(D::N, b.pb_rmul, r);
        coupling::outln!(
            "  bond of the smallest pair: R̄ = {rb:.4e} m, Ā = {a:.4e}, Ī = {i:.4e}; break force in tension {:.4e} N",
            b.pb_ten * a
        );
        coupling::outln!(
            "  bond shear strength at σ = 0: {:.4e} Pa; c̄/tan φ̄ = {:.4e} Pa (shear break in pure tension above it)",
            b.pb_coh,
            b.pb_coh / b.pb_fa.to_radians().tan()
        );
    }
    coupling::outln!(
        "  critical timestep √(m/k) of one contact: {:.4e} s",
        w.single_contact_dt()
    );
    if let Some(tr) = w.rayleigh_time() {
        coupling::outln!("  Rayleigh time: {tr:.4e} s");
    }
}

/// `seepdem check`'s timestep (of the primed world), neighbour skin and walls.
fn say_timestep_and_walls<D: Dim>(w: &seepdem::dem::world::World<D>) {
    let mode = match w.params.timestep {
        seepdem::dem::world::Timestep::Fixed(dt) => format!("fixed at {dt:.4e} s"),
        seepdem::dem::world::Timestep::Auto { safety } => format!("automatic, {safety} × min √(m/k) each cycle"),
    };
    coupling::outln!("  timestep: {mode}; first cycle Δt = {:.4e} s", w.dt);
    coupling::outln!("  neighbour skin: {:.4e} m", w.nlist.skin);
    for wall in &w.walls {
        coupling::outln!(
            "  wall {}: point {:?}, normal {:?}, area {:.4e} m{}",
            wall.name,
            wall.point.to_vec(),
            wall.normal.to_vec(),
            wall.area,
            if D::N == 2 { " (length × 1 m)" } else { "²" }
        );
    }
}

/// `seepdem check`'s stages, each with its limits, and the cycles in all.
fn say_stages(sc: &Scenario) {
    for (k, s) in sc.stages.iter().enumerate() {
        coupling::outln!(
            "  stage[{k}] {}: up to {} cycles{}{}{}",
            s.name,
            s.cycles,
            s.stop_ratio
                .map(|r| format!(", until ratio ≤ {r:e}"))
                .unwrap_or_default(),
            s.servo
                .as_ref()
                .map(|v| format!(", servo to {:?} Pa", v.stress))
                .unwrap_or_default(),
            s.install_bonds
                .as_ref()
                .map(|b| format!(", bonds at gap ≤ {:e} m", b.gap))
                .unwrap_or_default(),
        );
    }
    coupling::outln!("  total cycles (at most): {}", sc.total_cycles());
}

fn support_timing(args: SupportTimingArgs) -> Result<()> {
    let SupportTimingArgs {
        file,
        out,
        triggers,
        threads: t,
        jobs,
        quiet,
    } = args;
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{stem}-support-timing")));
    let opts = seepdem::app::study::StudyOptions {
        out: out.clone(),
        triggers: triggers.unwrap_or_else(|| seepdem::app::study::DEFAULT_TRIGGERS.to_vec()),
        threads: threads(t),
        jobs,
        quiet,
        exe: std::env::current_exe()?,
    };
    let r = seepdem::app::study::support_timing(&file, &opts)?;
    coupling::outln!(
            "study support-timing: {} schemes, {} at a time × {} threads; time: specimen {:.1} s, schemes {:.1} s ({}), figures and table {:.1} s, total {:.1} s",
            r.schemes.len(),
            r.jobs,
            r.threads_per_scheme,
            r.specimen_s,
            r.schemes_s,
            r.schemes
                .iter()
                .map(|s| format!("{} {:.1} s", s.scheme, s.wall_clock_s))
                .collect::<Vec<_>>()
                .join(", "),
            r.figures_s,
            r.total_s
        );
    coupling::out!("{}", std::fs::read_to_string(out.join("support_timing.md"))?);
    coupling::outln!("outputs in {}", out.display());
    Ok(())
}

fn sweep(args: SweepArgs) -> Result<()> {
    let SweepArgs {
        file,
        sets,
        noise,
        out,
        threads: t,
        jobs,
        quiet,
    } = args;
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{stem}-sweep")));
    let opts = seepdem::app::sweep::SweepOptions {
        out: out.clone(),
        keys: sets,
        noise,
        threads: threads(t),
        jobs,
        quiet,
        exe: std::env::current_exe()?,
    };
    let r = seepdem::app::sweep::sweep(&file, &opts)?;
    coupling::outln!(
        "study sweep: {} schemes, {} at a time × {} threads, {:.1} s; table in {}, claims in {}",
        r.rows.len(),
        r.jobs,
        r.threads_per_scheme,
        r.total_s,
        out.join("sweep.csv").display(),
        out.join("sweep.md").display()
    );
    Ok(())
}

fn paper(args: PaperArgs) -> Result<()> {
    let PaperArgs {
        out,
        docs,
        threads: t,
        jobs,
        quiet,
    } = args;
    let out = out.unwrap_or_else(|| PathBuf::from("runs/study-paper"));
    let threads = threads(t);
    seepdem::app::paper::paper(&seepdem::app::paper::PaperOptions {
        docs: docs.unwrap_or_else(|| out.clone()),
        out,
        jobs: jobs.unwrap_or(threads).max(1),
        threads,
        quiet,
        exe: std::env::current_exe()?,
    })?;
    Ok(())
}

fn support_search(args: SupportSearchArgs) -> Result<()> {
    let (file, opts) = search_options(args)?;
    let r = seepdem::app::study::support_search(&file, &opts)?;
    print_search(&r, &opts.out);
    Ok(())
}

/// `seepdem study support-search`'s arguments as the study's options (the range checked, the output folder's
/// default), with the scenario file.
fn search_options(args: SupportSearchArgs) -> Result<(PathBuf, seepdem::app::study::SearchStudyOptions)> {
    let SupportSearchArgs {
        file,
        objective,
        range,
        tolerance,
        max_runs,
        out,
        threads: t,
        jobs,
        quiet,
    } = args;
    let range = match range.as_deref() {
        None => None,
        Some(&[lo, hi]) if lo <= hi => Some((lo, hi)),
        Some(r) => anyhow::bail!("--range takes LO,HI with LO ≤ HI, got {r:?}"),
    };
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{stem}-support-search")));
    let opts = seepdem::app::study::SearchStudyOptions {
        out,
        objective,
        range,
        tolerance,
        max_runs,
        threads: threads(t),
        jobs,
        quiet,
        exe: std::env::current_exe()?,
    };
    Ok((file, opts))
}

/// The support search's report: every evaluation, the best trigger against no support, and the runs' times.
fn print_search(r: &seepdem::app::study::SearchReport, out: &Path) {
    let run_s: f64 = r.evaluations.iter().map(|e| e.run_s).sum();
    coupling::outln!(
        "study support-search: objective {} ({}) over triggers {}..={}, tolerance {}",
        r.objective.name(),
        r.unit,
        r.range.0,
        r.range.1,
        r.tolerance
    );
    for e in &r.evaluations {
        coupling::outln!(
            "  {:>3}. round {:>2}  trigger {:>6}  {} = {}  ({:.1} s)",
            e.order,
            e.round,
            e.trigger.to_string(),
            r.objective.name(),
            seepdem::app::study::fmt_value(e.value),
            e.run_s
        );
    }
    coupling::outln!(
        "best: support at {} cracks since excavation, {} = {} ({}); bracket {}..={}; no support: {}{}",
        r.best_trigger,
        r.objective.name(),
        seepdem::app::study::fmt_value(r.best_value),
        r.unit,
        r.bracket.0,
        r.bracket.1,
        seepdem::app::study::fmt_value(r.never_value),
        if r.never_value < r.best_value {
            "; no support is lower still"
        } else {
            ""
        }
    );
    coupling::outln!(
            "{} runs in {} round(s) ({}), {} at a time; time: specimen {:.1} s, search {:.1} s (runs {:.1} s summed), total {:.1} s; outputs in {}",
            r.runs,
            r.rounds,
            match r.stop {
                seepdem::app::support_search::Stop::Converged => "converged",
                seepdem::app::support_search::Stop::MaxRuns => "stopped at --max-runs",
            },
            r.jobs,
            r.specimen_s,
            r.search_s,
            run_s,
            r.total_s,
            out.display()
        );
}

/// `seepdem seepage`: the seepage solver alone, and a line on what it found.
fn seepage(file: &Path, out: Option<PathBuf>) -> Result<()> {
    let stem = file.file_stem().map(|s| s.to_os_string()).unwrap_or_default();
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(stem));
    let s = seepdem::app::seepage::run(file, &out)?;
    coupling::outln!(
        "seepage: {} cells, {} step(s), head {:.4} – {:.4} m, outflow {}; monitor heads {}; outputs in {}",
        s.cells,
        s.steps,
        s.head_min_m,
        s.head_max_m,
        s.outflow_m3_per_s
            .iter()
            .map(|(p, q)| format!("{p} {q:.4e} m³/s"))
            .collect::<Vec<_>>()
            .join(", "),
        if s.monitor_heads_m.is_empty() {
            "none".to_string()
        } else {
            s.monitor_heads_m
                .iter()
                .map(|h| {
                    h.map(|h| format!("{h:.4} m"))
                        .unwrap_or_else(|| "outside the mesh".into())
                })
                .collect::<Vec<_>>()
                .join(", ")
        },
        out.display()
    );
    Ok(())
}

/// `seepdem verify NAME|all`: each problem's report, or one JSON line each; an error if one fails.
fn verify(name: &str, json: bool) -> Result<()> {
    let names: Vec<&str> = if name == "all" {
        seepdem::app::verify::NAMES.to_vec()
    } else {
        vec![name]
    };
    let mut ok = true;
    for n in names {
        let r = seepdem::app::verify::run(n)?;
        ok &= r.pass;
        if json {
            coupling::outln!(
                "{}",
                serde_json::json!({"name": r.name, "metric": r.metric, "value": r.value,
                    "tolerance": r.tolerance, "pass": r.pass, "checks": r.checks})
            );
        } else {
            r.print();
        }
    }
    if !ok {
        anyhow::bail!("verification failed");
    }
    Ok(())
}

/// `seepdem bench NAME`: the case's figures as JSON (or its start state as a LAMMPS data file).
fn bench(
    name: &str,
    size: seepdem::app::bench::Size,
    json: bool,
    t: Option<usize>,
    write_data: Option<PathBuf>,
) -> Result<()> {
    let n = threads(t);
    match seepdem::app::bench::run(name, size, n, write_data.as_deref())? {
        None => coupling::outln!("wrote {}", write_data.unwrap().display()),
        Some(r) => {
            if json {
                coupling::outln!("{}", serde_json::to_string(&r)?);
            } else {
                coupling::outln!("{}", serde_json::to_string_pretty(&r)?);
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<()> = (|| {
        match cli.cmd {
            Cmd::Run { file, out, exec, sets } => {
                let stem = file.file_stem().map(|s| s.to_os_string()).unwrap_or_default();
                let out = out.unwrap_or_else(|| PathBuf::from("runs").join(stem));
                report(run::run_file_with(&file, &sets, &exec.options(&out))?, &out, exec.quiet);
            }
            Cmd::Check { file, sets } => check(&file, &sets)?,
            Cmd::Init { kind, file } => init(&kind, file.as_deref())?,
            Cmd::Seepage { file, out } => seepage(&file, out)?,
            Cmd::Resume { dir, exec } => {
                report(run::resume(&dir, &exec.options(&dir))?, &dir, exec.quiet);
            }
            Cmd::Study {
                study: StudyCmd::Sweep(a),
            } => sweep(a)?,
            Cmd::Study {
                study: StudyCmd::SupportTiming(a),
            } => support_timing(a)?,
            Cmd::Study {
                study: StudyCmd::Paper(a),
            } => paper(a)?,
            Cmd::Study {
                study: StudyCmd::SupportSearch(a),
            } => support_search(a)?,
            Cmd::Verify { name, json } => verify(&name, json)?,
            Cmd::Bench {
                name,
                json,
                threads: t,
                write_data,
                scale,
                steps,
            } => bench(&name, seepdem::app::bench::Size { scale, steps }, json, t, write_data)?,
        }
        Ok(())
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(se) = e.downcast_ref::<ScenarioError>() {
                eprintln!("error: {se}");
                ExitCode::from(2)
            } else {
                eprintln!("error: {e:#}");
                ExitCode::from(1)
            }
        }
    }
}
