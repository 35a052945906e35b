//! `seepdem study sweep FILE --set KEY=V1,V2 … [--noise KEY=V1,V2]`: one scenario run once per combination of
//! settings, side by side, and a table that sets each run against the study's claims.
//!
//! How: every combination of the `--set` lists (the first key outermost) is a scheme. Its scenario is the file's
//! with those keys set (`scenario::with_settings`), and with `start_from` and `fluid.mesh.path` made absolute
//! (they are read from the working folder, as `seepdem run` reads them), so schemes that start from one
//! specimen share it. Each scheme runs as a child `seepdem run` into `OUT/<scheme>`, `--jobs` at a time with a
//! share of the threads. The sweep is resumable: a scheme whose folder already holds the same scenario and a
//! `summary.json` is taken as it is, one with the same scenario and a checkpoint is resumed, any other is run
//! afresh.
//!
//! `--noise KEY=V1,V2` adds a key whose values should not matter — another packing (`seed` of a specimen made in
//! the run), the tunnel shifted by a few discs (`stage.excavate.excavate.center`) — as the innermost dimension.
//! The spread of a measure over its values, for each combination of the other keys, is the noise floor: a
//! difference between readings counts only where it exceeds that spread (`sweep.md` says so for every claim).
//!
//! The claims (docs/reproduction.md has the study's words for each):
//! - **damage per stress ratio**, per scheme, from the ratio of its excavation stage's servo stresses: 1:1 a
//!   ring to R_d/R0 ≈ 1.2; 1:2 sidewall ("V") zones to ≈ 1.5; 1:3 an "X" at ≈ 60° to ≈ 2.0 (`claim_for_ratio`);
//! - **transient amplifies damage**, where `fluid.mode` is swept: cracks in the zone, transient over steady;
//! - **the unsupported head drop** at the monitor, where there is a fluid and a monitor: cycles from the
//!   excavation to the drop (the study: ≈ 11,000);
//! - **the support ordering**, where `support.trigger_cracks` is swept: the triggers by final cracks in the zone
//!   (the study: 50 and 100 least, 0 more in the end).

use crate::app::scenario::{parse_value, with_settings, Scenario, Setting};
use crate::app::study::{read_series, run_side_by_side, share};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A swept key and its values (`KEY=V1,V2,…`; commas inside brackets or quotes do not split). Keys joined by
/// `+` take the same value together (`stage.in-situ.servo.stress+stage.excavate.servo.stress=[1e6,3e6],…`).
#[derive(Clone, Debug, PartialEq)]
pub struct SweepKey {
    pub key: String,
    pub values: Vec<toml::Value>,
}

impl std::str::FromStr for SweepKey {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (key, list) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected KEY=V1,V2,… e.g. stage.excavate.local_damping=0.7,0.05"))?;
        let key = key.trim();
        if key
            .split('+')
            .any(|k| k.is_empty() || k.split('.').any(|p| p.is_empty()))
        {
            return Err(format!("`{s}`: the key `{key}` has an empty part"));
        }
        let mut values = vec![];
        let (mut depth, mut quote, mut cur) = (0i32, false, String::new());
        for ch in list.chars() {
            match ch {
                '"' => quote = !quote,
                '[' | '{' if !quote => depth += 1,
                ']' | '}' if !quote => depth -= 1,
                ',' if !quote && depth == 0 => {
                    values.push(parse_value(cur.trim()));
                    cur.clear();
                    continue;
                }
                _ => {}
            }
            cur.push(ch);
        }
        if depth != 0 || quote {
            return Err(format!("`{s}`: unbalanced brackets or quotes in the values"));
        }
        values.push(parse_value(cur.trim()));
        if values.iter().any(|v| v.as_str() == Some("")) {
            return Err(format!("`{s}`: an empty value"));
        }
        Ok(Self {
            key: key.to_string(),
            values,
        })
    }
}

pub struct SweepOptions {
    pub out: PathBuf,
    pub keys: Vec<SweepKey>,
    pub noise: Option<SweepKey>,
    pub threads: usize,
    pub jobs: Option<usize>,
    pub quiet: bool,
    pub exe: PathBuf,
}

/// One scheme of a sweep: its settings (the swept keys' values, then the noise key's), folder name.
#[derive(Clone, Debug)]
struct Scheme {
    name: String,
    /// Every key set (a `+`-joined key gives one setting per part).
    settings: Vec<Setting>,
    /// Per swept key (as given, `+`-joined keys as one) its value's text.
    shown: Vec<(String, String)>,
    /// Index of the combination of the swept keys (schemes that differ only in the noise key share it).
    group: usize,
}

/// A value as the tables and folder names show it: strings bare, large and small numbers in exponent form,
/// arrays as `[a, b]`.
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(x) if *x != 0.0 && (x.abs() >= 1e4 || x.abs() < 1e-3) => format!("{x:e}"),
        toml::Value::Array(a) => format!("[{}]", a.iter().map(value_text).collect::<Vec<_>>().join(", ")),
        v => v.to_string(),
    }
}

fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._=+-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect::<String>()
        .trim_matches('_')
        .to_string()
}

/// The schemes: every combination, the first key outermost, the noise key innermost.
fn schemes(keys: &[SweepKey], noise: Option<&SweepKey>) -> Vec<Scheme> {
    let all: Vec<&SweepKey> = keys.iter().chain(noise).collect();
    // short names: the key's last part, or the whole key where two swept keys end alike
    let short: Vec<String> = all
        .iter()
        .map(|k| {
            let first = k.key.split('+').next().unwrap_or(&k.key);
            let last = first.rsplit('.').next().unwrap_or(first);
            let ends = |o: &&&SweepKey| o.key.split('+').next().and_then(|f| f.rsplit('.').next()) == Some(last);
            if all.iter().filter(ends).count() > 1 {
                first.to_string()
            } else {
                last.to_string()
            }
        })
        .collect();
    let mut out = vec![];
    let total: usize = all.iter().map(|k| k.values.len()).product();
    let per_group = noise.map(|n| n.values.len()).unwrap_or(1);
    for idx in 0..total {
        let mut rest = idx;
        let mut picks = vec![0; all.len()];
        for (d, k) in all.iter().enumerate().rev() {
            picks[d] = rest % k.values.len();
            rest /= k.values.len();
        }
        let settings: Vec<Setting> = all
            .iter()
            .zip(&picks)
            .flat_map(|(k, &p)| {
                k.key.split('+').map(move |part| Setting {
                    key: part.to_string(),
                    value: k.values[p].clone(),
                })
            })
            .collect();
        let shown: Vec<(String, String)> = all
            .iter()
            .zip(&picks)
            .map(|(k, &p)| (k.key.clone(), value_text(&k.values[p])))
            .collect();
        let name = shown
            .iter()
            .zip(&short)
            .map(|((_, v), n)| sanitize(&format!("{n}={v}")))
            .collect::<Vec<_>>()
            .join("__");
        out.push(Scheme {
            name: if name.is_empty() { "base".into() } else { name },
            settings,
            shown,
            group: idx / per_group,
        });
    }
    out
}

/// A scenario key read from the working folder, made absolute so that a scheme's folder can hold the file.
fn absolute_paths(text: &str) -> Result<Vec<Setting>> {
    let v: toml::Table = text.parse().context("reading the scenario as TOML")?;
    let cwd = std::env::current_dir()?;
    let mut out = vec![];
    let abs = |p: &str| toml::Value::String(cwd.join(p).display().to_string());
    if let Some(p) = v
        .get("start_from")
        .and_then(|p| p.as_str())
        .filter(|p| Path::new(p).is_relative())
    {
        out.push(Setting {
            key: "start_from".into(),
            value: abs(p),
        });
    }
    if let Some(p) = v
        .get("fluid")
        .and_then(|f| f.get("mesh"))
        .and_then(|m| m.get("path"))
        .and_then(|p| p.as_str())
        .filter(|p| Path::new(p).is_relative())
    {
        out.push(Setting {
            key: "fluid.mesh.path".into(),
            value: abs(p),
        });
    }
    Ok(out)
}

/// One scheme's results, from its summary.json.
#[derive(Clone, Debug, Serialize)]
pub struct SweepRow {
    pub scheme: String,
    /// The swept keys' values, as written in the scheme's scenario (the noise key last, when there is one).
    pub settings: Vec<(String, String)>,
    pub group: usize,
    /// The excavation stage's servo stresses (Pa, compression positive) and their ratio major/minor.
    pub stresses_pa: Vec<f64>,
    pub stress_ratio: Option<f64>,
    pub cracks_before_excavation: u64,
    pub cracks_since_excavation: u64,
    pub cracks_in_zone: u64,
    pub tensile_in_zone: u64,
    pub shear_in_zone: u64,
    pub zone_radius_ratio: Option<f64>,
    pub damage_radius_ratio: Option<f64>,
    pub damage_radius_ratio_all: Option<f64>,
    pub connected_cracks: Option<u64>,
    pub connected_radius_ratio: Option<f64>,
    pub boundary_layer_cracks: Option<u64>,
    pub shape: String,
    pub localisation_angle_deg: Option<f64>,
    pub convergence_m: Option<f64>,
    pub monitor_max_head_m: Option<f64>,
    pub monitor_final_head_m: Option<f64>,
    /// Cycles from the excavation to the monitor-head drop (below `drop_fraction` × its maximum).
    pub head_drop_after_cycles: Option<u64>,
    pub support_on_after_cycles: Option<u64>,
    /// The last exchange's tunnel inflow (m³/s per metre), most damaged cell's D and its exp(βD).
    pub tunnel_inflow_m3_per_s: Option<f64>,
    pub damage_max: Option<f64>,
    pub permeability_gain_max: Option<f64>,
    pub excavated_at_cycle: Option<u64>,
    pub cycles: u64,
    pub state_hash: String,
    pub wall_clock_s: f64,
}

