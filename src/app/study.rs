//! `seepdem study support-timing FILE`: the study's §3.4 — one scenario with a `[support]` table run with the
//! support switched on at several crack counts (0, 50, 100, 150, never), all from one shared specimen.
//!
//! How: the stages before the first `excavate` stage run once into `OUT/specimen` (with `start_from`, that is just
//! the loaded specimen) and stop there with a checkpoint. Each scheme's folder gets a copy of that checkpoint with
//! the scheme's scenario text (the trigger changed), its time series and VTK frames so far, and runs as a child
//! `seepdem resume` process. The support does nothing before the excavation, so the shared prefix is the same for
//! every scheme, and a resumed run is bit-identical to an uninterrupted one for any thread count
//! (`seepdem verify determinism`): each scheme's final state (`state_hash`) equals a single
//! `seepdem run OUT/<scheme>/scenario.toml`. The schemes run side by side, `--jobs` at a time (default: as many as
//! the cores allow), each with its share of the threads.
//!
//! `seepdem study support-search FILE` (`support_search`) runs the same machinery round by round: the triggers
//! a bracketing search (`crate::search`) asks for, side by side, until the trigger minimising an objective of the
//! final state (cracks, R_d/R0, inflow, convergence) is bracketed or the run cap is spent.

use crate::app::run::{self, Outcome, RunOptions};
use crate::app::scenario::Scenario;
use crate::app::support::Trigger;
use crate::dem::math::D2;
use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub struct StudyOptions {
    pub out: PathBuf,
    pub triggers: Vec<Trigger>,
    /// Cores to use in all.
    pub threads: usize,
    /// Schemes run at once (default: min(schemes, threads)).
    pub jobs: Option<usize>,
    pub quiet: bool,
    /// The seepdem program the schemes run with.
    pub exe: PathBuf,
}

pub const DEFAULT_TRIGGERS: [Trigger; 5] = [
    Trigger::At(0),
    Trigger::At(50),
    Trigger::At(100),
    Trigger::At(150),
    Trigger::Never,
];

/// The folder name of a scheme.
pub fn scheme_name(t: Trigger) -> String {
    match t {
        Trigger::At(n) => format!("support-{n}"),
        Trigger::Never => "never".into(),
    }
}

