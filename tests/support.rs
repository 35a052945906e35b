//! Support timing (the study's §3.4): the trigger, the tunnel-surface set, the radial force distribution, the
//! monitor interpolation and head drop, a short real run, and `study support-timing` and `study support-search`
//! smoke runs (the search logic itself is in tests/search.rs).

mod common;
use common::{json, seepdem};
use seepdem::app::fixes::Fixes;
use seepdem::app::scenario::Scenario;
use seepdem::app::support::{exposed_arcs, magnitudes, radial_forces, Support, Trigger};
use seepdem::dem::fix::StageClock;
use seepdem::dem::math::D2;
use seepdem::fluid::head_drop_cycle;
use std::f64::consts::PI;
use std::path::Path;

const TINY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/support-tiny.toml");

/// The trigger state machine on constructed crack series: on at the first cycle whose count ≥ trigger, at once for
/// 0, never for "never", and it stays on.
#[test]
fn trigger_switches_at_the_first_cycle_reaching_the_count() {
    // cracks since excavation after each cycle 0, 1, 2, ...: jumps by two at cycle 4 (3 → 5)
    let counts = [0u64, 0, 1, 3, 5, 5, 6, 9, 9, 12];
    let first_on = |t: Trigger| {
        let mut on = false;
        let mut at = None;
        for (c, &n) in counts.iter().enumerate() {
            if t.fires(on, n) {
                on = true;
                at.get_or_insert(c);
            }
            // once on, it never fires again
            assert!(!on || !t.fires(on, n));
        }
        at
    };
    assert_eq!(first_on(Trigger::At(0)), Some(0));
    assert_eq!(first_on(Trigger::At(1)), Some(2));
    assert_eq!(first_on(Trigger::At(4)), Some(4), "5 ≥ 4 at cycle 4 (skipped count)");
    assert_eq!(first_on(Trigger::At(5)), Some(4));
    assert_eq!(first_on(Trigger::At(12)), Some(9));
    assert_eq!(first_on(Trigger::At(13)), None);
    assert_eq!(first_on(Trigger::Never), None);
    assert!(!Trigger::Never.fires(false, u64::MAX));
}

/// A ring of N touching discs around a hole: seen from the centre each covers exactly 2π/N; a second ring right
/// behind it, on the same rays with the same angular size, is wholly shadowed.
#[test]
fn exposed_arcs_of_a_ring_of_discs() {
    let n = 24;
    let c = [0.3, -0.2];
    let d = 0.01;
    let r = d * (PI / n as f64).sin();
    let ring = |d: f64, r: f64| -> Vec<([f64; 2], f64)> {
        (0..n)
            .map(|k| {
                let a = 2.0 * PI * k as f64 / n as f64 + 0.1;
                ([c[0] + d * a.cos(), c[1] + d * a.sin()], r)
            })
            .collect()
    };
    let mut discs = ring(d, r);
    let arcs = exposed_arcs(c, &discs);
    for a in &arcs {
        assert!((a - 2.0 * PI / n as f64).abs() < 1e-12, "{a}");
    }
    discs.extend(ring(1.5 * d, 1.5 * r));
    let arcs = exposed_arcs(c, &discs);
    let inner: f64 = arcs[..n].iter().sum();
    assert!((inner - 2.0 * PI).abs() < 1e-12);
    for a in &arcs[n..] {
        assert!(a.abs() < 1e-12, "outer ring shadowed: {a}");
    }
    // remove one inner disc: the outer disc behind it is exposed by exactly the same arc
    discs.remove(3);
    let arcs = exposed_arcs(c, &discs);
    let outer_k = n - 1 + 3;
    assert!((arcs[outer_k] - 2.0 * PI / n as f64).abs() < 1e-12, "{}", arcs[outer_k]);
}

