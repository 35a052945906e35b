//! `seepdem study paper`: the study's Figures 5–14 from examples/ in one command, and `study.md`, which sets each
//! claim of the study beside the number obtained.
//!
//! What runs (the quick variants, so that it finishes in minutes on a 2-core machine): the quick specimen; the
//! nine excavation schemes `examples/excavation-1to{1,2,3}-*.toml` on it (Figs. 5–7; their `start_from` pointed
//! at the quick specimen); the six coupled schemes `examples/coupled-{steady,transient}-3-*.toml` (Figs. 8–11);
//! `seepdem study support-timing examples/support-quick.toml` (Figs. 12–14). The runs go side by side as child
//! processes, `--jobs` at a time. Each run's folder holds its full-size figures, VTK frames, summary and time
//! series; `study.md` and small copies of the key figures go to `--docs` (default: the output folder).

use crate::app::study::{self, StudyOptions};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub struct PaperOptions {
    pub out: PathBuf,
    /// Where `study.md` and its figures go (a `study/` folder beside it).
    pub docs: PathBuf,
    pub jobs: usize,
    pub threads: usize,
    pub quiet: bool,
    pub exe: PathBuf,
}

/// The nine excavation schemes: (file stem, σx, σy) in MPa.
pub const EXCAVATION: [(&str, f64, f64); 9] = [
    ("excavation-1to1-2.5", 2.5, 2.5),
    ("excavation-1to1-2.75", 2.75, 2.75),
    ("excavation-1to1-3", 3.0, 3.0),
    ("excavation-1to2-1", 1.0, 2.0),
    ("excavation-1to2-1.25", 1.25, 2.5),
    ("excavation-1to2-1.5", 1.5, 3.0),
    ("excavation-1to3-0.8", 0.8, 2.4),
    ("excavation-1to3-0.9", 0.9, 2.7),
    ("excavation-1to3-1", 1.0, 3.0),
];

/// The six coupled schemes (§3.3): (file stem, σx, σy).
pub const COUPLED: [(&str, f64, f64); 6] = [
    ("coupled-steady-3-3", 3.0, 3.0),
    ("coupled-steady-3-1.5", 1.5, 3.0),
    ("coupled-steady-3-1", 1.0, 3.0),
    ("coupled-transient-3-3", 3.0, 3.0),
    ("coupled-transient-3-1.5", 1.5, 3.0),
    ("coupled-transient-3-1", 1.0, 3.0),
];

#[derive(Clone, Debug, Default)]
struct Measures {
    cracks: u64,
    tensile: u64,
    shear: u64,
    rd: Option<f64>,
    angle: Option<f64>,
    r_tensile: Option<f64>,
    r_shear: Option<f64>,
    inflow: Option<f64>,
    monitor: Option<f64>,
    seconds: f64,
}

fn measures(dir: &Path) -> Result<Measures> {
    let p = dir.join("summary.json");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?)
            .with_context(|| format!("parsing {}", p.display()))?;
    let z = &s["tunnel"]["damage_zone"];
    let f = |v: &serde_json::Value| v.as_f64();
    let cell = |k: usize| -> Option<f64> { crate::app::output::json_number(s["fluid"]["last"].get(k)?) };
    let cols: Vec<String> = s["fluid"]["columns"]
        .as_array()
        .map(|a| a.iter().filter_map(|c| c.as_str().map(String::from)).collect())
        .unwrap_or_default();
    let col = |name: &str| cols.iter().position(|c| c == name).and_then(cell);
    Ok(Measures {
        cracks: s["cracks_total"].as_u64().unwrap_or(0),
        tensile: s["cracks_tensile"].as_u64().unwrap_or(0),
        shear: s["cracks_shear"].as_u64().unwrap_or(0),
        rd: if z["cracks"].as_u64().unwrap_or(0) > 0 {
            f(&z["damage_radius_ratio"])
        } else {
            None
        },
        angle: f(&z["localisation_angle_deg"]),
        r_tensile: f(&z["tensile_mean_radius_ratio"]),
        r_shear: f(&z["shear_mean_radius_ratio"]),
        inflow: col("tunnel_inflow_m3_per_s"),
        monitor: col("monitor1_head_m"),
        seconds: s["wall_clock_s"].as_f64().unwrap_or(0.0),
    })
}

