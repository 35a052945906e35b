//! `thiem`, `thiem-square`, `diffusion` and the 3D `thiem-3d`, `thiem-tet`, `sphere`, `diffusion-3d`, `one-layer`:
//! the embedded seepage solver (coupling crate) against closed forms.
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

/// The 3D studies (`thiem-3d`, `thiem-tet`, `sphere`, `diffusion-3d`): the finest run's RMS and max errors and its
/// flow through the inner boundary against the closed form, and second order between the three refinements.
fn study3(
    name: &str,
    s: coupling::verify::three_d::Study3,
    rms_tol: f64,
    flow_tol: Option<f64>,
    order_min: f64,
) -> Report {
    let fin = s.runs.last().unwrap();
    let mut c = vec![Check::bound(
        format!(
            "volume-weighted RMS |h − h_exact|/range, {} cells (max {:.2e}; the Cholesky factor stores {:.0} values per cell)",
            fin.cells, fin.max_error, fin.factor_nnz_per_cell
        ),
        fin.rms_error,
        rms_tol,
    )];
    if let Some(t) = flow_tol {
        c.push(Check::bound(
            format!(
                "inner-boundary flow, relative error vs the closed form, {} cells",
                fin.cells
            ),
            fin.flow_error,
            t,
        ));
    }
    for (k, (o, w)) in s.orders.iter().zip(s.runs.windows(2)).enumerate() {
        c.push(Check::at_least(
            format!(
                "observed order of the RMS error, meshes {} → {} ({} → {} cells)",
                k + 1,
                k + 2,
                w[0].cells,
                w[1].cells
            ),
            *o,
            order_min,
        ));
    }
    c.push(Check::boolean("coupling's own pass bar".into(), s.pass));
    Report::new(name, c)
}

fn gmsh_err(e: coupling::CouplingError) -> anyhow::Error {
    anyhow::anyhow!("seepage solver in 3D: {e}")
}

/// Thiem's problem on the 2D annulus extruded into layers: 16² × 2, 32² × 4, 64² × 8 hexahedra.
pub fn thiem_3d() -> anyhow::Result<Report> {
    let s = coupling::verify::three_d::thiem_extruded_study().map_err(err)?;
    Ok(study3("thiem-3d", s, 2e-4, Some(1e-3), 1.9))
}

/// Thiem's problem on Gmsh's tetrahedra of the hollow cylinder, three sizes.
pub fn thiem_tet() -> anyhow::Result<Report> {
    let s = coupling::verify::three_d::thiem_tet_study().map_err(gmsh_err)?;
    Ok(study3("thiem-tet", s, 2e-3, Some(1e-2), 1.7))
}

/// Flow to a spherical cavity on Gmsh's tetrahedra of the shell's octant, three sizes.
pub fn sphere() -> anyhow::Result<Report> {
    let s = coupling::verify::three_d::sphere_study().map_err(gmsh_err)?;
    Ok(study3("sphere", s, 2e-3, Some(1e-2), 1.7))
}

/// Transient 1D diffusion along a bar of Gmsh's tetrahedra, Δt ∝ h².
pub fn diffusion_3d() -> anyhow::Result<Report> {
    let s = coupling::verify::three_d::diffusion_3d_study().map_err(gmsh_err)?;
    Ok(study3("diffusion-3d", s, 1e-3, None, 1.7))
}

/// The study's square mesh solved in 2D and as a one-layer 3D mesh (front and back `empty`) by the same solver.
pub fn one_layer() -> anyhow::Result<Report> {
    let o = coupling::verify::three_d::one_layer(24, 48).map_err(err)?;
    Ok(Report::new(
        "one-layer",
        vec![
            Check::bound(
                format!("max |h_2D − h_3D|/(He − H0), {} cells, K over two decades", o.cells),
                o.head_difference,
                1e-12,
            ),
            Check::bound(
                "largest relative difference of the patch outflows".into(),
                o.outflow_difference,
                1e-12,
            ),
            Check::boolean(
                format!(
                    "the same deferred-correction sweeps ({} and {} linear solves)",
                    o.linear_solves[0], o.linear_solves[1]
                ),
                o.linear_solves[0] == o.linear_solves[1],
            ),
        ],
    ))
}