/// Pressure form: magnitudes sum to 2πR0·p (per metre) within round-off and point outward; force form: each disc
/// with an arc gets the force, a shadowed one none.
#[test]
fn force_distribution_sums_to_the_lining_force_and_points_outward() {
    let c = [0.05, 0.05];
    let arcs = [0.3, 0.0, 0.11, 1.7, 0.25, 2.9, 1e-3, 0.9];
    let pos: Vec<[f64; 2]> = (0..arcs.len())
        .map(|k| {
            let a = 0.77 * k as f64;
            [c[0] + 0.011 * a.cos(), c[1] + 0.0105 * a.sin()]
        })
        .collect();
    let (r0, p) = (0.01, 3e5);
    let m = magnitudes(&arcs, r0, Some(p), None);
    let total: f64 = m.iter().sum();
    let want = 2.0 * PI * r0 * p;
    assert!((total - want).abs() < 1e-12 * want, "{total} vs {want}");
    assert_eq!(m[1], 0.0, "no arc, no force");
    // shares ∝ arcs
    assert!((m[3] / m[0] - 1.7 / 0.3).abs() < 1e-12);
    let f = radial_forces(c, &pos, &m);
    for ((fk, x), mk) in f.iter().zip(&pos).zip(&m) {
        let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
        let norm = (fk[0] * fk[0] + fk[1] * fk[1]).sqrt();
        assert!((norm - mk).abs() < 1e-12 * want);
        if *mk > 0.0 {
            // outward: along (x − c), away from the tunnel centre
            let cos = (fk[0] * dx + fk[1] * dy) / (norm * (dx * dx + dy * dy).sqrt());
            assert!((cos - 1.0).abs() < 1e-12, "{cos}");
        }
    }
    let m = magnitudes(&arcs, r0, None, Some(250.0));
    assert_eq!(m.iter().filter(|&&x| x == 250.0).count(), 7);
    assert_eq!(m[1], 0.0);
}

fn lattice_world() -> (Scenario, seepdem::dem::world::World<D2>, Fixes<D2>) {
    let text = r#"
dimension = 2
[particles]
density = 2000.0
lattice = { counts = [20, 20], spacing = 1e-3, radius = 5e-4 }
[contact]
model = "linear-pbond"
emod = 2e9
kratio = 1.5
fric = 0.5
pb_emod = 2e9
pb_kratio = 1.5
pb_ten = 6e6
pb_coh = 3e6
[[stage]]
name = "bond"
cycles = 0
install_bonds = { gap = 1e-9 }
[[stage]]
name = "excavate"
cycles = 0
excavate = { center = [0.01, 0.01], radius = 2.9e-3 }
[support]
trigger_cracks = 0
pressure = 1e5
update_every = 100
"#;
    let sc = Scenario::parse(text, "lattice").unwrap();
    let (mut w, _, _) = seepdem::app::setup::build::<D2>(&sc, "lattice").unwrap();
    let mut fixes = Fixes::of(&sc, &mut w, None);
    for k in 0..sc.stages.len() {
        seepdem::app::run::run_stage_plain(&sc, &mut w, &mut fixes, k).unwrap();
    }
    (sc, w, fixes)
}

/// One support step: the fixes' work before a cycle of the excavation stage.
fn support_step(fixes: &mut Fixes<D2>, w: &mut seepdem::dem::world::World<D2>) -> seepdem::app::support::SupportState {
    let clock = StageClock {
        index: 1,
        name: "excavate",
        cycle: 0,
        cycles: 0,
    };
    fixes.pre_cycle(w, clock, &|_| {}).unwrap();
    // the world's sum of the fixes' forces, as the next cycle forms it
    w.external.sum_into(&mut w.particles.ext_force);
    fixes.get::<Support>().unwrap().state.clone()
}

