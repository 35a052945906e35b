//! The `restart` backend (stock laplacianFoam per solve) against the embedded solver with
//! `DarcyOptions::openfoam()` on the same mesh. The OpenFOAM tests fail with the reason when
//! `laplacianFoam` is not on PATH, unless `SEEPDEM_SKIP_OPENFOAM=1` says to skip; the fault tests use small
//! shell scripts in place of the solver and always run (on Unix).

use coupling::backends::openfoam_restart::{find_program, FoamError, FoamOptions, FoamRestart};
use coupling::coupler::SeepageBackend;
use coupling::mesh::{annulus, Mesh};
use coupling::{BoundaryCondition, DarcyOptions, DarcySolver, RingPlacement};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const R0: f64 = 1.0;
const RE: f64 = 10.0;
const HE: f64 = 25.0;

fn openfoam_available() -> bool {
    if find_program(Path::new("laplacianFoam")).is_some() {
        return true;
    }
    if std::env::var("SEEPDEM_SKIP_OPENFOAM").as_deref() == Ok("1") {
        eprintln!("SKIPPED: laplacianFoam is not on PATH (SEEPDEM_SKIP_OPENFOAM=1)");
        return false;
    }
    panic!("laplacianFoam is not on PATH: install OpenFOAM (apt-get install openfoam), or set SEEPDEM_SKIP_OPENFOAM=1 to skip")
}

fn mesh() -> Mesh {
    annulus(R0, RE, 20, 32, RingPlacement::FaceCentresOnCircle).unwrap()
}

/// K varying by an order of magnitude across a damage halo, and around the tunnel (so that the
/// linear face interpolation and the gradients are exercised).
fn conductivity(m: &Mesh) -> Vec<f64> {
    m.cell_centres
        .iter()
        .map(|c| {
            let r = c.norm();
            let th = c.y.atan2(c.x);
            1e-6 * (1.0 + 9.0 * (-(r - R0) * (r - R0)).exp()) * (1.0 + 0.5 * th.cos())
        })
        .collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn pair(bcs: &[(&str, BoundaryCondition)], ss: f64, h0: f64) -> (DarcySolver, FoamRestart) {
    let m = mesh();
    let k = conductivity(&m);
    let n = m.n_cells();
    let mut emb = DarcySolver::new(m.clone(), bcs, DarcyOptions::openfoam()).unwrap();
    emb.set_conductivity(&k).unwrap();
    emb.set_storage(&vec![ss; n]).unwrap();
    emb.set_head(&vec![h0; n]).unwrap();
    let mut foam = FoamRestart::new(m, bcs, FoamOptions::default()).unwrap();
    foam.set_conductivity(&k).unwrap();
    foam.set_storage(&vec![ss; n]).unwrap();
    foam.set_head(&vec![h0; n]).unwrap();
    (emb, foam)
}

/// Compares head, gradient, Darcy velocity and patch outflows; returns the normalised head difference.
fn compare(emb: &DarcySolver, foam: &FoamRestart, what: &str) -> f64 {
    let he = emb.head();
    let hf = foam.head();
    let d = max_diff(he, &hf) / HE;
    let ge = emb.gradient();
    let gf = foam.gradient();
    let gscale = ge.iter().map(|g| g.norm()).fold(0.0, f64::max);
    let dg = ge.iter().zip(&gf).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max) / gscale;
    let qe = emb.darcy_velocity();
    let qf = foam.darcy_velocity();
    let qscale = qe.iter().map(|g| g.norm()).fold(0.0, f64::max);
    let dq = qe.iter().zip(&qf).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max) / qscale;
    let mut dflow = 0.0f64;
    for p in ["tunnel", "outer"] {
        let a = emb.patch_outflow(p).unwrap();
        let b = foam.patch_outflow(p).unwrap();
        dflow = dflow.max((a - b).abs() / emb.patch_outflow("tunnel").unwrap().abs().max(1e-300));
    }
    println!(
        "{what}: max|h_emb - h_foam|/ΔH = {d:.3e}, gradient {dg:.3e}, Darcy velocity {dq:.3e}, patch outflow {dflow:.3e} (relative)"
    );
    assert!(d <= 1e-6, "{what}: head difference {d:e} > 1e-6");
    assert!(
        dg <= 1e-5 && dq <= 1e-5 && dflow <= 1e-5,
        "{what}: {dg:e} {dq:e} {dflow:e}"
    );
    d
}

