//! Scenario files: one TOML file describes a run completely. SI units throughout; stresses positive in
//! compression. Unknown keys are refused; every error names the key path and the expected unit.

pub use crate::app::excavation::ExcavateSpec;
pub use crate::dem::contact::spec::{ContactName, ContactSpec};
use crate::dem::contact::ContactModel;
use crate::dem::particles::MassConvention;
pub use crate::fluid::spec::{Backend, BoundarySpec, FluidSpec, MeshKind, MeshSpec, Schemes};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// A scenario error: what is wrong and where. The program exits with code 2 on these.
#[derive(Debug, Clone)]
pub struct ScenarioError {
    pub file: String,
    pub path: String,
    pub unit: String,
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "scenario {}: key `{}`", self.file, self.path)?;
        if !self.unit.is_empty() {
            write!(f, " (expected {})", self.unit)?;
        }
        write!(f, ": {}", self.message)
    }
}
impl std::error::Error for ScenarioError {}

/// Key paths (last components may be indices) and their expected units, for messages and the README.
pub const UNITS: &[(&str, &str)] = &[
    ("dimension", "2 or 3"),
    ("seed", "a non-negative integer"),
    ("gravity", "m/s², one component per dimension"),
    ("start_from", "a path to a run folder's checkpoint.bin"),
    ("orientation_tracking", "true or false"),
    ("neighbor.sort", "true or false"),
    ("particles.density", "kg/m³"),
    (
        "particles.read_data",
        "a path to a LAMMPS data file (atom_style sphere)",
    ),
    ("particles.mass_convention", "\"disc\" or \"sphere\""),
    ("particles.skin", "m"),
    ("particles.lattice.counts", "integers, one per dimension"),
    ("particles.lattice.spacing", "m"),
    ("particles.lattice.origin", "m, one component per dimension"),
    ("particles.lattice.jitter", "m"),
    ("particles.lattice.radius", "m"),
    ("particles.random.box_min", "m, one component per dimension"),
    ("particles.random.box_max", "m, one component per dimension"),
    ("particles.random.diameter", "[min, max] in m"),
    ("particles.random.porosity", "a fraction in (0, 1)"),
    ("particles.random.initial_scale", "a fraction in (0, 1]"),
    ("contact.model", "\"linear\", \"linear-pbond\", \"hertz\" or \"hooke\""),
    ("damping.local", "a fraction in [0, 1)"),
    ("timestep.mode", "\"auto\" or \"fixed\""),
    ("timestep.safety", "a factor in (0, 1]"),
    ("timestep.dt", "s"),
    ("walls.box_min", "m, one component per dimension"),
    ("walls.box_max", "m, one component per dimension"),
    ("walls.open", "names of box sides: xmin, xmax, ymin, ymax, zmin, zmax"),
    ("walls.friction", "a coefficient ≥ 0"),
    ("walls.plane.name", "a name"),
    ("walls.plane.point", "m"),
    ("walls.plane.normal", "a direction into the domain"),
    ("walls.plane.velocity", "m/s"),
    ("stage.name", "a name"),
    ("stage.cycles", "cycles (an integer ≥ 0)"),
    ("stage.stop_ratio", "a mean unbalanced-force ratio > 0"),
    ("stage.min_cycles", "cycles"),
    ("stage.remove_walls", "wall names"),
    ("stage.install_bonds.gap", "m"),
    (
        "stage.install_bonds.at",
        "\"start\", \"end\" or \"isotropic-mean\" (the latter two need a servo in the stage)",
    ),
    ("stage.servo.stress", "Pa, compression positive, one per axis"),
    ("stage.servo.gain", "PFC gain-factor in (0, 1]"),
    ("stage.servo.vmax", "m/s"),
    ("stage.servo.tolerance", "a relative stress error"),
    ("stage.wall_velocity", "m/s per wall name"),
    ("stage.local_damping", "a fraction in [0, 1)"),
    ("stage.friction", "a coefficient ≥ 0"),
    ("stage.radius_expansion", "true or false"),
    ("stage.excavate.center", "m, [x, y]"),
    ("stage.excavate.radius", "m"),
    ("stage.excavate.release_cycles", "cycles (0: all at once)"),
    ("stage.excavate.zone_radius", "a multiple of R0 > 1"),
    ("stage.carve.center", "m, [x, y]"),
    ("stage.carve.radius", "m"),
    ("calibration.test", "\"uniaxial\" or \"brazilian\""),
    ("calibration.stage", "a stage name"),
    ("calibration.post_peak", "a fraction in (0, 1)"),
    (
        "support.trigger_cracks",
        "a crack count since excavation ≥ 0, or \"never\"",
    ),
    ("support.pressure", "Pa (lining pressure p: 2πR0·p per metre of wall)"),
    ("support.force", "N per metre of thickness, per supported particle"),
    ("support.update_every", "cycles (an integer ≥ 1)"),
    ("monitor.drop_fraction", "a fraction in (0, 1)"),
    ("output.every", "cycles"),
    ("output.vtk_every", "cycles (0: at stage ends only)"),
    ("output.checkpoint_every", "cycles (0: at stage ends only)"),
];

/// Every documented key with its unit: `UNITS` and the contact styles' own keys (`contact.<key>`).
pub fn all_units() -> Vec<(String, &'static str)> {
    let own = |prefix: &'static str, t: &'static [(&'static str, &'static str)]| {
        t.iter().map(move |(k, u)| (format!("{prefix}{k}"), *u))
    };
    own("", UNITS)
        .chain(own("fluid.", crate::fluid::spec::UNITS))
        .chain(own("fluid.mesh.", crate::fluid::spec::MESH_UNITS))
        .chain(crate::dem::contact::spec::all_keys().map(|k| (format!("contact.{}", k.name), k.unit)))
        .collect()
}

