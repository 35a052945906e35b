//! The pair kernel's blocks (`dem::neighbor::Blocks`) and the spatial renumbering (`World::sort`): the forces the
//! blocks sum equal a plain serial sum over the pairs, the same bits for any thread count with and without far
//! pairs, and a renumbered world moves as the one left in its first order (the same particles, found by id).

use rand::{Rng, SeedableRng};
use seepdem::app::verify::bond::table1;
use seepdem::app::verify::collision::material;
use seepdem::dem::contact::ContactModel;
use seepdem::dem::math::{Dim, Vec2, Vec3, VecN, D2, D3};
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

/// `n` lattice sites of spheres (rows of 14), overlapping a little, with random velocities and spins so that
/// contacts load, slide and open; a sphere of 6 R first, in a hole of the lattice with 100 spheres on its surface
/// (its pairs, all listed under it, are more than the four-lane path's batch holds); a floor; a sphere of the
/// bottom layer exchanged with one of the top (far pairs).
fn pile3(n: usize, model: ContactModel, seed: u64, timestep: Timestep, shrink: f64) -> World<D3> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let side = 14;
    let mut cells: Vec<usize> = (0..n).collect();
    cells.swap(20, n - 20);
    let mut parts = Particles::<D3>::default();
    let site = |c: usize| {
        Vec3::new(
            (c % side) as f64,
            ((c / side) % side) as f64,
            (c / (side * side)) as f64,
        ) * (2.0 * R)
    };
    let centre = Vec3::new(6.5, 6.5, 4.5) * (2.0 * R);
    parts.push(centre, 6.0 * R * shrink, 2500.0, MassConvention::Sphere);
    // 100 spheres on its surface (a Fibonacci lattice: 2.5 R apart), pressed in by 2 % of R
    for k in 0..100 {
        let z = 1.0 - (2 * k + 1) as f64 / 100.0;
        let phi = k as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let u = Vec3::new((1.0 - z * z).sqrt() * phi.cos(), (1.0 - z * z).sqrt() * phi.sin(), z);
        parts.push(centre + u * (6.98 * R), R * shrink, 2500.0, MassConvention::Sphere);
    }
    for c in cells {
        if (site(c) - centre).norm() < 9.0 * R {
            continue;
        }
        let jitter = Vec3::new(
            rng.gen_range(-0.03..0.03),
            rng.gen_range(-0.03..0.03),
            rng.gen_range(-0.03..0.03),
        );
        let a = parts.push(
            site(c) + Vec3::new(0.0, 0.0, R) + jitter * R,
            R * shrink * rng.gen_range(0.98..1.03),
            2500.0,
            MassConvention::Sphere,
        );
        parts.vel[a] = Vec3::new(
            rng.gen_range(-0.3..0.3),
            rng.gen_range(-0.3..0.3),
            rng.gen_range(-0.3..0.3),
        );
        parts.omega[a] = Vec3::new(rng.gen_range(-300.0..300.0), rng.gen_range(-300.0..300.0), 0.0);
    }
    let params = Params {
        gravity: Vec3::new(0.0, 0.0, -9.81),
        local_damping: 0.0,
        mass_convention: MassConvention::Sphere,
        timestep,
    };
    let mut w = World::new(parts, model, params, seed);
    w.set_skin(0.2 * R);
    w.walls
        .push(Wall::new("floor", Vec3::zeros(), Vec3::new(0.0, 0.0, 1.0)));
    w
}

