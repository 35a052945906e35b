//! The pair kernel's blocks (`dem::neighbor::Blocks`) and the spatial renumbering (`World::sort`): the forces the
//! blocks sum equal a plain serial sum over the pairs, the same bits for any thread count with and without far
//! pairs, and a renumbered world moves as the one left in its first order (the same particles, found by id).

use rand::{Rng, SeedableRng};
use seepdem::app::verify::bond::table1;
use seepdem::app::verify::collision::material;
use seepdem::dem::contact::ContactModel;
use seepdem::dem::math::{Dim, Vec2, VecN, D2};
use seepdem::dem::particles::{MassConvention, Particles};
use seepdem::dem::walls::Wall;
use seepdem::dem::world::{Params, Timestep, World};

const R: f64 = 1e-3;

/// `n` discs on a square lattice, numbered row by row but for `swaps` random exchanges (which give an unsorted
/// world's blocks far pairs), under gravity: overlapping a little (`touching`) or a little apart, with or without
/// a floor.
fn pile(n: usize, model: ContactModel, seed: u64, touching: bool, floor: bool) -> World<D2> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let side = (n as f64).sqrt().ceil() as usize;
    let mut cells: Vec<(usize, usize)> = (0..side * side).map(|k| (k % side, k / side)).take(n).collect();
    for _ in 0..n / 1000 {
        let (a, b) = (rng.gen_range(0..n), rng.gen_range(0..n));
        cells.swap(a, b);
    }
    let mut p = Particles::<D2>::default();
    for (x, y) in cells {
        let jitter = Vec2::new(rng.gen_range(-0.03..0.03), rng.gen_range(-0.03..0.03)) * R;
        let r = R * if touching {
            rng.gen_range(0.98..1.03)
        } else {
            rng.gen_range(0.96..0.99)
        };
        p.push(
            Vec2::new(x as f64 * 2.0 * R, R + y as f64 * 2.0 * R) + jitter,
            r,
            2500.0,
            MassConvention::Disc,
        );
    }
    let params = Params {
        gravity: Vec2::new(0.0, -9.81),
        local_damping: 0.0,
        mass_convention: MassConvention::Disc,
        timestep: Timestep::Fixed(2e-7),
    };
    let mut w = World::new(p, model, params, seed);
    w.set_skin(0.2 * R);
    if floor {
        w.walls.push(Wall::new("floor", Vec2::zeros(), Vec2::new(0.0, 1.0)));
    }
    w
}

fn hertz() -> ContactModel {
    let mut m = ContactModel::Hertz(material(0.5));
    m.prepare();
    m
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// Gravity plus the pair forces, summed serially pair by pair from copies of the states (Δt = 0, as `prime`).
fn serial_forces<D: Dim>(w: &World<D>) -> Vec<D::V> {
    let p = &w.particles;
    let mut f: Vec<D::V> = (0..p.len())
        .map(|a| w.params.gravity * p.mass[a] + p.ext_force[a])
        .collect();
    for pair in &w.nlist.pairs {
        let (i, j) = (pair.i as usize, pair.j as usize);
        let d = p.pos[j] - p.pos[i];
        let reach = p.radius[i] + p.radius[j];
        if !pair.state.is_live() && d.norm_sq() >= reach * reach {
            continue;
        }
        let dist = d.norm();
        let n = d * (1.0 / dist);
        let g = seepdem::dem::contact::Geom::<D> {
            n,
            overlap: reach - dist,
            r_eff: p.radius[i] * p.radius[j] / reach,
            m_eff: p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]),
            r_min: p.radius[i].min(p.radius[j]),
            l: reach,
            vn: 0.0,
            vt: D::V::zero(),
            wrel: D::A::zero(),
            dt: 0.0,
        };
        let mut st = pair.state.clone();
        let (s, _) = w.model.force(&g, &mut st);
        let fj = n * s.f_n + s.f_s;
        f[j] += fj;
        f[i] -= fj;
    }
    f
}

fn max_norm(v: &[Vec2]) -> f64 {
    v.iter().map(|x| x.norm()).fold(0.0, f64::max)
}