/// Run `seepdem ARGS` with its output in `log`.
fn child(exe: &Path, args: &[String], log: &Path) -> Result<()> {
    let out = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let st = std::process::Command::new(exe)
        .args(args)
        .stdout(out.try_clone()?)
        .stderr(out)
        .status()
        .with_context(|| format!("starting {}", exe.display()))?;
    if !st.success() {
        bail!(
            "`seepdem {}` failed ({st}); its output is in {}",
            args.join(" "),
            log.display()
        );
    }
    Ok(())
}

/// Run the jobs (name, args) `jobs` at a time; every failure is reported, the others still run.
fn run_all(exe: &Path, list: Vec<(String, Vec<String>)>, logs: &Path, jobs: usize, quiet: bool) -> Result<()> {
    let queue = std::sync::Mutex::new(list.into_iter());
    let errors = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|| loop {
                let next = queue.lock().unwrap().next();
                let Some((name, args)) = next else { break };
                let t = Instant::now();
                match child(exe, &args, &logs.join(format!("{name}.log"))) {
                    Ok(()) if !quiet => coupling::outln!("  {name}: {:.1} s", t.elapsed().as_secs_f64()),
                    Ok(()) => {}
                    Err(e) => errors.lock().unwrap().push(format!("{name}: {e:#}")),
                }
            });
        }
    });
    let errors = errors.into_inner().unwrap();
    if !errors.is_empty() {
        bail!("{} run(s) failed:\n  {}", errors.len(), errors.join("\n  "));
    }
    Ok(())
}

/// A small copy of a figure for the docs: at most 420 px, and each colour channel rounded to 16 levels (the
/// figures are flat colours on white; the rounding keeps them readable and lets PNG compress them well).
fn thumbnail(src: &Path, dst: &Path) -> Result<()> {
    let im = image::open(src).with_context(|| format!("reading {}", src.display()))?;
    let mut small = im.thumbnail(420, 420).to_rgb8();
    for p in small.pixels_mut() {
        for c in p.0.iter_mut() {
            *c = ((*c as u16 * 15 + 127) / 255 * 17) as u8;
        }
    }
    small.save(dst).with_context(|| format!("writing {}", dst.display()))?;
    Ok(())
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}")).unwrap_or_else(|| "–".into())
}

/// The fifteen runs, as `seepdem` command lines: the nine excavation schemes from the quick specimen at `ckpt`
/// (their scenarios rewritten into `scen` to start from it) and the six coupled ones, each with `per_job` threads.
fn scheme_runs(out: &Path, scen: &Path, per_job: &str, ckpt: &Path) -> Result<Vec<(String, Vec<String>)>> {
    let s = |x: &str| x.to_string();
    let path = |p: &Path| p.display().to_string();
    let per_job = per_job.to_string();
    let mut list = Vec::new();
    for (name, _, _) in EXCAVATION {
        let text = std::fs::read_to_string(format!("examples/{name}.toml"))?;
        if !text.contains("runs/specimen/checkpoint.bin") {
            bail!("examples/{name}.toml no longer starts from runs/specimen/checkpoint.bin");
        }
        let file = scen.join(format!("{name}.toml"));
        std::fs::write(&file, text.replace("runs/specimen/checkpoint.bin", &path(ckpt)))?;
        list.push((
            s(name),
            vec![
                s("run"),
                path(&file),
                s("--quiet"),
                s("--threads"),
                per_job.clone(),
                s("--out"),
                path(&out.join(name)),
            ],
        ));
    }
    for (name, _, _) in COUPLED {
        list.push((
            s(name),
            vec![
                s("run"),
                format!("examples/{name}.toml"),
                s("--quiet"),
                s("--threads"),
                per_job.clone(),
                s("--out"),
                path(&out.join(name)),
            ],
        ));
    }
    Ok(list)
}