/// One row of the results table.
#[derive(Clone, Debug, Serialize)]
pub struct SchemeRow {
    pub scheme: String,
    pub trigger_cracks: Trigger,
    pub switched_on_at_cycle: Option<u64>,
    /// Cycles from the excavation to the switch.
    pub switched_on_after_cycles: Option<u64>,
    pub cycles_after_excavation: u64,
    /// Cracks since excavation at the end.
    pub cracks_tensile: u64,
    pub cracks_shear: u64,
    pub cracks_total: u64,
    /// R_d/R0: the radius holding 95 % of the cracks since excavation over R0.
    pub damage_radius_ratio: Option<f64>,
    pub convergence_m: Option<f64>,
    /// Tunnel inflow at the last exchange (m³/s per metre).
    pub tunnel_inflow_m3_per_s: Option<f64>,
    pub monitor_max_head_m: Option<f64>,
    pub monitor_final_head_m: Option<f64>,
    pub monitor_head_drop_cycle: Option<u64>,
    pub supported_particles: Option<usize>,
    pub state_hash: String,
    pub wall_clock_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct StudyReport {
    pub scenario: String,
    pub schemes: Vec<SchemeRow>,
    pub specimen_s: f64,
    pub schemes_s: f64,
    pub figures_s: f64,
    pub total_s: f64,
    pub jobs: usize,
    pub threads_per_scheme: usize,
    pub excavation_cycle: u64,
}

/// Set `support.trigger_cracks` in a scenario's text (comments are not kept; keys and values are).
pub fn with_trigger(text: &str, t: Trigger) -> Result<String> {
    let mut v: toml::Table = text.parse().context("reading the scenario as TOML")?;
    let sup = v
        .entry("support")
        .or_insert_with(|| toml::Value::Table(Default::default()));
    let Some(tab) = sup.as_table_mut() else {
        bail!("`support` is not a table")
    };
    tab.insert(
        "trigger_cracks".into(),
        match t {
            Trigger::At(n) => toml::Value::Integer(n as i64),
            Trigger::Never => toml::Value::String("never".into()),
        },
    );
    Ok(format!(
        "# a scheme of a `seepdem study`: the study's scenario with support.trigger_cracks = {t}\n{}",
        toml::to_string(&v)?
    ))
}

/// The shared specimen of a study: the stages before the first `excavate` stage, run once into `OUT/specimen`.
pub struct Specimen {
    /// The scenario's text and its name (the file as given).
    pub text: String,
    pub name: String,
    pub dir: PathBuf,
    /// The cycle at which the excavation stage starts, and the cracks (tensile, shear) made before it.
    pub excavation_cycle: u64,
    pub broken0: [u64; 2],
    pub seconds: f64,
}

/// Run the stages before the first `excavate` stage of `file` once into `out/specimen` (the scenario must have a
/// `[support]` table; `study` names the study in messages).
pub fn make_specimen(file: &Path, out: &Path, threads: usize, quiet: bool, study: &str) -> Result<Specimen> {
    let text = std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let name = file.display().to_string();
    let sc = Scenario::parse(&text, &name)?;
    if sc.support.is_none() {
        return Err(sc
            .err(
                &name,
                "support",
                format!("`study {study}` varies [support] trigger_cracks: the scenario needs a [support] table"),
            )
            .into());
    }
    let exc = sc
        .stages
        .iter()
        .find(|s| s.excavate.is_some())
        .map(|s| s.name.clone())
        .expect("validated: [support] needs an excavate stage");
    std::fs::create_dir_all(out)?;
    let t0 = Instant::now();
    let dir = out.join("specimen");
    let so = RunOptions {
        out: dir.clone(),
        quiet,
        stop_at: None,
        threads,
        stop_before_stage: Some(exc.clone()),
    };
    match run::run_file(file, &so)? {
        Outcome::Interrupted { .. } => {}
        Outcome::Finished(_) => bail!("the scenario ended before its excavation stage `{exc}`"),
    }
    let seconds = t0.elapsed().as_secs_f64();
    let base: crate::app::checkpoint::Saved<D2> = run::read_checkpoint(&dir.join(run::CHECKPOINT))?;
    Ok(Specimen {
        text,
        name,
        dir,
        excavation_cycle: base.world.cycle,
        broken0: base.world.broken,
        seconds,
    })
}

/// Threads for the next scheme to start: the idle ones (`total` − `in_use`) shared among the schemes that can
/// still start side by side — the free job slots, or the schemes left if fewer. At least one.
pub fn thread_share(total: usize, in_use: usize, free_slots: usize, left: usize) -> usize {
    (total.saturating_sub(in_use) / free_slots.min(left).max(1)).max(1)
}

/// How `threads` cores are shared among `n` schemes run side by side: (schemes at once, threads each).
pub fn share(threads: usize, jobs: Option<usize>, n: usize) -> (usize, usize) {
    let n = n.max(1);
    let jobs = jobs.unwrap_or(threads.min(n)).clamp(1, n);
    (jobs, (threads / jobs).max(1))
}

impl Specimen {
    /// Run one scheme per trigger from the specimen, each in its folder `out/<scheme_name>` (replaced if there)
    /// as a child `seepdem resume` process, `jobs` at a time with `per` threads each; the rows in the order of
    /// `triggers`, with each scheme's wall-clock seconds. When fewer schemes are left than job slots (the last
    /// of five on two cores), a scheme gets the idle threads too: `jobs × per` threads are shared among the
    /// schemes running at once. The results do not depend on the thread count.
    pub fn run_schemes(
        &self,
        out: &Path,
        triggers: &[Trigger],
        jobs: usize,
        per: usize,
        exe: &Path,
        quiet: bool,
    ) -> Result<Vec<SchemeRow>> {
        // one folder per scheme, started from a copy of the specimen's checkpoint
        let mut dirs = vec![];
        for &t in triggers {
            let dir = out.join(scheme_name(t));
            if dir.exists() {
                std::fs::remove_dir_all(&dir)?;
            }
            std::fs::create_dir_all(&dir)?;
            let stext = with_trigger(&self.text, t)?;
            let sfile = dir.join("scenario.toml");
            std::fs::write(&sfile, &stext)?;
            Scenario::parse(&stext, &sfile.display().to_string())?;
            let mut cp: crate::app::checkpoint::Saved<D2> = run::read_checkpoint(&self.dir.join(run::CHECKPOINT))?;
            cp.scenario_file = sfile.display().to_string();
            cp.scenario_text = stext;
            crate::app::checkpoint::write_saved(&cp, &dir)?;
            std::fs::copy(self.dir.join("timeseries.csv"), dir.join("timeseries.csv"))?;
            copy_dir(&self.dir.join("vtk"), &dir.join("vtk"))?;
            dirs.push(dir);
        }
        // the schemes side by side, child `seepdem resume` processes
        let names: Vec<String> = triggers.iter().map(|t| scheme_name(*t)).collect();
        let results = run_side_by_side(&names, jobs, per, quiet, |k, threads| run_child(exe, &dirs[k], threads));
        let mut rows = vec![];
        for (k, r) in results.into_iter().enumerate() {
            let secs = r.map_err(|e| e.context(format!("scheme {}", scheme_name(triggers[k]))))?;
            let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dirs[k].join("summary.json"))?)?;
            rows.push(row_of(&s, triggers[k], self.excavation_cycle, self.broken0, secs));
        }
        Ok(rows)
    }
}

