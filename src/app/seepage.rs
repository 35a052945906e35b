//! `seepdem seepage FILE`: the embedded seepage solver alone, as a user validating it would run it — a mesh, a
//! boundary condition per patch, K (uniform, an expression in x, y and r, or per cell from a file), S_s, time
//! steps and monitor points — writing the same fluid outputs as a coupled run.

use crate::app::scenario::{unit_of, BoundarySpec, ScenarioError};
use anyhow::{Context, Result};
use coupling::darcy::DarcySolver;
use coupling::mesh::{Mesh, Vec2};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeepageScenario {
    #[serde(default)]
    pub title: String,
    pub mesh: crate::fluid::MeshSpec,
    pub boundary: BTreeMap<String, BoundarySpec>,
    pub conductivity: Conductivity,
    /// Specific storage S_s (1/m), transient runs.
    #[serde(default = "default_storage")]
    pub storage: f64,
    #[serde(default)]
    pub initial_head: f64,
    /// Steady (one solve) or transient: `steps` implicit-Euler steps of `dt` seconds.
    pub mode: coupling::coupler::Mode,
    #[serde(default)]
    pub dt: Option<f64>,
    #[serde(default)]
    pub steps: Option<u64>,
    #[serde(default)]
    pub monitor: Vec<Vec<f64>>,
}

fn default_storage() -> f64 {
    1e-4
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Conductivity {
    /// K (m/s) everywhere.
    #[serde(default)]
    pub uniform: Option<f64>,
    /// K (m/s) as an expression of x, y and r (distance from the mesh centre), e.g. a damage halo
    /// "1e-7 * (1 + 99 * exp(-(r - 0.01) / 0.005))"; functions exp, ln, sqrt, abs, min, max, pow.
    #[serde(default)]
    pub expression: Option<String>,
    /// K (m/s) per cell, one value per line in cell order.
    #[serde(default)]
    pub file: Option<String>,
}

fn err(file: &str, path: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError {
        file: file.into(),
        path: path.into(),
        unit: unit_of_seepage(path).into(),
        message: message.into(),
    }
}

fn unit_of_seepage(path: &str) -> &'static str {
    match path {
        "conductivity.uniform" | "conductivity.expression" => "m/s",
        "storage" => "1/m",
        "dt" => "s",
        "steps" => "an integer ≥ 1",
        p if p.starts_with("mesh.") => crate::fluid::spec::MESH_UNITS
            .iter()
            .find(|(k, _)| p == format!("mesh.{k}"))
            .map(|(_, u)| *u)
            .unwrap_or("m"),
        p if p.starts_with("boundary") => {
            "per patch: { head = m } or { head_table = [[s, m], …] } or { flux = m/s } or { no_flux = true }"
        }
        p => unit_of(p),
    }
}

impl SeepageScenario {
    pub fn parse(text: &str, file: &str) -> Result<Self, ScenarioError> {
        let de = toml::Deserializer::new(text);
        serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            err(file, &path, inner.message().to_string())
        })
    }

    /// The mesh (`[mesh]`, the grammar of a coupled run's `[fluid.mesh]`: `fluid::MeshSpec`) and the centre of K
    /// expressions; relative mesh paths start at `base` (the working folder, as in `seepdem run`).
    pub fn build_mesh(&self, file: &str, base: &Path) -> Result<(Mesh, Vec2), ScenarioError> {
        let key = |k: &str| {
            if k.is_empty() {
                "mesh".to_string()
            } else {
                format!("mesh.{k}")
            }
        };
        let (cells, cell_key) = self.mesh.cells();
        crate::app::scenario::fits(
            "cells",
            cells,
            crate::app::scenario::MAX_CELLS,
            crate::app::scenario::BYTES_PER_CELL,
        )
        .map_err(|msg| err(file, &key(cell_key), msg))?;
        self.mesh.build(base).map_err(|(k, m)| err(file, &key(&k), m))
    }
}

