//! CPU cost of one particle → cell mapping on the quick coupled tunnel's geometry (1,600 cells of the study's square
//! with the R0 = 10 mm tunnel, ~2,700 discs of 0.75–1.2 mm, 8 mm measurement circles), with the circle lists
//! built afresh every call (`fresh`) or kept between calls while the particles jiggle (`kept`), and the forces
//! with and without each particle's last cell. Run single-threaded under `perf stat` or `time` for CPU seconds:
//!     RAYON_NUM_THREADS=1 cargo run --release -p coupling --example map_bench -- kept 400
//! `exchange` runs whole coupler exchanges (map, K, one transient step of 100 DEM cycles' time, forces) on the
//! embedded solver and prints the seconds by part.
use coupling::exchange::{
    map_particles, map_particles_with, particle_forces, particle_forces_with, ForceInputs, ForceModel, Locator,
    MapState, ParticleView, VoidFraction,
};
use coupling::mesh::{square_with_tunnel, RingPlacement, Vec2};

/// Every particle moves by up to 30 nm, as a quasi-static DEM assembly between exchanges.
fn jiggle(pos: &mut [Vec2], it: usize) {
    for (m, p) in pos.iter_mut().enumerate() {
        *p += Vec2::new(((m + it) % 7) as f64 - 3.0, ((m * 3 + it) % 5) as f64 - 2.0) * 1e-8;
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map(String::as_str).unwrap_or("kept");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let mesh = coupling::coupler::translated(
        square_with_tunnel(0.05, 0.01, 20, 80, RingPlacement::FaceCentresOnCircle).unwrap(),
        Vec2::new(0.05, 0.05),
    );
    let loc = Locator::new(&mesh);
    // a jittered hexagonal packing of 0.75–1.2 mm discs outside the tunnel
    let (mut pos, mut rad) = (vec![], vec![]);
    let s = 1.9e-3;
    let mut k = 0usize;
    for j in 0..(0.1 / (s * 0.866)) as usize {
        for i in 0..(0.1 / s) as usize {
            let p = Vec2::new((i as f64 + 0.5 * (j % 2) as f64) * s, j as f64 * s * 0.866);
            if (p - Vec2::new(0.05, 0.05)).norm() > 0.01 {
                pos.push(p);
                rad.push(0.75e-3 + 0.45e-3 * ((k * 7919) % 101) as f64 / 100.0);
                k += 1;
            }
        }
    }
    let vel = vec![Vec2::new(1e-3, 0.0); pos.len()];
    let b0 = vec![4u32; pos.len()];
    let b1 = vec![3u32; pos.len()];
    let model = VoidFraction::Circle { radius: 0.008 };
    let mut lists = MapState::default();
    let mut cells = vec![];
    let grad = vec![Vec2::new(100.0, 0.0); mesh.n_cells()];
    let por = vec![0.2; mesh.n_cells()];
    if mode == "exchange" {
        use coupling::coupler::{Coupler, Mode, Settings};
        use coupling::darcy::{BoundaryCondition, DarcyOptions};
        let bcs: Vec<(String, BoundaryCondition)> = ["left", "right", "top", "bottom", "tunnel"]
            .iter()
            .map(|p| {
                (
                    p.to_string(),
                    BoundaryCondition::FixedHead(if *p == "tunnel" { 0.0 } else { 25.0 }),
                )
            })
            .collect();
        let mut kc = coupling::permeability::KozenyCarman::new(1.95e-3);
        kc.beta = 5.0;
        let settings = Settings {
            void_fraction: model.clone(),
            force: ForceModel::Seepage,
            permeability: kc,
            fluid: Default::default(),
            mode: Mode::Transient,
            porosity_source: false,
        };
        let mut c = Coupler::embedded(mesh, &bcs, 1e-4, 0.0, settings, vec![], DarcyOptions::default()).unwrap();
        let t0 = std::time::Instant::now();
        let mut parts = coupling::coupler::ExchangeSeconds::default();
        for it in 0..n {
            jiggle(&mut pos, it);
            let view = ParticleView {
                pos: &pos,
                radius: &rad,
                vel: &vel,
                bonds0: &b0,
                bonds: &b1,
            };
            let (_, ex) = c.exchange(view, 3.8e-5).unwrap();
            parts += ex.seconds;
        }
        let per = |s: f64| 1e3 * s / n as f64;
        println!(
            "exchange: {:.3} ms per exchange (wall): map {:.3}, solve {:.3}, forces {:.3}",
            per(t0.elapsed().as_secs_f64()),
            per(parts.map),
            per(parts.solve),
            per(parts.forces)
        );
        return;
    }
    let t0 = std::time::Instant::now();
    let mut check = 0.0;
    for it in 0..n {
        jiggle(&mut pos, it);
        let view = ParticleView {
            pos: &pos,
            radius: &rad,
            vel: &vel,
            bonds0: &b0,
            bonds: &b1,
        };
        let fin = ForceInputs {
            rho: 1000.0,
            mu: 1e-3,
            g: 9.81,
            grad_h: &grad,
            darcy: &grad,
            porosity: &por,
            eps_min: 0.01,
            eps_max: 0.99,
        };
        let (f, forces) = match mode {
            "fresh" => (
                map_particles(&mesh, &loc, &model, view, None).unwrap(),
                particle_forces(&mesh, &loc, &ForceModel::Seepage, view, fin),
            ),
            _ => (
                map_particles_with(&mesh, &loc, &model, view, None, &mut lists).unwrap(),
                particle_forces_with(&mesh, &loc, &ForceModel::Seepage, view, fin, &mut cells)
                    .into_iter()
                    .map(|(f, _)| f)
                    .collect(),
            ),
        };
        check += f.porosity[100] + forces[7].x;
    }
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "{mode}: {} discs, {} cells, {n} calls, {:.3} ms per call (wall), list builds {}, check {check:.6e}",
        pos.len(),
        mesh.n_cells(),
        1e3 * dt / n as f64,
        lists.circle_lists.builds
    );
}
