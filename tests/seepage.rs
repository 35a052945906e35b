//! The coupled tunnel run on the embedded solver, end to end: water arrives at the monitor point after the
//! excavation (the head rises from the dry start towards its steady value), the tunnel drains, the particles feel
//! the seepage force, and a stopped-and-resumed coupled run ends bit-identical.

mod common;
use common::seepdem;
use std::process::Command;

fn column(csv: &str, name: &str) -> Vec<Option<f64>> {
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = head
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    lines
        .map(|l| l.split(',').nth(k).and_then(|v| v.parse().ok()))
        .collect()
}

#[test]
fn transient_head_rises_at_the_monitor_and_the_tunnel_drains() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    // a shorter excavation stage keeps the test quick
    let text = std::fs::read_to_string(format!("{root}/tests/data/tunnel-small.toml"))
        .unwrap()
        .replace("cycles = 60000\nmin_cycles = 20000", "cycles = 6000\nmin_cycles = 6000")
        // a row every 50 cycles, so that the first row after the coupling's start comes before its first exchange
        // (every 100 cycles) whatever cycle the confining stage ended at: the dry start is then seen as such
        .replace("every = 500\n", "every = 50\n");
    let file = dir.path().join("t.toml");
    std::fs::write(&file, &text).unwrap();
    let out = dir.path().join("full");
    let o = seepdem()
        .arg("run")
        .arg(&file)
        .arg("--quiet")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let head: Vec<f64> = column(&ts, "monitor1_head_m").into_iter().flatten().collect();
    assert!(
        head.len() > 10,
        "monitor head recorded every row after the coupling starts"
    );
    // dry start, rising head, bounded by the boundary heads
    assert!(head[0] < 1.0, "first {}", head[0]);
    let last = *head.last().unwrap();
    assert!(last > 5.0 && last < 25.0, "last {last}");
    // while the water arrives (up to 99 % of the final head) the head only rises
    let rising: Vec<f64> = head.iter().cloned().take_while(|&h| h < 0.99 * last).collect();
    assert!(rising.windows(2).all(|w| w[1] >= w[0] - 1e-9), "{rising:?}");
    // then it stays within 1 % of its final value (the particles move little)
    assert!(head[rising.len()..].iter().all(|&h| (h - last).abs() < 0.01 * last));
    let inflow: Vec<f64> = column(&ts, "tunnel_inflow_m3_per_s").into_iter().flatten().collect();
    assert!(*inflow.last().unwrap() > 0.0, "the tunnel drains");
    let s: serde_json::Value = common::json(&out.join("summary.json"));
    let f = &s["fluid"];
    assert_eq!(f["time_scale"], 1.0);
    assert_eq!(f["exchanges"].as_u64().unwrap(), 6000 / 100);
    // the seepage force points from the outer boundary towards the tunnel: on a symmetric problem the summed
    // force is small compared with the force on one side; here just check it is finite and recorded
    let fx: Vec<f64> = column(&ts, "fluid_force_x_N").into_iter().flatten().collect();
    assert!(fx.iter().all(|v| v.is_finite()));
    for m in [
        "head_map",
        "conductivity_map",
        "porosity_map",
        "damage_map",
        "timeseries",
    ] {
        let png = std::fs::read(out.join(format!("figures/{m}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{m}");
    }
    let pvd = std::fs::read_to_string(out.join("vtk/fluid.pvd")).unwrap();
    let frame = pvd
        .lines()
        .filter_map(|l| l.split("file=\"").nth(1))
        .next_back()
        .unwrap()
        .trim_end_matches("\"/>");
    let vtu = std::fs::read_to_string(out.join("vtk").join(frame)).unwrap();
    for field in ["head_m", "K_m_per_s", "voidfraction", "damage", "U_darcy_m_per_s"] {
        assert!(vtu.contains(&format!("Name=\"{field}\"")), "{field} in {frame}");
    }

    // stop in the middle of the coupled stage and resume: bit-identical end state and time series
    let part = dir.path().join("part");
    let stop = s["tunnel"]["excavated_at_cycle"].as_u64().unwrap() + 2550;
    let o = seepdem()
        .arg("run")
        .arg(&file)
        .args(["--quiet", "--stop-at", &stop.to_string(), "--out"])
        .arg(&part)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // the same stop as a checkpoint of the previous version, which ended before the kept factorisation
    let old = dir.path().join("old");
    std::fs::create_dir_all(&old).unwrap();
    for f in ["checkpoint.bin", "timeseries.csv", "scenario.toml"] {
        std::fs::copy(part.join(f), old.join(f)).unwrap();
    }
    // (format 3 holds the fixes' sections; the older formats are made from it as they were written)
    let bytes =
        seepdem::app::checkpoint::legacy::as_format_2(&std::fs::read(old.join("checkpoint.bin")).unwrap()).unwrap();
    std::fs::write(old.join("checkpoint.bin"), without_kept_factor(&bytes)).unwrap();
    // and as the last stop's version wrote it, before the excavation record: it resumes to the same state
    let last = dir.path().join("last");
    std::fs::create_dir_all(&last).unwrap();
    for f in ["checkpoint.bin", "timeseries.csv", "scenario.toml"] {
        std::fs::copy(part.join(f), last.join(f)).unwrap();
    }
    std::fs::write(last.join("checkpoint.bin"), without_excavation_record(&bytes)).unwrap();
    let o = seepdem().arg("resume").arg(&last).arg("--quiet").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let l: serde_json::Value = common::json(&last.join("summary.json"));
    assert_eq!(s["state_hash"], l["state_hash"]);
    let o = seepdem().arg("resume").arg(&part).arg("--quiet").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = common::json(&part.join("summary.json"));
    assert_eq!(s["state_hash"], r["state_hash"]);
    assert_eq!(ts, std::fs::read_to_string(part.join("timeseries.csv")).unwrap());
    // it resumes (refactoring where the kept factor is missing) to the end, close to the uninterrupted run
    let o = seepdem().arg("resume").arg(&old).arg("--quiet").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let old_ts = std::fs::read_to_string(old.join("timeseries.csv")).unwrap();
    assert_eq!(old_ts.lines().count(), ts.lines().count());
    let (a, b) = (column(&ts, "monitor1_head_m"), column(&old_ts, "monitor1_head_m"));
    let (a, b) = (a.last().unwrap().unwrap(), b.last().unwrap().unwrap());
    assert!(
        (a - b).abs() < 1e-3 * a,
        "monitor head {a} uninterrupted, {b} resumed from the old checkpoint"
    );
}

/// A checkpoint as the last stop's version wrote it: without the excavation record (`RunState.excavation`, its
/// last field: bonds cut, and an excavation released at once — start cycle, 0 cycles, no forces, factor 0).
fn without_excavation_record(bytes: &[u8]) -> Vec<u8> {
    let bytes = &as_format_1(bytes)[..];
    let n = bytes.len();
    let tail = &bytes[n - 40..];
    let word = |k: usize| u64::from_le_bytes(tail[8 * k..8 * k + 8].try_into().unwrap());
    assert_eq!((word(2), word(3), word(4)), (0, 0, 0), "no release in the record");
    bytes[..n - 40].to_vec()
}

/// A checkpoint of format 2 (magic, dimension, payload length and CRC-32, payload) rewritten in format 1 (magic,
/// dimension, payload), as every version before the checksum wrote it; format 1 is returned as it is.
fn as_format_1(bytes: &[u8]) -> Vec<u8> {
    match &bytes[..8] {
        b"SEEPDEM1" => bytes.to_vec(),
        b"SEEPDEM2" => [&b"SEEPDEM1"[..], &bytes[8..9], &bytes[21..]].concat(),
        m => panic!("not a checkpoint: {m:?}"),
    }
}

/// A checkpoint as the version before the kept factorisation wrote it: without its last field, the seepage
/// solver's factor origin (`Some((K per cell, Some(Δt)))` in a transient coupling), found from the end.
fn without_kept_factor(bytes: &[u8]) -> Vec<u8> {
    let bytes = &without_excavation_record(bytes)[..];
    let end = bytes.len() - 9; // Some(Δt): a tag and an f64
    assert_eq!(bytes[end], 1, "the factor's Δt is recorded");
    let n = (1..=(end - 9) / 8)
        .find(|&n| {
            let at = end - 8 * n - 9;
            bytes[at] == 1 && u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) == n as u64
        })
        .expect("the factor's K in the checkpoint");
    bytes[..end - 8 * n - 9].to_vec()
}