#[test]
fn transient_radial_matches_the_embedded_solver() {
    if !openfoam_available() {
        return;
    }
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("outer", BoundaryCondition::FixedHead(HE)),
    ];
    // DT = K/S_s ≈ 1e-2 m²/s: diffusion time over the 9 m ring ~ 1e4 s; 6 steps of 300 s
    let (mut emb, mut foam) = pair(&bcs, 1e-4, HE);
    let mut worst = 0.0f64;
    let mut seconds = Vec::new();
    for i in 0..6 {
        emb.step(300.0).unwrap();
        let t = Instant::now();
        foam.solve(Some(300.0)).unwrap();
        seconds.push(t.elapsed().as_secs_f64());
        worst = worst.max(compare(&emb, &foam, &format!("transient step {}", i + 1)));
    }
    // the drawdown has reached well into the domain (the test is not trivially 25 everywhere)
    let h = foam.head();
    assert!(h.iter().cloned().fold(f64::INFINITY, f64::min) < 5.0);
    assert!((foam.time() - 1800.0).abs() < 1e-9, "{}", foam.time());
    seconds.sort_by(f64::total_cmp);
    let (runs, total) = foam.run_stats();
    println!(
        "{} cells: worst max|Δh|/ΔH = {worst:.3e}; seconds per solve call: median {:.3}, min {:.3}, max {:.3} \
         (laplacianFoam process alone: {:.3} s mean over {runs} runs)",
        foam.mesh().n_cells(),
        seconds[seconds.len() / 2],
        seconds[0],
        seconds[seconds.len() - 1],
        total / runs as f64
    );
}

/// The embedded solver (laplacianFoam's schemes) and laplacianFoam on the study's square (16 × 64 cells): the tunnel
/// drained, the four sides and the start at head `h`, S_s = 1e-4 1/m.
fn square_pair(h: f64) -> (DarcySolver, FoamRestart) {
    square_pair_with(
        ["left", "right", "top", "bottom"].map(|p| (p, BoundaryCondition::FixedHead(h))),
        h,
    )
}

/// The same with the four sides' conditions given, the start at head `h`.
fn square_pair_with(sides: [(&str, BoundaryCondition); 4], h: f64) -> (DarcySolver, FoamRestart) {
    let m = coupling::mesh::square_with_tunnel(10.0, 1.0, 16, 64, RingPlacement::FaceCentresOnCircle).unwrap();
    let n = m.n_cells();
    let k = conductivity(&m);
    let mut bcs = vec![("tunnel", BoundaryCondition::FixedHead(0.0))];
    bcs.extend(sides);
    let mut emb = DarcySolver::new(m.clone(), &bcs, DarcyOptions::openfoam()).unwrap();
    let mut foam = FoamRestart::new(m, &bcs, FoamOptions::default()).unwrap();
    emb.set_conductivity(&k).unwrap();
    foam.set_conductivity(&k).unwrap();
    emb.set_head(&vec![h; n]).unwrap();
    foam.set_head(&vec![h; n]).unwrap();
    emb.set_storage(&vec![1e-4; n]).unwrap();
    foam.set_storage(&vec![1e-4; n]).unwrap();
    (emb, foam)
}

/// A boundary head that changes before every step (a ramp, as `head_table` gives), on the study's
/// non-orthogonal square mesh: laplacianFoam follows the embedded solver (laplacianFoam's schemes) to the same
/// 1e-6 of the range as with fixed heads.
#[test]
fn a_changed_boundary_head_takes_the_first_correction_from_its_new_value() {
    if !openfoam_available() {
        return;
    }
    let (mut emb, mut foam) = square_pair(0.0);
    let mut worst = 0.0f64;
    for i in 1..=6 {
        let h = HE * i as f64 / 6.0;
        for p in ["left", "right", "top", "bottom"] {
            emb.set_boundary(p, BoundaryCondition::FixedHead(h)).unwrap();
            foam.set_boundary(p, BoundaryCondition::FixedHead(h)).unwrap();
        }
        emb.step(300.0).unwrap();
        foam.solve(Some(300.0)).unwrap();
        let d = max_diff(emb.head(), &foam.head()) / HE;
        println!("ramp step {i}, outer head {h} m: max|Δh|/ΔH = {d:.3e}");
        worst = worst.max(d);
    }
    assert!(worst <= 1e-6, "{worst:e}");
}