/// `mapping`: particles → cells → forces on a regular packing (discs of radius r at spacing 2r, ε = 1 − π/4):
/// the porosity recovered in every interior cell within 1 % by both void-fraction models; exp(βD) applied
/// exactly; the summed seepage force equal to −∇p × (solid volume)/(1 − ε) = −∫∇p dV over the cells within 1 %.
pub fn mapping() -> anyhow::Result<Report> {
    use coupling::exchange::{Locator, ParticleView};
    use coupling::mesh::{rectangle, Vec2};
    let r = 0.5e-3;
    let n = 100;
    let (pos, rad) = coupling::exchange::square_packing(n, r);
    let vel = vec![Vec2::zeros(); pos.len()];
    let b0 = vec![4u32; pos.len()];
    let b1: Vec<u32> = (0..pos.len()).map(|k| if k % 2 == 0 { 3 } else { 4 }).collect();
    let view = ParticleView {
        pos: &pos,
        radius: &rad,
        vel: &vel,
        bonds0: &b0,
        bonds: &b1,
    };
    let mesh = rectangle(0.1, 0.1, 10, 10).map_err(err)?;
    let loc = Locator::new(&mesh);
    let mut checks = porosity_and_damage_checks(&mesh, &loc, view);
    // exp(βD): k(ε, D)/k(ε, 0) = exp(βD) exactly
    let kc = coupling::KozenyCarman::new(4e-4).with_beta(5.0);
    let ratio = kc.permeability(0.2, 0.3) / kc.permeability(0.2, 0.0);
    checks.push(Check::relative(
        "k(ε, D)/k(ε, 0) against exp(βD), β = 5, D = 0.3".into(),
        ratio,
        (1.5f64).exp(),
        1e-14,
    ));
    checks.push(seepage_force_check(&mesh, &loc, view));
    Ok(Report::new("mapping", checks))
}

/// `mapping`'s porosity and damage per interior cell, by both void-fraction models, against 1 − π/4 and 1/8.
fn porosity_and_damage_checks(
    mesh: &coupling::Mesh,
    loc: &coupling::exchange::Locator,
    view: coupling::exchange::ParticleView<'_>,
) -> Vec<Check> {
    use coupling::exchange::{map_particles, VoidFraction};
    let want = 1.0 - std::f64::consts::PI / 4.0;
    let interior = |c: &usize| {
        let x = mesh.cell_centres[*c];
        x.x > 0.01 && x.x < 0.09 && x.y > 0.01 && x.y < 0.09
    };
    let mut checks = vec![];
    // circles of 10 diameters (4 diameters sample the lattice unevenly: up to 3.6 % off)
    for (name, model) in [
        ("circle", VoidFraction::Circle { radius: 0.01 }),
        ("divided", VoidFraction::Divided { points: None }),
    ] {
        let f = match map_particles(mesh, loc, &model, view, None) {
            Ok(f) => f,
            Err(e) => {
                checks.push(Check::boolean(format!("{name}: the mapping ({e})"), false));
                continue;
            }
        };
        let worst = (0..mesh.n_cells())
            .filter(interior)
            .map(|c| ((f.porosity[c] - want) / want).abs())
            .fold(0.0, f64::max);
        checks.push(Check::bound(
            format!("{name}: worst interior-cell porosity error vs 1 − π/4"),
            worst,
            0.01,
        ));
        // every other particle lost one of its four bonds: D = 1/8 wherever whole pattern periods are counted
        let dworst = (0..mesh.n_cells())
            .filter(interior)
            .map(|c| (f.damage[c] - 0.125).abs() / 0.125)
            .fold(0.0, f64::max);
        checks.push(Check::bound(
            format!("{name}: worst interior-cell damage error vs 1/8"),
            dworst,
            0.02,
        ));
    }
    checks
}

/// `mapping`'s summed seepage force under a uniform head gradient against −∫∇p dV over the packed domain.
fn seepage_force_check(
    mesh: &coupling::Mesh,
    loc: &coupling::exchange::Locator,
    view: coupling::exchange::ParticleView<'_>,
) -> Check {
    use coupling::exchange::{map_particles, particle_forces, ForceInputs, ForceModel, VoidFraction};
    use coupling::mesh::Vec2;
    let cells = match map_particles(mesh, loc, &VoidFraction::Divided { points: None }, view, None) {
        Ok(c) => c,
        Err(e) => return Check::boolean(format!("the divided mapping ({e})"), false),
    };
    let gh = vec![Vec2::new(0.3, -0.1); mesh.n_cells()];
    let q = vec![Vec2::zeros(); mesh.n_cells()];
    let fin = ForceInputs {
        rho: 1000.0,
        mu: 1e-3,
        g: 9.81,
        grad_h: &gh,
        darcy: &q,
        porosity: &cells.porosity,
        eps_min: 0.05,
        eps_max: 0.95,
    };
    let f = particle_forces(mesh, loc, &ForceModel::Seepage, view, fin);
    let total: Vec2 = f.iter().sum();
    let grad_p = Vec2::new(0.3, -0.1) * (1000.0 * 9.81);
    let integral = -grad_p * (mesh.total_volume());
    Check::bound(
        "|Σ F_seepage + ∫∇p dV| / |∫∇p dV| over the packed domain".into(),
        (total - integral).norm() / integral.norm(),
        0.01,
    )
}