#[test]
fn a_fluid_boundary_for_a_missing_patch_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/tests/data/tunnel-small.toml"))
        .unwrap()
        .replace(
            "tunnel = { head = 0.0 }",
            "tunnel = { head = 0.0 }\nroof = { head = 1.0 }",
        );
    let file = dir.path().join("t.toml");
    std::fs::write(&file, &text).unwrap();
    for cmd in ["check", "run"] {
        let o = seepdem()
            .arg(cmd)
            .arg(&file)
            .arg("--quiet")
            .arg("--out")
            .arg(dir.path().join("o"))
            .output();
        let o = if cmd == "check" {
            seepdem().arg(cmd).arg(&file).output()
        } else {
            o
        }
        .unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("fluid.boundary.roof") && err.contains("no patch"), "{err}");
    }
    assert!(!dir.path().join("o").exists(), "nothing is written");
}

/// A persistent OpenFOAM backend whose solver cannot be found stops `seepdem check` at once, naming the key.
#[test]
fn a_missing_foam_solver_is_a_scenario_error() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/tests/data/tunnel-small.toml"))
        .unwrap()
        .replace(
            "mode = \"transient\"",
            "mode = \"transient\"\nbackend = \"socket\"\nfoam_solver = \"/nonexistent/seepdemFoam\"",
        );
    let file = dir.path().join("t.toml");
    std::fs::write(&file, &text).unwrap();
    let o = seepdem().arg("check").arg(&file).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("fluid.foam_solver") && err.contains("openfoam-case/build.sh"),
        "{err}"
    );
}

