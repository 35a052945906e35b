//! A bracketing search for the minimum of a function sampled at integer points in [lo, hi], for
//! `seepdem study support-search` (the objective: final damage against the support trigger).
//!
//! Every sample is kept and reused. The best point m is the smallest sampled value (ties: the smaller point); the
//! bracket is m's nearest sampled neighbours (or m itself at an end). Each round places `probes` new points in the
//! bracket's two gaps — in proportion to their lengths, evenly spaced in each — and evaluates them together (in
//! parallel, for the study). With one probe a round the point goes into the larger gap at 0.382 of it from m: the
//! golden-section search. With two it is a ternary search reusing its samples. The search stops when both gaps
//! are at most `tolerance` wide, when no unsampled point is left in the bracket, or when `max_runs` evaluations
//! (the ends included) are spent.
//!
//! Since every new point lies inside the bracket and the bracket always holds the best sample, the result is the
//! smallest value sampled: on a unimodal function the minimum to within the tolerance, on a noisy or multimodal
//! one a local minimum of the sampled curve, not necessarily the global one.

use anyhow::{bail, Result};
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Clone, Copy, Debug)]
pub struct SearchOptions {
    pub lo: u64,
    pub hi: u64,
    /// Stop once the best point's sampled neighbours are at most this far from it (≥ 1).
    pub tolerance: u64,
    /// At most this many evaluations in all, the ends and any samples given in advance included.
    pub max_runs: usize,
    /// New points per round (≥ 1; the study evaluates them side by side).
    pub probes: usize,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Sample {
    pub x: u64,
    pub value: f64,
    /// The round that evaluated it (0: given in advance).
    pub round: usize,
}

#[derive(Clone, Copy, Debug, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Stop {
    /// Both neighbours of the best point within the tolerance (or nothing left to sample in the bracket).
    Converged,
    /// `max_runs` spent first.
    MaxRuns,
}

#[derive(Clone, Debug, Serialize)]
pub struct SearchResult {
    pub best: u64,
    pub best_value: f64,
    /// The final bracket [a, b] around the best point (sampled points, or the best point itself at an end).
    pub bracket: (u64, u64),
    /// Every sample in evaluation order (within a round, in the order the round placed them).
    pub samples: Vec<Sample>,
    pub rounds: usize,
    pub stop: Stop,
}

/// The best sample (smallest value, ties to the smaller x) and its sampled neighbours.
fn bracket(seen: &BTreeMap<u64, f64>) -> (u64, u64, u64) {
    let (&m, _) = seen
        .iter()
        .min_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(b.0)))
        .expect("the ends are sampled");
    let a = seen.range(..m).next_back().map(|(&x, _)| x).unwrap_or(m);
    let b = seen.range(m + 1..).next().map(|(&x, _)| x).unwrap_or(m);
    (a, m, b)
}

/// Up to `k` new integer points in (a, b) around m, not yet sampled, most useful first; a gap no wider than
/// `tol` gets none.
pub fn probes(a: u64, m: u64, b: u64, k: usize, tol: u64, seen: &BTreeMap<u64, f64>) -> Vec<u64> {
    let g = |d: u64| if d > tol { d as f64 } else { 0.0 };
    let (gl, gr) = (g(m - a), g(b - m));
    let mut want: Vec<f64> = vec![];
    if k == 1 {
        // golden section: into the larger gap, 0.382 of it from m
        let c = 1.0 - 0.5 * (5f64.sqrt() - 1.0);
        want.push(if gr >= gl { m as f64 + c * gr } else { m as f64 - c * gl });
    } else if gl + gr > 0.0 {
        // k points shared by the gaps in proportion to their lengths, evenly spaced in each
        let mut kl = ((k as f64 * gl / (gl + gr)).round() as usize).min(k);
        if gl > 0.0 && kl == 0 {
            kl = 1;
        }
        if gr > 0.0 && kl == k {
            kl = k - 1;
        }
        let kr = k - kl;
        for i in 1..=kl {
            want.push(m as f64 - gl * i as f64 / (kl + 1) as f64);
        }
        for i in 1..=kr {
            want.push(m as f64 + gr * i as f64 / (kr + 1) as f64);
        }
        // nearest m first, so a truncated round keeps the closest ones
        want.sort_by(|p, q| (p - m as f64).abs().total_cmp(&(q - m as f64).abs()));
    }
    let mut out: Vec<u64> = vec![];
    let free = |x: u64, out: &Vec<u64>| x > a && x < b && !seen.contains_key(&x) && !out.contains(&x);
    for w in want {
        let x = w.round().clamp(a as f64, b as f64) as u64;
        if free(x, &out) {
            out.push(x);
        }
    }
    // rounding collided (small gaps): the unsampled points nearest m
    let mut d = 1;
    while out.len() < k && gl + gr > 0.0 && (m >= a + d || m + d <= b) {
        let left = m.checked_sub(d).filter(|_| gl > 0.0);
        let right = m.checked_add(d).filter(|_| gr > 0.0);
        for x in [left, right].into_iter().flatten() {
            if out.len() < k && free(x, &out) {
                out.push(x);
            }
        }
        d += 1;
    }
    out
}