pub fn support_timing(file: &Path, opts: &StudyOptions) -> Result<StudyReport> {
    let t_all = Instant::now();
    if opts.triggers.is_empty() {
        bail!("no schemes: give at least one trigger");
    }
    // 1. the shared specimen: the stages before the excavation, once
    let sp = make_specimen(file, &opts.out, opts.threads, opts.quiet, "support-timing")?;
    let exc_cycle = sp.excavation_cycle;
    if !opts.quiet {
        coupling::outln!(
            "study support-timing: specimen to cycle {exc_cycle} in {:.1} s ({}); schemes: {}",
            sp.seconds,
            sp.dir.display(),
            opts.triggers
                .iter()
                .map(|t| scheme_name(*t))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    // 2. the schemes side by side
    let (jobs, per) = share(opts.threads, opts.jobs, opts.triggers.len());
    let t1 = Instant::now();
    let rows = sp.run_schemes(&opts.out, &opts.triggers, jobs, per, &opts.exe, opts.quiet)?;
    let schemes_s = t1.elapsed().as_secs_f64();
    let dirs: Vec<PathBuf> = opts.triggers.iter().map(|t| opts.out.join(scheme_name(*t))).collect();
    // 3. the table and the figures
    let t2 = Instant::now();
    let mut series = vec![];
    for dir in &dirs {
        series.push(read_series(&dir.join("timeseries.csv"), exc_cycle)?);
    }
    let fig = opts.out.join("figures");
    std::fs::create_dir_all(&fig)?;
    let names: Vec<String> = rows.iter().map(|r| label(r.trigger_cracks)).collect();
    let marks: Vec<Option<u64>> = rows.iter().map(|r| r.switched_on_after_cycles).collect();
    line_figure(
        &series.iter().map(|s| s.head.clone()).collect::<Vec<_>>(),
        &names,
        &marks,
        "Monitor head against cycles since excavation",
        "head (m)",
        &fig.join("head_vs_cycles.png"),
    )?;
    line_figure(
        &series.iter().map(|s| s.cracks.clone()).collect::<Vec<_>>(),
        &names,
        &marks,
        "Cracks against cycles since excavation",
        "cracks since excavation",
        &fig.join("cracks_vs_cycles.png"),
    )?;
    side_by_side(&dirs, &names, "crack_map.png", &fig.join("crack_maps.png"))?;
    side_by_side(&dirs, &names, "head_map.png", &fig.join("head_maps.png"))?;
    write_table(&rows, &opts.out)?;
    let figures_s = t2.elapsed().as_secs_f64();
    let report = StudyReport {
        scenario: sp.name,
        schemes: rows,
        specimen_s: sp.seconds,
        schemes_s,
        figures_s,
        total_s: t_all.elapsed().as_secs_f64(),
        jobs,
        threads_per_scheme: per,
        excavation_cycle: exc_cycle,
    };
    crate::app::output::write_json(&opts.out.join("study.json"), &report)?;
    Ok(report)
}

/// Run `n = names.len()` jobs side by side, `jobs` at a time with `per` threads each: `run(k, threads)` for
/// job k. When fewer jobs are left than slots (the last of five on two cores), a job gets the idle threads too:
/// `jobs × per` threads are shared among the jobs running at once. Each job's wall-clock seconds, or its error,
/// in job order.
pub fn run_side_by_side(
    names: &[String],
    jobs: usize,
    per: usize,
    quiet: bool,
    run: impl Fn(usize, usize) -> Result<()> + Sync,
) -> Vec<Result<f64>> {
    let n = names.len();
    let jobs = jobs.clamp(1, n.max(1));
    let total = jobs * per;
    // (next job to start, threads in use, jobs running)
    let pool = std::sync::Mutex::new((0usize, 0usize, 0usize));
    let results: Vec<std::sync::Mutex<Option<Result<f64>>>> = (0..n).map(|_| Default::default()).collect();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let (k, threads) = {
                    let mut p = pool.lock().unwrap();
                    let k = p.0;
                    if k >= n {
                        break;
                    }
                    let threads = thread_share(total, p.1, jobs - p.2, n - k);
                    *p = (k + 1, p.1 + threads, p.2 + 1);
                    (k, threads)
                };
                let t = Instant::now();
                let r = run(k, threads).map(|_| t.elapsed().as_secs_f64());
                {
                    let mut p = pool.lock().unwrap();
                    p.1 -= threads;
                    p.2 -= 1;
                }
                if !quiet {
                    match &r {
                        Ok(s) => coupling::outln!("  {} finished in {s:.1} s", names[k]),
                        Err(e) => coupling::outln!("  {} failed: {e:#}", names[k]),
                    }
                }
                *results[k].lock().unwrap() = Some(r);
            });
        }
    });
    results
        .into_iter()
        .enumerate()
        .map(|(k, r)| {
            r.into_inner()
                .unwrap()
                .unwrap_or_else(|| Err(anyhow::anyhow!("{} did not run", names[k])))
        })
        .collect()
}