/// The four-lane hertz path (`contact::hertz4`) against the scalar kernel on 3D piles whose contacts load, slide
/// and open, with far pairs, particles with more pairs than a batch, the stiffness sums every cycle (automatic
/// timestep) or every 100th (fixed), tangential damping on and off: positions, velocities, spins, the pairs'
/// states, flags and forces, the stiffness sums and the state hash the same to the bit, for 1 and 2 threads.
#[test]
fn the_four_lane_hertz_kernel_gives_the_scalar_kernels_bits() {
    if !seepdem::dem::contact::hertz4::available() {
        eprintln!("no AVX on this processor: the four-lane path does not run, nothing to compare");
        return;
    }
    let cases = [
        (true, 0.5, Timestep::Fixed(2e-7)),
        (false, 0.1, Timestep::Auto { safety: 0.2 }),
        (true, 0.05, Timestep::Auto { safety: 0.2 }),
    ];
    for (damping, mu, timestep) in cases {
        let mut p = material(0.5);
        p.tangential_damping = damping;
        p.coefficientFriction = mu;
        let run = |scalar: bool, threads: usize| {
            let w = pile3(6000, ContactModel::Hertz(p.clone()), 5, timestep.clone(), 1.0);
            cycled(w, scalar, threads, 150)
        };
        let reference = run(true, 1);
        let pairs = &reference.nlist.pairs;
        let (nb, nfar) = (reference.nlist.blocks.len(), reference.nlist.blocks.far.len());
        assert!(nfar > 0, "{nfar} far pairs in {nb} blocks, {} pairs", pairs.len());
        let active = pairs.iter().filter(|q| q.state.active).count();
        assert!(active > 3000, "only {active} active contacts");
        let widest = (0..reference.particles.len())
            .map(|a| reference.nlist.i_start[a + 1] - reference.nlist.i_start[a])
            .max()
            .unwrap();
        assert!(
            widest as usize > seepdem::dem::contact::hertz4::BATCH,
            "widest {widest} pairs"
        );
        for threads in [1, 2] {
            let w = run(false, threads);
            same_bits(
                &w,
                &reference,
                &format!("damping {damping}, mu {mu}, {timestep:?}, {threads} threads"),
            );
        }
    }
}

/// The four-lane hertz path in 2D (discs, one angular component) against the scalar kernel: the disc pile with
/// far pairs, random velocities and spins (contacts that load, slide and open), the stiffness sums every cycle
/// and every 100th; the same bits for 1 and 2 threads.
#[test]
fn the_four_lane_hertz_kernel_gives_the_scalar_kernels_bits_in_2d() {
    if !seepdem::dem::contact::hertz4::available() {
        eprintln!("no AVX on this processor: the four-lane path does not run, nothing to compare");
        return;
    }
    for (mu, timestep) in [(0.5, Timestep::Fixed(2e-7)), (0.05, Timestep::Auto { safety: 0.2 })] {
        let run = |scalar: bool, threads: usize| {
            let mut p = material(0.5);
            p.coefficientFriction = mu;
            let mut model = ContactModel::Hertz(p);
            model.prepare();
            let mut w = pile(3000, model, 13, true, true);
            w.params.timestep = timestep.clone();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
            for a in 0..w.particles.len() {
                w.particles.vel[a] = Vec2::new(rng.gen_range(-0.3..0.3), rng.gen_range(-0.3..0.3));
                w.particles.omega[a][0] = rng.gen_range(-300.0..300.0);
            }
            cycled(w, scalar, threads, 150)
        };
        let reference = run(true, 1);
        assert!(!reference.nlist.blocks.far.is_empty(), "no far pairs");
        let active = reference.nlist.pairs.iter().filter(|q| q.state.active).count();
        assert!(active > 2000, "only {active} active contacts");
        for threads in [1, 2] {
            let w = run(false, threads);
            same_bits(&w, &reference, &format!("mu {mu}, {timestep:?}, {threads} threads"));
        }
    }
}

/// `w` primed and cycled `cycles` times on `threads` threads, on the scalar kernel or the lanes, the stiffness sums
/// formed every 100th cycle where the timestep does not need them every cycle.
fn cycled<D: Dim>(mut w: World<D>, scalar: bool, threads: usize, cycles: usize) -> World<D> {
    w.scalar_kernel = scalar;
    w.stiffness_every = 100;
    in_pool(threads, || {
        w.prime();
        for _ in 0..cycles {
            w.cycle();
        }
    });
    w
}