/// Only the figures study.md shows, made small (every run's full set stays in its folder).
fn thumbnails(out: &Path, figs: &Path) -> Result<()> {
    for name in ["excavation-1to1-3", "excavation-1to2-1.5", "excavation-1to3-1"] {
        thumbnail(
            &out.join(name).join("figures/crack_map.png"),
            &figs.join(format!("{name}-cracks.png")),
        )?;
    }
    for name in ["coupled-transient-3-3"] {
        for f in ["crack_map", "conductivity_map", "seepage_force_map"] {
            let src = out.join(name).join(format!("figures/{f}.png"));
            if src.exists() {
                thumbnail(&src, &figs.join(format!("{name}-{f}.png")))?;
            }
        }
    }
    for f in ["head_vs_cycles.png", "cracks_vs_cycles.png", "crack_maps.png"] {
        let src = out.join("support-timing").join("figures").join(f);
        if src.exists() {
            thumbnail(&src, &figs.join(format!("support-{f}")))?;
        }
    }
    Ok(())
}

/// `seepdem study paper`: the quick specimen, the fifteen excavation and coupled runs, the support timing, then
/// `study.md` and its figures.
pub fn paper(opts: &PaperOptions) -> Result<()> {
    let t0 = Instant::now();
    if !Path::new("examples/specimen-quick.toml").exists() {
        bail!("`seepdem study paper` runs the scenarios in examples/: run it from the seepdem source tree");
    }
    let out = &opts.out;
    let logs = out.join("logs");
    let scen = out.join("scenarios");
    std::fs::create_dir_all(&logs)?;
    std::fs::create_dir_all(&scen)?;
    let threads = opts.threads.max(1);
    let per_job = (threads / opts.jobs.max(1)).max(1).to_string();

    // 1. the shared quick specimen
    let spec = out.join("specimen-quick");
    let specimen_s = run_specimen(opts, &spec, &logs, threads)?;

    // 2. the nine excavation schemes and the six coupled ones, side by side
    let list = scheme_runs(
        out,
        &scen,
        &per_job,
        &std::fs::canonicalize(spec.join("checkpoint.bin"))?,
    )?;
    if !opts.quiet {
        coupling::outln!("study paper: {} runs, {} at a time", list.len(), opts.jobs);
    }
    let t = Instant::now();
    run_all(&opts.exe, list, &logs, opts.jobs, opts.quiet)?;
    let runs_s = t.elapsed().as_secs_f64();

    // 3. support timing (its own shared specimen and parallel schemes)
    let (st, support_s) = run_support_timing(opts, threads)?;

    // 4. study.md and its figures
    write_study(opts, &st, [specimen_s, runs_s, support_s], t0)
}

/// Run the shared quick specimen into `spec` with `threads` threads; its seconds.
fn run_specimen(opts: &PaperOptions, spec: &Path, logs: &Path, threads: usize) -> Result<f64> {
    let s = |x: &str| x.to_string();
    let path = |p: &Path| p.display().to_string();
    if !opts.quiet {
        coupling::outln!("study paper: the quick specimen");
    }
    let t = Instant::now();
    child(
        &opts.exe,
        &[
            s("run"),
            s("examples/specimen-quick.toml"),
            s("--quiet"),
            s("--threads"),
            threads.to_string(),
            s("--out"),
            path(spec),
        ],
        &logs.join("specimen-quick.log"),
    )?;
    Ok(t.elapsed().as_secs_f64())
}

/// Run the support-timing study of `examples/support-quick.toml`; its report and seconds.
fn run_support_timing(opts: &PaperOptions, threads: usize) -> Result<(study::StudyReport, f64)> {
    if !opts.quiet {
        coupling::outln!("study paper: support timing (examples/support-quick.toml)");
    }
    let t = Instant::now();
    let st = study::support_timing(
        Path::new("examples/support-quick.toml"),
        &StudyOptions {
            out: opts.out.join("support-timing"),
            triggers: study::DEFAULT_TRIGGERS.to_vec(),
            threads,
            jobs: None,
            quiet: true,
            exe: opts.exe.clone(),
        },
    )?;
    Ok((st, t.elapsed().as_secs_f64()))
}