pub(crate) fn run_child(exe: &Path, dir: &Path, threads: usize) -> Result<()> {
    let log = std::fs::File::create(dir.join("log.txt"))?;
    let st = std::process::Command::new(exe)
        .arg("resume")
        .arg(dir)
        .arg("--threads")
        .arg(threads.to_string())
        .arg("--quiet")
        .stdout(log.try_clone()?)
        .stderr(log)
        .status()
        .with_context(|| format!("starting {}", exe.display()))?;
    if !st.success() {
        bail!("`seepdem resume {}` failed ({st}); see its log.txt", dir.display());
    }
    Ok(())
}

fn copy_dir(from: &Path, to: &Path) -> Result<()> {
    if !from.is_dir() {
        return Ok(());
    }
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        if e.file_type()?.is_file() {
            std::fs::copy(e.path(), to.join(e.file_name()))?;
        }
    }
    Ok(())
}

fn label(t: Trigger) -> String {
    match t {
        Trigger::At(n) => format!("support at {n} cracks"),
        Trigger::Never => "no support".into(),
    }
}

/// A scheme's curves from its time series, from the excavation on: (cycles since excavation, value).
pub(crate) struct Series {
    pub head: Vec<(f64, f64)>,
    pub cracks: Vec<(f64, f64)>,
}

pub(crate) fn read_series(path: &Path, exc: u64) -> Result<Series> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n);
    let (ct, cs) = (col("cracks_tensile"), col("cracks_shear"));
    let ch = col("monitor1_head_m");
    let mut out = Series {
        head: vec![],
        cracks: vec![],
    };
    let mut base = None;
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        let Some(c) = v.first().and_then(|c| c.parse::<u64>().ok()) else {
            continue;
        };
        if c < exc {
            continue;
        }
        let num = |k: Option<usize>| k.and_then(|k| v.get(k)).and_then(|x| x.parse::<f64>().ok());
        let x = (c - exc) as f64;
        if let (Some(t), Some(s)) = (num(ct), num(cs)) {
            let b = *base.get_or_insert(t + s);
            out.cracks.push((x, t + s - b));
        }
        if let Some(h) = num(ch) {
            out.head.push((x, h));
        }
    }
    Ok(out)
}

fn row_of(s: &serde_json::Value, t: Trigger, exc: u64, broken0: [u64; 2], secs: f64) -> SchemeRow {
    let u = |v: &serde_json::Value| v.as_u64();
    let f = |v: &serde_json::Value| v.as_f64();
    let tun = &s["tunnel"];
    let fluid = &s["fluid"];
    let inflow = fluid["columns"].as_array().and_then(|cols| {
        let k = cols.iter().position(|c| c == "tunnel_inflow_m3_per_s")?;
        crate::app::output::json_number(&fluid["last"][k])
    });
    let mon = &s["monitors"][0];
    let (nt, ns) = (
        u(&s["cracks_tensile"]).unwrap_or(0).saturating_sub(broken0[0]),
        u(&s["cracks_shear"]).unwrap_or(0).saturating_sub(broken0[1]),
    );
    let on = u(&s["support"]["switched_on_at_cycle"]);
    SchemeRow {
        scheme: scheme_name(t),
        trigger_cracks: t,
        switched_on_at_cycle: on,
        switched_on_after_cycles: on.map(|c| c - exc),
        cycles_after_excavation: u(&s["cycles"]).unwrap_or(exc) - exc,
        cracks_tensile: nt,
        cracks_shear: ns,
        cracks_total: nt + ns,
        damage_radius_ratio: f(&tun["damage_zone"]["damage_radius_ratio"]),
        convergence_m: f(&tun["convergence_m"]),
        tunnel_inflow_m3_per_s: inflow,
        monitor_max_head_m: f(&mon["max_head_m"]),
        monitor_final_head_m: f(&mon["last_head_m"]),
        monitor_head_drop_cycle: u(&mon["head_drop_cycle"]),
        supported_particles: s["support"]["supported_particles"].as_u64().map(|n| n as usize),
        state_hash: s["state_hash"].as_str().unwrap_or_default().to_string(),
        wall_clock_s: secs,
    }
}

fn opt<T: std::fmt::Display>(v: &Option<T>) -> String {
    v.as_ref().map(|x| x.to_string()).unwrap_or_default()
}