#[test]
fn mpi_processes_need_the_restart_backend() {
    let root = env!("CARGO_MANIFEST_DIR");
    let base = std::fs::read_to_string(format!("{root}/tests/data/tunnel-small.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for (extra, want) in [
        ("backend = \"socket\"\nfoam_processes = 2", "need backend = \"restart\""),
        ("backend = \"restart\"\nfoam_processes = 0", "at least 1"),
    ] {
        let text = base.replace("mode = \"transient\"", &format!("mode = \"transient\"\n{extra}"));
        let file = dir.path().join("t.toml");
        std::fs::write(&file, &text).unwrap();
        let o = seepdem().arg("check").arg(&file).output().unwrap();
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("fluid.foam_processes") && err.contains(want), "{err}");
    }
}

/// The quick specimen, made once in `dir/specimen`; returns its checkpoint.
fn quick_specimen(dir: &std::path::Path) -> std::path::PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let spec = dir.join("specimen");
    let o = seepdem()
        .args([
            "run",
            &format!("{root}/tests/data/specimen-small.toml"),
            "--quiet",
            "--out",
        ])
        .arg(&spec)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    spec.join("checkpoint.bin")
}

/// The quick tunnel's coupled excavation stage from `checkpoint`, `cycles` long, with `fluid` keys added after
/// `mode = "transient"` (e.g. the backend).
fn short_coupled_scenario(checkpoint: &std::path::Path, cycles: u64, fluid: &str) -> String {
    let root = env!("CARGO_MANIFEST_DIR");
    let tunnel = std::fs::read_to_string(format!("{root}/tests/data/tunnel-small.toml")).unwrap();
    let tail = &tunnel[tunnel.find("[[stage]]\nname = \"excavate\"").unwrap()..];
    format!(
        "dimension = 2\nseed = 1\nstart_from = \"{}\"\n[contact]\nmodel = \"linear-pbond\"\nemod = 2e9\nkratio = 1.5\nfric = 0.5\npb_emod = 2e9\npb_kratio = 1.5\npb_ten = 6e6\npb_coh = 3e6\npb_fa = 40.0\n[damping]\nlocal = 0.7\n{}",
        checkpoint.display(),
        tail.replace("cycles = 60000\nmin_cycles = 20000", &format!("cycles = {cycles}"))
            .replace("mode = \"transient\"", &format!("mode = \"transient\"\n{fluid}"))
    )
}

