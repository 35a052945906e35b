//! Seconds per coupling interval of the four seepage backends side by side, in one run
//! (`bench/openfoam/run.sh` calls this; BENCHMARKS.md has the results).
//!
//! One interval is what `Coupler::exchange` asks of a backend: a new K field (here the K of the
//! last interval times a smooth factor that changes every interval, so no backend can reuse a
//! factorisation or a cached field), one implicit-Euler step of dt (1 + 3 non-orthogonal
//! correctors), and reading head, gradient, Darcy velocity and every patch outflow back.
//! Mesh: the study's square with a tunnel (`square_with_tunnel`, up to 43° non-orthogonal).
//!
//! `--dim 3`: the same square with its tunnel extruded into a 3D mesh of hexahedra (`square_with_tunnel_3d`, 8
//! layers of 0.25 m, the plane mesh of an eighth of the cells), its front and back impermeable, its bottom at the
//! far head too; the embedded solver then factors with the supernodal Cholesky.
//!
//! usage: foam_bench [--cells 10000,40000] [--intervals 10] [--backends embedded,restart,files,socket]
//! [--tolerance 1e-13] (OpenFOAM's absolute linear-solver tolerance; a backend name with `+gamg`,
//! e.g. `socket+gamg`, uses GAMG in place of PCG/DIC) [--dim 2|3]

use coupling::backends::openfoam_persistent::{ExchangeMode, FoamPersistent, PersistentOptions};
use coupling::backends::openfoam_restart::{FoamMesh, FoamOptions, FoamRestart, LinearSolver};
use coupling::coupler::{Embedded, SeepageBackend};
use coupling::mesh::{square_with_tunnel, square_with_tunnel_3d, FvVector, Mesh3};
use coupling::{BoundaryCondition, DarcyOptions, DarcySolver, Mesh, RingPlacement};
use std::time::Instant;

const HE: f64 = 25.0;

fn arg(name: &str, default: &str) -> String {
    let a: Vec<String> = std::env::args().collect();
    a.iter()
        .position(|x| x == name)
        .and_then(|i| a.get(i + 1).cloned())
        .unwrap_or_else(|| default.to_string())
}

/// n_r × n_theta with n_theta = 6.4 n_r rounded to a multiple of 8: 40 × 256 = 10 240 cells,
/// 80 × 512 = 40 960.
fn mesh_for(cells: usize) -> Mesh {
    let n_r = ((cells as f64 / 6.4).sqrt()).round() as usize;
    let n_theta = ((cells / n_r) as f64 / 8.0).round() as usize * 8;
    square_with_tunnel(10.0, 1.0, n_r, n_theta, RingPlacement::FaceCentresOnCircle).unwrap()
}

/// The 3D mesh of about `cells` hexahedra: the plane mesh of cells/nz extruded into nz layers of 0.25 m.
fn mesh_3d(cells: usize) -> Mesh3 {
    let nz = 8;
    let n_r = ((cells as f64 / nz as f64 / 6.4).sqrt()).round() as usize;
    let n_theta = ((cells / nz / n_r) as f64 / 8.0).round() as usize * 8;
    square_with_tunnel_3d(
        10.0,
        1.0,
        n_r,
        n_theta,
        RingPlacement::FaceCentresOnCircle,
        0.25 * nz as f64,
        nz,
    )
    .unwrap()
}

fn conductivity<M: FoamMesh>(m: &M, interval: usize) -> Vec<f64> {
    let s = 1.0 + 0.1 * interval as f64;
    (0..m.n_cells())
        .map(|c| {
            let c = m.cell_centre(c);
            let (x, y) = (c.get(0), c.get(1));
            let r = (x * x + y * y).sqrt();
            1e-6 * (1.0 + 99.0 * (-(r - 1.0) * (r - 1.0) * s).exp()) * (1.0 + 0.3 * (x * s).sin().abs())
        })
        .collect()
}

