//! Nothing a user types, nor a damaged file, may crash seepdem or make it lie: every test here is named after what
//! once broke (issue 14), and `mutated_scenarios_never_panic` throws a seeded corpus of hostile values at every
//! number of a scenario. Each case asserts the exit status (2 for a bad scenario or argument, 1 for a run that
//! had to stop), that the message names what is wrong, and that no panic or signal ended the program.

mod common;
use common::seepdem;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

/// A small random specimen: about 700 discs, a few hundred cycles.
const BASE: &str = r#"title = "hostile base"
dimension = 2
seed = 1
[particles]
density = 2000.0
[particles.random]
box_min = [0.0, 0.0]
box_max = [0.01, 0.01]
diameter = [3e-4, 4.8e-4]
porosity = 0.16
[contact]
model = "linear"
emod = 1e8
kratio = 1.5
fric = 0.5
[walls]
[[stage]]
name = "s"
cycles = 300
[output]
every = 50
checkpoint_every = 100
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `seepdem run FILE --quiet --threads 1 --out OUT` with `extra` arguments.
fn run(file: &Path, out: &Path, extra: &[&str]) -> Output {
    seepdem()
        .arg("run")
        .arg(file)
        .args(["--quiet", "--threads", "1", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// `seepdem resume DIR --quiet --threads 1`.
fn resume(dir: &Path) -> Output {
    seepdem()
        .args(["resume", "--quiet", "--threads", "1"])
        .arg(dir)
        .output()
        .unwrap()
}

fn sub(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from}");
    BASE.replacen(from, to, 1)
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The program ended by itself with `code`, said each of `needles`, and did not panic.
fn ended_with(o: &Output, code: i32, needles: &[&str], what: &str) {
    let t = text(o);
    assert!(!t.contains("panicked"), "{what}: a panic\n{t}");
    assert_eq!(o.status.code(), Some(code), "{what}: exit status {:?}\n{t}", o.status);
    for n in needles {
        assert!(t.contains(n), "{what}: `{n}` not in\n{t}");
    }
}

/// `check` and `run` both refuse `scenario` with exit 2, naming `needles`, and `run` writes nothing.
fn refused(scenario: &str, needles: &[&str], what: &str) {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", scenario);
    let o = seepdem().arg("check").arg(&f).output().unwrap();
    ended_with(&o, 2, needles, &format!("{what} (check)"));
    let out = dir.path().join("out");
    let o = run(&f, &out, &[]);
    ended_with(&o, 2, needles, &format!("{what} (run)"));
    assert!(!out.exists(), "{what}: run wrote {} before refusing", out.display());
}

/// A `[fluid]` table for BASE with an excavation at its centre: `mesh_n` sets n_r and n_theta, `left` the left
/// boundary, `monitor` the monitor point.
fn coupled(mesh_n: (u64, u64), left: &str, monitor: &str) -> String {
    format!(
        "{}[fluid]\nstart_stage = \"s\"\nmode = \"steady\"\nn_cycle = 50\ntime_scale = 1.0\nstorage = 1e-4\n\
         initial_head = 0.0\nbeta = 5.0\nvoid_fraction = {{ model = \"circle\", radius = 0.001 }}\n\
         force = {{ model = \"seepage\" }}\nmesh = {{ kind = \"square-tunnel\", center = [0.005, 0.005], half_width = \
         0.005, r0 = 0.001, n_r = {}, n_theta = {} }}\nmonitor = [{monitor}]\n[fluid.boundary]\nleft = {left}\n\
         right = {{ head = 1.0 }}\ntop = {{ head = 1.0 }}\nbottom = {{ head = 1.0 }}\ntunnel = {{ head = 0.0 }}\n",
        BASE.replace(
            "cycles = 300",
            "cycles = 300\nexcavate = { center = [0.005, 0.005], radius = 0.001 }"
        ),
        mesh_n.0,
        mesh_n.1
    )
}

#[test]
fn non_finite_or_oversized_diameters_are_errors_not_panics() {
    let d = "diameter = [3e-4, 4.8e-4]";
    refused(
        &sub(d, "diameter = [nan, nan]"),
        &["particles.random.diameter[0]", "finite"],
        "nan",
    );
    refused(
        &sub(d, "diameter = [1e-3, inf]"),
        &["particles.random.diameter[1]", "finite"],
        "inf",
    );
    refused(
        &sub(d, "diameter = [0.02, 0.03]"),
        &["particles.random.diameter", "does not fit"],
        "bigger than the box",
    );
}

#[test]
fn thread_counts_beyond_the_limit_are_refused_before_any_file() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", BASE);
    for n in ["100000", "0"] {
        let out = dir.path().join(format!("out-{n}"));
        let o = seepdem()
            .args([
                "run",
                f.to_str().unwrap(),
                "--quiet",
                "--threads",
                n,
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        ended_with(&o, 2, &["worker threads", "1024"], &format!("--threads {n}"));
        assert!(!out.exists());
    }
}

#[test]
fn stop_at_zero_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", BASE);
    let o = seepdem()
        .args(["run", f.to_str().unwrap(), "--stop-at", "0"])
        .output()
        .unwrap();
    ended_with(&o, 2, &["--stop-at"], "--stop-at 0");
}

#[cfg(unix)]
#[test]
fn a_closed_stdout_is_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", BASE);
    // `seepdem check FILE | head -0`: the reader is gone before the first line
    let mut child = seepdem()
        .arg("check")
        .arg(&f)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    ended_with(&o, 0, &[], "check with a closed stdout");
}

#[test]
fn sizes_that_would_exhaust_memory_are_refused_with_the_figure() {
    let lattice = |counts: &str| {
        BASE.replace(
            "[particles.random]\nbox_min = [0.0, 0.0]\nbox_max = [0.01, 0.01]\ndiameter = [3e-4, 4.8e-4]\nporosity = 0.16",
            &format!("[particles.lattice]\ncounts = {counts}\nspacing = 1e-3\nradius = 4e-4"),
        )
        .replace("[walls]\n", "")
    };
    refused(
        &lattice("[1000000, 1000000]"),
        &["particles.lattice.counts", "1.000e12 particles", "GB"],
        "counts",
    );
    refused(
        &sub("diameter = [3e-4, 4.8e-4]", "diameter = [1e-300, 1e-300]"),
        &["particles.random", "GB"],
        "tiny discs",
    );
    refused(
        &sub("box_max = [0.01, 0.01]", "box_max = [1000.0, 1000.0]"),
        &["particles.random", "GB"],
        "huge box",
    );
    let fluid = coupled((100000, 100000), "{ head = 1.0 }", "[0.003, 0.005]");
    refused(&fluid, &["fluid.mesh.n_r", "1.000e10 cells", "GB"], "fluid mesh");
}

#[test]
fn nonsense_numbers_are_refused_naming_the_key() {
    let lattice = |body: &str| {
        BASE.replace(
            "[particles.random]\nbox_min = [0.0, 0.0]\nbox_max = [0.01, 0.01]\ndiameter = [3e-4, 4.8e-4]\nporosity = 0.16",
            &format!("[particles.lattice]\n{body}"),
        )
        .replace("[walls]\n", "")
    };
    let cases: Vec<(String, Vec<&str>, &str)> = vec![
        (
            lattice("counts = [0, 10]\nspacing = 1e-3\nradius = 4e-4"),
            vec!["particles.lattice.counts", "no particles"],
            "zero count",
        ),
        (
            lattice("counts = [4294967296, 4294967296]\nspacing = 1e-3\nradius = 4e-4"),
            vec!["particles.lattice.counts", "GB"],
            "a count product that wraps",
        ),
        (
            lattice("counts = [4, 4]\nspacing = 1e-3\nradius = 4e-4\njitter = nan"),
            vec!["particles.lattice.jitter", "finite"],
            "jitter nan",
        ),
        (
            sub(
                "cycles = 300",
                "cycles = 300\nexcavate = { center = [0.005, 0.005], radius = 1e9 }",
            ),
            vec!["stage[0].excavate", "does not cut the model"],
            "excavation radius 1e9",
        ),
        (
            sub(
                "cycles = 300",
                "cycles = 300\nexcavate = { center = [0.5, 0.5], radius = 1e-3 }",
            ),
            vec!["stage[0].excavate", "does not cut the model"],
            "excavation outside",
        ),
        (
            sub(
                "cycles = 300",
                "cycles = 300\nexcavate = { center = [nan, nan], radius = 1e-3 }",
            ),
            vec!["stage[0].excavate.center[0]", "finite"],
            "excavation centre nan",
        ),
        (
            sub("seed = 1", "seed = 1\ngravity = [0.0, -1e300]"),
            vec!["gravity", "1,000 g"],
            "gravity 1e300",
        ),
        (
            sub(
                "cycles = 300",
                "cycles = 300\nservo = { stress = [1e300, 1e300], vmax = 0.5 }",
            ),
            vec!["stage[0].servo.stress[0]", "units"],
            "servo 1e300",
        ),
        (
            BASE.split("[[stage]]").next().unwrap().to_string(),
            vec!["stage", "at least one"],
            "no stage",
        ),
    ];
    for (s, needles, what) in cases {
        refused(&s, &needles, what);
    }
}

#[test]
fn fluid_numbers_and_points_are_checked_before_the_first_cycle() {
    let fluid = |left: &str, monitor: &str| coupled((4, 16), left, monitor);
    refused(
        &fluid("{ head = nan }", "[0.003, 0.005]"),
        &["fluid.boundary.left.head", "finite"],
        "head nan",
    );
    refused(
        &fluid("{ head = 1.0 }", "[nan, 0.005]"),
        &["fluid.monitor[0][0]", "finite"],
        "monitor nan",
    );
    refused(
        &fluid("{ head = 1.0 }", "[0.5, 0.5]"),
        &["fluid.monitor[0]", "outside the fluid mesh"],
        "monitor outside",
    );
}

/// A checkpoint with one byte changed resumed with exit 0 and a wrong state, or panicked indexing out of bounds.
#[test]
fn a_damaged_checkpoint_is_an_error_never_a_wrong_state() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", BASE);
    let good = dir.path().join("good");
    let o = run(&f, &good, &["--stop-at", "100"]);
    ended_with(&o, 0, &[], "the run to damage");
    let bytes = std::fs::read(good.join("checkpoint.bin")).unwrap();
    let n = bytes.len();
    // the header, the length, the checksum, and bytes spread through the payload; then a cut-short file
    let mut positions: Vec<usize> = (0..24).collect();
    positions.extend((1..40).map(|k| k * n / 40));
    let mut variants: Vec<(String, Vec<u8>)> = positions
        .iter()
        .map(|&p| {
            let mut b = bytes.clone();
            b[p] ^= 0x5a;
            (format!("byte {p} of {n} changed"), b)
        })
        .collect();
    variants.push(("cut in half".into(), bytes[..n / 2].to_vec()));
    variants.push(("empty".into(), vec![]));
    for (what, b) in variants {
        let d = dir.path().join("bad");
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        for file in ["scenario.toml", "timeseries.csv"] {
            std::fs::copy(good.join(file), d.join(file)).unwrap();
        }
        std::fs::write(d.join("checkpoint.bin"), &b).unwrap();
        let o = resume(&d);
        let t = text(&o);
        assert!(!t.contains("panicked"), "{what}: a panic\n{t}");
        assert_eq!(o.status.code(), Some(1), "{what}: resumed with {:?}\n{t}", o.status);
        assert!(
            t.contains("checkpoint.bin"),
            "{what}: the message does not name the file\n{t}"
        );
        assert!(
            !d.join("summary.json").exists(),
            "{what}: a summary was written from a damaged state"
        );
    }
}

/// A checkpoint of a format this build does not know names the format and says a newer seepdem wrote it.
#[test]
fn a_checkpoint_of_a_newer_format_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    ended_with(&run(&f, &out, &["--stop-at", "100"]), 0, &[], "the run");
    let mut bytes = std::fs::read(out.join("checkpoint.bin")).unwrap();
    assert_eq!(&bytes[..8], b"SEEPDEM4");
    bytes[7] = b'5';
    std::fs::write(out.join("checkpoint.bin"), &bytes).unwrap();
    let o = resume(&out);
    ended_with(
        &o,
        1,
        &["checkpoint.bin", "format 5", "newer seepdem"],
        "a format-5 file",
    );
}