/// The same coupled interval sequence on the embedded solver, on OpenFOAM's stock laplacianFoam (restart mode)
/// and on the persistent seepdemFoam (files and socket modes). All four solve the same discrete equations
/// (DarcyOptions::openfoam() is laplacianFoam's scheme set); what differs is the linear solver (Cholesky against
/// PCG to 1e-13) and summation order. Those 1e-12 differences in the forces are amplified by the DEM over the 600
/// cycles (the trajectories are chaotic): observed (2026-12) monitor head and tunnel inflow agreeing to 1e-9–1e-8
/// relative, and to 6.5e-8 after a change of summation order in the particle–cell mapping. Bound: 1e-6 for both;
/// a scheme or boundary difference (linear against harmonic K, a boundary correction) moves both by 1e-3 or more,
/// so the bound still tells a wrong scheme from round-off by three orders.
/// The crack counts are equal. Fails with the reason when OpenFOAM or the built solver (openfoam-case/build.sh) is
/// missing, unless SEEPDEM_SKIP_OPENFOAM=1.
#[test]
fn openfoam_backends_match_the_embedded_solver_in_a_coupled_run() {
    if !openfoam_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = quick_specimen(dir.path());
    let backends = ["embedded", "restart", "files", "socket"];
    let last = runs_per_backend(dir.path(), &checkpoint, &backends, |t| t);
    backends_agree(&last, &backends);
}

/// A head that varies in time (`head_table`) on the outer sides, a ramp from 0 to 25 m over the first 1e-4 s of
/// the run's 1.36e-4 s of fluid time: the restart and socket backends follow the embedded solver to the same 1e-6
/// as with fixed heads (measured 2e-9; each interval's solve takes the table's value at its end on every
/// backend; before the embedded solver took its first correction from the new boundary value it was 1e-5).
/// Needs OpenFOAM, as the test above.
#[test]
fn a_head_table_drives_the_openfoam_backends_as_the_embedded_solver() {
    if !openfoam_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = quick_specimen(dir.path());
    let backends = ["embedded", "restart", "socket"];
    let last = runs_per_backend(dir.path(), &checkpoint, &backends, ramp_outer);
    backends_agree(&last, &backends);
}

/// The quick tunnel's outer sides on a ramp of `head_table` from 0 m to 25 m over `until` seconds of fluid time.
fn ramp_outer_until(text: String, until: f64) -> String {
    ["left", "right", "top", "bottom"].iter().fold(text, |t, side| {
        t.replace(
            &format!("{side} = {{ head = 25.0 }}"),
            &format!("{side} = {{ head_table = [[0.0, 0.0], [{until:e}, 25.0]] }}"),
        )
    })
}

fn ramp_outer(text: String) -> String {
    ramp_outer_until(text, 1e-4)
}

/// `head_table` in a coupled run on the embedded solver: a table of one row is the constant head to the bit
/// (the same state hash), and a ramp from a dry boundary leaves less head at the monitor than the constant 25 m.
#[test]
fn a_head_table_of_one_row_is_the_constant_head_and_a_ramp_lowers_the_monitor_head() {
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = quick_specimen(dir.path());
    let one_row = |t: String| t.replace("head = 25.0 }", "head_table = [[0.0, 25.0]] }");
    let runs = [
        runs_per_backend(&dir.path().join("constant"), &checkpoint, &["embedded"], |t| t),
        runs_per_backend(&dir.path().join("one-row"), &checkpoint, &["embedded"], one_row),
        runs_per_backend(&dir.path().join("ramp"), &checkpoint, &["embedded"], ramp_outer),
    ];
    let [constant, one, ramp] = [&runs[0][0], &runs[1][0], &runs[2][0]];
    assert_eq!(constant["state_hash"], one["state_hash"]);
    let fluid_time = ramp["fluid"]["fluid_time_s"].as_f64().unwrap();
    println!("fluid time {fluid_time:e} s");
    let head = |s: &serde_json::Value| s["fluid"]["last"][2].as_f64().unwrap();
    assert!(
        head(ramp) < head(constant),
        "ramp {} against constant {}",
        head(ramp),
        head(constant)
    );
}