/// `subcycling`: the coupled quick tunnel (transient 25 m head) with an exchange every 100 and every 25 cycles:
/// the monitor head and the inflow at the end of a 3,000-cycle coupled stage differ by < 1 %, and the summed
/// seepage force by < 1 % of the force field's scale (Σ|F|: the summed force itself is a residual of opposing
/// forces whose size depends on the packing's asymmetry — 124 and 10 N/m in two realizations that differ only in
/// the floating-point order — so it is no scale of its own).
pub fn subcycling() -> anyhow::Result<Report> {
    use crate::app::run::{run_file, Outcome, RunOptions};
    let dir = tempfile::tempdir()?;
    let spec_text = include_str!("../../../tests/data/specimen-small.toml");
    let spec_file = dir.path().join("specimen.toml");
    std::fs::write(&spec_file, spec_text)?;
    let opts = |out: &str| RunOptions {
        out: dir.path().join(out),
        quiet: true,
        stop_at: None,
        stop_before_stage: None,
        threads: rayon::current_num_threads(),
    };
    run_file(&spec_file, &opts("specimen"))?;
    let tunnel = include_str!("../../../tests/data/tunnel-small.toml");
    // the tunnel scenario's excavation and fluid tables, started from the specimen
    let tail = &tunnel[tunnel.find("[[stage]]\nname = \"excavate\"").expect("excavate stage")..];
    let head = &tunnel[..tunnel.find("[particles]").expect("particles table")];
    let mut results = vec![];
    for n in [100u64, 25] {
        let text = format!(
            "{}start_from = \"{}\"\n\n[contact]\nmodel = \"linear-pbond\"\nemod = 2e9\nkratio = 1.5\nfric = 0.5\npb_emod = 2e9\npb_kratio = 1.5\npb_ten = 6e6\npb_coh = 3e6\npb_fa = 40.0\n\n[damping]\nlocal = 0.7\n\n{}",
            head.replace("\ntitle", "\n# subcycling\ntitle"),
            dir.path().join("specimen/checkpoint.bin").display(),
            tail.replace("cycles = 60000\nmin_cycles = 20000", "cycles = 3000").replace("n_cycle = 100", &format!("n_cycle = {n}"))
        );
        let file = dir.path().join(format!("n{n}.toml"));
        std::fs::write(&file, text)?;
        let Outcome::Finished(s) = run_file(&file, &opts(&format!("n{n}")))? else {
            anyhow::bail!("run n_cycle = {n} did not finish");
        };
        let f = s.fluid.expect("fluid summary");
        let col = |name: &str| -> f64 {
            let k = f.columns.iter().position(|c| c == name).unwrap();
            f.last[k].unwrap_or(f64::NAN)
        };
        results.push((
            col("monitor1_head_m"),
            col("fluid_force_x_N"),
            col("fluid_force_y_N"),
            col("tunnel_inflow_m3_per_s"),
            col("fluid_force_abs_N"),
        ));
    }
    let (a, b) = (results[0], results[1]);
    let fa = (a.1 * a.1 + a.2 * a.2).sqrt();
    let fb = (b.1 * b.1 + b.2 * b.2).sqrt();
    let df = ((a.1 - b.1).powi(2) + (a.2 - b.2).powi(2)).sqrt();
    let scale = a.4;
    Ok(Report::new(
        "subcycling",
        vec![
            Check::relative("monitor head, N_cycle = 25 vs 100".into(), b.0, a.0, 0.01),
            Check::bound(
                format!("|ΣF(25) − ΣF(100)| / Σ|F|(100) (|ΣF| {fb:.3e} vs {fa:.3e} N/m, Σ|F| {scale:.3e} N/m)"),
                df / scale,
                0.01,
            ),
            Check::relative("tunnel inflow, N_cycle = 25 vs 100".into(), b.3, a.3, 0.01),
        ],
    ))
}

/// `openfoam-thiem`, `-transient`, `-damage`: the embedded solver (laplacianFoam's schemes) against Debian's
/// OpenFOAM (stock laplacianFoam per solve, the `restart` backend) on the same 9,600-cell mesh and problem.
pub fn openfoam(problem: coupling::verify::openfoam::FoamProblem) -> anyhow::Result<Report> {
    let c = coupling::verify::openfoam::compare_restart(problem).map_err(|e| {
        anyhow::anyhow!("OpenFOAM comparison: {e} (OpenFOAM v1912 is needed: apt-get install openfoam)")
    })?;
    let mut checks = vec![
        Check::bound(
            format!(
                "max |h_embedded − h_OpenFOAM|/(He − H0) over {} cells × {} step(s), K range {:.1e}",
                c.cells, c.steps, c.k_range
            ),
            c.max_head_difference,
            1e-6,
        ),
        Check::relative(
            format!(
                "tunnel inflow, OpenFOAM {:.6e} vs embedded {:.6e} m³/s per m",
                c.inflow_openfoam, c.inflow_embedded
            ),
            c.inflow_openfoam,
            c.inflow_embedded,
            1e-6,
        ),
    ];
    if let (Some(e), Some(f)) = (c.thiem_error_embedded, c.thiem_error_openfoam) {
        if c.problem.ends_with("-3d") {
            // on tetrahedra laplacianFoam's three correctors are not converged (the accurate set is: verify thiem-tet);
            // what is compared here is that both solvers make the same error
            checks.push(Check::relative(
                format!("max |H − Ha|/(He − H0) of the embedded solver against OpenFOAM's ({f:.3e}), laplacianFoam's schemes"),
                e,
                f,
                1e-6,
            ));
        } else {
            checks.push(Check::bound(
                format!("embedded max |H − Ha|/(He − H0) (OpenFOAM: {f:.3e})"),
                e,
                1e-3,
            ));
        }
    }
    Ok(Report::new(&c.problem, checks))
}