/// The study's claim for a stress ratio (major over minor): the pattern, R_d/R0, and the lobe angle (1:3).
pub fn claim_for_ratio(ratio: f64) -> Option<(&'static str, f64, Option<f64>, &'static str)> {
    if (ratio - 1.0).abs() < 0.25 {
        Some((
            "ring",
            1.2,
            None,
            "1:1: a roughly uniform ring, R_d/R0 ≈ 1.2, no localisation angle",
        ))
    } else if (ratio - 2.0).abs() < 0.5 {
        Some((
            "sidewalls",
            1.5,
            None,
            "1:2: V-shaped zones at the sidewalls, R_d/R0 ≈ 1.5",
        ))
    } else if (ratio - 3.0).abs() < 0.5 {
        Some((
            "X",
            2.0,
            Some(60.0),
            "1:3: an X-shaped zone, bands at ≈ 60°, R_d/R0 ≈ 2.0",
        ))
    } else {
        None
    }
}

fn row_of(s: &serde_json::Value, sc: &Scenario, scheme: &Scheme, secs: f64) -> SweepRow {
    let u = |v: &serde_json::Value| v.as_u64();
    let f = |v: &serde_json::Value| v.as_f64();
    let t = &s["tunnel"];
    let z = &t["damage_zone"];
    let exc = u(&t["excavated_at_cycle"]);
    let stresses = sc
        .stages
        .iter()
        .find(|st| st.excavate.is_some())
        .and_then(|st| st.servo.as_ref())
        .map(|sv| sv.stress.clone())
        .unwrap_or_default();
    let (smax, smin) = (
        stresses.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        stresses.iter().copied().fold(f64::INFINITY, f64::min),
    );
    let since = u(&z["cracks"]).unwrap_or(0);
    let total = u(&s["cracks_total"]).unwrap_or(0);
    let mon = &s["monitors"][0];
    SweepRow {
        scheme: scheme.name.clone(),
        settings: scheme.shown.clone(),
        group: scheme.group,
        stress_ratio: (smin > 0.0 && smax.is_finite()).then(|| smax / smin),
        stresses_pa: stresses,
        cracks_before_excavation: total.saturating_sub(since),
        cracks_since_excavation: since,
        cracks_in_zone: u(&z["cracks_in_zone"]).unwrap_or(0),
        tensile_in_zone: u(&z["tensile_in_zone"]).unwrap_or(0),
        shear_in_zone: u(&z["shear_in_zone"]).unwrap_or(0),
        zone_radius_ratio: f(&z["zone_radius_ratio"]),
        damage_radius_ratio: f(&z["damage_radius_ratio"]),
        damage_radius_ratio_all: f(&z["damage_radius_ratio_all"]),
        connected_cracks: u(&z["connected_cracks"]),
        connected_radius_ratio: f(&z["connected_radius_ratio"]),
        boundary_layer_cracks: u(&z["boundary_layer_cracks"]),
        shape: z["shape"].as_str().unwrap_or("").to_string(),
        localisation_angle_deg: f(&z["localisation_angle_deg"]),
        convergence_m: f(&t["convergence_m"]),
        monitor_max_head_m: f(&mon["max_head_m"]),
        monitor_final_head_m: f(&mon["last_head_m"]),
        head_drop_after_cycles: u(&mon["head_drop_cycle"]).zip(exc).map(|(c, e)| c.saturating_sub(e)),
        support_on_after_cycles: u(&s["support"]["switched_on_at_cycle"])
            .zip(exc)
            .map(|(c, e)| c.saturating_sub(e)),
        tunnel_inflow_m3_per_s: fluid_last(s, "tunnel_inflow_m3_per_s"),
        damage_max: fluid_last(s, "damage_max"),
        permeability_gain_max: fluid_last(s, "permeability_gain_max"),
        excavated_at_cycle: exc,
        cycles: u(&s["cycles"]).unwrap_or(0),
        state_hash: s["state_hash"].as_str().unwrap_or_default().to_string(),
        wall_clock_s: secs,
    }
}

/// A cell of the summary's last fluid exchange by its column name (`None` without a fluid or before it starts).
fn fluid_last(s: &serde_json::Value, column: &str) -> Option<f64> {
    let f = &s["fluid"];
    let k = f["columns"]
        .as_array()?
        .iter()
        .position(|c| c.as_str() == Some(column))?;
    crate::app::output::json_number(&f["last"][k])
}