/// Each fix reads its own checkpoint section: a section for a fix the run does not have is an error naming it,
/// a missing one leaves the fix at its start (as a checkpoint written before the fix existed).
#[test]
fn a_checkpoint_section_without_its_fix_is_named() {
    use seepdem::dem::math::D2;
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    ended_with(&run(&f, &out, &["--stop-at", "100"]), 0, &[], "the run");
    let mut saved = seepdem::app::run::read_checkpoint::<D2>(&out.join("checkpoint.bin")).unwrap();
    let names: Vec<&str> = saved.sections.iter().map(|s| s.0.as_str()).collect();
    assert_eq!(
        names,
        ["expansion", "excavation"],
        "the fixes of a plain run, in their order"
    );
    saved.sections.push(("magnet".into(), vec![1, 2, 3]));
    seepdem::app::checkpoint::write_saved(&saved, &out).unwrap();
    let o = resume(&out);
    ended_with(
        &o,
        1,
        &["checkpoint.bin", "fix `magnet`", "expansion, excavation"],
        "an unknown section",
    );
    // without any section the run resumes (the fixes at their start: nothing had excavated yet)
    saved.sections.clear();
    seepdem::app::checkpoint::write_saved(&saved, &out).unwrap();
    ended_with(&resume(&out), 0, &[], "no sections");
}

