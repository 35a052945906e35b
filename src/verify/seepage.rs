//! `thiem`, `thiem-square`, `diffusion`: the embedded seepage solver (coupling crate) against closed forms.
//! The problems and meshes live in `coupling::verify`; this file states the pass bars as checks.

use super::{Check, Report};

fn err(e: coupling::CouplingError) -> anyhow::Error {
    anyhow::anyhow!("seepage solver: {e}")
}

/// Steady radial flow to a tunnel R0 = 1 m inside Re = 10 m, He = 25 m, H0 = 0, on 25², 50², 100² cells.
pub fn thiem() -> anyhow::Result<Report> {
    let s = coupling::verify::thiem_study().map_err(err)?;
    let fin = s.runs.last().unwrap();
    let mut c = vec![
        Check::bound(
            format!("max |H − Ha|/(He − H0) over all cell centres, {} cells", fin.cells),
            fin.max_error,
            1e-4,
        ),
        Check::bound(
            format!("inflow relative error vs 2πK(He − H0)/ln(Re/R0), {} cells", fin.cells),
            fin.inflow_error,
            1e-3,
        ),
        Check::boolean(format!("at most 10,000 cells ({})", fin.cells), fin.cells <= 10_000),
    ];
    for (k, o) in s.orders.iter().enumerate() {
        c.push(Check::at_least(
            format!("observed order under refinement, grids {} → {}", k + 1, k + 2),
            *o,
            1.9,
        ));
    }
    Ok(Report::new("thiem", c))
}

/// The study's square outer boundary, near the tunnel, against Thiem with the conformal Re = 1.0787·a.
pub fn thiem_square() -> anyhow::Result<Report> {
    let s = coupling::verify::thiem_square_study().map_err(err)?;
    let fin = s.runs.last().unwrap();
    let c = vec![
        Check::bound(
            format!(
                "max |H − Ha|/(He − H0) for r ≤ 2R0 vs Thiem with Re = 1.0787a, {} cells",
                fin.cells
            ),
            fin.near_error_conformal,
            1e-4,
        ),
        Check::bound(
            "max error over all cells vs the exact series solution".into(),
            fin.max_error_exact,
            3e-4,
        ),
        Check::bound("inflow relative error".into(), fin.inflow_error, 1e-3),
        Check::relative(
            "equivalent radius of the series solution / a".into(),
            fin.equivalent_radius_over_a,
            1.0787,
            1e-3,
        ),
        Check::boolean("coupling's own pass bar (orders ≥ 1.6)".into(), s.pass),
    ];
    Ok(Report::new("thiem-square", c))
}

/// 1D transient diffusion against the erfc closed form, with time-step convergence.
pub fn diffusion() -> anyhow::Result<Report> {
    let s = coupling::verify::diffusion_study().map_err(err)?;
    let fin = s.runs.last().unwrap();
    let mut c = vec![Check::bound(
        format!("max error vs erfc, {} cells, {} steps", fin.cells, fin.steps),
        fin.max_error,
        1e-3,
    )];
    for (k, o) in s.orders.iter().enumerate() {
        c.push(Check::at_least(
            format!("order in Δt, step counts {} → {}", k + 1, k + 2),
            *o,
            0.9,
        ));
    }
    Ok(Report::new("diffusion", c))
}