/// A fixed-flux side on the study's non-orthogonal square while K changes before every step (as a coupled run's
/// damage changes it every interval): laplacianFoam follows the embedded solver to the same 1e-6 of the range.
#[test]
fn a_changed_conductivity_takes_the_flux_boundary_correction_from_its_new_value() {
    if !openfoam_available() {
        return;
    }
    let (mut emb, mut foam) = square_pair_with(
        [
            ("left", BoundaryCondition::FixedFlux(1e-4)),
            ("right", BoundaryCondition::FixedHead(HE)),
            ("top", BoundaryCondition::NoFlux),
            ("bottom", BoundaryCondition::NoFlux),
        ],
        HE,
    );
    let k0 = conductivity(emb.mesh());
    let mut worst = 0.0f64;
    for i in 1..=6 {
        let k: Vec<f64> = k0.iter().map(|k| k * (1.0 + 0.5 * i as f64)).collect();
        emb.set_conductivity(&k).unwrap();
        foam.set_conductivity(&k).unwrap();
        emb.step(300.0).unwrap();
        foam.solve(Some(300.0)).unwrap();
        let d = max_diff(emb.head(), &foam.head()) / HE;
        println!("step {i}, K × {}: max|Δh|/ΔH = {d:.3e}", 1.0 + 0.5 * i as f64);
        worst = worst.max(d);
    }
    assert!(worst <= 1e-6, "{worst:e}");
}

#[test]
fn two_mpi_processes_match_the_serial_solver() {
    // processes = 2: decomposePar (hierarchical 2 × 1 × 1), mpirun -np 2 laplacianFoam -parallel, reconstructPar
    if !openfoam_available() {
        return;
    }
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("outer", BoundaryCondition::FixedHead(HE)),
    ];
    let (mut emb, _) = pair(&bcs, 1e-4, HE);
    let m = mesh();
    let n = m.n_cells();
    let mut par = FoamRestart::new(
        m.clone(),
        &bcs,
        FoamOptions {
            processes: 2,
            ..Default::default()
        },
    )
    .unwrap();
    par.set_conductivity(&conductivity(&m)).unwrap();
    par.set_storage(&vec![1e-4; n]).unwrap();
    par.set_head(&vec![HE; n]).unwrap();
    for i in 0..2 {
        emb.step(300.0).unwrap();
        par.solve(Some(300.0)).unwrap();
        // the subdomains' PCG sums in another order: agreement to the solver tolerance, not bit for bit
        let d = compare(&emb, &par, &format!("2 processes, transient step {}", i + 1));
        assert!(d < 1e-10, "{d}");
    }
    for log in ["log.decomposePar", "log.laplacianFoam", "log.reconstructPar"] {
        assert!(par.case_dir().join(log).exists(), "{log}");
    }
    assert!(par.case_dir().join("processor1").is_dir());
}

#[test]
fn steady_with_fixed_flux_then_no_flux_transient() {
    if !openfoam_available() {
        return;
    }
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("outer", BoundaryCondition::FixedFlux(2e-7)),
    ];
    let (mut emb, mut foam) = pair(&bcs, 1e-4, 0.0);
    emb.solve_steady().unwrap();
    foam.solve(None).unwrap();
    compare(&emb, &foam, "steady, fixed flux outside");
    // inflow through `outer` leaves through the tunnel
    let q_in: f64 = -foam.patch_outflow("outer").unwrap();
    assert!((foam.patch_outflow("tunnel").unwrap() - q_in).abs() < 1e-9 * q_in);
    // then seal the outside and let it drain for two steps
    emb.set_boundary("outer", BoundaryCondition::NoFlux).unwrap();
    foam.set_boundary("outer", BoundaryCondition::NoFlux).unwrap();
    for i in 0..2 {
        emb.step(500.0).unwrap();
        foam.solve(Some(500.0)).unwrap();
        compare(&emb, &foam, &format!("no-flux outside, step {}", i + 1));
    }
    // steady again with a fixed-head outside: the same backend switches back to steadyState
    emb.set_boundary("outer", BoundaryCondition::FixedHead(HE)).unwrap();
    foam.set_boundary("outer", BoundaryCondition::FixedHead(HE)).unwrap();
    emb.solve_steady().unwrap();
    foam.solve(None).unwrap();
    compare(&emb, &foam, "steady, fixed head outside");
}

// ------------------------------------------------------------------------------------------------
// faults (no OpenFOAM needed: small scripts stand in for the solver)
// ------------------------------------------------------------------------------------------------