#[derive(Serialize)]
pub struct SweepReport {
    pub scenario: String,
    pub keys: Vec<String>,
    pub noise_key: Option<String>,
    pub rows: Vec<SweepRow>,
    /// Per group of schemes that differ only in the noise key: the spread (max − min) of the cracks in the
    /// zone and of R_d/R0 over the noise values.
    pub noise_floor: Vec<NoiseFloor>,
    pub jobs: usize,
    pub threads_per_scheme: usize,
    pub total_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct NoiseFloor {
    pub group: usize,
    pub cracks_in_zone_spread: u64,
    pub damage_radius_spread: f64,
}

/// Run the sweep.
pub fn sweep(file: &Path, o: &SweepOptions) -> Result<SweepReport> {
    let t0 = Instant::now();
    let text = std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let name = file.display().to_string();
    if o.keys.is_empty() && o.noise.is_none() {
        bail!("nothing to sweep: give at least one --set KEY=V1,V2");
    }
    let fixed = absolute_paths(&text)?;
    let list = schemes(&o.keys, o.noise.as_ref());
    let (texts, parsed) = scheme_scenarios(&text, &name, &fixed, &list)?;
    std::fs::create_dir_all(&o.out)?;
    let todo = prepare_schemes(&o.out, &list, &texts)?;
    if !o.quiet {
        say_schemes(&list, &todo);
    }
    let (jobs, per) = share(o.threads, o.jobs, todo.len().max(1));
    let names: Vec<String> = todo.iter().map(|&(k, _)| list[k].name.clone()).collect();
    let results = run_side_by_side(&names, jobs, per, o.quiet, |j, threads| {
        let (k, resume) = todo[j];
        run_scheme(&o.exe, &o.out.join(&list[k].name), resume, threads)
    });
    let mut secs = vec![None; list.len()];
    for (j, r) in results.into_iter().enumerate() {
        let k = todo[j].0;
        secs[k] = Some(r.map_err(|e| e.context(format!("scheme {}", list[k].name)))?);
    }
    let rows = read_rows(&o.out, &list, &parsed, &secs)?;
    let noise_floor = noise_floors(&rows, o.noise.is_some());
    figures(&o.out, &list, &rows)?;
    let report = SweepReport {
        scenario: name,
        keys: o.keys.iter().map(|k| k.key.clone()).collect(),
        noise_key: o.noise.as_ref().map(|k| k.key.clone()),
        rows,
        noise_floor,
        jobs,
        threads_per_scheme: per,
        total_s: t0.elapsed().as_secs_f64(),
    };
    crate::app::output::write_json(&o.out.join("sweep.json"), &report)?;
    crate::app::output::write_atomic(&o.out.join("sweep.csv"), csv(&report).as_bytes())?;
    crate::app::output::write_atomic(&o.out.join("sweep.md"), markdown(&report).as_bytes())?;
    Ok(report)
}

/// Every scheme's scenario text and parsed scenario, validated before anything runs (each needs an excavate
/// stage).
fn scheme_scenarios(
    text: &str,
    name: &str,
    fixed: &[Setting],
    list: &[Scheme],
) -> Result<(Vec<String>, Vec<Scenario>)> {
    let mut texts = vec![];
    let mut parsed = vec![];
    for s in list {
        let mut sets = fixed.to_vec();
        sets.extend(s.settings.iter().cloned());
        let t = with_settings(text, name, &sets)?;
        let sc = Scenario::parse(&t, &format!("{name} (scheme {})", s.name))?;
        if !sc.stages.iter().any(|st| st.excavate.is_some()) {
            return Err(sc
                .err(
                    name,
                    "stage",
                    "a sweep compares damage zones: the scenario needs an excavate stage",
                )
                .into());
        }
        texts.push(t);
        parsed.push(sc);
    }
    Ok((texts, parsed))
}

/// What each scheme needs: nothing (done: the same scenario, finished), a resume (the same scenario with a
/// checkpoint), or a fresh run (its folder emptied and its scenario written); the (scheme, resume) pairs to run.
fn prepare_schemes(out: &Path, list: &[Scheme], texts: &[String]) -> Result<Vec<(usize, bool)>> {
    let mut todo = vec![];
    for (k, s) in list.iter().enumerate() {
        let dir = out.join(&s.name);
        let same = std::fs::read_to_string(dir.join("scenario.toml")).ok().as_deref() == Some(texts[k].as_str());
        let done = same && dir.join("summary.json").is_file() && {
            let sum: Option<serde_json::Value> = std::fs::read_to_string(dir.join("summary.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok());
            sum.map(|v| v["finished"].as_bool() == Some(true)).unwrap_or(false)
        };
        if done {
            continue;
        }
        let resume = same && dir.join(crate::app::run::CHECKPOINT).is_file();
        if !resume {
            if dir.exists() {
                std::fs::remove_dir_all(&dir)?;
            }
            std::fs::create_dir_all(&dir)?;
            std::fs::write(dir.join("scenario.toml"), &texts[k])?;
        }
        todo.push((k, resume));
    }
    Ok(todo)
}

/// The sweep's opening line: how many schemes run, were done before, or resume.
fn say_schemes(list: &[Scheme], todo: &[(usize, bool)]) {
    coupling::outln!(
        "study sweep: {} schemes ({} to run, {} done before){}",
        list.len(),
        todo.len(),
        list.len() - todo.len(),
        if todo.iter().any(|t| t.1) {
            format!(
                ", {} resumed from their checkpoints",
                todo.iter().filter(|t| t.1).count()
            )
        } else {
            String::new()
        }
    );
}

/// One row per scheme from its `summary.json`, with this sweep's wall-clock seconds where it ran now (else the
/// summary's).
fn read_rows(out: &Path, list: &[Scheme], parsed: &[Scenario], secs: &[Option<f64>]) -> Result<Vec<SweepRow>> {
    let mut rows = vec![];
    for (k, s) in list.iter().enumerate() {
        let dir = out.join(&s.name);
        let sum: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("summary.json")).with_context(|| format!("scheme {}", s.name))?,
        )?;
        let secs = secs[k].unwrap_or_else(|| sum["wall_clock_s"].as_f64().unwrap_or(0.0));
        rows.push(row_of(&sum, &parsed[k], s, secs));
    }
    Ok(rows)
}

fn run_scheme(exe: &Path, dir: &Path, resume: bool, threads: usize) -> Result<()> {
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join("log.txt"))?;
    let mut cmd = std::process::Command::new(exe);
    if resume {
        cmd.arg("resume").arg(dir);
    } else {
        cmd.arg("run").arg(dir.join("scenario.toml")).arg("--out").arg(dir);
    }
    let st = cmd
        .arg("--threads")
        .arg(threads.to_string())
        .arg("--quiet")
        .stdout(log.try_clone()?)
        .stderr(log)
        .status()
        .with_context(|| format!("starting {}", exe.display()))?;
    if !st.success() {
        bail!("the scheme in {} failed ({st}); see its log.txt", dir.display());
    }
    Ok(())
}