/// laplacianFoam and the built seepdemFoam are there, or the test may be skipped (SEEPDEM_SKIP_OPENFOAM=1);
/// otherwise it fails with the reason.
fn openfoam_or_skip() -> bool {
    if !common::tool_or_skip("laplacianFoam", "openfoam", "SEEPDEM_SKIP_OPENFOAM") {
        return false;
    }
    if let Err(e) = coupling::backends::openfoam_persistent::default_solver() {
        if std::env::var("SEEPDEM_SKIP_OPENFOAM").is_ok_and(|v| v == "1") {
            println!("SKIPPED: {e} (SEEPDEM_SKIP_OPENFOAM=1)");
            return false;
        }
        panic!("{e} (or SEEPDEM_SKIP_OPENFOAM=1 to skip)");
    }
    true
}

/// The 600-cycle coupled interval sequence once per backend (laplacianFoam's schemes), the scenario text passed
/// through `edit`; their summaries.
fn runs_per_backend(
    dir: &std::path::Path,
    checkpoint: &std::path::Path,
    backends: &[&str],
    edit: impl Fn(String) -> String,
) -> Vec<serde_json::Value> {
    let mut last = vec![];
    for backend in backends {
        let text = edit(short_coupled_scenario(
            checkpoint,
            600,
            &format!("backend = \"{backend}\"\nschemes = \"openfoam\""),
        ));
        std::fs::create_dir_all(dir).unwrap();
        let file = dir.join(format!("{backend}.toml"));
        std::fs::write(&file, text).unwrap();
        let out = dir.join(backend);
        let o = seepdem()
            .arg("run")
            .arg(&file)
            .arg("--quiet")
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{backend}: {}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value = common::json(&out.join("summary.json"));
        last.push(s);
    }
    last
}

/// Every backend's run against the first's: the same exchanges and cracks, the monitor head and tunnel inflow
/// within 1e-6 relative (see the test above for why this bound).
fn backends_agree(last: &[serde_json::Value], backends: &[&str]) {
    let a = &last[0];
    assert_eq!(a["fluid"]["exchanges"], 6);
    let cell = |s: &serde_json::Value, k: usize| s["fluid"]["last"][k].as_f64().unwrap();
    for (b, name) in last[1..].iter().zip(&backends[1..]) {
        assert_eq!(a["fluid"]["exchanges"], b["fluid"]["exchanges"], "{name}");
        for (k, what, tol) in [(2, "monitor head", 1e-6), (3, "tunnel inflow", 1e-6)] {
            let (x, y) = (cell(a, k), cell(b, k));
            println!(
                "{what}: embedded {x:.12e}, {name} {y:.12e} (relative {:.2e})",
                ((x - y) / x).abs()
            );
            assert!(((x - y) / x).abs() < tol, "{what}: embedded {x}, {name} {y}");
        }
        assert_eq!(a["cracks_total"], b["cracks_total"], "{name}");
    }
}