/// The blocks' sums against the serial sum (at rest, so the contacts' forces are the springs' alone), with far
/// pairs (the random order) and without (sorted): agreement to 1e-12 of the largest force; the same bits for 1
/// and 2 threads.
#[test]
fn the_blocks_sum_the_pairs_as_a_serial_loop_does_for_any_thread_count() {
    for sorted in [false, true] {
        let mut w = pile(3000, hertz(), 7, true, false);
        w.sort = sorted;
        w.rebuild(0.0);
        let far = w.nlist.blocks.far.len();
        assert!(w.nlist.blocks.len() > 2, "{} blocks", w.nlist.blocks.len());
        if sorted {
            assert_eq!(far, 0, "far pairs once sorted");
        } else {
            assert!(far >= 5, "only {far} far pairs with particles exchanged");
        }
        let reference = serial_forces(&w);
        let mut by_threads = vec![];
        for threads in [1, 2] {
            let mut wt = pile(3000, hertz(), 7, true, false);
            wt.sort = sorted;
            wt.rebuild(0.0);
            in_pool(threads, || wt.prime());
            by_threads.push(wt.particles.force.clone());
            let scale = max_norm(&reference);
            for (a, (x, y)) in wt.particles.force.iter().zip(&reference).enumerate() {
                assert!(
                    (x - y).norm() <= 1e-12 * scale,
                    "particle {a}: {x:?} against {y:?} (sorted {sorted})"
                );
            }
        }
        assert_eq!(by_threads[0], by_threads[1], "1 and 2 threads differ (sorted {sorted})");
    }
}

/// A bonded pile settling under gravity for 400 cycles, renumbered in spatial order at every rebuild and not:
/// every particle (found by id) within 1e-9 R of its twin — round-off apart, where a pair or a fix that lost
/// track of its particles would be a radius off — the same bonds intact, a fix's force on the same particle.
#[test]
fn a_renumbered_world_moves_as_the_one_left_in_its_order() {
    let run = |sorted: bool| {
        let mut w = pile(2000, table1(1.0), 11, false, true);
        w.sort = sorted;
        w.install_bonds(0.05 * R);
        // a fix's force on particle id 17, pulling it up
        let k = w.particles.index_of(17).unwrap();
        w.external.set("test", vec![(k as u32, Vec2::new(0.0, 1e-3))]);
        w.prime();
        for _ in 0..400 {
            w.cycle();
        }
        w
    };
    let (a, b) = (run(false), run(true));
    assert!(b.nlist.builds > 1, "no rebuild in the sorted run");
    assert_ne!(a.particles.id, b.particles.id, "the sorted run kept its order");
    assert_eq!(a.bond_count(), b.bond_count());
    for (k, &id) in a.particles.id.iter().enumerate() {
        let m = b.particles.index_of(id).expect("every id is found");
        let d = (a.particles.pos[k] - b.particles.pos[m]).norm();
        assert!(d < 1e-9 * R, "particle {id} is {d:e} m from its twin");
    }
    let pulled = b.external.get("test");
    assert_eq!(pulled.len(), 1);
    assert_eq!(b.particles.id[pulled[0].0 as usize], 17);
}

/// `index_of` after a renumbering and a deletion: every id is found at its particle, a removed one nowhere.
#[test]
fn ids_are_found_after_renumbering_and_deletion() {
    let mut w = pile(1200, hertz(), 3, true, false);
    w.sort = true;
    w.rebuild(0.0);
    assert!(
        !w.particles.id.windows(2).all(|p| p[0] < p[1]),
        "the sort left the order"
    );
    let remove: Vec<bool> = w.particles.id.iter().map(|&id| id % 7 == 0).collect();
    w.delete(&remove);
    for (k, &id) in w.particles.id.iter().enumerate() {
        assert_eq!(w.particles.index_of(id), Some(k));
    }
    assert_eq!(w.particles.index_of(14), None);
    assert_eq!(w.particles.index_of(1_000_000), None);
}