/// The first round's points: the range's ends not yet known (`first`), with the first probes placed as if the
/// ends were known to be equal, as many as `max_runs` leaves after the `done` samples.
fn first_round(o: &SearchOptions, seen: &BTreeMap<u64, f64>, first: Vec<u64>, done: usize, tol: u64) -> Vec<u64> {
    let mut s = seen.clone();
    for &x in &first {
        s.insert(x, f64::NEG_INFINITY);
    }
    let inner: BTreeMap<u64, f64> = s.range(o.lo..=o.hi).map(|(&x, &v)| (x, v)).collect();
    let (a, m, b) = bracket(&inner);
    let left = o.max_runs - done - first.len();
    let mut p = first;
    p.extend(probes(a, m, b, o.probes.max(1), tol, &s).into_iter().take(left));
    p
}

/// A later round's probes around the bracket of the samples `seen`; or why the search stops (the bracket within
/// the tolerance, no new point left, `max_runs` spent after the `done` samples).
fn next_round(o: &SearchOptions, seen: &BTreeMap<u64, f64>, done: usize, tol: u64) -> Result<Vec<u64>, Stop> {
    let inner: BTreeMap<u64, f64> = seen.range(o.lo..=o.hi).map(|(&x, &v)| (x, v)).collect();
    let (a, m, b) = bracket(&inner);
    if m - a <= tol && b - m <= tol {
        return Err(Stop::Converged);
    }
    let p = probes(a, m, b, o.probes.max(1), tol, seen);
    if p.is_empty() {
        return Err(Stop::Converged);
    }
    let left = o.max_runs.saturating_sub(done);
    if left == 0 {
        return Err(Stop::MaxRuns);
    }
    Ok(p.into_iter().take(left).collect())
}

/// Search [lo, hi] for the minimum of `eval`, which evaluates a round's points (in the order given) and returns
/// their values. `known` are samples already made (reused, and counted against `max_runs`). The ends are always
/// evaluated, in the first round with its first probes.
pub fn search(
    o: &SearchOptions,
    known: &[(u64, f64)],
    mut eval: impl FnMut(&[u64]) -> Result<Vec<f64>>,
) -> Result<SearchResult> {
    if o.lo > o.hi {
        bail!("the range {},{} is empty", o.lo, o.hi);
    }
    let tol = o.tolerance.max(1);
    let mut seen: BTreeMap<u64, f64> = BTreeMap::new();
    let mut samples = vec![];
    for &(x, v) in known {
        if seen.insert(x, v).is_none() {
            samples.push(Sample { x, value: v, round: 0 });
        }
    }
    let ends: Vec<u64> = [o.lo, o.hi]
        .into_iter()
        .filter(|x| !seen.contains_key(x))
        .fold(vec![], |mut v, x| {
            if !v.contains(&x) {
                v.push(x);
            }
            v
        });
    if samples.len() + ends.len() > o.max_runs {
        bail!(
            "--max-runs {} is too few: the ends of the range need {} run(s)",
            o.max_runs,
            samples.len() + ends.len()
        );
    }
    let mut round = 0;
    let mut first = ends;
    let stop = loop {
        let pts = if round == 0 && !first.is_empty() {
            first_round(o, &seen, std::mem::take(&mut first), samples.len(), tol)
        } else {
            match next_round(o, &seen, samples.len(), tol) {
                Ok(p) => p,
                Err(stop) => break stop,
            }
        };
        round += 1;
        let v = eval(&pts)?;
        if v.len() != pts.len() {
            bail!("the evaluation returned {} values for {} points", v.len(), pts.len());
        }
        for (&x, &y) in pts.iter().zip(&v) {
            if y.is_nan() {
                bail!("the objective at {x} is not a number");
            }
            seen.insert(x, y);
            samples.push(Sample { x, value: y, round });
        }
    };
    let inner: BTreeMap<u64, f64> = seen.range(o.lo..=o.hi).map(|(&x, &v)| (x, v)).collect();
    let (a, m, b) = bracket(&inner);
    Ok(SearchResult {
        best: m,
        best_value: inner[&m],
        bracket: (a, b),
        samples,
        rounds: round,
        stop,
    })
}