fn noise_floors(rows: &[SweepRow], noise: bool) -> Vec<NoiseFloor> {
    if !noise {
        return vec![];
    }
    let groups = rows.iter().map(|r| r.group).max().map(|g| g + 1).unwrap_or(0);
    (0..groups)
        .map(|g| {
            let members: Vec<&SweepRow> = rows.iter().filter(|r| r.group == g).collect();
            let c: Vec<u64> = members.iter().map(|r| r.cracks_in_zone).collect();
            let d: Vec<f64> = members.iter().filter_map(|r| r.damage_radius_ratio).collect();
            NoiseFloor {
                group: g,
                cracks_in_zone_spread: c.iter().max().unwrap_or(&0) - c.iter().min().unwrap_or(&0),
                damage_radius_spread: d.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                    - d.iter().copied().fold(f64::INFINITY, f64::min),
            }
        })
        .map(|mut n| {
            if !n.damage_radius_spread.is_finite() {
                n.damage_radius_spread = 0.0;
            }
            n
        })
        .collect()
}

fn figures(out: &Path, list: &[Scheme], rows: &[SweepRow]) -> Result<()> {
    let fig = out.join("figures");
    std::fs::create_dir_all(&fig)?;
    let dirs: Vec<PathBuf> = list.iter().map(|s| out.join(&s.name)).collect();
    let names: Vec<String> = list.iter().map(|s| s.name.replace("__", " ")).collect();
    crate::app::study::side_by_side(&dirs, &names, "crack_map.png", &fig.join("crack_maps.png"))?;
    crate::app::study::side_by_side(&dirs, &names, "head_map.png", &fig.join("head_maps.png"))?;
    let mut cracks = vec![];
    let mut heads = vec![];
    for (d, r) in dirs.iter().zip(rows) {
        let s = read_series(&d.join("timeseries.csv"), r.excavated_at_cycle.unwrap_or(0))?;
        cracks.push(s.cracks);
        heads.push(s.head);
    }
    let marks: Vec<Option<u64>> = rows.iter().map(|r| r.support_on_after_cycles).collect();
    crate::app::study::line_figure(
        &cracks,
        &names,
        &marks,
        "Cracks against cycles since excavation",
        "cracks since excavation",
        &fig.join("cracks_vs_cycles.png"),
    )?;
    if heads.iter().all(|h| !h.is_empty()) {
        crate::app::study::line_figure(
            &heads,
            &names,
            &marks,
            "Monitor head against cycles since excavation",
            "head (m)",
            &fig.join("head_vs_cycles.png"),
        )?;
    }
    Ok(())
}

fn opt<T: std::fmt::Display>(v: &Option<T>) -> String {
    v.as_ref().map(|x| x.to_string()).unwrap_or_default()
}
fn optf(v: &Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}")).unwrap_or_default()
}

const COLUMNS: [&str; 23] = [
    "cracks_before_excavation",
    "cracks_since_excavation",
    "cracks_in_zone",
    "tensile_in_zone",
    "shear_in_zone",
    "damage_radius_ratio",
    "damage_radius_ratio_all",
    "connected_cracks",
    "connected_radius_ratio",
    "boundary_layer_cracks",
    "shape",
    "localisation_angle_deg",
    "convergence_um",
    "monitor_max_head_m",
    "monitor_final_head_m",
    "head_drop_after_cycles",
    "support_on_after_cycles",
    "tunnel_inflow_m3_per_s",
    "damage_max",
    "permeability_gain_max",
    "stress_ratio",
    "wall_clock_s",
    "state_hash",
];

