//! Verification problems: each a closed form or a published figure, with its tolerance beside it. They are
//! `seepdem verify NAME` and cargo tests (tests/verify.rs) at once.

pub mod bond;
pub mod collision;
pub mod determinism;
pub mod energy;
pub mod ergun;
pub mod seepage;
pub mod servo;
pub mod tunnel3d;

use serde::Serialize;

/// One compared figure. `value` is the error measure (relative unless said) and passes when ≤ `tolerance`.
#[derive(Clone, Debug, Serialize)]
pub struct Check {
    pub metric: String,
    pub got: f64,
    pub expected: f64,
    pub value: f64,
    pub tolerance: f64,
    pub pass: bool,
}

impl Check {
    pub fn relative(metric: String, got: f64, expected: f64, tolerance: f64) -> Self {
        let value = ((got - expected) / expected).abs();
        Self {
            metric: format!("{metric}: relative error"),
            got,
            expected,
            value,
            tolerance,
            pass: value <= tolerance,
        }
    }
    pub fn bound(metric: String, value: f64, tolerance: f64) -> Self {
        Self {
            metric,
            got: value,
            expected: 0.0,
            value,
            tolerance,
            pass: value <= tolerance,
        }
    }
    /// `got` must be at least `min` (e.g. an observed order of convergence); value = shortfall.
    pub fn at_least(metric: String, got: f64, min: f64) -> Self {
        let value = (min - got).max(0.0);
        Self {
            metric: format!("{metric} ≥ {min}"),
            got,
            expected: min,
            value,
            tolerance: 0.0,
            pass: value == 0.0,
        }
    }
    pub fn boolean(metric: String, ok: bool) -> Self {
        Self::bound(metric, if ok { 0.0 } else { 1.0 }, 0.0)
    }
}

/// A problem's result: the worst check, scaled by its tolerance, is the headline.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub name: String,
    pub metric: String,
    pub value: f64,
    pub tolerance: f64,
    pub pass: bool,
    pub checks: Vec<Check>,
}

impl Report {
    pub fn new(name: &str, checks: Vec<Check>) -> Self {
        let worst = checks
            .iter()
            .map(|c| {
                if c.tolerance > 0.0 {
                    c.value / c.tolerance
                } else if c.value > 0.0 {
                    f64::INFINITY
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max);
        Self {
            name: name.to_string(),
            metric: "worst check error / its tolerance".to_string(),
            value: worst,
            tolerance: 1.0,
            pass: checks.iter().all(|c| c.pass),
            checks,
        }
    }

    pub fn print(&self) {
        println!(
            "{}: {} ({} = {:.4} ≤ {})",
            self.name,
            if self.pass { "PASS" } else { "FAIL" },
            self.metric,
            self.value,
            self.tolerance
        );
        for c in &self.checks {
            println!(
                "  {} {:<60} got {:<14.8e} expected {:<14.8e} error {:.3e} (tol {:.1e})",
                if c.pass { "ok " } else { "BAD" },
                c.metric,
                c.got,
                c.expected,
                c.value,
                c.tolerance
            );
        }
    }
}

pub const NAMES: &[&str] = &[
    "collision-hooke",
    "collision-hertz",
    "bond-tension",
    "bond-shear",
    "bond-bending",
    "energy",
    "servo",
    "determinism",
    "thiem",
    "thiem-square",
    "diffusion",
    "thiem-3d",
    "thiem-tet",
    "sphere",
    "diffusion-3d",
    "one-layer",
    "mapping",
    "subcycling",
    "openfoam-thiem",
    "openfoam-transient",
    "openfoam-damage",
    "openfoam-thiem-3d",
    "openfoam-transient-3d",
    "ergun",
    "tunnel-3d",
];

pub fn run(name: &str) -> anyhow::Result<Report> {
    Ok(match name {
        "collision-hooke" => collision::hooke_report(),
        "collision-hertz" => collision::hertz_report(),
        "bond-tension" => bond::tension_report(),
        "bond-shear" => bond::shear_report(),
        "bond-bending" => bond::bending_report(),
        "energy" => energy::report(),
        "servo" => servo::report(),
        "determinism" => determinism::report()?,
        "thiem" => seepage::thiem()?,
        "thiem-square" => seepage::thiem_square()?,
        "diffusion" => seepage::diffusion()?,
        "thiem-3d" => seepage::thiem_3d()?,
        "thiem-tet" => seepage::thiem_tet()?,
        "sphere" => seepage::sphere()?,
        "diffusion-3d" => seepage::diffusion_3d()?,
        "one-layer" => seepage::one_layer()?,
        "mapping" => seepage::mapping()?,
        "subcycling" => seepage::subcycling()?,
        "openfoam-thiem" => seepage::openfoam(coupling::verify::openfoam::FoamProblem::Thiem)?,
        "openfoam-transient" => seepage::openfoam(coupling::verify::openfoam::FoamProblem::Transient)?,
        "openfoam-damage" => seepage::openfoam(coupling::verify::openfoam::FoamProblem::Damage)?,
        "openfoam-thiem-3d" => seepage::openfoam(coupling::verify::openfoam::FoamProblem::Thiem3d)?,
        "openfoam-transient-3d" => seepage::openfoam(coupling::verify::openfoam::FoamProblem::Transient3d)?,
        "ergun" => ergun::report()?,
        "tunnel-3d" => tunnel3d::report()?,
        _ => anyhow::bail!("unknown verification problem '{name}'; known: {}", NAMES.join(", ")),
    })
}