/// A kill between a temporary file's creation and its rename left `.tmp` files for ever.
#[test]
fn temporaries_a_killed_run_left_are_removed_by_the_next_resume() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    let o = run(&f, &out, &["--stop-at", "100"]);
    ended_with(&o, 0, &[], "the first part");
    let stale = out.join(".seepdem-abc123.tmp");
    std::fs::write(&stale, b"half a checkpoint").unwrap();
    let o = resume(&out);
    ended_with(&o, 0, &[], "the resume");
    assert!(!stale.exists(), "the stale temporary is still there");
    assert!(out.join("summary.json").is_file());
}

/// Atomically written files were 0600 while the others were 0644.
#[cfg(unix)]
#[test]
fn every_output_file_is_readable_like_the_others() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    let o = run(&f, &out, &[]);
    ended_with(&o, 0, &[], "the run");
    for name in [
        "summary.json",
        "checkpoint.bin",
        "cracks.csv",
        "timeseries.csv",
        "scenario.toml",
    ] {
        let mode = std::fs::metadata(out.join(name)).unwrap().permissions().mode() & 0o044;
        assert_eq!(mode, 0o044, "{name} is not readable by group and others");
    }
}

/// A fixed Δt 1.94 times the critical one ran to exit 0 and broke every bond.
#[test]
fn an_unstable_timestep_stops_the_run_with_a_diagnosis() {
    let scenario = |timestep: &str| {
        format!(
            r#"title = "a bonded lattice on a floor"
dimension = 2
seed = 1
gravity = [0.0, -9.81]
[particles]
density = 2000.0
[particles.lattice]
counts = [20, 20]
spacing = 1e-3
radius = 5e-4
[contact]
model = "linear-pbond"
emod = 1e8
kratio = 1.5
fric = 0.5
pb_emod = 1e8
pb_kratio = 1.5
pb_ten = 1e6
pb_coh = 1e6
pb_fa = 30.0
[walls]
box_min = [0.0, 0.0]
box_max = [0.02, 0.03]
{timestep}
[[stage]]
name = "s"
cycles = 3000
install_bonds = {{ gap = 1e-6 }}
[output]
every = 500
"#
        )
    };
    let dir = tempfile::tempdir().unwrap();
    let bad = write(
        dir.path(),
        "bad.toml",
        &scenario("[timestep]\nmode = \"fixed\"\ndt = 2.7e-6"),
    );
    let o = run(&bad, &dir.path().join("bad"), &[]);
    ended_with(
        &o,
        1,
        &["unstable at cycle 100", "stability limit", "timestep.mode = \"auto\""],
        "Δt = 2.7e-6 s",
    );
    // the automatic Δt on the same model runs to its end with every bond intact
    let good = write(dir.path(), "good.toml", &scenario(""));
    let out = dir.path().join("good");
    let o = run(&good, &out, &[]);
    ended_with(&o, 0, &[], "the automatic Δt");
    let s: serde_json::Value = common::json(&out.join("summary.json"));
    assert_eq!(s["cracks_total"], 0, "{s}");
}