fn cells(r: &SweepRow) -> Vec<String> {
    vec![
        r.cracks_before_excavation.to_string(),
        r.cracks_since_excavation.to_string(),
        r.cracks_in_zone.to_string(),
        r.tensile_in_zone.to_string(),
        r.shear_in_zone.to_string(),
        optf(&r.damage_radius_ratio, 2),
        optf(&r.damage_radius_ratio_all, 2),
        opt(&r.connected_cracks),
        optf(&r.connected_radius_ratio, 2),
        opt(&r.boundary_layer_cracks),
        r.shape.clone(),
        optf(&r.localisation_angle_deg, 0),
        optf(&r.convergence_m.map(|c| c * 1e6), 1),
        optf(&r.monitor_max_head_m, 3),
        optf(&r.monitor_final_head_m, 3),
        opt(&r.head_drop_after_cycles),
        opt(&r.support_on_after_cycles),
        r.tunnel_inflow_m3_per_s.map(|q| format!("{q:.4e}")).unwrap_or_default(),
        optf(&r.damage_max, 4),
        optf(&r.permeability_gain_max, 3),
        optf(&r.stress_ratio, 2),
        format!("{:.1}", r.wall_clock_s),
        r.state_hash.clone(),
    ]
}

fn csv(rep: &SweepReport) -> String {
    let mut keys: Vec<String> = rep.keys.clone();
    keys.extend(rep.noise_key.clone());
    let mut s = format!("scheme,{},{}\n", keys.join(","), COLUMNS.join(","));
    for r in &rep.rows {
        let vals: Vec<String> = r
            .settings
            .iter()
            .map(|(_, v)| format!("\"{}\"", v.replace('"', "\"\"")))
            .collect();
        let _ = writeln!(s, "{},{},{}", r.scheme, vals.join(","), cells(r).join(","));
    }
    s
}

/// The spread of the noise key for the group of a row (0 without a noise key).
fn floor_of(rep: &SweepReport, group: usize) -> (u64, f64) {
    rep.noise_floor
        .iter()
        .find(|n| n.group == group)
        .map(|n| (n.cracks_in_zone_spread, n.damage_radius_spread))
        .unwrap_or((0, 0.0))
}

/// `sweep.md`: the schemes' table, then each scheme against the study's claims and the claims between schemes.
fn markdown(rep: &SweepReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Sweep of {}\n", rep.scenario);
    schemes_table(rep, &mut s);
    let _ = writeln!(s, "\n## Against the study's claims\n");
    claims_per_scheme(rep, &mut s);
    claims_between_schemes(rep, &mut s);
    s
}

/// The swept keys and the table of schemes with their damage-zone measures.
fn schemes_table(rep: &SweepReport, s: &mut String) {
    let mut keys: Vec<String> = rep.keys.clone();
    keys.extend(rep.noise_key.clone().map(|k| format!("{k} (noise)")));
    let _ = writeln!(
        s,
        "Keys: {}. Damage-zone measures are those of `summary.json` (`tunnel.damage_zone`): cracks since the \
         excavation within the zone radius (R_d/R0: their 95 % radius), the raw 95 % radius of all of them, the \
         zone connected to the wall, and the cracks in the box's boundary layer.\n",
        keys.join(", ")
    );
    let short = |k: &str| {
        let first = k.split('+').next().unwrap_or(k);
        first.rsplit('.').next().unwrap_or(first).to_string()
    };
    let head: Vec<String> = keys.iter().map(|k| short(k)).collect();
    let cols = [
        "cracks before / since excavation",
        "in zone (tensile / shear)",
        "R_d/R0 zone / all",
        "connected: cracks, R/R0",
        "boundary layer",
        "shape, lobe (°)",
        "convergence (µm)",
        "monitor max / end (m)",
        "head drop after (cycles)",
        "s",
    ];
    let _ = writeln!(s, "| {} | {} |", head.join(" | "), cols.join(" | "));
    let _ = writeln!(s, "|{}", "---|".repeat(head.len() + cols.len()));
    for r in &rep.rows {
        let vals: Vec<String> = r.settings.iter().map(|(_, v)| v.clone()).collect();
        let _ = writeln!(
            s,
            "| {} | {} / {} | {} ({} / {}) | {} / {} | {}, {} | {} | {}, {} | {} | {} / {} | {} | {:.0} |",
            vals.join(" | "),
            r.cracks_before_excavation,
            r.cracks_since_excavation,
            r.cracks_in_zone,
            r.tensile_in_zone,
            r.shear_in_zone,
            optf(&r.damage_radius_ratio, 2),
            optf(&r.damage_radius_ratio_all, 2),
            opt(&r.connected_cracks),
            optf(&r.connected_radius_ratio, 2),
            opt(&r.boundary_layer_cracks),
            r.shape,
            optf(&r.localisation_angle_deg, 0),
            optf(&r.convergence_m.map(|c| c * 1e6), 1),
            optf(&r.monitor_max_head_m, 2),
            optf(&r.monitor_final_head_m, 2),
            opt(&r.head_drop_after_cycles),
            r.wall_clock_s
        );
    }
}