/// K per cell from the `[conductivity]` table.
fn conductivity(
    sc: &SeepageScenario,
    file: &str,
    mesh: &Mesh,
    centre: Vec2,
    base: &Path,
) -> Result<Vec<f64>, ScenarioError> {
    let c = &sc.conductivity;
    let given = c.uniform.is_some() as u8 + c.expression.is_some() as u8 + c.file.is_some() as u8;
    if given != 1 {
        return Err(err(
            file,
            "conductivity",
            "give exactly one of uniform, expression, file",
        ));
    }
    let n = mesh.n_cells();
    let k: Vec<f64> = if let Some(u) = c.uniform {
        vec![u; n]
    } else if let Some(expr) = &c.expression {
        conductivity_of_expression(expr, file, mesh, centre)?
    } else {
        let path = base.join(c.file.as_ref().unwrap());
        conductivity_of_file(&path, file, n)?
    };
    if let Some(bad) = k.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(err(
            file,
            "conductivity",
            format!("K must be positive and finite; cell {bad} has {}", k[bad]),
        ));
    }
    Ok(k)
}

/// An expression's evaluation context: the functions exp, ln, sqrt, abs, min, max and pow.
fn expression_context() -> evalexpr::HashMapContext {
    let mut ctx = evalexpr::HashMapContext::new();
    use evalexpr::{ContextWithMutableFunctions, Function, Value};
    let unary = |f: fn(f64) -> f64| Function::new(move |a: &Value| Ok(Value::Float(f(a.as_number()?))));
    let binary = |f: fn(f64, f64) -> f64| {
        Function::new(move |a: &Value| {
            let t = a.as_tuple()?;
            if t.len() != 2 {
                return Err(evalexpr::EvalexprError::wrong_function_argument_amount(t.len(), 2));
            }
            Ok(Value::Float(f(t[0].as_number()?, t[1].as_number()?)))
        })
    };
    for (name, f) in [
        ("exp", f64::exp as fn(f64) -> f64),
        ("ln", f64::ln),
        ("sqrt", f64::sqrt),
        ("abs", f64::abs),
    ] {
        ctx.set_function(name.into(), unary(f)).expect("register");
    }
    for (name, f) in [
        ("min", f64::min as fn(f64, f64) -> f64),
        ("max", f64::max),
        ("pow", f64::powf),
    ] {
        ctx.set_function(name.into(), binary(f)).expect("register");
    }
    ctx
}

/// K per cell from `conductivity.expression`, evaluated at each cell centre's x, y and distance r from `centre`.
fn conductivity_of_expression(expr: &str, file: &str, mesh: &Mesh, centre: Vec2) -> Result<Vec<f64>, ScenarioError> {
    use evalexpr::{ContextWithMutableVariables, Value};
    let tree = evalexpr::build_operator_tree(expr).map_err(|e| err(file, "conductivity.expression", e.to_string()))?;
    let mut ctx = expression_context();
    let mut out = Vec::with_capacity(mesh.n_cells());
    for x in &mesh.cell_centres {
        ctx.set_value("x".into(), Value::Float(x.x)).expect("set");
        ctx.set_value("y".into(), Value::Float(x.y)).expect("set");
        ctx.set_value("r".into(), Value::Float((x - centre).norm()))
            .expect("set");
        let v = tree
            .eval_with_context(&ctx)
            .and_then(|v| v.as_number())
            .map_err(|e| err(file, "conductivity.expression", format!("at ({}, {}): {e}", x.x, x.y)))?;
        out.push(v);
    }
    Ok(out)
}

/// K per cell from `conductivity.file` at `path`: one value a line (blank lines and `#` comments skipped), as
/// many as the mesh's `n` cells.
fn conductivity_of_file(path: &Path, file: &str, n: usize) -> Result<Vec<f64>, ScenarioError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| err(file, "conductivity.file", format!("{}: {e}", path.display())))?;
    let mut out = vec![];
    for (line, l) in text.lines().enumerate() {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        out.push(l.parse::<f64>().map_err(|e| {
            err(
                file,
                "conductivity.file",
                format!("{} line {}: {e}", path.display(), line + 1),
            )
        })?);
    }
    if out.len() != n {
        return Err(err(
            file,
            "conductivity.file",
            format!("{} has {} values, the mesh has {n} cells", path.display(), out.len()),
        ));
    }
    Ok(out)
}

#[derive(Debug, Serialize)]
pub struct SeepageSummary {
    pub title: String,
    pub cells: usize,
    pub mode: coupling::coupler::Mode,
    pub steps: u64,
    pub time_s: f64,
    pub outflow_m3_per_s: BTreeMap<String, f64>,
    pub monitor_heads_m: Vec<Option<f64>>,
    pub head_min_m: f64,
    pub head_max_m: f64,
    /// Wall-clock seconds per solver step (the solve only: assembly, factorisation, corrections, gradients).
    pub solve_seconds_per_step: f64,
    pub units: &'static str,
}