/// Every bit of the state two runs should share: the particles' positions, velocities, spins, forces and torques,
/// the pairs' states (the linear part's and the granular styles' history, the flag, an intact bond's force and
/// moments), the diagnostic pair forces and flags, the stiffness sums, the cracks and the state hash.
fn same_bits<D: Dim>(w: &World<D>, r: &World<D>, case: &str) {
    fn bits<V: VecN>(v: &[V]) -> Vec<u64> {
        v.iter().flat_map(|x| (0..V::LEN).map(|d| x.get(d).to_bits())).collect()
    }
    let k = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(w.state_hash(), r.state_hash(), "{case}");
    let (p, q) = (&w.particles, &r.particles);
    assert_eq!(bits(&p.pos), bits(&q.pos), "{case}");
    assert_eq!(bits(&p.vel), bits(&q.vel), "{case}");
    assert_eq!(bits(&p.omega), bits(&q.omega), "{case}");
    assert_eq!(bits(&p.force), bits(&q.force), "{case}");
    assert_eq!(bits(&p.torque), bits(&q.torque), "{case}");
    assert_eq!(bits(&w.pair_force), bits(&r.pair_force), "{case}");
    assert_eq!(w.touching, r.touching, "{case}");
    assert_eq!(k(&w.k_tran), k(&r.k_tran), "{case}");
    assert_eq!(k(&w.k_rot), k(&r.k_rot), "{case}");
    assert_eq!(w.nlist.pairs.len(), r.nlist.pairs.len(), "{case}");
    for (a, b) in w.nlist.pairs.iter().zip(&r.nlist.pairs) {
        let (s, t) = (&a.state, &b.state);
        assert_eq!((a.i, a.j, s.active), (b.i, b.j, t.active), "{case}");
        assert_eq!(bits(&[s.fs]), bits(&[t.fs]), "{case}");
        assert_eq!(s.fn_lin.to_bits(), t.fn_lin.to_bits(), "{case}");
        let bond = |s: &seepdem::dem::contact::PairState<D>| {
            s.bond.as_ref().map(|b| {
                let mut v = k(&[b.f_n, b.m_t]);
                v.extend(bits(&[b.f_s]));
                v.extend(bits(&[b.m_b]));
                v
            })
        };
        assert_eq!(bond(s), bond(t), "{case}");
    }
    assert_eq!(w.broken, r.broken, "{case}");
    assert_eq!(format!("{:?}", w.cracks), format!("{:?}", r.cracks), "{case}");
    // the walls (computed beside the blocks on the lanes' cycle, after the far pairs on the scalar one)
    assert_eq!(w.walls.len(), r.walls.len(), "{case}");
    for (a, b) in w.walls.iter().zip(&r.walls) {
        assert_eq!(bits(&[a.force]), bits(&[b.force]), "{case}: wall {}", a.name);
        assert_eq!(a.k_sum.to_bits(), b.k_sum.to_bits(), "{case}: wall {}", a.name);
        assert_eq!(a.contacts.len(), b.contacts.len(), "{case}: wall {}", a.name);
        for (c, d) in a.contacts.iter().zip(&b.contacts) {
            assert_eq!((c.p, c.state.active), (d.p, d.state.active), "{case}: wall {}", a.name);
            assert_eq!(bits(&[c.state.fs]), bits(&[d.state.fs]), "{case}: wall {}", a.name);
        }
    }
}