fn optf(v: &Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$e}")).unwrap_or_default()
}

const TABLE_HEAD: [&str; 13] = [
    "scheme",
    "trigger_cracks",
    "switched_on_at_cycle",
    "cracks_tensile",
    "cracks_shear",
    "cracks_total",
    "damage_radius_ratio",
    "tunnel_inflow_m3_per_s",
    "monitor_max_head_m",
    "monitor_final_head_m",
    "monitor_head_drop_cycle",
    "state_hash",
    "wall_clock_s",
];

fn cells(r: &SchemeRow) -> Vec<String> {
    vec![
        r.scheme.clone(),
        r.trigger_cracks.to_string(),
        opt(&r.switched_on_at_cycle),
        r.cracks_tensile.to_string(),
        r.cracks_shear.to_string(),
        r.cracks_total.to_string(),
        r.damage_radius_ratio.map(|x| format!("{x:.3}")).unwrap_or_default(),
        optf(&r.tunnel_inflow_m3_per_s, 4),
        r.monitor_max_head_m.map(|x| format!("{x:.3}")).unwrap_or_default(),
        r.monitor_final_head_m.map(|x| format!("{x:.3}")).unwrap_or_default(),
        opt(&r.monitor_head_drop_cycle),
        r.state_hash.clone(),
        format!("{:.1}", r.wall_clock_s),
    ]
}

/// `support_timing.csv`, `.json` and `.md`: one row per scheme (cracks since excavation).
fn write_table(rows: &[SchemeRow], out: &Path) -> Result<()> {
    let mut csv = TABLE_HEAD.join(",") + "\n";
    let mut md = format!(
        "| {} |\n|{}\n",
        TABLE_HEAD.join(" | "),
        " --- |".repeat(TABLE_HEAD.len())
    );
    for r in rows {
        let c = cells(r);
        csv += &(c.join(",") + "\n");
        md += &format!("| {} |\n", c.join(" | "));
    }
    md += "\nCracks are those since excavation; R_d/R0 holds 95 % of them; the inflow and the final head are the \
           last exchange's; the head drop is the first exchange after the monitor head's maximum where it is below \
           `monitor.drop_fraction` of it.\n";
    crate::app::output::write_atomic(&out.join("support_timing.csv"), csv.as_bytes())?;
    crate::app::output::write_atomic(&out.join("support_timing.md"), md.as_bytes())?;
    crate::app::output::write_json(&out.join("support_timing.json"), rows)?;
    Ok(())
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(0, 0, 0),
    RGBColor(148, 103, 189),
];

fn pe<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing a figure: {e:?}")
}

/// One curve per scheme (Figs. 13 and 14 style); a dot where each scheme's support switched on.
pub(crate) fn line_figure(
    curves: &[Vec<(f64, f64)>],
    names: &[String],
    marks: &[Option<u64>],
    title: &str,
    ylabel: &str,
    path: &Path,
) -> Result<()> {
    crate::app::figures::register_font();
    let root = BitMapBackend::new(path, (1000, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let xmax = curves.iter().flatten().map(|p| p.0).fold(1.0, f64::max);
    let ymax = curves.iter().flatten().map(|p| p.1).fold(0.0, f64::max);
    let ymin = curves.iter().flatten().map(|p| p.1).fold(0.0, f64::min);
    let pad = 0.05 * (ymax - ymin).max(1e-12);
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..xmax, ymin..ymax + pad)
        .map_err(pe)?;
    c.configure_mesh()
        .x_desc("cycles since excavation")
        .y_desc(ylabel)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(pe)?;
    for (k, (pts, name)) in curves.iter().zip(names).enumerate() {
        let col = COLORS[k % COLORS.len()];
        c.draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))
            .map_err(pe)?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        if let Some(on) = marks.get(k).copied().flatten() {
            let x = on as f64;
            if let Some(p) = pts.iter().min_by(|a, b| (a.0 - x).abs().total_cmp(&(b.0 - x).abs())) {
                c.draw_series(std::iter::once(Circle::new((x, p.1), 6, col.filled())))
                    .map_err(pe)?;
            }
        }
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(pe)?;
    root.present().map_err(pe)?;
    Ok(())
}