/// A backend by name; `name+gamg` uses GAMG in place of PCG/DIC.
fn backend<M: FoamMesh + 'static>(name: &str, m: M, bcs: &[(&str, BoundaryCondition)]) -> Box<dyn SeepageBackend<M>> {
    let (base, solver) = match name.strip_suffix("+gamg") {
        Some(b) => (b, LinearSolver::Gamg),
        None => (name, LinearSolver::Pcg),
    };
    let foam = FoamOptions {
        linear_solver: solver,
        tolerance: arg("--tolerance", "1e-13").parse().unwrap(),
        ..Default::default()
    };
    match base {
        "embedded" => Box::new(Embedded(DarcySolver::new(m, bcs, DarcyOptions::openfoam()).unwrap())),
        "restart" => Box::new(FoamRestart::new(m, bcs, foam).unwrap()),
        "files" | "socket" => {
            let mode = if base == "files" {
                ExchangeMode::Files
            } else {
                ExchangeMode::Socket
            };
            let mut o = PersistentOptions::new(mode);
            o.foam = foam;
            // --keep: keep the case (its log.seepdemFoam has the solver's own timings per step)
            o.foam.keep_case = std::env::args().any(|a| a == "--keep");
            let f = FoamPersistent::new(m, bcs, o).unwrap_or_else(|e| panic!("{e}"));
            if std::env::args().any(|a| a == "--keep") {
                eprintln!("{name}: case {}", f.case_dir().display());
            }
            Box::new(f)
        }
        other => panic!("unknown backend {other}"),
    }
}

fn main() {
    let cells: Vec<usize> = arg("--cells", "10000,40000")
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    println!("| cells | backend | s/interval (median) | min | max | vs restart | max\\|h − h_embedded\\|/ΔH |");
    println!("|---|---|---|---|---|---|---|");
    for &nc in &cells {
        if arg("--dim", "2") == "3" {
            let m = mesh_3d(nc);
            let bcs = [
                ("tunnel", BoundaryCondition::FixedHead(0.0)),
                ("left", BoundaryCondition::FixedHead(HE)),
                ("right", BoundaryCondition::FixedHead(HE)),
                ("top", BoundaryCondition::FixedHead(HE)),
                ("bottom", BoundaryCondition::FixedHead(HE)),
                ("back", BoundaryCondition::NoFlux),
                ("front", BoundaryCondition::NoFlux),
            ];
            run(m, &bcs);
        } else {
            let m = mesh_for(nc);
            let mut bcs = vec![("tunnel", BoundaryCondition::FixedHead(0.0))];
            for p in ["left", "right", "top", "bottom"] {
                bcs.push((p, BoundaryCondition::FixedHead(HE)));
            }
            run(m, &bcs);
        }
    }
}

/// Every backend on one mesh, one after the other; prints a table row each.
fn run<M: FoamMesh + 'static>(m: M, bcs: &[(&str, BoundaryCondition)]) {
    let intervals: usize = arg("--intervals", "10").parse().unwrap();
    let names: Vec<String> = arg("--backends", "embedded,restart,files,socket")
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let dt = 300.0;
    let n = m.n_cells();
    let mut results: Vec<(String, f64, f64, f64, Vec<f64>)> = vec![];
    for name in &names {
        let mut b = backend(name, m.clone(), bcs);
        b.set_head(&vec![HE; n]).unwrap();
        let mut times = vec![];
        // two warm-up intervals (first factorisation, page cache), then the measured ones
        for i in 0..intervals + 2 {
            let k = conductivity(&m, i);
            let t = Instant::now();
            b.set_conductivity(&k).unwrap();
            b.solve(Some(dt)).unwrap();
            let h = b.head();
            let g = b.gradient();
            let u = b.darcy_velocity();
            let q = b.patch_outflows().unwrap();
            std::hint::black_box((h, g, u, q));
            if i >= 2 {
                times.push(t.elapsed().as_secs_f64());
            }
        }
        times.sort_by(f64::total_cmp);
        let med = times[times.len() / 2];
        results.push((name.clone(), med, times[0], times[times.len() - 1], b.head()));
        drop(b);
    }
    let restart = results.iter().find(|r| r.0 == "restart").map(|r| r.1);
    let emb = results.iter().find(|r| r.0 == "embedded").map(|r| r.4.clone());
    for (name, med, lo, hi, h) in &results {
        let ratio = restart.map(|r| format!("{:.1}×", r / med)).unwrap_or_default();
        let d = emb
            .as_ref()
            .map(|e| {
                let d = e.iter().zip(h).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / HE;
                format!("{d:.1e}")
            })
            .unwrap_or_default();
        println!("| {n} | {name} | {med:.4} | {lo:.4} | {hi:.4} | {ratio} | {d} |");
    }
}