/// The unit of a key path such as `stage[2].servo.stress[1]`.
pub fn unit_of(path: &str) -> &'static str {
    let mut p = String::new();
    let mut depth = 0;
    for ch in path.chars() {
        match ch {
            '[' => depth += 1,
            ']' => depth -= 1,
            c if depth == 0 => p.push(c),
            _ => {}
        }
    }
    let p = p.trim_end_matches('.');
    // a contact style's keys carry their units beside the style (`dem::contact::spec`), the fluid's beside its
    // table (`fluid::spec`)
    if let Some(u) = p.strip_prefix("contact.").and_then(crate::dem::contact::spec::unit_of) {
        return u;
    }
    let longest = |t: &[(&'static str, &'static str)], p: &str| {
        t.iter()
            .filter(|(k, _)| p == *k || p.starts_with(&format!("{k}.")))
            .max_by_key(|(k, _)| k.len())
            .map(|(_, u)| *u)
    };
    if let Some(m) = p.strip_prefix("fluid.mesh.") {
        return longest(crate::fluid::spec::MESH_UNITS, m).unwrap_or("");
    }
    if let Some(f) = p.strip_prefix("fluid.") {
        return longest(crate::fluid::spec::UNITS, f).unwrap_or("");
    }
    longest(UNITS, p).unwrap_or("")
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    #[serde(default)]
    pub title: String,
    pub dimension: u8,
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub gravity: Option<Vec<f64>>,
    /// Start from a saved specimen (a run folder's `checkpoint.bin`) instead of generating particles.
    #[serde(default)]
    pub start_from: Option<String>,
    /// Track each particle's orientation (PFC's `model orientation-tracking on`; off by default, as in PFC and
    /// in LIGGGHTS' `nve/sphere`, since nothing in the mechanics reads it): integrated from the spin each cycle
    /// and written to the particles' frames (`orientation`: the angle in 2D, the rotation vector in 3D, rad).
    /// A setting of the run, applied again on resume; orientations count from when tracking is first on.
    #[serde(default)]
    pub orientation_tracking: bool,
    #[serde(default)]
    pub particles: Option<ParticlesSpec>,
    pub contact: ContactSpec,
    #[serde(default)]
    pub damping: DampingSpec,
    #[serde(default)]
    pub neighbor: NeighborSpec,
    #[serde(default)]
    pub timestep: TimestepSpec,
    #[serde(default)]
    pub walls: Option<WallsSpec>,
    #[serde(default, rename = "stage")]
    pub stages: Vec<StageSpec>,
    #[serde(default)]
    pub output: OutputSpec,
    /// Seepage coupling (2D): the fluid mesh, boundary conditions and exchange settings.
    #[serde(default)]
    pub fluid: Option<FluidSpec>,
    /// A laboratory calibration test (2D): uniaxial compression or Brazilian, measured in one loading stage.
    #[serde(default)]
    pub calibration: Option<crate::app::calibration::CalibrationSpec>,
    /// Support of the tunnel wall (2D): a radial force on the surface particles from a crack-count trigger on.
    #[serde(default)]
    pub support: Option<crate::app::support::SupportSpec>,
    /// How the monitor-head drop is read.
    #[serde(default)]
    pub monitor: crate::app::support::MonitorSpec,
}

named_choice! {
    /// How Δt is set (`timestep.mode`).
    TimestepMode {
        /// From the stiffest contact each cycle, times `timestep.safety`.
        Auto = "auto",
        /// `timestep.dt`.
        Fixed = "fixed",
    } default Auto
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesSpec {
    /// Density (kg/m³) of the generated particles (a `read_data` file gives each atom's own).
    #[serde(default)]
    pub density: Option<f64>,
    #[serde(default)]
    pub mass_convention: MassConvention,
    /// Verlet skin (default 0.2 × smallest radius).
    #[serde(default)]
    pub skin: Option<f64>,
    #[serde(default)]
    pub lattice: Option<LatticeSpec>,
    #[serde(default)]
    pub random: Option<RandomSpec>,
    /// Start from a LAMMPS/LIGGGHTS data file (`atom_style sphere`: id type diameter density x y z, optional
    /// Velocities), as LAMMPS' `read_data` (the format `seepdem bench --write-data` writes); a relative path is
    /// taken from the folder the run starts in, as `start_from`.
    #[serde(default)]
    pub read_data: Option<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeSpec {
    pub counts: Vec<usize>,
    pub spacing: f64,
    #[serde(default)]
    pub origin: Option<Vec<f64>>,
    #[serde(default)]
    pub jitter: f64,
    pub radius: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    pub box_min: Vec<f64>,
    pub box_max: Vec<f64>,
    pub diameter: Vec<f64>,
    pub porosity: f64,
    /// Radii start at this fraction of their final value (radius expansion).
    #[serde(default = "default_initial_scale")]
    pub initial_scale: f64,
}
fn default_initial_scale() -> f64 {
    0.5
}

/// The `[neighbor]` table: the neighbour list's settings that a run sets afresh on every start and resume (the
/// skin is `particles.skin`, kept in the checkpoint).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeighborSpec {
    /// Renumber the particles in spatial order at each neighbour-list build (LAMMPS' `atom_modify sort`): the
    /// pair kernel's parallel blocks need it (`dem::neighbor::Blocks`); the output files list the particles in
    /// id order either way.
    #[serde(default = "yes")]
    pub sort: bool,
}

impl Default for NeighborSpec {
    fn default() -> Self {
        Self { sort: true }
    }
}

fn yes() -> bool {
    true
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DampingSpec {
    #[serde(default)]
    pub local: f64,
}

/// The `[timestep]` table: `mode` (default "auto") picks the struct that reads its other keys.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "mode")]
pub enum TimestepSpec {
    #[serde(rename = "auto")]
    Auto(AutoTimestep),
    #[serde(rename = "fixed")]
    Fixed(FixedTimestep),
}

/// `mode = "auto"`: Δt from the stiffest contact each cycle (PFC's automatic timestep), times a safety factor.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AutoTimestep {
    /// The factor on the critical Δt, in (0, 1] (default 0.8).
    #[serde(default = "default_safety")]
    pub safety: f64,
}

/// `mode = "fixed"`: one Δt for the whole run (LIGGGHTS' `timestep`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedTimestep {
    /// Δt (s).
    pub dt: f64,
}

fn default_safety() -> f64 {
    0.8
}

impl Default for TimestepSpec {
    fn default() -> Self {
        TimestepSpec::Auto(AutoTimestep {
            safety: default_safety(),
        })
    }
}

impl<'de> Deserialize<'de> for TimestepSpec {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        let (mode, rest) = crate::tagged_table::<De, TimestepMode>(d, "mode", Some(TimestepMode::Auto))?;
        let what = format!("mode = \"{mode}\"");
        Ok(match mode {
            TimestepMode::Auto => TimestepSpec::Auto(crate::table_as::<De, _>(rest, &what, |k| {
                unit_of(&format!("timestep.{k}"))
            })?),
            TimestepMode::Fixed => TimestepSpec::Fixed(crate::table_as::<De, _>(rest, &what, |k| {
                unit_of(&format!("timestep.{k}"))
            })?),
        })
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallsSpec {
    #[serde(default)]
    pub box_min: Option<Vec<f64>>,
    #[serde(default)]
    pub box_max: Option<Vec<f64>>,
    #[serde(default)]
    pub open: Vec<String>,
    /// Friction coefficient of particle–wall contacts (default: the contact model's). PFC's rigid servo walls
    /// are usually frictionless.
    #[serde(default)]
    pub friction: Option<f64>,
    #[serde(default)]
    pub plane: Vec<PlaneSpec>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    pub name: String,
    pub point: Vec<f64>,
    pub normal: Vec<f64>,
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    pub name: String,
    pub cycles: u64,
    #[serde(default)]
    pub stop_ratio: Option<f64>,
    /// Cycles the stage runs at least before `stop_ratio` may end it.
    #[serde(default)]
    pub min_cycles: u64,
    /// Box walls removed at the start of the stage (e.g. the lateral walls of a uniaxial test).
    #[serde(default)]
    pub remove_walls: Vec<String>,
    #[serde(default)]
    pub install_bonds: Option<BondInstallSpec>,
    #[serde(default)]
    pub servo: Option<ServoSpec>,
    #[serde(default)]
    pub wall_velocity: BTreeMap<String, Vec<f64>>,
    #[serde(default)]
    pub local_damping: Option<f64>,
    #[serde(default)]
    pub friction: Option<f64>,
    #[serde(default)]
    pub radius_expansion: bool,
    #[serde(default)]
    pub excavate: Option<ExcavateSpec>,
    /// Keep only the particles whose centres lie inside a circle (a Brazilian disc cut from a compacted box).
    #[serde(default)]
    pub carve: Option<ExcavateSpec>,
}

/// Delete the particles whose centres lie inside a circle (2D) or a cylinder along z (3D).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BondInstallSpec {
    #[serde(default)]
    pub gap: f64,
    /// When in the stage the bonds go in: at its `start` (the default), at its `end` (after its servo loading
    /// has equilibrated: bonded at the in-situ stress), or at the `isotropic-mean` of its servo stresses (the
    /// stage is preceded by a servo loading to the mean, the bonds go in there, then the stage's own loading).
    #[serde(default)]
    pub at: BondAt,
}