/// The surface set on a square lattice around a hole (known answer: the discs with R0 ≤ d < R0 + r), the
/// pressure on it, then a member that falls inward leaves and the disc behind it joins.
#[test]
fn surface_set_on_a_lattice_follows_a_falling_particle() {
    let (_, mut w, mut fixes) = lattice_world();
    let (c, r0, r) = ([0.01, 0.01], 2.9e-3, 5e-4);
    let d = |w: &seepdem::dem::world::World<D2>, a: usize| {
        let x = w.particles.pos[a];
        ((x.x - c[0]).powi(2) + (x.y - c[1]).powi(2)).sqrt()
    };
    let want: Vec<u32> = (0..w.particles.len())
        .filter(|&a| d(&w, a) < r0 + r)
        .map(|a| w.particles.id[a])
        .collect();
    assert_eq!(want.len(), 8, "{}", want.len());
    let st = support_step(&mut fixes, &mut w);
    assert_eq!(st.members, want);
    assert!(st.on, "trigger 0: on at once");
    assert_eq!(st.on_cycle, Some(w.cycle));
    // Σ|F| = 2πR0·p, outward, and it is what the support's buffer and the world's ext_force carry
    assert!((st.total_force - 2.0 * PI * r0 * 1e5).abs() < 1e-9);
    let mut sum = 0.0;
    for (id, f) in &st.applied {
        let a = w.particles.index_of(*id).unwrap();
        let e = w.particles.ext_force[a];
        assert_eq!([e.x, e.y], *f);
        assert!(w.external.get("support").contains(&(a as u32, e)));
        let x = w.particles.pos[a];
        assert!(f[0] * (x.x - c[0]) + f[1] * (x.y - c[1]) > 0.0);
        sum += (f[0] * f[0] + f[1] * f[1]).sqrt();
    }
    assert!((sum - 2.0 * PI * r0 * 1e5).abs() < 1e-9 * sum);
    // the member nearest the +x axis falls into the opening by 1.2 radii
    let a = (0..w.particles.len())
        .filter(|&a| st.members.binary_search(&w.particles.id[a]).is_ok())
        .min_by(|&a, &b| {
            let ang = |a: usize| {
                let x = w.particles.pos[a];
                (x.y - c[1]).atan2(x.x - c[0]).abs()
            };
            ang(a).total_cmp(&ang(b))
        })
        .unwrap();
    let id = w.particles.id[a];
    let x = w.particles.pos[a];
    let (ux, uy) = ((x.x - c[0]) / d(&w, a), (x.y - c[1]) / d(&w, a));
    let moved = seepdem::dem::math::Vec2::new(x.x - 1.2 * r * ux, x.y - 1.2 * r * uy);
    w.particles.pos[a] = moved;
    let before = st.members.len();
    w.cycle += 100; // the next surface update
    let st = support_step(&mut fixes, &mut w);
    assert!(st.departed.contains(&id) && !st.members.contains(&id));
    assert!(st.joined >= 1, "a disc behind it joins");
    // a joiner lies behind the fallen disc: farther out, on nearly the same ray
    let behind = st.members.iter().any(|m| {
        let b = w.particles.index_of(*m).unwrap();
        let y = w.particles.pos[b];
        let (dx, dy) = (y.x - c[0], y.y - c[1]);
        let db = (dx * dx + dy * dy).sqrt();
        db > r0 + r && (dx * ux + dy * uy) / db > 0.95
    });
    assert!(behind, "members {:?}", st.members);
    assert!(st.members.len() >= before);
    assert!(
        (st.total_force - 2.0 * PI * r0 * 1e5).abs() < 1e-9,
        "still the lining force"
    );
    // the fallen particle carries no support any more
    let e = w.particles.ext_force[a];
    assert!(e.x.abs() < 1e-9 && e.y.abs() < 1e-9, "{e:?}");
}

