//! Linear solves, seconds per step and accuracy of the FiPy benchmark problem (bench/fipy: 20,480 cells, 100
//! implicit-Euler steps of 5 ms) for a range of corrector settings, to choose the defaults:
//!     cargo run --release -p coupling --example transient_sweeps -- depth 0 5 10
//!     cargo run --release -p coupling --example transient_sweeps -- step 0 0.003 0.01 0.03
//! `depth` varies the Anderson depth (step tolerance 0), `step` the step tolerance (depth 5). Each run's heads
//! are compared with the tight run (both 0 tolerance-free: depth 5, step tolerance 0) at steps 1, 5, 20 and 100,
//! beside the time error of the tight run itself (against the same run with steps of 2.5 ms) at those times.
use coupling::darcy::{BoundaryCondition, DarcyOptions, DarcySolver};
use coupling::mesh::{square_with_tunnel, RingPlacement, Vec2};

const MARKS: [usize; 4] = [1, 5, 20, 100];

/// Heads at the marked steps of 5 ms (or the same times with `sub` steps each), solves per step, seconds.
fn run(opts: DarcyOptions, sub: usize) -> (Vec<Vec<f64>>, Vec<usize>, f64) {
    let mesh = coupling::coupler::translated(
        square_with_tunnel(0.05, 0.01, 80, 256, RingPlacement::FaceCentresOnCircle).unwrap(),
        Vec2::new(0.05, 0.05),
    );
    let n = mesh.n_cells();
    let bcs: Vec<(&str, BoundaryCondition)> = ["left", "right", "top", "bottom", "tunnel"]
        .iter()
        .map(|p| {
            (
                *p,
                BoundaryCondition::FixedHead(if *p == "tunnel" { 0.0 } else { 25.0 }),
            )
        })
        .collect();
    let mut s = DarcySolver::new(mesh, &bcs, opts).unwrap();
    s.set_uniform_conductivity(1e-6).unwrap();
    s.set_storage(&vec![1e-4; n]).unwrap();
    s.set_head(&vec![0.0; n]).unwrap();
    let t0 = std::time::Instant::now();
    let (mut heads, mut per_step) = (vec![], vec![]);
    for step in 1..=100 {
        let mut solves = 0;
        for _ in 0..sub {
            solves += s.step(0.005 / sub as f64).unwrap().linear_solves;
        }
        per_step.push(solves);
        if MARKS.contains(&step) {
            heads.push(s.head().to_vec());
        }
    }
    (heads, per_step, t0.elapsed().as_secs_f64())
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let what = args.first().map(String::as_str).unwrap_or("step");
    let values: Vec<f64> = args.iter().skip(1).filter_map(|s| s.parse().ok()).collect();
    let tight = DarcyOptions {
        step_tolerance: 0.0,
        ..DarcyOptions::default()
    };
    let (reference, _, _) = run(tight, 1);
    let (halved, _, _) = run(tight, 2);
    let time_error: Vec<String> = reference
        .iter()
        .zip(&halved)
        .map(|(a, b)| format!("{:.1e}", max_diff(a, b)))
        .collect();
    println!("time error of the tight run at steps {MARKS:?} (max |h(dt) - h(dt/2)|, m): {time_error:?}");
    for v in if values.is_empty() { vec![0.01] } else { values } {
        let opts = match what {
            "depth" => DarcyOptions {
                anderson_depth: v as usize,
                step_tolerance: 0.0,
                ..DarcyOptions::default()
            },
            _ => DarcyOptions {
                step_tolerance: v,
                ..DarcyOptions::default()
            },
        };
        let (heads, per_step, secs) = run(opts, 1);
        let diff: Vec<String> = heads
            .iter()
            .zip(&reference)
            .map(|(a, b)| format!("{:.1e}", max_diff(a, b)))
            .collect();
        println!(
            "{what} {v}: {} solves, {:.2} ms/step, first 15 steps {:?}; max |h - h_tight| {diff:?}",
            per_step.iter().sum::<usize>(),
            1e3 * secs / 100.0,
            &per_step[..15],
        );
        if std::env::var_os("ALL_STEPS").is_some() {
            println!("  solves per step: {per_step:?}");
        }
    }
}