/// When a stage's bonds are installed (the readings of docs/reproduction.md: bonded before the in-situ loading,
/// at its isotropic mean, or at the in-situ stress).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BondAt {
    #[default]
    Start,
    IsotropicMean,
    End,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    pub stress: Vec<f64>,
    #[serde(default = "default_gain")]
    pub gain: f64,
    pub vmax: f64,
    #[serde(default = "default_tol")]
    pub tolerance: f64,
}
fn default_gain() -> f64 {
    0.8
}
fn default_tol() -> f64 {
    0.01
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    #[serde(default = "default_every")]
    pub every: u64,
    #[serde(default)]
    pub vtk_every: u64,
    #[serde(default)]
    pub checkpoint_every: u64,
}
fn default_every() -> u64 {
    100
}
impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            every: default_every(),
            vtk_every: 0,
            checkpoint_every: 0,
        }
    }
}

/// Keys where an infinite value means "no limit" (TOML's `inf`); every other number must be finite.
const INFINITE_ALLOWED: [&str; 1] = ["fluid.foam_timeout"];

/// The first number in a parsed scenario that is NaN, or infinite where that means nothing, with its key path in
/// the form the scenario errors use (`stage[0].servo.stress[1]`).
fn non_finite(v: &toml::Value, path: &str) -> Option<(String, f64)> {
    match v {
        toml::Value::Float(x) if x.is_nan() || (x.is_infinite() && !INFINITE_ALLOWED.contains(&path)) => {
            Some((path.to_string(), *x))
        }
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(k, x)| non_finite(x, &format!("{path}[{k}]"))),
        toml::Value::Table(t) => t.iter().find_map(|(k, x)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            non_finite(x, &p)
        }),
        _ => None,
    }
}

/// The most particles a scenario may generate: far beyond the study's 70,000, so that a slip of a unit is an error
/// with the figure rather than an out-of-memory abort (the machine's memory may set a lower bound: `fits`).
pub const MAX_PARTICLES: f64 = 2.0e7;
/// The most fluid cells a built-in mesh may have.
pub const MAX_CELLS: f64 = 2.0e7;
/// Memory a particle takes in a run (its state, neighbour pairs, contacts and bonds), bytes: 59–92 MB resident
/// measured on the study's 70,000-disc model (in-situ loading; excavation with the fluid coupling), rounded up.
/// Used only to say what a refused size would need.
pub const BYTES_PER_PARTICLE: f64 = 1500.0;
/// Memory a fluid cell takes (the mesh, the factorised matrix and the exchanged fields), bytes: an estimate of
/// the same kind, not measured above 10,000 cells.
pub const BYTES_PER_CELL: f64 = 2000.0;