/// A small case in `case` (a failed solver's case is kept for its log: the tests give one in their own
/// temporary folder, removed with it).
fn small(case: PathBuf, program: PathBuf, timeout: Duration) -> FoamRestart {
    let m = annulus(R0, RE, 2, 4, RingPlacement::FaceCentresOnCircle).unwrap();
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("outer", BoundaryCondition::FixedHead(HE)),
    ];
    FoamRestart::new(
        m,
        &bcs,
        FoamOptions {
            program,
            timeout,
            case_dir: Some(case),
            ..Default::default()
        },
    )
    .unwrap()
}

#[cfg(unix)]
fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

#[test]
fn missing_solver_says_how_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = small(
        dir.path().join("case"),
        PathBuf::from("laplacianFoam-not-installed-here"),
        Duration::from_secs(5),
    );
    let e = f.try_solve(Some(1.0)).unwrap_err();
    assert!(matches!(e, FoamError::NotInstalled { .. }), "{e}");
    let msg = f.solve(Some(1.0)).unwrap_err().to_string();
    println!("{msg}");
    assert!(msg.contains("apt-get install openfoam"), "{msg}");
}

#[cfg(unix)]
#[test]
fn failing_solver_quotes_the_last_20_log_lines() {
    let dir = tempfile::tempdir().unwrap();
    let p = script(dir.path(), "fails", "i=1; while [ $i -le 30 ]; do echo \"log line $i\"; i=$((i+1)); done; echo 'FOAM FATAL ERROR: boom' >&2; exit 3");
    let mut f = small(dir.path().join("case"), p, Duration::from_secs(30));
    let e = f.try_solve(Some(1.0)).unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    assert!(matches!(e, FoamError::Failed { .. }), "{msg}");
    assert!(
        msg.contains("exit status: 3") && msg.contains("FOAM FATAL ERROR: boom"),
        "{msg}"
    );
    assert!(
        msg.contains("log line 30") && msg.contains("log line 12") && !msg.contains("log line 11\n"),
        "{msg}"
    );
}

#[cfg(unix)]
#[test]
fn hanging_solver_times_out() {
    let dir = tempfile::tempdir().unwrap();
    let p = script(dir.path(), "hangs", "echo starting; echo still going; exec sleep 30");
    let mut f = small(dir.path().join("case"), p, Duration::from_millis(300));
    let t = Instant::now();
    let e = f.try_solve(Some(1.0)).unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    assert!(matches!(e, FoamError::Timeout { .. }), "{msg}");
    assert!(msg.contains("still going"), "{msg}");
    assert!(t.elapsed() < Duration::from_secs(10));
}

#[cfg(unix)]
#[test]
fn malformed_output_field_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    // writes a broken T into time directory 1 (the case starts at 0, dt = 1)
    let p = script(
        dir.path(),
        "garbage",
        "case=$2; mkdir -p \"$case/1\"; printf 'FoamFile\\n{\\n    format ascii;\\n    class volScalarField;\\n}\\ndimensions [0 1 0 0 0 0 0];\\ninternalField nonuniform List<scalar> 3\\n(\\n1\\nx\\n2\\n);\\nboundaryField\\n{\\n}\\n' > \"$case/1/T\"",
    );
    let mut f = small(dir.path().join("case"), p, Duration::from_secs(30));
    let e = f.try_solve(Some(1.0)).unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    assert!(matches!(e, FoamError::Read(_)), "{msg}");
    assert!(msg.contains("/1/T:"), "{msg}");
    let FoamError::Read(r) = e else { unreachable!() };
    assert!(
        matches!(r.location, coupling::mesh::openfoam_format::Location::Line(_)),
        "{r:?}"
    );
}

#[cfg(unix)]
#[test]
fn solver_that_writes_nothing_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = script(dir.path(), "nothing", "echo did nothing");
    let mut f = small(dir.path().join("case"), p, Duration::from_secs(30));
    let msg = f.try_solve(Some(1.0)).unwrap_err().to_string();
    assert!(
        msg.contains("no new time directory") && msg.contains("did nothing"),
        "{msg}"
    );
}

/// The study's square (up to 43° non-orthogonality): the deferred correction of both codes.
#[test]
fn non_orthogonal_square_matches_the_embedded_solver() {
    if !openfoam_available() {
        return;
    }
    let (mut emb, mut foam) = square_pair(HE);
    let n = emb.mesh().n_cells();
    let mut worst = 0.0f64;
    for _ in 0..3 {
        emb.step(300.0).unwrap();
        foam.solve(Some(300.0)).unwrap();
        let d = max_diff(emb.head(), &foam.head()) / HE;
        worst = worst.max(d);
    }
    emb.solve_steady().unwrap();
    foam.solve(None).unwrap();
    let ds = max_diff(emb.head(), &foam.head()) / HE;
    println!("square {n} cells: transient max|Δh|/ΔH = {worst:.3e}, steady {ds:.3e}");
    assert!(worst <= 1e-6 && ds <= 1e-6, "{worst:e} {ds:e}");
}

