//! The persistent backends (`files` and `socket`: the project's seepdemFoam, kept running)
//! against the embedded solver with `DarcyOptions::openfoam()` on the same mesh, and their faults.
//!
//! These tests need Debian's OpenFOAM and the solver built by `openfoam-case/build.sh`: when
//! either is missing they FAIL with the reason, unless `SEEPDEM_SKIP_OPENFOAM=1` says to skip.
//! The fault tests that use small shell scripts in place of the solver always run (on Unix).
#![cfg(unix)]

use coupling::backends::openfoam_persistent::{default_solver, ExchangeMode, FoamPersistent, PersistentOptions};
use coupling::backends::openfoam_restart::FoamError;
use coupling::coupler::SeepageBackend;
use coupling::mesh::{annulus, square_with_tunnel, Mesh};
use coupling::{BoundaryCondition, DarcyOptions, DarcySolver, RingPlacement};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const R0: f64 = 1.0;
const RE: f64 = 10.0;
const HE: f64 = 25.0;
const MODES: [ExchangeMode; 2] = [ExchangeMode::Files, ExchangeMode::Socket];

/// The built solver, or None when told to skip; otherwise a missing solver fails the test.
fn solver() -> Option<PathBuf> {
    if std::env::var("SEEPDEM_SKIP_OPENFOAM").as_deref() == Ok("1") {
        eprintln!("SKIPPED: SEEPDEM_SKIP_OPENFOAM=1");
        return None;
    }
    match default_solver() {
        Ok(p) => Some(p),
        Err(e) => panic!("{e}\n(set SEEPDEM_SKIP_OPENFOAM=1 to skip the OpenFOAM tests)"),
    }
}

/// K over three orders of magnitude: a damage halo around the tunnel (×1000 at the wall, decaying
/// over a radius) and a left–right variation, so that face interpolation and gradients matter.
fn conductivity(m: &Mesh) -> Vec<f64> {
    m.cell_centres
        .iter()
        .map(|c| {
            let r = c.norm();
            let th = c.y.atan2(c.x);
            1e-7 * 10f64.powf(3.0 * (-(r - R0) * (r - R0) / 2.0).exp()) * (1.0 + 0.5 * th.cos())
        })
        .collect()
}