/// `study.md` and its small figures in `--docs`, from the runs' summaries; `secs` are the specimen's, the
/// runs' and the support timing's seconds, `t0` the start of it all.
fn write_study(opts: &PaperOptions, st: &study::StudyReport, secs: [f64; 3], t0: Instant) -> Result<()> {
    let out = &opts.out;
    let [specimen_s, runs_s, support_s] = secs;
    let docs = &opts.docs;
    let figs = docs.join("study");
    std::fs::create_dir_all(&figs)?;
    let mut ex = Vec::new();
    for (name, sx, sy) in EXCAVATION {
        ex.push((name, sx, sy, measures(&out.join(name))?));
    }
    let mut co = Vec::new();
    for (name, sx, sy) in COUPLED {
        co.push((name, sx, sy, measures(&out.join(name))?));
    }
    thumbnails(out, &figs)?;
    let md = render(
        &ex,
        &co,
        st,
        [specimen_s, runs_s, support_s, t0.elapsed().as_secs_f64()],
        opts,
    );
    let md_path = docs.join("study.md");
    std::fs::write(&md_path, md).with_context(|| format!("writing {}", md_path.display()))?;
    if !opts.quiet {
        coupling::outln!(
            "study paper: specimen {specimen_s:.1} s, 15 runs {runs_s:.1} s, support timing {support_s:.1} s, total {:.1} s; \
             {} and {}/",
            t0.elapsed().as_secs_f64(),
            md_path.display(),
            figs.display()
        );
    }
    Ok(())
}

type Row<'a> = (&'a str, f64, f64, Measures);

/// Append the line `s` to the document `m`.
fn w(m: &mut String, s: &str) {
    m.push_str(s);
    m.push('\n');
}

fn render(ex: &[Row], co: &[Row], st: &study::StudyReport, secs: [f64; 4], opts: &PaperOptions) -> String {
    let mut m = String::new();
    render_header(&mut m, secs, opts);
    render_excavation(&mut m, ex);
    render_coupled(&mut m, co);
    render_support(&mut m, st);
    render_why_quick(&mut m);
    m
}

/// The title and how the document was made.
fn render_header(m: &mut String, secs: [f64; 4], opts: &PaperOptions) {
    w(m, "# The study reproduced: each claim beside the number obtained\n");
    w(
        m,
        &format!(
            "Written by `seepdem study paper --out {} --docs {}` (the quick variants: discs five times Table 1's, \
             2,754 before excavation; Table 1's micro-parameters unchanged, nothing tuned). Time on this machine: \
             specimen {:.0} s, the fifteen excavation and coupled runs {:.0} s ({} at a time), support timing {:.0} s, \
             {:.0} s in all. Every run's folder under the output folder has its full-size figures (crack map, stress \
             cross, force chains, rose, maps of head, K, porosity, damage, velocity, seepage force), VTK frames, \
             `summary.json` and `timeseries.csv`. Stress convention: σx horizontal, σy vertical (the study's §3.3 text \
             and its Fig. 11 caption disagree on which of the pair is horizontal; every example follows the text and the \
             figure titles of Figs. 5–7, the major stress vertical: docs/reproduction.md says why). The \
             study's own figures are not numeric: its claims are read from its text.\n",
            opts.out.display(),
            opts.docs.display(),
            secs[0],
            secs[1],
            opts.jobs,
            secs[2],
            secs[3]
        ),
    );
}