/// A solver script's own children were left running after a timeout (only the direct child was killed), and the
/// log the error named was deleted with the temporary case.
#[cfg(target_os = "linux")]
#[test]
fn a_timed_out_solver_leaves_no_child_running_and_keeps_its_log() {
    let dir = tempfile::tempdir().unwrap();
    let pidfile = dir.path().join("child.pid");
    let p = script(
        dir.path(),
        "forks",
        &format!(
            "sleep 300 & echo $! > {}; echo started a child; sleep 30",
            pidfile.display()
        ),
    );
    let mut f = small(dir.path().join("case"), p, Duration::from_millis(500));
    let e = f.try_solve(Some(1.0)).unwrap_err();
    let FoamError::Timeout { log, .. } = &e else {
        panic!("{e}")
    };
    let log = PathBuf::from(log);
    drop(f);
    assert!(log.is_file(), "the log {} named by the error is gone", log.display());
    let _ = std::fs::remove_dir_all(log.parent().unwrap());
    let child: u32 = std::fs::read_to_string(&pidfile).unwrap().trim().parse().unwrap();
    // killed (and, once its parent is gone, reaped by init): no longer running or sleeping
    let t = Instant::now();
    loop {
        let state = std::fs::read_to_string(format!("/proc/{child}/stat"))
            .ok()
            .and_then(|s| {
                s.rfind(')')
                    .and_then(|k| s[k + 1..].split_whitespace().next().map(str::to_string))
            });
        match state.as_deref() {
            None | Some("Z") | Some("X") => break,
            Some(s) => assert!(
                t.elapsed() < Duration::from_secs(5),
                "the solver's child {child} is still {s}"
            ),
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_3d_case_in_two_mpi_processes_matches_the_embedded_solver() {
    // a 3D mesh written as it is (no extrusion, no `empty` patch): the square with its tunnel in 4 layers (43°
    // non-orthogonal in plane), a fixed head and an impermeable side, decomposed into 2 subdomains; the embedded
    // solver with laplacianFoam's schemes, transient steps
    if !openfoam_available() {
        return;
    }
    let m = coupling::mesh::square_with_tunnel_3d(10.0, 1.0, 8, 32, RingPlacement::VerticesOnCircle, 2.0, 4).unwrap();
    let n = m.n_cells();
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("left", BoundaryCondition::FixedHead(HE)),
        ("right", BoundaryCondition::FixedHead(HE)),
        ("top", BoundaryCondition::FixedHead(HE)),
        ("bottom", BoundaryCondition::NoFlux),
        ("back", BoundaryCondition::NoFlux),
        ("front", BoundaryCondition::NoFlux),
    ];
    let opts = FoamOptions {
        processes: 2,
        ..Default::default()
    };
    let k: Vec<f64> = (0..n).map(|c| 1e-6 * (1.0 + (c % 3) as f64)).collect();
    let mut emb = DarcySolver::new(m.clone(), &bcs, opts.darcy_options()).unwrap();
    let mut par = FoamRestart::new(m, &bcs, opts).unwrap();
    emb.set_conductivity(&k).unwrap();
    par.set_conductivity(&k).unwrap();
    emb.set_storage(&vec![1e-4; n]).unwrap();
    par.set_storage(&vec![1e-4; n]).unwrap();
    emb.set_head(&vec![HE; n]).unwrap();
    par.set_head(&vec![HE; n]).unwrap();
    for i in 0..2 {
        emb.step(300.0).unwrap();
        par.solve(Some(300.0)).unwrap();
        let d = max_diff(emb.head(), &par.head()) / HE;
        assert!(d < 1e-10, "3D, 2 processes, step {}: {d:e}", i + 1);
    }
    let q = (
        emb.patch_outflow("tunnel").unwrap(),
        par.patch_outflow("tunnel").unwrap(),
    );
    assert!((q.0 - q.1).abs() <= 1e-8 * q.0.abs(), "tunnel outflow {q:?}");
    assert!(par.case_dir().join("processor1").is_dir());
}