/// This machine's memory (bytes), where the operating system says (Linux's /proc/meminfo).
fn memory_total() -> Option<f64> {
    let m = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kb: f64 = m
        .lines()
        .find(|l| l.starts_with("MemTotal:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb * 1024.0)
}

/// Whether `n` items of `bytes_each` fit under `max` and in this machine's memory; the refusal says how many and
/// how much memory they would take.
pub fn fits(what: &str, n: f64, max: f64, bytes_each: f64) -> Result<(), String> {
    let need = n * bytes_each;
    let mem = memory_total();
    if n.is_finite() && n <= max && mem.map(|m| need <= m).unwrap_or(true) {
        return Ok(());
    }
    let room = mem
        .map(|m| format!(", this machine has {:.1} GB", m / 1e9))
        .unwrap_or_default();
    Err(format!(
        "would make about {n:.3e} {what}, about {:.3e} GB at {bytes_each} bytes each (at most {max:.0e}{room}): check \
         the units",
        need / 1e9
    ))
}

/// The largest gravity accepted, m/s² (1,000 g, beyond a geotechnical centrifuge's).
pub const MAX_GRAVITY: f64 = 1.0e4;
/// The largest elastic modulus accepted (`emod`, `pb_emod`, `youngsModulus`), Pa: ten times diamond's.
pub use crate::dem::contact::spec::MAX_MODULUS;
/// The largest wall speed accepted, m/s (a quasi-static test moves its platens at mm/s to m/s).
pub const MAX_WALL_SPEED: f64 = 1.0e3;
/// The largest servo stress accepted, Pa (10 GPa, beyond any rock's strength by an order of magnitude).
pub const MAX_STRESS: f64 = 1.0e10;

pub const BOX_SIDES: [&str; 6] = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"];

impl Scenario {
    /// Parse TOML text; errors name the key path and its unit.
    pub fn parse(text: &str, file: &str) -> Result<Self, ScenarioError> {
        if let Ok(root) = text.parse::<toml::Table>() {
            if let Some((path, x)) = non_finite(&toml::Value::Table(root), "") {
                return Err(ScenarioError {
                    file: file.to_string(),
                    unit: unit_of(&path).to_string(),
                    path,
                    message: format!("is {x}: every number in a scenario must be finite"),
                });
            }
        }
        let de = toml::Deserializer::new(text);
        let sc: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            let mut msg = inner.message().to_string();
            if let Some(span) = inner.span() {
                let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                msg = format!("{msg} (line {line})");
            }
            ScenarioError {
                file: file.to_string(),
                unit: unit_of(&path).to_string(),
                path: if path == "." { "(top level)".into() } else { path },
                message: msg,
            }
        })?;
        sc.validate(file)?;
        Ok(sc.expand_bonding())
    }

    /// Stages whose bonds go in at their `end` or at the `isotropic-mean` of their stresses become the stages that
    /// do it: `NAME` then `NAME:bond` (0 cycles, the bonds) for `end`; `NAME:mean` (the servo to the mean of the
    /// stage's stresses, with the stage's stopping rules), `NAME:bond`, then `NAME` for `isotropic-mean`.
    /// Deterministic, so a resumed run (which parses its scenario again) finds the same stage list.
    fn expand_bonding(mut self) -> Self {
        let mut out = Vec::with_capacity(self.stages.len());
        for st in std::mem::take(&mut self.stages) {
            let Some(b) = st.install_bonds.clone().filter(|b| b.at != BondAt::Start) else {
                out.push(st);
                continue;
            };
            let bond = StageSpec {
                name: format!("{}:bond", st.name),
                cycles: 0,
                stop_ratio: None,
                min_cycles: 0,
                remove_walls: vec![],
                install_bonds: Some(BondInstallSpec {
                    gap: b.gap,
                    at: BondAt::Start,
                }),
                servo: st.servo.clone(),
                wall_velocity: st.wall_velocity.clone(),
                local_damping: st.local_damping,
                friction: st.friction,
                radius_expansion: false,
                excavate: None,
                carve: None,
            };
            let mut main = st;
            main.install_bonds = None;
            if b.at == BondAt::IsotropicMean {
                let mut mean = main.clone();
                mean.name = format!("{}:mean", main.name);
                if let Some(sv) = mean.servo.as_mut() {
                    let m = sv.stress.iter().sum::<f64>() / sv.stress.len().max(1) as f64;
                    sv.stress.iter_mut().for_each(|s| *s = m);
                }
                mean.excavate = None;
                mean.carve = None;
                main.remove_walls.clear();
                let bond = StageSpec {
                    servo: mean.servo.clone(),
                    ..bond
                };
                out.push(mean);
                out.push(bond);
                out.push(main);
            } else {
                out.push(main);
                out.push(bond);
            }
        }
        self.stages = out;
        self
    }

    /// A vector key must have one finite component per dimension.
    fn check_len(&self, file: &str, p: &str, v: &[f64]) -> Result<(), ScenarioError> {
        let n = self.dimension as usize;
        if v.len() != n {
            return Err(self.err(file, p, format!("has {} components, the scenario is {n}D", v.len())));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(self.err(file, p, "has a component that is not a finite number"));
        }
        Ok(())
    }

    fn check_positive(&self, file: &str, p: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(file, p, format!("must be positive, got {v}")))
        }
    }

    pub fn err(&self, file: &str, path: &str, message: impl Into<String>) -> ScenarioError {
        ScenarioError {
            file: file.to_string(),
            path: path.to_string(),
            unit: unit_of(path).to_string(),
            message: message.into(),
        }
    }

    fn validate(&self, file: &str) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let n = self.dimension as usize;
        if n != 2 && n != 3 {
            return e("dimension", format!("got {}", self.dimension));
        }
        let len = |p: &str, v: &[f64]| self.check_len(file, p, v);
        if let Some(g) = &self.gravity {
            len("gravity", g)?;
            let m = g.iter().fold(0.0f64, |a, x| a.hypot(*x));
            if m > MAX_GRAVITY {
                return e(
                    "gravity",
                    format!("|g| = {m:.3e} m/s² exceeds {MAX_GRAVITY:.0e} m/s² (1,000 g)"),
                );
            }
        }
        let ps = match (&self.particles, &self.start_from) {
            (Some(_), Some(_)) => {
                return e("start_from", "give either start_from or [particles], not both".into());
            }
            (None, None) => {
                return e(
                    "particles",
                    "is required (or start from a specimen with start_from)".into(),
                )
            }
            (None, Some(_)) => {
                if self.walls.is_some() {
                    return e(
                        "walls",
                        "come from the specimen when start_from is given; leave [walls] out".into(),
                    );
                }
                None
            }
            (Some(ps), None) => Some(ps),
        };
        if let Some(ps) = ps {
            self.validate_particles(file, ps)?;
        }
        if self.stages.is_empty() {
            return e(
                "stage",
                "at least one [[stage]] is required: a run is its stages".into(),
            );
        }
        self.validate_rest(file)
    }

    fn validate_particles(&self, file: &str, ps: &ParticlesSpec) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let positive = |p: &str, v: f64| self.check_positive(file, p, v);
        if let Some(s) = ps.skin {
            positive("particles.skin", s)?;
        }
        if ps.read_data.is_some() {
            if ps.lattice.is_some() || ps.random.is_some() {
                return e(
                    "particles.read_data",
                    "give either read_data or a generator ([particles.lattice], [particles.random]), not both".into(),
                );
            }
            if ps.density.is_some() {
                return e(
                    "particles.density",
                    "comes from the data file with read_data (each atom's density column): leave it out".into(),
                );
            }
            return Ok(());
        }
        match ps.density {
            None => return e("particles.density", "is required by a generator".into()),
            Some(d) => positive("particles.density", d)?,
        }
        match (&ps.lattice, &ps.random) {
            (Some(_), Some(_)) | (None, None) => e(
                "particles",
                "give exactly one generator: [particles.lattice] or [particles.random], or read_data".into(),
            ),
            (Some(l), None) => self.validate_lattice(file, l),
            (None, Some(r)) => self.validate_random(file, r),
        }
    }

    /// `[particles.lattice]`: counts for every axis, a size that fits, no overlap at the start.
    fn validate_lattice(&self, file: &str, l: &LatticeSpec) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let n = self.dimension as usize;
        let len = |p: &str, v: &[f64]| self.check_len(file, p, v);
        let positive = |p: &str, v: f64| self.check_positive(file, p, v);
        if l.counts.len() != n {
            return e(
                "particles.lattice.counts",
                format!("has {} entries, the scenario is {n}D", l.counts.len()),
            );
        }
        if l.counts.contains(&0) {
            return e(
                "particles.lattice.counts",
                format!("{:?} makes no particles: every count must be at least 1", l.counts),
            );
        }
        let total: f64 = l.counts.iter().map(|c| *c as f64).product();
        if let Err(m) = fits("particles", total, MAX_PARTICLES, BYTES_PER_PARTICLE) {
            return e("particles.lattice.counts", m);
        }
        positive("particles.lattice.spacing", l.spacing)?;
        positive("particles.lattice.radius", l.radius)?;
        if let Some(o) = &l.origin {
            len("particles.lattice.origin", o)?;
        }
        if l.jitter < 0.0 || 2.0 * (l.radius + l.jitter) > l.spacing {
            return e(
                "particles.lattice.jitter",
                format!(
                    "particles overlap at start: 2(radius + jitter) = {} > spacing",
                    2.0 * (l.radius + l.jitter)
                ),
            );
        }
        Ok(())
    }

    /// `[particles.random]`: a box, a diameter range that fits in it, a porosity, a size that fits.
    fn validate_random(&self, file: &str, r: &RandomSpec) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let n = self.dimension as usize;
        let len = |p: &str, v: &[f64]| self.check_len(file, p, v);
        len("particles.random.box_min", &r.box_min)?;
        len("particles.random.box_max", &r.box_max)?;
        if r.box_min.iter().zip(&r.box_max).any(|(a, b)| b <= a) {
            return e(
                "particles.random.box_max",
                "must exceed box_min in every component".into(),
            );
        }
        if r.diameter.len() != 2 || r.diameter[0] <= 0.0 || r.diameter[1] < r.diameter[0] {
            return e(
                "particles.random.diameter",
                format!("must be [min, max] with 0 < min ≤ max, got {:?}", r.diameter),
            );
        }
        if !(r.porosity > 0.0 && r.porosity < 1.0) {
            return e("particles.random.porosity", format!("got {}", r.porosity));
        }
        if !(r.initial_scale > 0.0 && r.initial_scale <= 1.0) {
            return e("particles.random.initial_scale", format!("got {}", r.initial_scale));
        }
        let side = r
            .box_min
            .iter()
            .zip(&r.box_max)
            .map(|(a, b)| b - a)
            .fold(f64::INFINITY, f64::min);
        if r.diameter[1] >= side {
            return e(
                "particles.random.diameter",
                format!(
                    "a particle of diameter {} m does not fit in the box (its smallest side is {side} m)",
                    r.diameter[1]
                ),
            );
        }
        let volume: f64 = r.box_min.iter().zip(&r.box_max).map(|(a, b)| b - a).product();
        let d = 0.5 * (r.diameter[0] + r.diameter[1]);
        let each = if n == 2 {
            std::f64::consts::PI * d * d / 4.0
        } else {
            std::f64::consts::PI * d * d * d / 6.0
        };
        let count = volume * (1.0 - r.porosity) / each;
        if let Err(m) = fits("particles", count, MAX_PARTICLES, BYTES_PER_PARTICLE) {
            return e("particles.random", m);
        }
        Ok(())
    }

    fn validate_rest(&self, file: &str) -> Result<(), ScenarioError> {
        self.validate_model(file)?;
        self.validate_stages(file)?;
        self.validate_fixes_tables(file)?;
        self.validate_fluid(file)?;
        self.validate_output(file)?;
        Ok(())
    }

    /// The contact model, the damping, the timestep and the walls.
    fn validate_model(&self, file: &str) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let n = self.dimension as usize;
        let len = |p: &str, v: &[f64]| self.check_len(file, p, v);
        let positive = |p: &str, v: f64| self.check_positive(file, p, v);
        self.contact_model(file)?;
        if !(0.0..1.0).contains(&self.damping.local) {
            return e("damping.local", format!("got {}", self.damping.local));
        }
        match &self.timestep {
            TimestepSpec::Auto(a) => {
                if !(a.safety > 0.0 && a.safety <= 1.0) {
                    return e("timestep.safety", format!("got {}", a.safety));
                }
            }
            TimestepSpec::Fixed(f) => positive("timestep.dt", f.dt)?,
        }
        if let Some(w) = &self.walls {
            if let Some(v) = &w.box_min {
                len("walls.box_min", v)?;
            }
            if let Some(v) = &w.box_max {
                len("walls.box_max", v)?;
            }
            for (k, o) in w.open.iter().enumerate() {
                if !BOX_SIDES[..2 * n].contains(&o.as_str()) {
                    return e(&format!("walls.open[{k}]"), format!("unknown side \"{o}\""));
                }
            }
            for (k, p) in w.plane.iter().enumerate() {
                len(&format!("walls.plane[{k}].point"), &p.point)?;
                len(&format!("walls.plane[{k}].normal"), &p.normal)?;
                if p.normal.iter().all(|x| *x == 0.0) {
                    return e(&format!("walls.plane[{k}].normal"), "is the zero vector".into());
                }
                if let Some(v) = &p.velocity {
                    len(&format!("walls.plane[{k}].velocity"), v)?;
                }
            }
        }
        Ok(())
    }

    /// Every stage: its name, cycles, servo, walls, excavation, bonds.
    fn validate_stages(&self, file: &str) -> Result<(), ScenarioError> {
        for (k, s) in self.stages.iter().enumerate() {
            self.validate_stage(file, k, s)?;
        }
        Ok(())
    }

    /// Stage `k`: its stopping rule, bonding, servo, unique name, wall motions, damping and friction, excavation and
    /// carving.
    fn validate_stage(&self, file: &str, k: usize, s: &StageSpec) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let len = |p: &str, v: &[f64]| self.check_len(file, p, v);
        let positive = |p: &str, v: f64| self.check_positive(file, p, v);
        let p = |key: &str| format!("stage[{k}].{key}");
        if let Some(r) = s.stop_ratio {
            positive(&p("stop_ratio"), r)?;
        }
        if let Some(b) = s.install_bonds.as_ref().filter(|b| b.at != BondAt::Start) {
            if s.servo.is_none() {
                return e(
                    &p("install_bonds.at"),
                    format!("{:?} bonds after a servo loading: the stage has no servo", b.at),
                );
            }
            if s.excavate.is_some() || s.carve.is_some() || s.radius_expansion {
                return e(
                    &p("install_bonds.at"),
                    "bond in a loading stage of its own, not in one that excavates, carves or expands".into(),
                );
            }
        }
        if let Some(sv) = &s.servo {
            self.validate_servo(file, k, sv)?;
        }
        if let Some(j) = self.stages[..k].iter().position(|o| o.name == s.name) {
            return e(
                &p("name"),
                format!(
                    "\"{}\" is the name of stage[{j}] too: stages are addressed by name, so names are unique",
                    s.name
                ),
            );
        }
        for (name, v) in &s.wall_velocity {
            len(&format!("stage[{k}].wall_velocity.{name}"), v)?;
            let speed = v.iter().fold(0.0f64, |a, x| a.hypot(*x));
            if speed > MAX_WALL_SPEED {
                return e(
                    &format!("stage[{k}].wall_velocity.{name}"),
                    format!("{speed:e} m/s exceeds {MAX_WALL_SPEED:.0e} m/s: check the units"),
                );
            }
        }
        if let Some(d) = s.local_damping {
            if !(0.0..1.0).contains(&d) {
                return e(&p("local_damping"), format!("got {d}"));
            }
        }
        if let Some(f) = s.friction {
            if f.is_nan() || f < 0.0 {
                return e(&p("friction"), format!("got {f}"));
            }
        }
        if s.radius_expansion && !self.particles.as_ref().map(|p| p.random.is_some()).unwrap_or(false) {
            return e(&p("radius_expansion"), "needs a [particles.random] specimen".into());
        }
        self.validate_openings(file, k, s)
    }

    /// Stage `k`'s `excavate` and `carve`: a centre [x, y], a positive radius, a damage zone beyond the wall.
    fn validate_openings(&self, file: &str, k: usize, s: &StageSpec) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let n = self.dimension as usize;
        let positive = |p: &str, v: f64| self.check_positive(file, p, v);
        let p = |key: &str| format!("stage[{k}].{key}");
        if let Some(x) = &s.excavate {
            if x.center.len() != 2 {
                return e(
                    &p("excavate.center"),
                    format!("has {} components, expected [x, y]", x.center.len()),
                );
            }
            positive(&p("excavate.radius"), x.radius)?;
            if x.zone_radius.is_nan() || x.zone_radius <= 1.0 {
                return e(&p("excavate.zone_radius"), format!("got {}", x.zone_radius));
            }
        }
        if let Some(x) = &s.carve {
            if n != 2 || x.center.len() != 2 {
                return e(
                    &p("carve.center"),
                    format!("needs a 2D scenario and [x, y], got {:?}", x.center),
                );
            }
            positive(&p("carve.radius"), x.radius)?;
            if x.release_cycles > 0 {
                return e(
                    &p("carve.release_cycles"),
                    "a carve removes the outside at once: release_cycles belongs to excavate".into(),
                );
            }
        }
        Ok(())
    }

    /// Stage `k`'s servo: one stress per axis, in range, its gain, speed and tolerance, and box walls to move.
    fn validate_servo(&self, file: &str, k: usize, sv: &ServoSpec) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let n = self.dimension as usize;
        let positive = |p: &str, v: f64| self.check_positive(file, p, v);
        let p = |key: &str| format!("stage[{k}].{key}");
        if sv.stress.len() != n {
            return e(
                &p("servo.stress"),
                format!("has {} entries, one per axis of the {n}D box", sv.stress.len()),
            );
        }
        for (a, st) in sv.stress.iter().enumerate() {
            if *st > MAX_STRESS {
                return e(
                    &format!("stage[{k}].servo.stress[{a}]"),
                    format!("{st:e} Pa exceeds {MAX_STRESS:.0e} Pa: check the units (Pa, not kPa or MPa)"),
                );
            }
            if !(st.is_finite() && *st >= 0.0) {
                return e(
                    &format!("stage[{k}].servo.stress[{a}]"),
                    format!("must be ≥ 0 (compression positive), got {st}"),
                );
            }
        }
        positive(&p("servo.vmax"), sv.vmax)?;
        if !(sv.gain > 0.0 && sv.gain <= 1.0) {
            return e(&p("servo.gain"), format!("got {}", sv.gain));
        }
        positive(&p("servo.tolerance"), sv.tolerance)?;
        let random = self.particles.as_ref().map(|p| p.random.is_some()).unwrap_or(false);
        if self.walls.is_none() && !random && self.start_from.is_none() {
            return e(
                &p("servo"),
                "servo control needs box walls ([walls] box_min/box_max)".into(),
            );
        }
        Ok(())
    }

    /// The calibration, support and monitor tables.
    fn validate_fixes_tables(&self, file: &str) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let n = self.dimension as usize;
        if let Some(c) = &self.calibration {
            if n != 2 {
                return e("calibration", "the calibration tests are 2D: set dimension = 2".into());
            }
            if !self.stages.iter().any(|s| s.name == c.stage) {
                return e("calibration.stage", format!("no stage is named \"{}\"", c.stage));
            }
            if !(c.post_peak > 0.0 && c.post_peak < 1.0) {
                return e("calibration.post_peak", format!("got {}", c.post_peak));
            }
        }
        if let Some(sp) = &self.support {
            if n != 2 {
                return e("support", "support is 2D: set dimension = 2".into());
            }
            if !self.stages.iter().any(|s| s.excavate.is_some()) {
                return e(
                    "support",
                    "needs a stage with `excavate` (the tunnel it supports)".into(),
                );
            }
            match (sp.pressure, sp.force) {
                (Some(_), Some(_)) | (None, None) => {
                    return e(
                        "support",
                        "give exactly one of `pressure` (Pa) or `force` (N per metre per particle)".into(),
                    )
                }
                (Some(p), None) => self.check_positive(file, "support.pressure", p)?,
                (None, Some(f)) => self.check_positive(file, "support.force", f)?,
            }
            if sp.update_every == 0 {
                return e("support.update_every", "must be at least 1".into());
            }
        }
        let df = self.monitor.drop_fraction;
        if !(df > 0.0 && df < 1.0) {
            return e("monitor.drop_fraction", format!("got {df}"));
        }
        Ok(())
    }

    /// The `[fluid]` table (its mesh is checked against the excavation; the mesh itself is built by `fluid::check_spec`).
    fn validate_fluid(&self, file: &str) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let n = self.dimension as usize;
        let positive = |p: &str, v: f64| self.check_positive(file, p, v);
        if let Some(f) = &self.fluid {
            if let Err((k, m)) = f.backend_spec() {
                return e(&k, m);
            }
            if !self.stages.iter().any(|s| s.name == f.start_stage) {
                return e("fluid.start_stage", format!("no stage is named \"{}\"", f.start_stage));
            }
            let (cells, cell_key) = f.mesh.cells();
            if let Err(m) = fits("cells", cells, MAX_CELLS, BYTES_PER_CELL) {
                return e(&format!("fluid.mesh.{cell_key}"), m);
            }
            self.validate_fluid_hole(file, f)?;
            if f.n_cycle == 0 {
                return e("fluid.n_cycle", "must be ≥ 1".into());
            }
            positive("fluid.time_scale", f.time_scale)?;
            positive("fluid.storage", f.storage)?;
            positive("fluid.k0", f.k0)?;
            positive("fluid.density", f.density)?;
            positive("fluid.viscosity", f.viscosity)?;
            positive("fluid.gravity", f.gravity)?;
            if let Some(d) = f.diameter {
                positive("fluid.diameter", d)?;
            }
            if f.porosity_range.len() != 2
                || !(0.0 < f.porosity_range[0]
                    && f.porosity_range[0] < f.porosity_range[1]
                    && f.porosity_range[1] < 1.0)
            {
                return e("fluid.porosity_range", format!("got {:?}", f.porosity_range));
            }
            for (name, b) in &f.boundary {
                if let Some(m) = b.problem() {
                    return e(&format!("fluid.boundary.{name}"), m);
                }
            }
            if let coupling::exchange::VoidFraction::Circle { radius } = f.void_fraction {
                positive("fluid.void_fraction.radius", radius)?;
            }
            if let Err((k, m)) = f.mesh.check_dimension(n) {
                return e(&format!("fluid.mesh.{k}"), m);
            }
            let point = if n == 2 { "[x, y]" } else { "[x, y, z]" };
            for (k, m) in f.monitor.iter().enumerate() {
                if m.len() != n {
                    return e(&format!("fluid.monitor[{k}]"), format!("needs {point} (a {n}D run)"));
                }
            }
        }
        Ok(())
    }

    /// A square-tunnel mesh's drained hole must be the excavated one: elsewhere the wall would drain inside the
    /// rock and the opening would hold no water boundary.
    fn validate_fluid_hole(&self, file: &str, f: &FluidSpec) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        let centre = f
            .mesh
            .centre()
            .map_err(|(k, m)| self.err(file, &format!("fluid.mesh.{k}"), m))?;
        if let crate::fluid::MeshSpec::SquareTunnel(m) = &f.mesh {
            let r0 = m.r0;
            if let Some((k, x)) = self
                .stages
                .iter()
                .enumerate()
                .find_map(|(k, s)| s.excavate.as_ref().map(|x| (k, x)))
            {
                let off = (centre.x - x.center[0]).hypot(centre.y - x.center[1]);
                let tol = 1e-6 * x.radius;
                if off > tol || (r0 - x.radius).abs() > tol {
                    return e(
                        "fluid.mesh.center",
                        format!(
                            "the square-tunnel mesh's hole (centre {:?}, r0 {r0}) is not the excavation of stage[{k}] \
                             (centre {:?}, radius {}): move both together (in a sweep, join the keys with +: \
                             stage.NAME.excavate.center+fluid.mesh.center=…)",
                            [centre.x, centre.y],
                            x.center,
                            x.radius
                        ),
                    );
                }
            }
        }
        Ok(())
    }

    /// The output cadences.
    fn validate_output(&self, file: &str) -> Result<(), ScenarioError> {
        let e = |p: &str, m: String| Err(self.err(file, p, m));
        if self.output.every == 0 {
            return e("output.every", "must be ≥ 1".into());
        }
        Ok(())
    }

    /// The contact model of the `[contact]` table (each style builds its own: `dem::contact::spec`).
    pub fn contact_model(&self, file: &str) -> Result<ContactModel, ScenarioError> {
        self.contact.build().map_err(|(key, m)| self.err(file, &key, m))
    }

    pub fn total_cycles(&self) -> u64 {
        self.stages.iter().map(|s| s.cycles).sum()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A minimal valid scenario: a 4 × 4 lattice of linear-contact discs, one stage (other modules' tests start
    /// from it too).
    pub(crate) const OK: &str = r#"
dimension = 2
[particles]
density = 2000.0
[particles.lattice]
counts = [4, 4]
spacing = 1e-3
radius = 4e-4
[contact]
model = "linear"
emod = 1e8
kratio = 1.5
fric = 0.5
[[stage]]
name = "s"
cycles = 10
"#;

    #[test]
    fn a_minimal_scenario_parses() {
        let s = Scenario::parse(OK, "t.toml").unwrap();
        assert_eq!(s.contact_model("t").unwrap().name(), "linear");
    }

    #[test]
    fn pfc_kn_ks_give_the_linear_stiffness() {
        let t = OK.replace("emod = 1e8\nkratio = 1.5", "kn = 2e6\nks = 1e6");
        let s = Scenario::parse(&t, "t.toml").unwrap();
        match s.contact_model("t").unwrap() {
            ContactModel::Linear(p) => {
                assert_eq!(p.kn_ks, Some([2e6, 1e6]));
                assert_eq!(p.stiffness(2, 1e-3, 2e-3), (2e6, 1e6));
                assert_eq!(p.stiffness(2, 5e-3, 1e-2), (2e6, 1e6), "whatever the size");
            }
            m => panic!("{m:?}"),
        }
        // both ways at once, or kn without ks, name the key
        for (text, path) in [
            (
                OK.replace("kratio = 1.5", "kratio = 1.5\nkn = 2e6\nks = 1e6"),
                "contact.emod",
            ),
            (OK.replace("emod = 1e8\nkratio = 1.5", "kn = 2e6"), "contact.ks"),
            (
                OK.replace("emod = 1e8\nkratio = 1.5", "kn = -2e6\nks = 1e6"),
                "contact.kn",
            ),
        ] {
            let e = Scenario::parse(&text, "t.toml").unwrap_err();
            assert_eq!(e.path, path, "{e}");
        }
    }

    #[test]
    fn unknown_key_is_named() {
        let t = OK.replace("fric = 0.5", "fric = 0.5\nfrick = 1.0");
        let e = Scenario::parse(&t, "t.toml").unwrap_err();
        assert!(e.to_string().contains("frick"), "{e}");
    }

    #[test]
    fn wrong_type_names_path_and_unit() {
        let t = OK.replace("emod = 1e8", "emod = \"hard\"");
        let e = Scenario::parse(&t, "t.toml").unwrap_err();
        assert_eq!(e.path, "contact.emod");
        assert_eq!(e.unit, "Pa");
    }

    #[test]
    fn negative_radius_is_refused() {
        let t = OK.replace("radius = 4e-4", "radius = -4e-4");
        let e = Scenario::parse(&t, "t.toml").unwrap_err();
        assert_eq!(e.path, "particles.lattice.radius");
        assert_eq!(e.unit, "m");
    }

    #[test]
    fn key_of_another_model_is_refused() {
        let t = OK.replace("fric = 0.5", "fric = 0.5\nyoungsModulus = 1e7");
        let e = Scenario::parse(&t, "t.toml").unwrap_err();
        assert_eq!(e.path, "contact.youngsModulus");
    }

    #[test]
    fn a_timestep_key_of_the_other_mode_is_refused() {
        // each mode reads its own keys: a safety factor means nothing to a fixed Δt, a Δt nothing to auto
        for (table, want) in [
            (
                "[timestep]\nmode = \"fixed\"\ndt = 1e-6\nsafety = 0.5",
                "mode = \"fixed\": unknown field `safety`",
            ),
            ("[timestep]\ndt = 1e-6", "mode = \"auto\": unknown field `dt`"),
            ("[timestep]\nmode = \"fixed\"", "mode = \"fixed\": missing field `dt`"),
            (
                "[timestep]\nmode = \"fixed\"\ndt = \"small\"",
                "mode = \"fixed\": dt (s): invalid type",
            ),
            ("[timestep]\nmode = \"fast\"", "mode: unknown variant `fast`"),
        ] {
            let e = Scenario::parse(&format!("{OK}{table}\n"), "t.toml").unwrap_err();
            assert_eq!(e.path, "timestep", "{e}");
            assert!(e.message.contains(want) && e.message.contains("(line "), "{e}");
        }
        let fixed = Scenario::parse(&format!("{OK}[timestep]\nmode = \"fixed\"\ndt = 1e-6\n"), "t.toml").unwrap();
        assert!(matches!(fixed.timestep, TimestepSpec::Fixed(FixedTimestep { dt }) if dt == 1e-6));
        let auto = Scenario::parse(&format!("{OK}[timestep]\nsafety = 0.5\n"), "t.toml").unwrap();
        assert!(matches!(auto.timestep, TimestepSpec::Auto(AutoTimestep { safety }) if safety == 0.5));
        let e = Scenario::parse(&format!("{OK}[timestep]\nsafety = 1.5\n"), "t.toml").unwrap_err();
        assert_eq!(e.path, "timestep.safety");
    }

    #[test]
    fn units_of_indexed_paths() {
        assert_eq!(
            unit_of("stage[2].servo.stress[1]"),
            "Pa, compression positive, one per axis"
        );
        assert_eq!(unit_of("contact.pb_fa"), "degrees");
    }
}

/// One `--set KEY=VALUE` override of a scenario key.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// Dotted key path; an array of tables (`stage`) is entered by a member's `name` or by its index:
    /// `stage.excavate.local_damping`, `stage.0.cycles`, `fluid.beta`.
    pub key: String,
    pub value: toml::Value,
}