/// Figures 5–7: the nine excavation schemes and the claims on them.
fn render_excavation(m: &mut String, ex: &[Row]) {
    w(
        m,
        "## Figures 5–7: excavation, three stress ratios, three stresses each\n",
    );
    w(m, "| scheme | σx (MPa) | σy (MPa) | cracks | tensile | shear | R_d/R0 | localisation (°) | mean r/R0 tensile / shear |");
    w(m, "|---|---|---|---|---|---|---|---|---|");
    for (n, sx, sy, q) in ex {
        w(
            m,
            &format!(
                "| {n} | {sx} | {sy} | {} | {} | {} | {} | {} | {} / {} |",
                q.cracks,
                q.tensile,
                q.shear,
                opt(q.rd, 2),
                opt(q.angle, 0),
                opt(q.r_tensile, 2),
                opt(q.r_shear, 2)
            ),
        );
    }
    excavation_claims(m, ex);
    w(
        m,
        "\nAt the study's stresses Table 1 barely cracks this specimen; docs/excavation.md shows the same schemes at \
         twice the stress (a ring at 1:1, sidewall damage and inclined shear bands at 1:3) and discusses why.\n",
    );
    w(m, "| 1:1, 3 MPa | 1:2, 1.5 MPa | 1:3, 1 MPa |\n|---|---|---|");
    w(
        m,
        "| ![](study/excavation-1to1-3-cracks.png) | ![](study/excavation-1to2-1.5-cracks.png) | ![](study/excavation-1to3-1-cracks.png) |\n",
    );
}

/// The excavation claims' table: the crack counts per stress ratio and whether they grow with the stress.
fn excavation_claims(m: &mut String, ex: &[Row]) {
    let total = |pre: &str| {
        ex.iter()
            .filter(|e| e.0.starts_with(pre))
            .map(|e| e.3.cracks)
            .sum::<u64>()
    };
    let (c11, c12, c13) = (
        total("excavation-1to1"),
        total("excavation-1to2"),
        total("excavation-1to3"),
    );
    let monotone = |pre: &str| {
        let v: Vec<u64> = ex.iter().filter(|e| e.0.starts_with(pre)).map(|e| e.3.cracks).collect();
        v.windows(2).all(|p| p[0] <= p[1])
    };
    let verdict = |n: u64| match n {
        0 => "not reproduced: no cracks",
        1..=9 => "not reproduced: too few cracks for a pattern",
        _ => "see the crack maps",
    };
    w(m, "\n| claim of the study | obtained | verdict |\n|---|---|---|");
    w(
        m,
        &format!(
            "| 1:1 — a roughly uniform ring, R_d/R0 ≈ 1.2 | cracks over the three 1:1 schemes: {c11} | {} |",
            verdict(c11)
        ),
    );
    w(
        m,
        &format!(
            "| 1:2 — V-shaped cracking at the sidewalls to ≈ 1.5 R0 | cracks over the three 1:2 schemes: {c12} | {} |",
            verdict(c12)
        ),
    );
    w(
        m,
        &format!(
            "| 1:3 — X-shaped shear bands at ≈ 60°, to ≈ 2.0 R0 | cracks over the three 1:3 schemes: {c13} | {} |",
            verdict(c13)
        ),
    );
    w(
        m,
        &format!(
            "| more stress at one ratio → more cracks | crack counts non-decreasing with stress: 1:1 {}, 1:2 {}, 1:3 {} | {} |",
            monotone("excavation-1to1"),
            monotone("excavation-1to2"),
            monotone("excavation-1to3"),
            if c11 + c12 + c13 == 0 { "untestable (no cracks)" } else { "as listed" }
        ),
    );
}