/// The noise floor's note and the table of each scheme's damage zone against the claim for its stress ratio.
fn claims_per_scheme(rep: &SweepReport, s: &mut String) {
    if rep.noise_key.is_some() {
        let _ = writeln!(
            s,
            "Noise floor: the spread of a measure over the values of `{}` with every other key fixed. A \
             difference between schemes counts only where it exceeds the larger floor of the two.\n",
            rep.noise_key.as_deref().unwrap_or("")
        );
    } else {
        let _ = writeln!(
            s,
            "No noise key was given (`--noise`): no difference below is known to exceed the scatter between \
             packings.\n"
        );
    }
    let _ = writeln!(s, "| scheme | claim | obtained | verdict |\n|---|---|---|---|");
    for r in &rep.rows {
        let Some((shape, rd, angle, words)) = r.stress_ratio.and_then(claim_for_ratio) else {
            continue;
        };
        let (nf, df) = floor_of(rep, r.group);
        let rd_ok = r
            .damage_radius_ratio
            .map(|d| (d - rd).abs() <= 0.15 * rd + df)
            .unwrap_or(false);
        let shape_ok = r.shape == shape;
        let angle_ok = angle
            .map(|a| r.localisation_angle_deg.map(|l| (l - a).abs() <= 10.0).unwrap_or(false))
            .unwrap_or(true);
        let verdict = match (shape_ok, rd_ok && angle_ok) {
            (true, true) => "reproduced",
            (true, false) => "shape only",
            (false, true) => "extent only",
            (false, false) => "not reproduced",
        };
        let _ = writeln!(
            s,
            "| {} | {words} | {} cracks in the zone (±{nf}), {}, R_d/R0 {} (±{df:.2}){} | {verdict} |",
            r.scheme,
            r.cracks_in_zone,
            r.shape,
            optf(&r.damage_radius_ratio, 2),
            r.localisation_angle_deg
                .map(|a| format!(", lobe {a:.0}°"))
                .unwrap_or_default()
        );
    }
}

/// Claims that compare schemes: transient against steady (`fluid.mode` swept) and the support ordering
/// (`support.trigger_cracks` swept), each among schemes equal in every other key.
fn claims_between_schemes(rep: &SweepReport, s: &mut String) {
    let pos = |key: &str| rep.keys.iter().position(|k| k == key);
    if let Some(m) = pos("fluid.mode") {
        transient_claim(rep, m, s);
    }
    let drops: Vec<&SweepRow> = rep.rows.iter().filter(|r| r.monitor_max_head_m.is_some()).collect();
    if !drops.is_empty() {
        head_drop_claim(&drops, s);
    }
    if let Some(m) = pos("support.trigger_cracks") {
        support_ordering_claim(rep, m, s);
    }
}

/// Whether two schemes' settings are equal in every key but the `skip`-th.
fn others_equal(a: &SweepRow, b: &SweepRow, skip: usize) -> bool {
    a.settings
        .iter()
        .zip(&b.settings)
        .enumerate()
        .all(|(k, (x, y))| k == skip || x == y)
}

/// Transient against steady seepage (the `m`-th key, `fluid.mode`): each transient scheme's cracks in the zone
/// against each steady one's equal in every other key.
fn transient_claim(rep: &SweepReport, m: usize, s: &mut String) {
    let _ = writeln!(
        s,
        "\n**Transient high-head seepage amplifies the damage** (the study's §3.3):\n"
    );
    for t in rep.rows.iter().filter(|r| r.settings[m].1 == "transient") {
        for st in rep
            .rows
            .iter()
            .filter(|r| r.settings[m].1 == "steady" && others_equal(r, t, m))
        {
            let floor = floor_of(rep, t.group).0.max(floor_of(rep, st.group).0);
            let d = t.cracks_in_zone as i64 - st.cracks_in_zone as i64;
            let _ = writeln!(
                s,
                "- {} against {}: {} against {} cracks in the zone ({:+}; noise floor {floor}) — {}",
                t.scheme,
                st.scheme,
                t.cracks_in_zone,
                st.cracks_in_zone,
                d,
                if rep.noise_key.is_none() {
                    "no noise floor measured (--noise), so no verdict"
                } else if d.unsigned_abs() <= floor {
                    "within the noise"
                } else if d > 0 {
                    "amplified, as the study says"
                } else {
                    "less damage under transient seepage: refuted"
                }
            );
        }
    }
}

/// The unsupported schemes' head drop at the monitor, among the schemes `drops` that have a monitor head.
fn head_drop_claim(drops: &[&SweepRow], s: &mut String) {
    let _ = writeln!(
        s,
        "\n**The unsupported head drop at the monitor** (the study: a sharp drop ≈ 11,000 cycles after the \
         excavation):\n"
    );
    for r in drops.iter().filter(|r| r.support_on_after_cycles.is_none()) {
        let _ = writeln!(
            s,
            "- {}: {}",
            r.scheme,
            match r.head_drop_after_cycles {
                Some(c) => format!("the head dropped {c} cycles after the excavation"),
                None => format!(
                    "no drop (max {} m, end {} m)",
                    optf(&r.monitor_max_head_m, 2),
                    optf(&r.monitor_final_head_m, 2)
                ),
            }
        );
    }
}