/// A solver crash mid-run (issue 5, faults): the third laplacianFoam run of a `restart` coupled run fails. The run
/// stops with the solver's log quoted and its checkpoint intact; `seepdem resume` with a working OpenFOAM re-runs
/// the failed interval and ends exactly where an uninterrupted run ends (same state hash). Fails with the reason
/// when OpenFOAM is missing, unless SEEPDEM_SKIP_OPENFOAM=1.
#[cfg(unix)]
#[test]
fn a_crashed_openfoam_interval_is_rerun_by_resume() {
    use std::os::unix::fs::PermissionsExt;
    let real = Command::new("sh")
        .args(["-c", "command -v laplacianFoam"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    let Some(real) = real else {
        if std::env::var("SEEPDEM_SKIP_OPENFOAM").is_ok_and(|v| v == "1") {
            println!("SKIPPED: laplacianFoam is not on PATH (SEEPDEM_SKIP_OPENFOAM=1)");
            return;
        }
        panic!("laplacianFoam is not on PATH: apt-get install openfoam (or SEEPDEM_SKIP_OPENFOAM=1 to skip)");
    };
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = quick_specimen(dir.path());
    let text = short_coupled_scenario(&checkpoint, 500, "backend = \"restart\"\nschemes = \"openfoam\"");
    let file = dir.path().join("restart.toml");
    std::fs::write(&file, text).unwrap();
    // a laplacianFoam that works twice, then fails with a FOAM FATAL ERROR
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let counter = dir.path().join("runs");
    let fake = bin.join("laplacianFoam");
    std::fs::write(
        &fake,
        format!(
            "#!/bin/sh\nn=$(cat '{c}' 2>/dev/null || echo 0); n=$((n+1)); echo $n > '{c}'\n\
             if [ $n -ge 3 ]; then echo 'FOAM FATAL ERROR: injected failure (test)'; exit 1; fi\nexec '{real}' \"$@\"\n",
            c = counter.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let crashed = dir.path().join("crashed");
    // the failed interval's case is kept for its log, in the temporary folder: this test's own
    let tmp = dir.path().join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    let o = seepdem()
        .arg("run")
        .arg(&file)
        .args(["--quiet", "--out"])
        .arg(&crashed)
        .env("PATH", &path)
        .env("TMPDIR", &tmp)
        .output()
        .unwrap();
    assert!(!o.status.success(), "the injected failure must stop the run");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        std::fs::read_dir(&tmp)
            .unwrap()
            .flatten()
            .any(|e| e.path().join("log.laplacianFoam").is_file()),
        "the failed case is kept with its log"
    );
    assert!(err.contains("injected failure (test)"), "the log tail is quoted: {err}");
    assert!(err.contains("seepdem resume"), "the message says how to go on: {err}");
    assert!(crashed.join("checkpoint.bin").exists());
    // resume with the real laplacianFoam: the failed interval is re-run
    let o = seepdem().arg("resume").arg(&crashed).arg("--quiet").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let whole = dir.path().join("whole");
    let o = seepdem()
        .arg("run")
        .arg(&file)
        .args(["--quiet", "--out"])
        .arg(&whole)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |d: &std::path::Path| -> serde_json::Value { common::json(&d.join("summary.json")) };
    let (a, b) = (read(&crashed), read(&whole));
    assert_eq!(a["fluid"]["exchanges"], b["fluid"]["exchanges"]);
    assert_eq!(
        a["state_hash"], b["state_hash"],
        "resumed after the crash vs uninterrupted"
    );
}

/// `fluid.mesh.kind = "gmsh"` in a coupled scenario: the user's mesh is read and its patches must each have a
/// boundary condition (the gmsh file's patches are the quick tunnel's names: tunnel, left, right, top, bottom).
#[test]
fn a_coupled_scenario_takes_its_own_mesh_file() {
    let root = env!("CARGO_MANIFEST_DIR");
    let base = std::fs::read_to_string(format!("{root}/tests/data/tunnel-small.toml")).unwrap();
    let line = base
        .lines()
        .find(|l| l.starts_with("mesh = { kind = \"square-tunnel\""))
        .unwrap();
    let msh = format!("{root}/coupling/tests/data/gmsh_4.8.4_extruded/tunnel_prism_22.msh");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("own.toml");
    // this mesh is a 1 m tunnel at the origin: the quick tunnel's monitor point lies outside it, which would never
    // read a head, and is refused; without the monitor the scenario is sound
    std::fs::write(
        &file,
        base.replace(line, &format!("mesh = {{ kind = \"gmsh\", path = \"{msh}\" }}")),
    )
    .unwrap();
    let o = seepdem().arg("check").arg(&file).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("fluid.monitor[0]"));
    let base = base.replace("monitor = [[0.03, 0.05]]\n", "");
    std::fs::write(
        &file,
        base.replace(line, &format!("mesh = {{ kind = \"gmsh\", path = \"{msh}\" }}")),
    )
    .unwrap();
    let o = seepdem().arg("check").arg(&file).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a patch without a condition is named
    std::fs::write(
        &file,
        base.replace(line, &format!("mesh = {{ kind = \"gmsh\", path = \"{msh}\" }}"))
            .replace("left = { head = 25.0 }\n", ""),
    )
    .unwrap();
    let o = seepdem().arg("check").arg(&file).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("left"));
    // kind = "gmsh" without a path
    std::fs::write(&file, base.replace(line, "mesh = { kind = \"gmsh\" }")).unwrap();
    let o = seepdem().arg("check").arg(&file).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("`fluid.mesh`") && err.contains("kind = \"gmsh\": missing field `path`"),
        "{err}"
    );
}
