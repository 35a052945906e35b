//! Linear solves and seconds per step of the FiPy benchmark problem (bench/fipy: 20,480 cells, 100 implicit-Euler
//! steps of 5 ms) for a range of Anderson depths, to choose the default:
//!     cargo run --release -p coupling --example transient_sweeps -- 0 5 10
use coupling::darcy::{BoundaryCondition, DarcyOptions, DarcySolver};
use coupling::mesh::{square_with_tunnel, RingPlacement, Vec2};

fn main() {
    let depths: Vec<usize> = std::env::args().skip(1).filter_map(|s| s.parse().ok()).collect();
    for depth in if depths.is_empty() { vec![5] } else { depths } {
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
        let opts = DarcyOptions {
            anderson_depth: depth,
            ..DarcyOptions::default()
        };
        let mut s = DarcySolver::new(mesh, &bcs, opts).unwrap();
        s.set_uniform_conductivity(1e-6).unwrap();
        s.set_storage(&vec![1e-4; n]).unwrap();
        s.set_head(&vec![0.0; n]).unwrap();
        let t0 = std::time::Instant::now();
        let mut per_step = vec![];
        for _ in 0..100 {
            per_step.push(s.step(0.005).unwrap().linear_solves);
        }
        let dt = t0.elapsed().as_secs_f64();
        let total: usize = per_step.iter().sum();
        println!(
            "depth {depth}: {total} solves, {:.2} ms/step, first 15 steps {:?}, last 10 {:?}",
            1e3 * dt / 100.0,
            &per_step[..15],
            &per_step[90..]
        );
    }
}