/// Two runs into one folder interleaved their time series.
#[test]
fn a_second_run_into_a_busy_folder_is_refused_with_the_holders_pid() {
    let dir = tempfile::tempdir().unwrap();
    let long = write(dir.path(), "long.toml", &sub("cycles = 300", "cycles = 100000000"));
    let out = dir.path().join("out");
    let mut first = seepdem()
        .args(["run", long.to_str().unwrap(), "--quiet", "--threads", "1", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = std::time::Instant::now();
    while !out.join("timeseries.csv").exists() {
        assert!(t.elapsed().as_secs() < 60, "the first run never started");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let o = seepdem()
        .args(["run", long.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let o2 = seepdem().args(["resume", "--quiet"]).arg(&out).output().unwrap();
    first.kill().unwrap();
    first.wait().unwrap();
    ended_with(
        &o,
        1,
        &["in use by another seepdem run", &format!("pid {}", first.id())],
        "the second run",
    );
    let t2 = text(&o2);
    assert!(!t2.contains("panicked") && o2.status.code() == Some(1), "{t2}");
}

/// The seepage command read `mesh.path` from the scenario's folder, `run` from the working folder.
#[test]
fn seepage_reads_relative_paths_from_the_working_folder_as_run_does() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        dir.path(),
        "own.toml",
        "title = \"own mesh\"\nmode = \"steady\"\nn_cycle = 50\n[mesh]\nkind = \"gmsh\"\npath = \"coupling/tests/data/gmsh_4.8.4_extruded/tunnel_prism_22.msh\"\n\
         [conductivity]\nuniform = 1e-5\n[boundary]\ntunnel = { head = 0.0 }\nouter = { head = 1.0 }\n",
    );
    let o = seepdem()
        .current_dir(root)
        .arg("seepage")
        .arg(&f)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let t = text(&o);
    assert!(!t.contains("panicked"), "{t}");
    assert!(
        !t.contains("No such file"),
        "the mesh path was not read from the working folder\n{t}"
    );
}

/// A small deterministic generator (xorshift), so that the corpus is the same on every machine.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[(self.next() % v.len() as u64) as usize]
    }
}

/// Every number of a coupled tunnel scenario replaced, one or two at a time, by a hostile value: `check` must end
/// with 0 or 2, never a panic, a signal or an out-of-memory abort. Bounded: 150 variants of a ~700-disc model.
#[test]
fn mutated_scenarios_never_panic() {
    let base = coupled((4, 16), "{ head = 1.0 }", "[0.003, 0.005]").replace(
        "cycles = 300\n",
        "cycles = 300\nservo = { stress = [1e5, 1e5], vmax = 0.5 }\n",
    );
    // the places a number stands: after "= ", "[", ", "
    let re_num = |s: &str| -> Vec<(usize, usize)> {
        let b = s.as_bytes();
        let mut out = vec![];
        let mut k = 0;
        while k < b.len() {
            let starts = (b[k].is_ascii_digit() || b[k] == b'-') && k > 0 && matches!(b[k - 1], b' ' | b'[' | b'=');
            if starts {
                let mut e = k + 1;
                while e < b.len() && (b[e].is_ascii_alphanumeric() || matches!(b[e], b'.' | b'-' | b'+')) {
                    e += 1;
                }
                let tok = &s[k..e];
                if tok.parse::<f64>().is_ok() {
                    out.push((k, e));
                }
                k = e;
            } else {
                k += 1;
            }
        }
        out
    };
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "base.toml", &base);
    let o = seepdem().arg("check").arg(&f).output().unwrap();
    ended_with(&o, 0, &["OK"], "the unmutated scenario");
    let spots = re_num(&base);
    assert!(spots.len() > 30, "{}", spots.len());
    let hostile = [
        "nan",
        "inf",
        "-inf",
        "-1",
        "0",
        "0.0",
        "1e300",
        "-1e300",
        "1e-300",
        "4294967296",
        "18446744073709551615",
        "-9223372036854775808",
        "1e20",
        "0.5",
        "3",
        "\"x\"",
        "[]",
        "true",
    ];
    let mut rng = Rng(0x5eed_d3e4_2026_1217);
    let mut refused = 0;
    for case in 0..150 {
        let mut s = base.clone();
        let k = 1 + (rng.next() % 2) as usize;
        let mut chosen: Vec<(usize, usize)> = (0..k).map(|_| *rng.pick(&spots)).collect();
        chosen.sort();
        chosen.dedup();
        let mut changed = vec![];
        for &(a, b) in chosen.iter().rev() {
            let v = *rng.pick(&hostile);
            changed.push(format!("{} -> {v}", &s[a..b]));
            s.replace_range(a..b, v);
        }
        let f = write(dir.path(), &format!("m{case}.toml"), &s);
        let o = seepdem().arg("check").arg(&f).output().unwrap();
        let t = text(&o);
        let what = format!("variant {case} ({})", changed.join(", "));
        assert!(!t.contains("panicked"), "{what}: a panic\n{t}");
        assert!(
            matches!(o.status.code(), Some(0) | Some(2)),
            "{what}: ended with {:?}\n{t}",
            o.status
        );
        if o.status.code() == Some(2) {
            assert!(t.contains("error:"), "{what}: exit 2 without an error line\n{t}");
            refused += 1;
        }
    }
    println!("{refused} of 150 variants refused with a clear error, the rest valid");
}