/// The schemes' PNG maps of one kind side by side (Fig. 12 style), each under its scheme's name.
pub(crate) fn side_by_side(dirs: &[PathBuf], names: &[String], file: &str, path: &Path) -> Result<()> {
    let imgs: Vec<image::RgbImage> = dirs
        .iter()
        .filter_map(|d| image::open(d.join("figures").join(file)).ok())
        .map(|i| i.to_rgb8())
        .collect();
    if imgs.len() != dirs.len() {
        return Ok(()); // a scheme without this map (no fluid: no head map)
    }
    let (w, h) = (
        imgs.iter().map(|i| i.width()).max().unwrap_or(1),
        imgs.iter().map(|i| i.height()).max().unwrap_or(1),
    );
    let strip = 40u32;
    let (tw, th) = (w * imgs.len() as u32, h + strip);
    let mut buf = vec![255u8; (tw * th * 3) as usize];
    for (k, img) in imgs.iter().enumerate() {
        for (x, y, p) in img.enumerate_pixels() {
            let (gx, gy) = (k as u32 * w + x, strip + y);
            let o = ((gy * tw + gx) * 3) as usize;
            buf[o..o + 3].copy_from_slice(&p.0);
        }
    }
    {
        crate::app::figures::register_font();
        let root = BitMapBackend::with_buffer(&mut buf, (tw, th)).into_drawing_area();
        for (k, n) in names.iter().enumerate() {
            root.draw_text(
                n,
                &("sans-serif", 26).into_font().color(&BLACK),
                (k as i32 * w as i32 + 20, 8),
            )
            .map_err(pe)?;
        }
        root.present().map_err(pe)?;
    }
    image::save_buffer(path, &buf, tw, th, image::ColorType::Rgb8)?;
    Ok(())
}

/// What `study support-search` minimises, read from a scheme's final state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Final cracks since excavation (count).
    Cracks,
    /// R_d/R0 (dimensionless).
    DamageRadius,
    /// Tunnel inflow at the last exchange (m³/s per metre).
    Inflow,
    /// Wall convergence: mean inward radial displacement of the surface particles since excavation (m).
    Convergence,
}

impl std::str::FromStr for Objective {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "cracks" => Objective::Cracks,
            "damage_radius" | "damage-radius" => Objective::DamageRadius,
            "inflow" => Objective::Inflow,
            "convergence" => Objective::Convergence,
            _ => {
                return Err(format!(
                    "unknown objective `{s}`: cracks, damage_radius, inflow or convergence"
                ))
            }
        })
    }
}

impl Objective {
    pub fn name(self) -> &'static str {
        match self {
            Objective::Cracks => "cracks",
            Objective::DamageRadius => "damage_radius",
            Objective::Inflow => "inflow",
            Objective::Convergence => "convergence",
        }
    }
    pub fn unit(self) -> &'static str {
        match self {
            Objective::Cracks => "cracks since excavation",
            Objective::DamageRadius => "R_d/R0",
            Objective::Inflow => "m³/s per metre",
            Objective::Convergence => "m",
        }
    }
    /// The value of a scheme (None: the run does not report it, e.g. inflow without `[fluid]`).
    pub fn of(self, r: &SchemeRow) -> Option<f64> {
        match self {
            Objective::Cracks => Some(r.cracks_total as f64),
            Objective::DamageRadius => r.damage_radius_ratio,
            Objective::Inflow => r.tunnel_inflow_m3_per_s,
            Objective::Convergence => r.convergence_m,
        }
    }
}

pub struct SearchStudyOptions {
    pub out: PathBuf,
    pub objective: Objective,
    /// The triggers searched (default: 0 to the unsupported run's final cracks since excavation).
    pub range: Option<(u64, u64)>,
    pub tolerance: u64,
    /// Runs in all, "never" and the ends included.
    pub max_runs: usize,
    pub threads: usize,
    /// Schemes at once, and the new triggers per search round (default min(threads, 4)).
    pub jobs: Option<usize>,
    pub quiet: bool,
    pub exe: PathBuf,
}