/// Figures 8–11: the six coupled schemes, steady and transient.
fn render_coupled(m: &mut String, co: &[Row]) {
    w(
        m,
        "## Figures 8–11: coupled damage–seepage, steady low head (1 m) and transient 25 m head\n",
    );
    w(m, "| scheme | σx (MPa) | σy (MPa) | cracks | tensile | shear | R_d/R0 | monitor head (m) | tunnel inflow (m³/s per m) | run (s) |");
    w(m, "|---|---|---|---|---|---|---|---|---|---|");
    for (n, sx, sy, q) in co {
        w(
            m,
            &format!(
                "| {n} | {sx} | {sy} | {} | {} | {} | {} | {} | {} | {:.0} |",
                q.cracks,
                q.tensile,
                q.shear,
                opt(q.rd, 2),
                opt(q.monitor, 3),
                q.inflow.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "–".into()),
                q.seconds
            ),
        );
    }
    let pairs: Vec<(u64, u64, Option<f64>, Option<f64>)> = (0..3)
        .map(|k| (co[k].3.cracks, co[k + 3].3.cracks, co[k].3.inflow, co[k + 3].3.inflow))
        .collect();
    let more_damage = pairs.iter().filter(|p| p.1 > p.0).count();
    w(m, "\n| claim of the study | obtained | verdict |\n|---|---|---|");
    w(
        m,
        &format!(
            "| 3–3: cracks at the sidewalls and crown/invert, a “+”-shaped high-K zone; 3–1.5: “V” at the sidewalls; 3–1: “X” at ≈ 60° | steady cracks {}, {}, {} | {} |",
            pairs[0].0,
            pairs[1].0,
            pairs[2].0,
            if pairs.iter().all(|p| p.0 < 5) { "not reproduced: too few cracks for a pattern" } else { "see the maps" }
        ),
    );
    w(
        m,
        &format!(
            "| under the transient 25 m head the damage zone expands markedly | transient vs steady cracks: {} | {} of 3 schemes have more cracks under the transient head |",
            pairs.iter().map(|p| format!("{} vs {}", p.1, p.0)).collect::<Vec<_>>().join(", "),
            more_damage
        ),
    );
    w(
        m,
        &format!(
            "| seepage velocities increase markedly under the high head | tunnel inflow transient / steady: {} | the 25 m head against the 1 m one alone gives ×25 at steady state |",
            pairs
                .iter()
                .map(|p| match (p.2, p.3) {
                    (Some(a), Some(b)) if a != 0.0 => format!("×{:.1}", b / a),
                    _ => "–".into(),
                })
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    w(
        m,
        "| steady seepage forces are small against the in-situ stress and barely change the damage | the coupled steady schemes' crack counts against the uncoupled excavation at the same stresses are in the two tables | compare |\n",
    );
    w(m, "| transient 3–3: cracks | K | seepage force |\n|---|---|---|");
    w(
        m,
        "| ![](study/coupled-transient-3-3-crack_map.png) | ![](study/coupled-transient-3-3-conductivity_map.png) | ![](study/coupled-transient-3-3-seepage_force_map.png) |\n",
    );
}

/// Figures 12–14: the support-timing schemes.
fn render_support(m: &mut String, st: &study::StudyReport) {
    w(m, "## Figures 12–14: support timing\n");
    w(
        m,
        &format!(
            "`seepdem study support-timing examples/support-quick.toml` (σx = 1, σy = 3 MPa, examples/support.toml's \
             reading; at this resolution the opening hardly cracks, so the triggers above 0 are not reached; lining \
             pressure 0.3 MPa, the study gives none): specimen {:.0} s, schemes {:.0} s.\n",
            st.specimen_s, st.schemes_s
        ),
    );
    w(m, "| scheme | on at cycle | cracks since excavation (T / S) | R_d/R0 | inflow (m³/s per m) | monitor max / final head (m) | head drop at cycle |");
    w(m, "|---|---|---|---|---|---|---|");
    for r in &st.schemes {
        w(
            m,
            &format!(
                "| {} | {} | {} ({} / {}) | {} | {} | {} / {} | {} |",
                r.scheme,
                r.switched_on_at_cycle
                    .map(|c| c.to_string())
                    .unwrap_or_else(|| "never".into()),
                r.cracks_total,
                r.cracks_tensile,
                r.cracks_shear,
                opt(r.damage_radius_ratio, 2),
                r.tunnel_inflow_m3_per_s
                    .map(|v| format!("{v:.3e}"))
                    .unwrap_or_else(|| "–".into()),
                opt(r.monitor_max_head_m, 3),
                opt(r.monitor_final_head_m, 3),
                r.monitor_head_drop_cycle
                    .map(|c| c.to_string())
                    .unwrap_or_else(|| "none".into())
            ),
        );
    }
    support_claims(m, st);
    w(m, "| head at the monitor point | cracks since excavation |\n|---|---|");
    w(
        m,
        "| ![](study/support-head_vs_cycles.png) | ![](study/support-cracks_vs_cycles.png) |\n",
    );
    w(m, "![](study/support-crack_maps.png)\n");
}

/// The support-timing claims' table: the unsupported head drop, the final cracks per trigger, the head curves.
fn support_claims(m: &mut String, st: &study::StudyReport) {
    let by = |name: &str| st.schemes.iter().find(|r| r.scheme.contains(name));
    let cr = |name: &str| {
        by(name)
            .map(|r| r.cracks_total.to_string())
            .unwrap_or_else(|| "–".into())
    };
    let never = by("never");
    let fired: Vec<&str> = st
        .schemes
        .iter()
        .filter(|r| r.switched_on_at_cycle.is_some())
        .map(|r| r.scheme.as_str())
        .collect();
    w(m, "\n| claim of the study | obtained | verdict |\n|---|---|---|");
    w(
        m,
        &format!(
            "| unsupported, the monitor head drops sharply (≈ 11,000 cycles) when the damage zone reaches the monitor point | head drop: {} | {} |",
            never
                .and_then(|r| r.monitor_head_drop_cycle)
                .map(|c| format!("at cycle {c}"))
                .unwrap_or_else(|| "none".into()),
            if never.and_then(|r| r.monitor_head_drop_cycle).is_some() { "reproduced (see the cycle)" } else { "not reproduced: the damage zone does not reach the monitor point" }
        ),
    );
    w(
        m,
        &format!(
            "| support at 50 and 100 cracks gives the least final damage, nearly identical | final cracks: 0 → {}, 50 → {}, 100 → {}, 150 → {}, never → {}; schemes whose trigger was reached: {} | {} |",
            cr("support-0"),
            cr("support-50"),
            cr("support-100"),
            cr("support-150"),
            cr("never"),
            if fired.is_empty() { "none".to_string() } else { fired.join(", ") },
            "triggers the quick model never reaches leave their schemes equal to `never`"
        ),
    );
    w(
        m,
        "| the monitor heads of all schemes rise roughly linearly at first and slow after ≈ 7,000 cycles; immediate support: less damage early, more late | the head and crack curves below | compare |\n",
    );
}

/// Why the document runs the quick variant.
fn render_why_quick(m: &mut String) {
    w(
        m,
        "## Why the quick variant and not the full size\n\nThe full-size specimen (≈ 70,000 discs, \
         `examples/specimen.toml`) and its schemes take minutes to tens of minutes each on two cores (BENCHMARKS.md); \
         the same scenarios run at full size from `examples/` once `runs/specimen` exists. The quick specimen's \
         discs are five times Table 1's, so R0/d ≈ 5 and the stress concentration at the wall is resolved by few \
         particles: its damage at a given stress is not the full-size model's. The full-size runs were made and \
         are reported beside the study in [excavation.md](excavation.md) (the nine schemes: wall damage at the \
         study's stresses and locations, R_d/R0 1.16–1.33) and [support-full.md](support-full.md) (the five \
         support schemes in 26 min: immediate support 21 cracks, at 50 cracks 55, unsupported 76; no head \
         drop), both under the earlier readings (bonds at the seating stress). Under the current ones (bonds at \
         the isotropic mean of the in-situ stresses, the major stress vertical) the quick specimen does not crack \
         at the study's stresses; the half-resolution model of the main job (`examples/tunnel.toml`, R0/d ≈ 13) \
         does, and [reproduction.md](reproduction.md) sets every reading the study leaves open against the \
         scatter between packings, at half and at full resolution.\n",
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(cracks: [u64; 9]) -> Vec<(&'static str, f64, f64, Measures)> {
        EXCAVATION
            .iter()
            .zip(cracks)
            .map(|(&(n, sx, sy), c)| {
                (
                    n,
                    sx,
                    sy,
                    Measures {
                        cracks: c,
                        ..Default::default()
                    },
                )
            })
            .collect()
    }

    fn coupled(cracks: [u64; 6], inflow: [f64; 6]) -> Vec<(&'static str, f64, f64, Measures)> {
        COUPLED
            .iter()
            .zip(cracks.iter().zip(inflow))
            .map(|(&(n, sx, sy), (&c, q))| {
                (
                    n,
                    sx,
                    sy,
                    Measures {
                        cracks: c,
                        inflow: Some(q),
                        ..Default::default()
                    },
                )
            })
            .collect()
    }

    fn report() -> study::StudyReport {
        study::StudyReport {
            scenario: "s".into(),
            schemes: vec![],
            specimen_s: 1.0,
            schemes_s: 2.0,
            figures_s: 0.1,
            total_s: 3.1,
            jobs: 2,
            threads_per_scheme: 1,
            excavation_cycle: 0,
        }
    }

    fn opts() -> PaperOptions {
        PaperOptions {
            out: "o".into(),
            docs: "d".into(),
            jobs: 2,
            threads: 2,
            quiet: true,
            exe: "seepdem".into(),
        }
    }

    #[test]
    fn verdicts_follow_the_crack_counts() {
        // no cracks at 1:1, too few at 1:2, a pattern at 1:3 (non-decreasing in all three)
        let md = render(
            &rows([0, 0, 0, 1, 2, 3, 10, 20, 40]),
            &coupled([1, 1, 2, 1, 3, 5], [1.0, 1.0, 1.0, 25.0, 25.5, 26.0]),
            &report(),
            [1.0, 2.0, 3.0, 6.0],
            &opts(),
        );
        assert!(
            md.contains("cracks over the three 1:1 schemes: 0 | not reproduced: no cracks"),
            "{md}"
        );
        assert!(
            md.contains("cracks over the three 1:2 schemes: 6 | not reproduced: too few cracks"),
            "{md}"
        );
        assert!(
            md.contains("cracks over the three 1:3 schemes: 70 | see the crack maps"),
            "{md}"
        );
        assert!(md.contains("1:1 true, 1:2 true, 1:3 true"), "{md}");
        // transient against steady: 1 vs 1, 3 vs 1, 5 vs 2 → two of three with more cracks; inflow ratios
        assert!(md.contains("1 vs 1, 3 vs 1, 5 vs 2 | 2 of 3 schemes"), "{md}");
        assert!(md.contains("×25.0, ×25.5, ×26.0"), "{md}");
        // a decrease is reported as such
        let md = render(
            &rows([0, 5, 3, 0, 0, 0, 0, 0, 0]),
            &coupled([0; 6], [1.0; 6]),
            &report(),
            [0.0; 4],
            &opts(),
        );
        assert!(md.contains("1:1 false, 1:2 true, 1:3 true"), "{md}");
    }

    #[test]
    fn thumbnails_are_small_and_keep_flat_colours() {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("a.png");
        let mut im = image::RgbImage::from_pixel(900, 600, image::Rgb([255, 255, 255]));
        for x in 100..300 {
            for y in 100..200 {
                im.put_pixel(x, y, image::Rgb([255, 0, 0]));
            }
        }
        im.save(&src).unwrap();
        let dst = dir.path().join("b.png");
        thumbnail(&src, &dst).unwrap();
        let t = image::open(&dst).unwrap().to_rgb8();
        assert_eq!((t.width(), t.height()), (420, 280));
        // pure white and pure red survive the rounding to 16 levels exactly
        assert_eq!(t.get_pixel(5, 5).0, [255, 255, 255]);
        assert_eq!(t.get_pixel(90, 70).0, [255, 0, 0]);
    }
}