/// S_s varying per cell (stock laplacianFoam cannot take this; seepdemFoam can).
fn storage(m: &Mesh) -> Vec<f64> {
    m.cell_centres.iter().map(|c| 1e-4 * (1.0 + 0.5 * (c.x / RE))).collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn pair(
    m: Mesh,
    bcs: &[(&str, BoundaryCondition)],
    h0: f64,
    mode: ExchangeMode,
    program: &Path,
) -> (DarcySolver, FoamPersistent) {
    let k = conductivity(&m);
    let ss = storage(&m);
    let n = m.n_cells();
    let mut emb = DarcySolver::new(m.clone(), bcs, DarcyOptions::openfoam()).unwrap();
    emb.set_conductivity(&k).unwrap();
    emb.set_storage(&ss).unwrap();
    emb.set_head(&vec![h0; n]).unwrap();
    let mut opts = PersistentOptions::new(mode);
    opts.program = Some(program.to_path_buf());
    let mut foam = FoamPersistent::new(m, bcs, opts).unwrap_or_else(|e| panic!("{e}"));
    foam.set_conductivity(&k).unwrap();
    foam.set_storage(&ss).unwrap();
    foam.set_head(&vec![h0; n]).unwrap();
    (emb, foam)
}

/// Head (normalised by the head range), gradient, Darcy velocity and patch outflows (relative to
/// their largest magnitude); returns the head difference.
fn compare(emb: &DarcySolver, foam: &FoamPersistent, what: &str) -> f64 {
    let d = max_diff(emb.head(), &foam.head()) / HE;
    let rel = |a: &[coupling::Vec2], b: &[coupling::Vec2]| {
        let s = a.iter().map(|g| g.norm()).fold(0.0, f64::max);
        a.iter().zip(b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max) / s
    };
    let dg = rel(emb.gradient(), &foam.gradient());
    let dq = rel(&emb.darcy_velocity(), &foam.darcy_velocity());
    let flows = emb.patch_outflows();
    let scale = flows.iter().map(|(_, q)| q.abs()).fold(0.0, f64::max).max(1e-300);
    let mut dflow = 0.0f64;
    for (p, q) in &flows {
        dflow = dflow.max((q - foam.patch_outflow(p).unwrap()).abs() / scale);
    }
    println!(
        "{what} [{}]: max|h_emb - h_foam|/ΔH = {d:.3e}, gradient {dg:.3e}, Darcy velocity {dq:.3e}, patch outflow {dflow:.3e}",
        foam.name()
    );
    assert!(d <= 1e-6, "{what} [{}]: head difference {d:e} > 1e-6", foam.name());
    assert!(
        dg <= 1e-5 && dq <= 1e-5 && dflow <= 1e-5,
        "{what} [{}]: gradient {dg:e}, velocity {dq:e}, outflow {dflow:e}",
        foam.name()
    );
    d
}

#[test]
fn transient_with_varying_storage_and_a_source_matches_the_embedded_solver() {
    let Some(program) = solver() else { return };
    for mode in MODES {
        let bcs = [
            ("tunnel", BoundaryCondition::FixedHead(0.0)),
            ("outer", BoundaryCondition::FixedHead(HE)),
        ];
        let m = annulus(R0, RE, 20, 32, RingPlacement::FaceCentresOnCircle).unwrap();
        let (mut emb, mut foam) = pair(m, &bcs, HE, mode, &program);
        // a source in a band (q = −∂ε/∂t of a compacting skeleton), 1/s
        let q: Vec<f64> = emb
            .mesh()
            .cell_centres
            .iter()
            .map(|c| if (c.norm() - 4.0).abs() < 1.0 { 2e-6 } else { 0.0 })
            .collect();
        emb.set_source(&q).unwrap();
        foam.set_source(&q).unwrap();
        let mut worst = 0.0f64;
        for i in 0..5 {
            emb.step(300.0).unwrap();
            foam.solve(Some(300.0)).unwrap();
            worst = worst.max(compare(&emb, &foam, &format!("transient step {}", i + 1)));
        }
        let h = foam.head();
        assert!(
            h.iter().cloned().fold(f64::INFINITY, f64::min) < 5.0,
            "the drawdown has developed"
        );
        let (n, s) = foam.run_stats();
        println!(
            "[{}] {} cells: worst {worst:.3e}; {:.4} s per solve",
            foam.name(),
            foam.mesh().n_cells(),
            s / n as f64
        );
    }
}

#[test]
fn steady_and_changing_boundary_conditions_on_the_square_match() {
    let Some(program) = solver() else { return };
    for mode in MODES {
        // the study's square, up to 43° non-orthogonality: the deferred correction of both codes
        let m = square_with_tunnel(10.0, 1.0, 16, 64, RingPlacement::FaceCentresOnCircle).unwrap();
        let mut bcs = vec![("tunnel", BoundaryCondition::FixedHead(0.0))];
        bcs.push(("left", BoundaryCondition::FixedFlux(2e-7)));
        for p in ["right", "top", "bottom"] {
            bcs.push((p, BoundaryCondition::FixedHead(HE)));
        }
        let (mut emb, mut foam) = pair(m, &bcs, 0.0, mode, &program);
        emb.solve_steady().unwrap();
        foam.solve(None).unwrap();
        compare(&emb, &foam, "steady, fixed flux on the left");
        // seal the left side and step twice; then back to a fixed head and steady again
        // After a change of condition OpenFOAM's first deferred correction uses grad(h) with the new
        // patch values, the embedded solver its gradient from the end of the last solve (old values);
        // with 3 correctors on this skewed mesh that leaves 4e-6 of ΔH between them. Re-setting the head
        // refreshes the embedded gradient, so both start from the same one. (The coupler never changes a
        // condition during a run.)
        emb.set_boundary("left", BoundaryCondition::NoFlux).unwrap();
        let h = emb.head().to_vec();
        emb.set_head(&h).unwrap();
        foam.set_boundary("left", BoundaryCondition::NoFlux).unwrap();
        for i in 0..2 {
            emb.step(500.0).unwrap();
            foam.solve(Some(500.0)).unwrap();
            compare(&emb, &foam, &format!("no-flux left, step {}", i + 1));
        }
        emb.set_boundary("left", BoundaryCondition::FixedHead(HE)).unwrap();
        let h = emb.head().to_vec();
        emb.set_head(&h).unwrap();
        foam.set_boundary("left", BoundaryCondition::FixedHead(HE)).unwrap();
        emb.solve_steady().unwrap();
        foam.solve(None).unwrap();
        compare(&emb, &foam, "steady, fixed head all round");
        let q_in = foam.patch_outflow("tunnel").unwrap();
        let outer: f64 = ["left", "right", "top", "bottom"]
            .iter()
            .map(|p| foam.patch_outflow(p).unwrap())
            .sum();
        assert!(
            (q_in + outer).abs() < 1e-9 * q_in,
            "steady mass balance: {q_in} {outer}"
        );
    }
}

#[test]
fn killing_the_solver_mid_run_quotes_its_log() {
    let Some(program) = solver() else { return };
    for mode in MODES {
        let bcs = [
            ("tunnel", BoundaryCondition::FixedHead(0.0)),
            ("outer", BoundaryCondition::FixedHead(HE)),
        ];
        let m = annulus(R0, RE, 8, 16, RingPlacement::FaceCentresOnCircle).unwrap();
        let (_, mut foam) = pair(m, &bcs, HE, mode, &program);
        foam.solve(Some(100.0)).unwrap();
        foam.solve(Some(100.0)).unwrap();
        let st = std::process::Command::new("kill")
            .args(["-9", &foam.solver_pid().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
        let t = Instant::now();
        let e = foam.try_solve(Some(100.0)).unwrap_err();
        let msg = e.to_string();
        println!("[{}] {msg}", mode.name());
        assert!(matches!(e, FoamError::Failed { .. }), "{msg}");
        assert!(msg.contains("signal: 9"), "{msg}");
        assert!(
            msg.contains("log.seepdemFoam") && msg.contains("Step 2 transient"),
            "{msg}"
        );
        assert!(t.elapsed() < Duration::from_secs(20));
        // and it stays an error
        assert!(foam.try_solve(Some(100.0)).is_err());
        // the failed case is kept for its log (the error names it): this test's to remove
        let case = foam.case_dir().to_path_buf();
        drop(foam);
        assert!(case.join("log.seepdemFoam").is_file());
        std::fs::remove_dir_all(&case).unwrap();
    }
}

// ------------------------------------------------------------------------------------------------
// faults without OpenFOAM: small scripts stand in for the solver
// ------------------------------------------------------------------------------------------------

fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

/// A small case in `case` (a failed solver's case is kept for its log: the tests give one in their own
/// temporary folder, removed with it).
fn small(case: PathBuf, program: PathBuf, timeout: Duration) -> Result<FoamPersistent, FoamError> {
    small_in(case, ExchangeMode::Files, program, timeout)
}

fn small_in(
    case: PathBuf,
    mode: ExchangeMode,
    program: PathBuf,
    timeout: Duration,
) -> Result<FoamPersistent, FoamError> {
    let m = annulus(R0, RE, 2, 4, RingPlacement::FaceCentresOnCircle).unwrap();
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("outer", BoundaryCondition::FixedHead(HE)),
    ];
    let mut opts = PersistentOptions::new(mode);
    opts.program = Some(program);
    opts.foam.timeout = timeout;
    opts.foam.case_dir = Some(case);
    opts.startup_timeout = Duration::from_secs(20);
    FoamPersistent::new(m, &bcs, opts)
}

/// The script's way of saying "ready" (what seepdemFoam writes after reading the mesh).
const READY: &str = "mkdir -p reply; printf 'step 0;\\nstatus ready;\\n' > reply/done.t; mv reply/done.t reply/done";

#[test]
fn missing_solver_says_how_to_build_it_and_install_openfoam() {
    let dir = tempfile::tempdir().unwrap();
    let e = small(
        dir.path().join("case"),
        PathBuf::from("/nonexistent/seepdemFoam"),
        Duration::from_secs(5),
    )
    .err()
    .unwrap();
    let msg = e.to_string();
    println!("{msg}");
    assert!(matches!(e, FoamError::NotBuilt { .. }), "{msg}");
    assert!(
        msg.contains("openfoam-case/build.sh") && msg.contains("apt-get install openfoam"),
        "{msg}"
    );
}

#[test]
fn solver_that_dies_at_start_quotes_its_log() {
    let dir = tempfile::tempdir().unwrap();
    let p = script(
        dir.path(),
        "dies",
        "i=1; while [ $i -le 30 ]; do echo \"log line $i\"; i=$((i+1)); done; echo 'FOAM FATAL ERROR: boom' >&2; exit 3",
    );
    for mode in MODES {
        let t = Instant::now();
        let e = small_in(dir.path().join(mode.name()), mode, p.clone(), Duration::from_secs(5))
            .err()
            .unwrap();
        let msg = e.to_string();
        println!("[{}] {msg}", mode.name());
        assert!(matches!(e, FoamError::Failed { .. }), "{msg}");
        assert!(
            msg.contains("exit status: 3") && msg.contains("FOAM FATAL ERROR: boom"),
            "{msg}"
        );
        assert!(msg.contains("log line 30") && !msg.contains("log line 11\n"), "{msg}");
        // the exit ends the wait at once (no startup timeout)
        assert!(t.elapsed() < Duration::from_secs(10));
    }
}

#[test]
fn hanging_solver_times_out_per_interval() {
    let dir = tempfile::tempdir().unwrap();
    let p = script(
        dir.path(),
        "hangs",
        &format!("{READY}; echo waiting for nothing; exec sleep 30"),
    );
    let mut f = small(dir.path().join("case"), p, Duration::from_millis(400)).unwrap();
    let t = Instant::now();
    let e = f.try_solve(Some(1.0)).unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    assert!(matches!(e, FoamError::Timeout { .. }), "{msg}");
    assert!(msg.contains("waiting for nothing"), "{msg}");
    assert!(t.elapsed() < Duration::from_secs(10));
}

#[test]
fn malformed_reply_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    // answers step 1 with a broken head field
    let p = script(
        dir.path(),
        "garbage",
        &format!(
            "{READY}; while [ ! -f exchange/request ]; do sleep 0.05; done; \
             printf 'FoamFile {{ format ascii; class volScalarField; }}\\ninternalField nonuniform List<scalar> 3 (1 x 2);\\n' > reply/h; \
             printf 'step 1;\\nstatus ok;\\n' > reply/done.t; mv reply/done.t reply/done; exec sleep 30"
        ),
    );
    let mut f = small(dir.path().join("case-h"), p, Duration::from_secs(10)).unwrap();
    let msg = f.try_solve(Some(1.0)).unwrap_err().to_string();
    println!("{msg}");
    assert!(msg.contains("reply/h"), "{msg}");
    // and a `done` that is not `key value;`
    let p = script(
        dir.path(),
        "bad-done",
        &format!(
            "{READY}; while [ ! -f exchange/request ]; do sleep 0.05; done; \
             printf 'step 1;\\nstatus ok;\\noutflow tunnel 1 2 3;\\n' > reply/done.t; mv reply/done.t reply/done; exec sleep 30"
        ),
    );
    let mut f = small(dir.path().join("case-done"), p, Duration::from_secs(10)).unwrap();
    let msg = f.try_solve(Some(1.0)).unwrap_err().to_string();
    println!("{msg}");
    assert!(msg.contains("reply/done") && msg.contains("line 3"), "{msg}");
}

/// The persistent solver on 3D cases (issue 17 item 4), in both modes: Gmsh's tetrahedra of a block with its
/// tunnel (the stored file, written as it is) and the study's square with its tunnel extruded into 3 layers (43°
/// non-orthogonal in plane), K over two orders of magnitude, a varying S_s and a source; transient steps, then
/// the steady solution after a change of condition. Heads to 1e-6 of the range, gradient, velocity and patch
/// outflows to 1e-5 of their largest, as the plane cases.
#[test]
fn a_3d_case_in_both_modes_matches_the_embedded_solver() {
    use coupling::mesh::gmsh::read_msh_3d;
    use coupling::mesh::{square_with_tunnel_3d, Mesh3, Vec3};
    let Some(program) = solver() else { return };
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gmsh_4.8.4_3d/block_41.msh");
    let meshes = [
        read_msh_3d(&data).unwrap(),
        square_with_tunnel_3d(10.0, 1.0, 8, 32, RingPlacement::VerticesOnCircle, 2.0, 3).unwrap(),
    ];
    let rel = |a: &[Vec3], b: &[Vec3]| {
        let s = a.iter().map(|g| g.norm()).fold(0.0, f64::max);
        a.iter().zip(b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max) / s
    };
    for m in meshes {
        let n = m.n_cells();
        let bcs = [
            ("tunnel", BoundaryCondition::FixedHead(0.0)),
            ("left", BoundaryCondition::FixedHead(HE)),
            ("right", BoundaryCondition::FixedHead(HE)),
            ("top", BoundaryCondition::FixedHead(HE)),
            ("bottom", BoundaryCondition::NoFlux),
            ("back", BoundaryCondition::NoFlux),
            ("front", BoundaryCondition::FixedFlux(1e-7)),
        ];
        let k: Vec<f64> = m
            .cell_centres
            .iter()
            .map(|c| 1e-6 * 10f64.powf(2.0 * (-c.norm_squared()).exp()))
            .collect();
        let ss: Vec<f64> = m.cell_centres.iter().map(|c| 1e-4 * (1.0 + 0.3 * c.z)).collect();
        let q: Vec<f64> = (0..n).map(|c| 1e-7 * (c % 5) as f64).collect();
        for mode in MODES {
            let mut emb = DarcySolver::new(m.clone(), &bcs, DarcyOptions::openfoam()).unwrap();
            let mut opts = PersistentOptions::new(mode);
            opts.program = Some(program.clone());
            let mut foam: FoamPersistent<Mesh3> =
                FoamPersistent::new(m.clone(), &bcs, opts).unwrap_or_else(|e| panic!("{e}"));
            emb.set_conductivity(&k).unwrap();
            emb.set_head(&vec![HE; n]).unwrap();
            emb.set_source(&q).unwrap();
            foam.set_conductivity(&k).unwrap();
            foam.set_head(&vec![HE; n]).unwrap();
            foam.set_source(&q).unwrap();
            emb.set_storage(&ss).unwrap();
            foam.set_storage(&ss).unwrap();
            let check = |emb: &DarcySolver<Mesh3>, foam: &FoamPersistent<Mesh3>, what: &str| {
                let d = max_diff(emb.head(), &foam.head()) / HE;
                let dg = rel(emb.gradient(), &foam.gradient());
                let dq = rel(&emb.darcy_velocity(), &foam.darcy_velocity());
                let flows = emb.patch_outflows();
                let scale = flows.iter().map(|(_, q)| q.abs()).fold(0.0, f64::max);
                let dflow = flows
                    .iter()
                    .map(|(p, q)| (q - foam.patch_outflow(p).unwrap()).abs() / scale)
                    .fold(0.0, f64::max);
                println!("3D {n} cells, {what} [{}]: head {d:.3e}, gradient {dg:.3e}, velocity {dq:.3e}, outflow {dflow:.3e}", foam.name());
                assert!(
                    d <= 1e-6 && dg <= 1e-5 && dq <= 1e-5 && dflow <= 1e-5,
                    "3D {n} cells, {what} [{}]",
                    foam.name()
                );
            };
            for step in 0..2 {
                emb.step(200.0).unwrap();
                foam.solve(Some(200.0)).unwrap();
                check(&emb, &foam, &format!("transient step {}", step + 1));
            }
            emb.set_boundary("bottom", BoundaryCondition::FixedHead(HE)).unwrap();
            foam.set_boundary("bottom", BoundaryCondition::FixedHead(HE)).unwrap();
            emb.solve_steady().unwrap();
            foam.solve(None).unwrap();
            check(&emb, &foam, "steady, bottom now at the far head");
        }
    }
}