/// One evaluated scheme, in evaluation order.
#[derive(Clone, Debug, Serialize)]
pub struct SearchRow {
    pub order: usize,
    /// The search round (0: "never" and the range's start, run first when the range is the default one; with
    /// `--range`, "never" runs in round 1).
    pub round: usize,
    pub trigger: Trigger,
    pub scheme: String,
    pub value: f64,
    pub cracks_total: u64,
    pub run_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct SearchReport {
    pub scenario: String,
    pub objective: Objective,
    pub unit: String,
    pub range: (u64, u64),
    pub tolerance: u64,
    pub max_runs: usize,
    /// The best sampled trigger and its value (the smallest value among the integer triggers evaluated).
    pub best_trigger: u64,
    pub best_value: f64,
    /// The final bracket around it.
    pub bracket: (u64, u64),
    pub never_value: f64,
    pub stop: crate::app::support_search::Stop,
    pub runs: usize,
    pub rounds: usize,
    pub jobs: usize,
    pub specimen_s: f64,
    pub search_s: f64,
    pub total_s: f64,
    pub excavation_cycle: u64,
    pub evaluations: Vec<SearchRow>,
}

/// `seepdem study support-search`: the trigger minimising the objective, by a bracketing search
/// (`crate::search`) over the integer triggers, every scheme run from one shared specimen as in `support_timing`.
pub fn support_search(file: &Path, o: &SearchStudyOptions) -> Result<SearchReport> {
    let t_all = Instant::now();
    if o.max_runs < 2 {
        bail!(
            "--max-runs {} is too few: \"never\" and the range's ends need at least 2",
            o.max_runs
        );
    }
    let sp = make_specimen(file, &o.out, o.threads, o.quiet, "support-search")?;
    let jobs = o.jobs.unwrap_or(o.threads.min(4)).max(1);
    if !o.quiet {
        coupling::outln!(
            "study support-search: specimen to cycle {} in {:.1} s ({}); objective {} ({}), {} new trigger(s) a round",
            sp.excavation_cycle,
            sp.seconds,
            sp.dir.display(),
            o.objective.name(),
            o.objective.unit(),
            jobs
        );
    }
    let t1 = Instant::now();
    let ev = SearchEvaluator {
        sp: &sp,
        o,
        jobs,
        rows: std::cell::RefCell::new(Vec::new()),
        round: std::cell::Cell::new(0),
    };
    let (so, res) = run_search(&ev)?;
    let never_value = ev.rows.borrow()[0].value;
    let search_s = t1.elapsed().as_secs_f64();
    let rows = ev.rows.into_inner();
    write_search(&rows, o, res.best, &o.out)?;
    let report = SearchReport {
        scenario: sp.name.clone(),
        objective: o.objective,
        unit: o.objective.unit().into(),
        range: (so.lo, so.hi),
        tolerance: o.tolerance,
        max_runs: o.max_runs,
        best_trigger: res.best,
        best_value: res.best_value,
        bracket: res.bracket,
        never_value,
        stop: res.stop,
        runs: rows.len(),
        rounds: res.rounds,
        jobs,
        specimen_s: sp.seconds,
        search_s,
        total_s: t_all.elapsed().as_secs_f64(),
        excavation_cycle: sp.excavation_cycle,
        evaluations: rows,
    };
    crate::app::output::write_json(&o.out.join("search.json"), &report)?;
    Ok(report)
}

/// The support search's evaluations: the shared specimen, the options, the job slots, every row evaluated so far
/// and the current round.
struct SearchEvaluator<'a> {
    sp: &'a Specimen,
    o: &'a SearchStudyOptions,
    jobs: usize,
    rows: std::cell::RefCell<Vec<SearchRow>>,
    round: std::cell::Cell<usize>,
}

impl SearchEvaluator<'_> {
    /// Evaluate a batch of triggers side by side; their values, in order.
    fn evaluate(&self, ts: &[Trigger]) -> Result<Vec<f64>> {
        let o = self.o;
        let (j, per) = share(o.threads, Some(self.jobs), ts.len());
        if !o.quiet {
            coupling::outln!(
                "  round {}: {}",
                self.round.get(),
                ts.iter().map(|t| t.to_string()).collect::<Vec<_>>().join(", ")
            );
        }
        let got = self.sp.run_schemes(&o.out, ts, j, per, &o.exe, o.quiet)?;
        let mut vals = vec![];
        for r in got {
            let v = o.objective.of(&r).with_context(|| {
                format!(
                    "scheme {}: its run reports no {} (inflow needs a [fluid] table, convergence and damage_radius an excavation)",
                    r.scheme,
                    o.objective.name()
                )
            })?;
            let mut rs = self.rows.borrow_mut();
            let order = rs.len() + 1;
            rs.push(SearchRow {
                order,
                round: self.round.get(),
                trigger: r.trigger_cracks,
                scheme: r.scheme.clone(),
                value: v,
                cracks_total: r.cracks_total,
                run_s: r.wall_clock_s,
            });
            vals.push(v);
        }
        Ok(vals)
    }
}

/// The search itself: its options (the range, from `--range` or from "never"'s crack count) and its result.
fn run_search(
    ev: &SearchEvaluator,
) -> Result<(
    crate::app::support_search::SearchOptions,
    crate::app::support_search::SearchResult,
)> {
    let o = ev.o;
    // "never" is the reference, and the default range's end: without --range it runs first (round 0) with the
    // range's start; with one, in the search's first round
    let lo = o.range.map(|r| r.0).unwrap_or(0);
    let (hi, known) = match o.range {
        Some(r) => (r.1, vec![]),
        None => {
            let v = ev.evaluate(&[Trigger::Never, Trigger::At(lo)])?;
            (ev.rows.borrow()[0].cracks_total, vec![(lo, v[1])])
        }
    };
    let so = crate::app::support_search::SearchOptions {
        lo,
        hi: hi.max(lo),
        tolerance: o.tolerance,
        max_runs: o.max_runs - 1,
        probes: ev.jobs,
    };
    let res = crate::app::support_search::search(&so, &known, |xs| {
        ev.round.set(ev.round.get() + 1);
        let mut ts: Vec<Trigger> = xs.iter().map(|&x| Trigger::At(x)).collect();
        let with_never = ev.rows.borrow().is_empty();
        if with_never {
            ts.insert(0, Trigger::Never);
        }
        let mut v = ev.evaluate(&ts)?;
        if with_never {
            v.remove(0);
        }
        Ok(v)
    })?;
    Ok((so, res))
}