/// The four-lane linear and linear-pbond path (`contact::linear4`) against the scalar kernel on a 2D pile of
/// Table 1 discs, bonded where they touch, thrown apart by random velocities and spins so that bonds break in
/// tension and shear and contacts load, slide and open: PFC's deformability stiffness and its `kn`/`ks`, the
/// absolute and the incremental normal force, bending moments at half and full contribution, the stiffness sums
/// every cycle (automatic timestep) and every 100th; the same bits for 1 and 2 threads, the cracks included.
#[test]
fn the_four_lane_linear_pbond_kernel_gives_the_scalar_kernels_bits() {
    if !seepdem::dem::contact::lanes::available() {
        eprintln!("no AVX on this processor: the four-lane path does not run, nothing to compare");
        return;
    }
    let cases = [
        (1.0, 0, None, Timestep::Fixed(2e-7)),
        (0.7, 1, Some([2e9, 1e9]), Timestep::Auto { safety: 0.3 }),
        (1.0, 1, None, Timestep::Auto { safety: 0.3 }),
    ];
    for (mcf, lin_mode, kn_ks, timestep) in cases {
        let run = |scalar: bool, threads: usize| {
            let mut model = table1(mcf);
            if let ContactModel::LinearPbond(l, _) = &mut model {
                l.lin_mode = lin_mode;
                l.kn_ks = kn_ks;
            }
            let mut w = pile(3000, model, 19, false, true);
            w.params.timestep = timestep.clone();
            w.install_bonds(0.05 * R);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
            for a in 0..w.particles.len() {
                w.particles.vel[a] = Vec2::new(rng.gen_range(-0.05..0.05), rng.gen_range(-0.05..0.05));
                w.particles.omega[a][0] = rng.gen_range(-50.0..50.0);
            }
            cycled(w, scalar, threads, 200)
        };
        let reference = run(true, 1);
        let case = format!("mcf {mcf}, lin_mode {lin_mode}, kn_ks {kn_ks:?}, {timestep:?}");
        assert!(!reference.nlist.blocks.far.is_empty(), "no far pairs ({case})");
        let [tensile, shear] = reference.broken;
        assert!(
            tensile > 20 && shear > 20,
            "{tensile} tensile, {shear} shear cracks ({case})"
        );
        let bonds = reference.bond_count();
        assert!(bonds > 1000, "{bonds} bonds left ({case})");
        let unbonded = reference
            .nlist
            .pairs
            .iter()
            .filter(|q| q.state.active && q.state.bond.is_none())
            .count();
        assert!(unbonded > 30, "{unbonded} unbonded contacts ({case})");
        for threads in [1, 2] {
            same_bits(&run(false, threads), &reference, &format!("{case}, {threads} threads"));
        }
    }
}

/// The four-lane linear-pbond path in 3D against the scalar kernel: a bonded sphere pile (Table 1 read as PFC3D's
/// parallel bond) with random velocities and spins, so that bonds bend, twist and break; far pairs and a sphere
/// with more pairs than a batch (the scalar path beside the lanes); the same bits for 1 and 2 threads.
#[test]
fn the_four_lane_linear_pbond_kernel_gives_the_scalar_kernels_bits_in_3d() {
    if !seepdem::dem::contact::lanes::available() {
        eprintln!("no AVX on this processor: the four-lane path does not run, nothing to compare");
        return;
    }
    for (mcf, timestep) in [(1.0, Timestep::Fixed(1e-7)), (0.7, Timestep::Auto { safety: 0.3 })] {
        let run = |scalar: bool, threads: usize| {
            let mut w = pile3(4000, table1(mcf), 29, timestep.clone(), 0.97);
            w.install_bonds(0.05 * R);
            // a tenth of the pile's random velocities and spins: bonds that load and some that break
            for a in 0..w.particles.len() {
                w.particles.vel[a] *= 0.1;
                w.particles.omega[a] *= 0.1;
            }
            cycled(w, scalar, threads, 200)
        };
        let reference = run(true, 1);
        let case = format!("mcf {mcf}, {timestep:?}");
        assert!(!reference.nlist.blocks.far.is_empty(), "no far pairs ({case})");
        let [tensile, shear] = reference.broken;
        assert!(
            tensile > 20 && shear > 20,
            "{tensile} tensile, {shear} shear cracks ({case})"
        );
        assert!(
            reference.bond_count() > 1000,
            "{} bonds left ({case})",
            reference.bond_count()
        );
        for threads in [1, 2] {
            same_bits(&run(false, threads), &reference, &format!("{case}, {threads} threads"));
        }
    }
}