impl std::str::FromStr for Setting {
    type Err = String;
    /// `KEY=VALUE` with VALUE in TOML syntax (`0.05`, `[1e6, 3e6]`, `"end"`); a bare word that is not TOML
    /// (`end`, `isotropic-mean`, `never`) is taken as a string.
    fn from_str(s: &str) -> Result<Self, String> {
        let (key, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected KEY=VALUE, e.g. stage.excavate.local_damping=0.05"))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
            return Err(format!("`{s}`: the key `{key}` has an empty part"));
        }
        Ok(Self {
            key: key.to_string(),
            value: parse_value(value.trim()),
        })
    }
}

/// A TOML value from its text; text that is not a TOML value is a string.
pub fn parse_value(text: &str) -> toml::Value {
    format!("v = {text}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.value {
            toml::Value::String(s) => write!(f, "{}={s}", self.key),
            v => write!(f, "{}={v}", self.key),
        }
    }
}

/// The scenario text with the settings applied (in order), as TOML with a header comment naming them. A key
/// whose tables do not exist yet is created (`support.pressure` in a file without `[support]`); entering a
/// value that is not a table, or an array member that does not exist, is an error naming the key. The result
/// is parsed and validated by the caller like any scenario.
pub fn with_settings(text: &str, file: &str, sets: &[Setting]) -> Result<String, ScenarioError> {
    if sets.is_empty() {
        return Ok(text.to_string());
    }
    let fail = |key: &str, m: String| ScenarioError {
        file: file.to_string(),
        path: key.to_string(),
        unit: unit_of(key).to_string(),
        message: m,
    };
    let mut root: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| fail("(top level)", format!("not TOML: {}", e.message())))?;
    for s in sets {
        let parts: Vec<&str> = s.key.split('.').collect();
        let mut cur: &mut toml::Table = &mut root;
        let mut k = 0;
        while k + 1 < parts.len() {
            let part = parts[k];
            let entry = cur
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(Default::default()));
            cur = match entry {
                toml::Value::Table(t) => t,
                toml::Value::Array(items) => {
                    let sel = parts[k + 1];
                    let pos = items
                        .iter()
                        .position(|it| it.get("name").and_then(|n| n.as_str()) == Some(sel))
                        .or_else(|| sel.parse::<usize>().ok().filter(|&i| i < items.len()))
                        .ok_or_else(|| {
                            fail(
                                &s.key,
                                format!("`{part}` has no member named or numbered `{sel}` (--set {s})"),
                            )
                        })?;
                    if k + 2 >= parts.len() {
                        return Err(fail(&s.key, format!("give a key inside `{part}.{sel}` (--set {s})")));
                    }
                    k += 1;
                    match &mut items[pos] {
                        toml::Value::Table(t) => t,
                        _ => return Err(fail(&s.key, format!("`{part}.{sel}` is not a table"))),
                    }
                }
                _ => return Err(fail(&s.key, format!("`{part}` is a value, not a table (--set {s})"))),
            };
            k += 1;
        }
        cur.insert(parts[parts.len() - 1].to_string(), s.value.clone());
    }
    let header: Vec<String> = sets.iter().map(|s| format!("# --set {s}")).collect();
    let body = toml::to_string(&root).map_err(|e| fail("(top level)", e.to_string()))?;
    Ok(format!("{}\n{body}", header.join("\n")))
}