/// An objective value as written: a count as an integer, anything else in full precision, e.g. `3.2e-7`.
pub fn fmt_value(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `search.csv` (evaluation order) and `search.png` (the objective against the trigger, the best marked).
fn write_search(rows: &[SearchRow], o: &SearchStudyOptions, best: u64, out: &Path) -> Result<()> {
    let mut csv = "order,round,trigger,scheme,objective,value,cracks_total,run_s\n".to_string();
    for r in rows {
        csv += &format!(
            "{},{},{},{},{},{},{},{:.2}\n",
            r.order,
            r.round,
            r.trigger,
            r.scheme,
            o.objective.name(),
            fmt_value(r.value),
            r.cracks_total,
            r.run_s
        );
    }
    crate::app::output::write_atomic(&out.join("search.csv"), csv.as_bytes())?;
    search_figure(rows, o.objective, best, &out.join("search.png"))
}

fn search_figure(rows: &[SearchRow], obj: Objective, best: u64, path: &Path) -> Result<()> {
    crate::app::figures::register_font();
    let mut pts: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| match r.trigger {
            Trigger::At(n) => Some((n as f64, r.value)),
            Trigger::Never => None,
        })
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let never = rows.iter().find(|r| r.trigger == Trigger::Never).map(|r| r.value);
    let root = BitMapBackend::new(path, (1000, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let xmax = pts.iter().map(|p| p.0).fold(1.0, f64::max);
    let ys = pts.iter().map(|p| p.1).chain(never);
    let (ymin, ymax) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let pad = 0.08 * (ymax - ymin).max(1e-12 * ymax.abs().max(1.0));
    let mut c = ChartBuilder::on(&root)
        .caption(
            format!("Support search: {} against the trigger", obj.name()),
            ("sans-serif", 22),
        )
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.02 * xmax..1.02 * xmax, ymin - pad..ymax + pad)
        .map_err(pe)?;
    c.configure_mesh()
        .x_desc("support trigger (cracks since excavation)")
        .y_desc(format!("{} ({})", obj.name(), obj.unit()))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(pe)?;
    let blue = COLORS[0];
    c.draw_series(LineSeries::new(pts.clone(), blue.stroke_width(2)))
        .map_err(pe)?
        .label("evaluated triggers")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2)));
    c.draw_series(pts.iter().map(|&p| Circle::new(p, 4, blue.filled())))
        .map_err(pe)?;
    if let Some(v) = never {
        let grey = RGBColor(120, 120, 120);
        c.draw_series(DashedLineSeries::new(
            vec![(-0.02 * xmax, v), (1.02 * xmax, v)],
            8,
            6,
            grey.stroke_width(2),
        ))
        .map_err(pe)?
        .label("no support")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2)));
    }
    if let Some(p) = pts.iter().find(|p| p.0 == best as f64) {
        let red = COLORS[3];
        c.draw_series(std::iter::once(Circle::new(*p, 9, red.stroke_width(3))))
            .map_err(pe)?
            .label(format!("best: trigger {best}, {}", fmt_value(p.1)))
            .legend(move |(x, y)| Circle::new((x + 10, y), 6, red.stroke_width(3)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(pe)?;
    root.present().map_err(pe)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::thread_share;

    /// Five schemes on two cores, two at a time: one thread each while two run side by side, both threads for the
    /// fifth when it starts alone; never more threads than are idle (at least one).
    #[test]
    fn the_last_scheme_gets_the_idle_threads() {
        // first round: nothing running, two slots, five left
        assert_eq!(thread_share(2, 0, 2, 5), 1);
        assert_eq!(thread_share(2, 1, 1, 4), 1);
        // the fifth starts while the fourth still runs: one idle thread
        assert_eq!(thread_share(2, 1, 1, 1), 1);
        // the fifth starts alone
        assert_eq!(thread_share(2, 0, 2, 1), 2);
        // eight threads, three slots, two schemes left: four each
        assert_eq!(thread_share(8, 0, 3, 2), 4);
        // all threads busy (cannot happen with the shares above, but never zero)
        assert_eq!(thread_share(2, 2, 1, 1), 1);
    }
}