/// Monitor heads: the containing cell's head plus its gradient times the offset reproduce a linear field exactly.
#[test]
fn monitor_interpolation_is_exact_for_a_linear_head() {
    use coupling::coupler::{translated, Coupler, Mode, Settings};
    use coupling::darcy::BoundaryCondition;
    use coupling::exchange::{ForceModel, VoidFraction};
    use coupling::mesh::{square_with_tunnel, RingPlacement, Vec2};
    use coupling::permeability::{Fluid, KozenyCarman};
    let mesh = translated(
        square_with_tunnel(0.05, 0.01, 10, 40, RingPlacement::FaceCentresOnCircle).unwrap(),
        Vec2::new(0.05, 0.05),
    );
    let bcs: Vec<(String, BoundaryCondition)> = ["left", "right", "top", "bottom", "tunnel"]
        .iter()
        .map(|n| (n.to_string(), BoundaryCondition::FixedHead(0.0)))
        .collect();
    let settings = Settings {
        void_fraction: VoidFraction::Circle { radius: 0.004 },
        force: ForceModel::Seepage,
        permeability: KozenyCarman::new(4e-4),
        fluid: Fluid::default(),
        mode: Mode::Steady,
        porosity_source: false,
    };
    let h = |p: Vec2| 3.0 + 120.0 * p.x - 45.0 * p.y;
    let g = Vec2::new(120.0, -45.0);
    let c = Coupler::embedded(mesh.clone(), &bcs, 1e-4, 0.0, settings, vec![], Default::default()).unwrap();
    let head: Vec<f64> = mesh.cell_centres.iter().map(|&p| h(p)).collect();
    let grad = vec![g; head.len()];
    for p in [
        Vec2::new(0.03, 0.05),
        Vec2::new(0.0712, 0.0433),
        Vec2::new(0.001, 0.099),
        Vec2::new(0.05, 0.0615),
    ] {
        let got = c.head_at(&head, &grad, p).unwrap();
        assert!((got - h(p)).abs() < 1e-12, "{got} vs {}", h(p));
    }
    assert!(
        c.head_at(&head, &grad, Vec2::new(0.05, 0.05)).is_none(),
        "inside the tunnel: no cell"
    );
}

/// The head-drop cycle: the first sample after the maximum below the fraction of it.
#[test]
fn head_drop_cycle_of_constructed_series() {
    // linear rise to 10 m at cycle 7000, a plateau, then a sharp drop from 11,000 (the study's Fig. 13 shape)
    let mut s: Vec<(u64, f64)> = (0..=70).map(|k| (100 * k, k as f64 / 7.0)).collect();
    s.extend((71..=110).map(|k| (100 * k, 10.0 - 0.001 * (k - 70) as f64)));
    s.extend((111..=130).map(|k| (100 * k, 9.96 - 0.5 * (k - 110) as f64)));
    // 0.9 × 10 = 9: 9.96 − 0.5·2 = 8.96 at cycle 11,200 is the first below
    assert_eq!(head_drop_cycle(&s, 0.9), Some(11_200));
    assert_eq!(head_drop_cycle(&s, 0.5), Some(12_000)); // 9.96 − 5 = 4.96 < 5
                                                        // never drops: a monotone rise
    let rise: Vec<(u64, f64)> = (0..50).map(|k| (k, k as f64)).collect();
    assert_eq!(head_drop_cycle(&rise, 0.9), None);
    // a dip that recovers above the old maximum clears the drop; the later one counts
    let dip = [(0, 1.0), (1, 10.0), (2, 8.0), (3, 12.0), (4, 11.0), (5, 10.0), (6, 9.0)];
    assert_eq!(head_drop_cycle(&dip, 0.9), Some(5)); // 10 < 10.8
                                                     // never positive: no drop
    assert_eq!(head_drop_cycle(&[(0, 0.0), (1, -1.0)], 0.9), None);
}