#[cfg(test)]
mod setting_tests {
    use super::*;

    const TEXT: &str = r#"
title = "t"
[damping]
local = 0.7
[[stage]]
name = "in-situ"
cycles = 100
[[stage]]
name = "excavate"
cycles = 200
"#;

    fn set(s: &str) -> Setting {
        s.parse().unwrap()
    }

    #[test]
    fn settings_reach_tables_and_stages_by_name_or_index() {
        let out = with_settings(
            TEXT,
            "t.toml",
            &[
                set("damping.local=0.05"),
                set("stage.excavate.local_damping=0.1"),
                set("stage.0.install_bonds.at=end"),
                set("support.trigger_cracks=never"),
                set("fluid.monitor=[[0.03, 0.05]]"),
            ],
        )
        .unwrap();
        let t: toml::Table = out.parse().unwrap();
        assert_eq!(t["damping"]["local"].as_float(), Some(0.05));
        let st = t["stage"].as_array().unwrap();
        assert_eq!(st[1]["local_damping"].as_float(), Some(0.1));
        assert_eq!(st[0]["install_bonds"]["at"].as_str(), Some("end"));
        assert_eq!(t["support"]["trigger_cracks"].as_str(), Some("never"));
        assert_eq!(t["fluid"]["monitor"][0][1].as_float(), Some(0.05));
        assert!(out.starts_with("# --set damping.local=0.05\n"));
    }