/// The support ordering (the `m`-th key, `support.trigger_cracks`): per group of schemes equal in every other
/// key, the triggers from least to most cracks in the zone.
fn support_ordering_claim(rep: &SweepReport, m: usize, s: &mut String) {
    let _ = writeln!(
        s,
        "\n**The support ordering** (the study: support at 50 and 100 cracks least damage, at 0 more in the \
         end):\n"
    );
    let mut seen = vec![];
    for r in &rep.rows {
        if seen.iter().any(|g: &&SweepRow| others_equal(g, r, m)) {
            continue;
        }
        seen.push(r);
        let mut same: Vec<&SweepRow> = rep.rows.iter().filter(|o| others_equal(o, r, m)).collect();
        same.sort_by_key(|o| o.cracks_in_zone);
        let floor = same.iter().map(|o| floor_of(rep, o.group).0).max().unwrap_or(0);
        let order: Vec<String> = same
            .iter()
            .map(|o| format!("{} ({})", o.settings[m].1, o.cracks_in_zone))
            .collect();
        let best: Vec<&str> = same.iter().take(2).map(|o| o.settings[m].1.as_str()).collect();
        let spread = same.last().map(|o| o.cracks_in_zone).unwrap_or(0) - same[0].cracks_in_zone;
        let _ = writeln!(
            s,
            "- least to most cracks in the zone: {} (noise floor {floor}) — {}",
            order.join(" < "),
            if rep.noise_key.is_none() {
                "no noise floor measured (--noise), so no verdict".to_string()
            } else if spread <= floor {
                "all within the noise".to_string()
            } else if best.contains(&"50") && best.contains(&"100") {
                "50 and 100 least, as the study says".to_string()
            } else {
                format!("the least: {}; the study's 50 and 100 not reproduced", best.join(", "))
            }
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_split_at_top_level_commas_only() {
        let k: SweepKey = "stage.excavate.excavate.center=[0.05, 0.05],[0.051,0.05]"
            .parse()
            .unwrap();
        assert_eq!(k.values.len(), 2);
        assert_eq!(k.values[1].as_array().unwrap()[0].as_float(), Some(0.051));
        let k: SweepKey = "stage.in-situ.install_bonds.at=start,isotropic-mean,end"
            .parse()
            .unwrap();
        let v: Vec<&str> = k.values.iter().map(|v| v.as_str().unwrap()).collect();
        assert_eq!(v, ["start", "isotropic-mean", "end"]);
        assert!("x=[1,2".parse::<SweepKey>().is_err());
        assert!("x=1,,2".parse::<SweepKey>().is_err());
    }

    #[test]
    fn schemes_are_every_combination_with_the_noise_innermost() {
        let a: SweepKey = "stage.in-situ.local_damping=0.7,0.05".parse().unwrap();
        let b: SweepKey = "stage.excavate.local_damping=0.7,0.05".parse().unwrap();
        let n: SweepKey = "seed=1,2,3".parse().unwrap();
        let list = schemes(&[a, b], Some(&n));
        assert_eq!(list.len(), 12);
        // the two keys end alike: the whole key names them
        assert_eq!(
            list[0].name,
            "stage.in-situ.local_damping=0.7__stage.excavate.local_damping=0.7__seed=1"
        );
        assert_eq!(list[1].settings[2].value.as_integer(), Some(2));
        let groups: Vec<usize> = list.iter().map(|s| s.group).collect();
        assert_eq!(groups, [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3]);
        let names: std::collections::BTreeSet<&str> = list.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names.len(), 12, "folder names are unique");
    }

    #[test]
    fn keys_joined_by_plus_take_one_value_together() {
        let k: SweepKey = "stage.in-situ.servo.stress+stage.excavate.servo.stress=[1e6,3e6],[3e6,3e6]"
            .parse()
            .unwrap();
        let list = schemes(&[k], None);
        assert_eq!(list.len(), 2);
        assert_eq!(list[0].settings.len(), 2);
        assert_eq!(list[0].settings[1].key, "stage.excavate.servo.stress");
        assert_eq!(list[1].settings[0].value, list[1].settings[1].value);
        assert_eq!(list[1].name, "stress=_3e6__3e6");
        assert_eq!(list[1].shown.len(), 1);
    }

    #[test]
    fn the_claim_of_each_ratio() {
        assert_eq!(claim_for_ratio(1.0).unwrap().0, "ring");
        assert_eq!(claim_for_ratio(2.0).unwrap().0, "sidewalls");
        assert_eq!(claim_for_ratio(3.0).unwrap().2, Some(60.0));
        assert!(claim_for_ratio(5.0).is_none());
    }
}