fn run(file: &Path, out: &Path) -> serde_json::Value {
    let o = seepdem()
        .args(["run", file.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    json(&out.join("summary.json"))
}

/// A short real run: the support switches on at the cycle of the trigger's crack in the catalogue, and the time
/// series and summary say so.
#[test]
fn a_real_run_switches_on_at_the_trigger_crack() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let s = run(Path::new(TINY), &out);
    let exc = s["tunnel"]["excavated_at_cycle"].as_u64().unwrap();
    let sup = &s["support"];
    let on = sup["switched_on_at_cycle"]
        .as_u64()
        .expect("the tiny run reaches 5 cracks");
    // the catalogue: the 5th crack since excavation happened in cycle `on`
    let csv = std::fs::read_to_string(out.join("cracks.csv")).unwrap();
    let mut cycles: Vec<u64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .filter(|&c| c >= exc)
        .collect();
    cycles.sort_unstable();
    assert!(cycles.len() >= 5);
    assert_eq!(on, cycles[4], "first cycle with ≥ 5 cracks since excavation");
    let at = sup["cracks_at_switch"].as_u64().unwrap();
    assert_eq!(at, cycles.iter().filter(|&&c| c <= on).count() as u64);
    assert!(at >= 5);
    let total = sup["support_force_total_n_per_m"].as_f64().unwrap();
    let want = 2.0 * PI * 0.005 * 2e5;
    assert!((total - want).abs() < 1e-9 * want, "{total} vs {want}");
    assert!(sup["supported_particles"].as_u64().unwrap() > 5);
    // time series: off before, on after, with the force total
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = ts.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k_on = head.iter().position(|h| *h == "support_on").unwrap();
    let k_f = head.iter().position(|h| *h == "support_force_N").unwrap();
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        let c: u64 = v[0].parse().unwrap();
        let is_on = v[k_on] == "1";
        assert_eq!(is_on, c >= on, "cycle {c}");
        if is_on {
            let f: f64 = v[k_f].parse().unwrap();
            assert!((f - want).abs() < 1e-6 * want);
        }
    }
    // the event list: one event per crack, M_e = (2/3)·log10(E) − 2.9
    let ev = std::fs::read_to_string(out.join("events.csv")).unwrap();
    assert_eq!(ev.lines().count(), csv.lines().count());
    let first: Vec<&str> = ev.lines().nth(1).unwrap().split(',').collect();
    let e: f64 = first[5].parse().unwrap();
    let m: f64 = first[6].parse().unwrap();
    assert!((m - (2.0 / 3.0 * e.log10() - 2.9)).abs() < 1e-4);
    // the monitor block
    let m = &s["monitors"][0];
    assert!(m["max_head_m"].as_f64().unwrap() > 0.0);
    // never: the same scenario with "never" does not switch on
    let text = std::fs::read_to_string(TINY)
        .unwrap()
        .replace("trigger_cracks = 5", "trigger_cracks = \"never\"");
    let f = dir.path().join("never.toml");
    std::fs::write(&f, text).unwrap();
    let s = run(&f, &dir.path().join("never"));
    assert!(s["support"]["switched_on_at_cycle"].is_null());
    assert_eq!(s["support"]["supported_particles"].as_u64(), Some(0));
}

/// Scenario errors name the key and the unit (exit 2).
#[test]
fn support_keys_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(TINY).unwrap();
    for (from, to, key) in [
        ("pressure = 2e5", "pressure = 2e5\nforce = 10.0", "`support`"),
        ("pressure = 2e5", "", "`support`"),
        ("pressure = 2e5", "pressure = -1.0", "support.pressure"),
        (
            "trigger_cracks = 5",
            "trigger_cracks = \"soon\"",
            "support.trigger_cracks",
        ),
    ] {
        let f = dir.path().join("bad.toml");
        std::fs::write(&f, base.replace(from, to)).unwrap();
        let o = seepdem().args(["check", f.to_str().unwrap()]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{to}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(key), "{e}");
    }
}