/// `seepdem check examples/excavation-1to1-2.5.toml` failed on its missing specimen without saying what to run.
#[cfg(unix)]
#[test]
fn check_of_a_scheme_before_its_specimen_names_the_scenario_to_run_first() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    // from a folder where runs/specimen does not exist, with the examples beside it
    std::os::unix::fs::symlink(format!("{root}/examples"), dir.path().join("examples")).unwrap();
    let o = seepdem()
        .current_dir(dir.path())
        .args(["check", "examples/excavation-1to1-2.5.toml"])
        .output()
        .unwrap();
    ended_with(
        &o,
        2,
        &[
            "start_from",
            "does not exist yet",
            "seepdem run examples/specimen.toml --out runs/specimen",
        ],
        "a scheme before its specimen",
    );
}

/// Void-fraction settings that cannot work are refused before anything runs, naming the key and why: CFDEM's
/// `divided` (and `centre`) on cells smaller than the discs (it clamped 4,767 cells and read a head of 2.7 m against
/// 10.2 m), a count of `divided`'s points the plane does not take (3D's 29), a measurement circle smaller than a
/// disc, and circles far larger than the mesh near its boundary.
#[test]
fn void_fraction_settings_that_cannot_work_are_refused() {
    let file = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tunnel-small.toml"));
    let fine = "fluid.mesh={ kind = \"square-tunnel\", center = [0.05, 0.05], half_width = 0.05, r0 = 0.01, n_r = 40, n_theta = 160 }";
    let cases: [(&[&str], &[&str]); 5] = [
        (
            &["--set", "fluid.void_fraction={ model = \"divided\" }", "--set", fine],
            &["fluid.void_fraction", "needs cells larger than the particles"],
        ),
        (
            &["--set", "fluid.void_fraction={ model = \"centre\" }", "--set", fine],
            &[
                "fluid.void_fraction",
                "centre model needs cells larger than the particles",
            ],
        ),
        (
            &["--set", "fluid.void_fraction={ model = \"divided\", points = 29 }"],
            &["fluid.void_fraction.points", "1 + 3n(n + 1)", "not 29"],
        ),
        (
            &["--set", "fluid.void_fraction.radius=0.001"],
            &["fluid.void_fraction.radius", "too few discs"],
        ),
        (
            &["--set", "fluid.void_fraction.radius=0.2"],
            &["fluid.void_fraction.radius", "of its area in the fluid mesh"],
        ),
    ];
    for (sets, needles) in cases {
        let o = seepdem().arg("check").arg(file).args(sets).output().unwrap();
        ended_with(&o, 2, needles, &format!("check {sets:?}"));
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        ended_with(&run(file, &out, sets), 2, needles, &format!("run {sets:?}"));
        assert!(!out.join("timeseries.csv").exists(), "{sets:?}: nothing written");
    }
    // the shipped settings pass
    let o = seepdem().arg("check").arg(file).output().unwrap();
    ended_with(&o, 0, &["fluid: backend embedded"], "check tunnel-small");
}