    #[test]
    fn a_setting_into_nothing_names_the_key() {
        let e = with_settings(TEXT, "t.toml", &[set("stage.relax.cycles=5")]).unwrap_err();
        assert_eq!(e.path, "stage.relax.cycles");
        assert!(e.message.contains("no member named or numbered `relax`"), "{e}");
        let e = with_settings(TEXT, "t.toml", &[set("title.x=1")]).unwrap_err();
        assert!(e.message.contains("is a value, not a table"), "{e}");
        assert!("noequals".parse::<Setting>().is_err());
        assert!("a..b=1".parse::<Setting>().is_err());
    }

    #[test]
    fn bonds_at_the_end_or_at_the_mean_become_stages_of_their_own() {
        let text = r#"
title = "t"
dimension = 2
[particles]
density = 2000.0
[particles.random]
box_min = [0.0, 0.0]
box_max = [0.01, 0.01]
diameter = [1e-3, 1.2e-3]
porosity = 0.2
[contact]
model = "linear-pbond"
emod = 1e9
kratio = 1.5
fric = 0.5
pb_emod = 1e9
pb_kratio = 1.5
pb_ten = 1e6
pb_coh = 1e6
pb_fa = 30.0
[walls]
friction = 0.0
[[stage]]
name = "in-situ"
cycles = 100
stop_ratio = 1e-4
servo = { stress = [1e6, 3e6], vmax = 0.5 }
install_bonds = { gap = 0.0, at = "isotropic-mean" }
[[stage]]
name = "excavate"
cycles = 200
"#;
        let sc = Scenario::parse(text, "t.toml").unwrap();
        let names: Vec<&str> = sc.stages.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["in-situ:mean", "in-situ:bond", "in-situ", "excavate"]);
        assert_eq!(sc.stages[0].servo.as_ref().unwrap().stress, vec![2e6, 2e6]);
        assert!(sc.stages[0].install_bonds.is_none() && sc.stages[2].install_bonds.is_none());
        assert_eq!(sc.stages[1].cycles, 0);
        assert_eq!(sc.stages[1].install_bonds.as_ref().unwrap().at, BondAt::Start);
        let end = Scenario::parse(&text.replace("isotropic-mean", "end"), "t.toml").unwrap();
        let names: Vec<&str> = end.stages.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["in-situ", "in-situ:bond", "excavate"]);
        let bad = text.replace("servo = { stress = [1e6, 3e6], vmax = 0.5 }\n", "");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err();
        assert_eq!(e.path, "stage[0].install_bonds.at");
    }
}