/// `study support-timing` with two schemes: the folders, figures and table exist, and each scheme's final state
/// is that of a single `seepdem run` of its scenario.
#[test]
fn study_support_timing_smoke() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let o = seepdem()
        .args([
            "study",
            "support-timing",
            TINY,
            "--triggers",
            "0,never",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "support_timing.csv",
        "support_timing.json",
        "support_timing.md",
        "study.json",
        "figures/head_vs_cycles.png",
        "figures/cracks_vs_cycles.png",
        "figures/crack_maps.png",
        "figures/head_maps.png",
        "specimen/checkpoint.bin",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let table = json(&out.join("support_timing.json"));
    assert_eq!(table.as_array().unwrap().len(), 2);
    for (scheme, on) in [("support-0", true), ("never", false)] {
        let s = json(&out.join(scheme).join("summary.json"));
        assert_eq!(s["finished"], true);
        let exc = s["tunnel"]["excavated_at_cycle"].as_u64().unwrap();
        if on {
            assert_eq!(
                s["support"]["switched_on_at_cycle"].as_u64(),
                Some(exc),
                "trigger 0: at once"
            );
        } else {
            assert!(s["support"]["switched_on_at_cycle"].is_null());
        }
        let single = run(
            &out.join(scheme).join("scenario.toml"),
            &dir.path().join(format!("single-{scheme}")),
        );
        assert_eq!(s["state_hash"], single["state_hash"], "{scheme}");
        assert_eq!(s["cracks_total"], single["cracks_total"]);
        // the time series too, row for row
        let a = std::fs::read_to_string(out.join(scheme).join("timeseries.csv")).unwrap();
        let b = std::fs::read_to_string(dir.path().join(format!("single-{scheme}/timeseries.csv"))).unwrap();
        assert_eq!(a, b, "{scheme}");
    }
}

/// `study support-search` on the tiny scenario: "never" and the ends are run, the files are there, every
/// evaluated scheme has its folder, the runs stay within --max-runs, and the reported best is the smallest
/// objective among the evaluated triggers in search.csv.
#[test]
fn study_support_search_smoke() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("search");
    let o = seepdem()
        .args([
            "study",
            "support-search",
            TINY,
            "--max-runs",
            "4",
            "--jobs",
            "2",
            "--threads",
            "2",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["search.csv", "search.json", "search.png", "specimen/checkpoint.bin"] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(out.join("search.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<String>> = lines.map(|l| l.split(',').map(String::from).collect()).collect();
    assert!(rows.len() >= 3 && rows.len() <= 4, "{} runs", rows.len());
    let (kt, kv, ks) = (col("trigger"), col("value"), col("scheme"));
    for r in &rows {
        assert!(out.join(&r[ks]).join("summary.json").is_file(), "{}", r[ks]);
    }
    // "never" first; the range is 0 to its final cracks since excavation, both ends evaluated
    assert_eq!(rows[0][kt], "never");
    let hi: u64 = rows[0][col("cracks_total")].parse().unwrap();
    let triggers: Vec<u64> = rows[1..].iter().map(|r| r[kt].parse().unwrap()).collect();
    assert!(triggers.contains(&0) && triggers.contains(&hi), "{triggers:?}, hi {hi}");
    let min = rows[1..]
        .iter()
        .map(|r| r[kv].parse::<f64>().unwrap())
        .fold(f64::INFINITY, f64::min);
    let s = json(&out.join("search.json"));
    assert_eq!(s["best_value"].as_f64().unwrap(), min);
    assert_eq!(s["objective"], "cracks");
    assert_eq!(s["runs"].as_u64().unwrap() as usize, rows.len());
    let best = s["best_trigger"].as_u64().unwrap();
    let best_row = rows.iter().find(|r| r[kt] == best.to_string()).unwrap();
    assert_eq!(best_row[kv].parse::<f64>().unwrap(), min);
    // the objective is the scheme's own final count since excavation
    let sum = json(&out.join(&best_row[ks]).join("summary.json"));
    let exc0 = json(&out.join("never").join("summary.json"));
    assert_eq!(sum["finished"], true);
    assert!(sum["cracks_total"].as_u64().unwrap() >= min as u64);
    assert_eq!(exc0["support"]["switched_on_at_cycle"], serde_json::Value::Null);
    assert!(stdout.contains(&format!("best: support at {best} cracks")), "{stdout}");
}