/// One condition per mesh patch (each patch's condition must be one kind; a condition for a patch the mesh does
/// not have is an error).
fn conditions(
    sc: &SeepageScenario,
    name: &str,
    mesh: &Mesh,
) -> Result<Vec<(String, coupling::darcy::BoundaryCondition)>> {
    let mut bcs = vec![];
    for p in &mesh.patches {
        let b = sc.boundary.get(&p.name).ok_or_else(|| {
            err(
                name,
                &format!("boundary.{}", p.name),
                format!(
                    "is missing (mesh patches: {})",
                    mesh.patches
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
        if let Some(m) = b.problem() {
            return Err(err(name, &format!("boundary.{}", p.name), m).into());
        }
        bcs.push((p.name.clone(), b.condition()));
    }
    for key in sc.boundary.keys() {
        if !mesh.patches.iter().any(|p| &p.name == key) {
            return Err(err(name, &format!("boundary.{key}"), "the mesh has no such patch").into());
        }
    }
    Ok(bcs)
}

/// The steps and Δt: one steady solve, or `steps` transient steps of `dt`.
fn schedule(sc: &SeepageScenario, name: &str) -> Result<(u64, Option<f64>)> {
    Ok(match sc.mode {
        coupling::coupler::Mode::Steady => (1, None),
        coupling::coupler::Mode::Transient => {
            let dt = sc
                .dt
                .filter(|d| *d > 0.0)
                .ok_or_else(|| err(name, "dt", "a transient run needs dt > 0"))?;
            let steps = sc
                .steps
                .filter(|s| *s > 0)
                .ok_or_else(|| err(name, "steps", "a transient run needs steps ≥ 1"))?;
            (steps, Some(dt))
        }
    })
}

/// The fields of the end state: `fluid.vtu` (head, K, Darcy velocity, head gradient), `cells.csv` and the mesh
/// itself as `mesh.json` (for other codes run on the same cells: the FiPy benchmark reads it).
fn write_fields(out: &Path, mesh: &Mesh, solver: &DarcySolver, k: &[f64]) -> Result<()> {
    let n = mesh.n_cells();
    let q = solver.darcy_velocity();
    crate::fluid::write_mesh_vtk(
        mesh,
        &[("head_m", solver.head().to_vec()), ("K_m_per_s", k.to_vec())],
        &[("U_darcy_m_per_s", q.clone()), ("grad_h", solver.gradient().to_vec())],
        &out.join("fluid.vtu"),
    )?;
    let mut cells = String::from("cell,x_m,y_m,head_m,K_m_per_s,qx_m_per_s,qy_m_per_s\n");
    for c in 0..n {
        let x = mesh.cell_centres[c];
        cells += &format!(
            "{c},{:.9e},{:.9e},{:.9e},{:.6e},{:.6e},{:.6e}\n",
            x.x,
            x.y,
            solver.head()[c],
            k[c],
            q[c].x,
            q[c].y
        );
    }
    crate::app::output::write_atomic(&out.join("cells.csv"), cells.as_bytes())?;
    // the mesh itself, for other codes run on the same cells (the FiPy benchmark reads it)
    let patches: BTreeMap<String, Vec<[usize; 2]>> = mesh
        .patches
        .iter()
        .map(|p| (p.name.clone(), p.faces().map(|f| mesh.faces[f].vertices).collect()))
        .collect();
    let mesh_json = serde_json::json!({
        "points": mesh.points.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
        "cells": mesh.cell_vertices,
        "patches": patches,
        "thickness": mesh.thickness,
    });
    crate::app::output::write_atomic(&out.join("mesh.json"), serde_json::to_string(&mesh_json)?.as_bytes())?;
    Ok(())
}

/// The head at point p: its cell's head and gradient (None outside the mesh).
fn head_at(s: &DarcySolver, locator: &coupling::exchange::Locator, mesh: &Mesh, p: Vec2) -> Option<f64> {
    let c = locator.locate(p)?;
    Some(s.head()[c] + s.gradient()[c].dot(&(p - mesh.cell_centres[c])))
}

/// The time series' header: the step, the time, each monitor's head, each patch's outflow.
fn series_header(monitors: usize, mesh: &Mesh) -> String {
    let mut header = vec!["step".to_string(), "time_s".into()];
    header.extend((0..monitors).map(|k| format!("monitor{}_head_m", k + 1)));
    header.extend(mesh.patches.iter().map(|p| format!("{}_outflow_m3_per_s", p.name)));
    header.join(",")
}

/// The run's summary after `steps` steps to fluid time `time`, `solve_s` seconds in the solver.
fn summary_of(
    sc: &SeepageScenario,
    solver: &DarcySolver,
    monitors: &[Vec2],
    (steps, time, solve_s): (u64, f64, f64),
    head_at: impl Fn(&DarcySolver, Vec2) -> Option<f64>,
) -> Result<SeepageSummary> {
    let mesh = solver.mesh();
    let head = solver.head();
    Ok(SeepageSummary {
        title: sc.title.clone(),
        cells: mesh.n_cells(),
        mode: sc.mode,
        steps,
        time_s: time,
        outflow_m3_per_s: mesh
            .patches
            .iter()
            .map(|p| Ok((p.name.clone(), solver.patch_outflow(&p.name)?)))
            .collect::<Result<_, coupling::CouplingError>>()?,
        monitor_heads_m: monitors.iter().map(|&p| head_at(solver, p)).collect(),
        head_min_m: head.iter().cloned().fold(f64::INFINITY, f64::min),
        head_max_m: head.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        solve_seconds_per_step: solve_s / steps as f64,
        units: "SI; 2D per metre of thickness (flow rates in m³/s per m)",
    })
}

/// Run a seepage scenario file into `out`. Also returns the seconds spent in the solver per step.
pub fn run(file: &Path, out: &Path) -> Result<SeepageSummary> {
    let name = file.display().to_string();
    let text = std::fs::read_to_string(file).with_context(|| format!("reading {name}"))?;
    let sc = SeepageScenario::parse(&text, &name)?;
    // relative paths (mesh.path, conductivity.file) are read from the working folder, the one rule of every
    // seepdem command (`run`'s start_from and fluid.mesh.path, the sweep's schemes)
    let base = Path::new("");
    let (mesh, centre) = sc.build_mesh(&name, base)?;
    let k = conductivity(&sc, &name, &mesh, centre, base)?;
    let bcs = conditions(&sc, &name, &mesh)?;
    let (steps, dt) = schedule(&sc, &name)?;
    let n = mesh.n_cells();
    let mut solver = DarcySolver::new(mesh.clone(), &bcs, Default::default())?;
    solver.set_conductivity(&k)?;
    solver.set_storage(&vec![sc.storage; n])?;
    solver.set_head(&vec![sc.initial_head; n])?;
    let locator = coupling::exchange::Locator::new(&mesh);
    let monitors: Vec<Vec2> = sc
        .monitor
        .iter()
        .map(|m| Vec2::new(m[0], m.get(1).cloned().unwrap_or(0.0)))
        .collect();
    let head_at = |s: &DarcySolver, p: Vec2| head_at(s, &locator, &mesh, p);
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut series = std::io::BufWriter::new(std::fs::File::create(out.join("timeseries.csv"))?);
    writeln!(series, "{}", series_header(monitors.len(), &mesh))?;
    let mut time = 0.0;
    let mut solve_s = 0.0;
    // the heads that vary in time (`head_table`), set at each step's end time before its solve
    let varying: Vec<(&String, &BoundarySpec)> = sc.boundary.iter().filter(|(_, b)| b.varies()).collect();
    for step in 1..=steps {
        let t0 = std::time::Instant::now();
        match dt {
            Some(dt) => {
                for (patch, b) in &varying {
                    solver.set_boundary(patch, b.condition_at(time + dt))?;
                }
                solver.step(dt)?;
                time += dt;
            }
            None => {
                solver.solve_steady()?;
            }
        }
        solve_s += t0.elapsed().as_secs_f64();
        let mut row = vec![step.to_string(), format!("{time:.9e}")];
        row.extend(
            monitors
                .iter()
                .map(|&p| head_at(&solver, p).map(|h| format!("{h:.9e}")).unwrap_or_default()),
        );
        // every patch's outflow from one pass over the faces
        for (_, q) in solver.patch_outflows() {
            row.push(format!("{q:.9e}"));
        }
        writeln!(series, "{}", row.join(","))?;
    }
    series.flush()?;
    write_fields(out, &mesh, &solver, &k)?;
    let summary = summary_of(&sc, &solver, &monitors, (steps, time, solve_s), head_at)?;
    crate::app::output::write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}
