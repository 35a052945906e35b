//! The bracketing search of `study support-search` on constructed objectives with known minima.

use seepdem::app::support_search::{search, SearchOptions, SearchResult, Stop};
use std::cell::RefCell;

fn opts(lo: u64, hi: u64, tolerance: u64, max_runs: usize, probes: usize) -> SearchOptions {
    SearchOptions {
        lo,
        hi,
        tolerance,
        max_runs,
        probes,
    }
}

/// Run the search on `f`, checking the bookkeeping every search must keep: no point evaluated twice, every
/// point in range, the ends evaluated, the runs within `max_runs`, the rounds' sizes within `probes` (+ the ends
/// in the first), and the best the smallest value sampled (ties to the smaller point).
fn run(o: &SearchOptions, f: impl Fn(u64) -> f64) -> SearchResult {
    let calls = RefCell::new(vec![]);
    let r = search(o, &[], |xs| {
        calls.borrow_mut().push(xs.to_vec());
        Ok(xs.iter().map(|&x| f(x)).collect())
    })
    .unwrap();
    let calls = calls.into_inner();
    let all: Vec<u64> = calls.iter().flatten().copied().collect();
    let mut uniq = all.clone();
    uniq.sort_unstable();
    uniq.dedup();
    assert_eq!(uniq.len(), all.len(), "a point evaluated twice: {all:?}");
    assert!(all.iter().all(|&x| x >= o.lo && x <= o.hi));
    assert!(all.contains(&o.lo) && all.contains(&o.hi), "the ends: {all:?}");
    assert!(all.len() <= o.max_runs, "{} runs > {}", all.len(), o.max_runs);
    assert!(calls[0].len() <= o.probes + 2);
    for c in &calls[1..] {
        assert!(!c.is_empty() && c.len() <= o.probes, "{c:?}");
    }
    assert_eq!(r.samples.len(), all.len());
    assert_eq!(
        r.samples.iter().map(|s| s.x).collect::<Vec<_>>(),
        all,
        "evaluation order"
    );
    let min = all.iter().map(|&x| f(x)).fold(f64::INFINITY, f64::min);
    assert_eq!(r.best_value, min);
    assert_eq!(r.best, *all.iter().filter(|&&x| f(x) == min).min().unwrap());
    assert!(r.bracket.0 <= r.best && r.best <= r.bracket.1);
    r
}

/// A unimodal objective: the exact minimum, for one probe a round (golden section) and for several, and in
/// about log runs.
#[test]
fn unimodal_finds_the_minimum() {
    for (lo, hi, m) in [(0, 300, 137), (0, 57, 3), (10, 20, 19), (0, 1000, 500), (5, 6, 6)] {
        for probes in [1, 2, 3, 4] {
            let f = |x: u64| (x as f64 - m as f64).powi(2) + 0.5 * x as f64 / hi as f64;
            let r = run(&opts(lo, hi, 1, 40, probes), f);
            assert_eq!(r.best, m, "{lo}..{hi}, probes {probes}");
            assert_eq!(r.stop, Stop::Converged);
            let n = r.samples.len();
            let log = ((hi - lo + 1) as f64).ln() / 1.618f64.ln();
            assert!(
                n as f64 <= 2.0 + probes as f64 * (log + 3.0),
                "{n} runs, probes {probes}"
            );
        }
    }
    // golden section, one probe a round: at most about log_φ(range) + 4 runs for 0..=300
    let r = run(&opts(0, 300, 1, 40, 1), |x| (x as f64 - 137.0).abs());
    assert_eq!(r.best, 137);
    assert!(r.samples.len() <= 16, "{}", r.samples.len());
    // a tolerance: stops with the neighbours within it, the minimum within it too
    let r = run(&opts(0, 300, 10, 40, 2), |x| (x as f64 - 137.0).abs());
    assert!(r.best.abs_diff(137) <= 10 && r.best - r.bracket.0 <= 10 && r.bracket.1 - r.best <= 10);
    assert!(r.samples.len() < run(&opts(0, 300, 1, 40, 2), |x| (x as f64 - 137.0).abs()).samples.len());
}

/// A flat objective: it stops (ties go to the smaller trigger) and returns the constant.
#[test]
fn flat_returns_the_constant_at_the_smallest_tie() {
    for probes in [1, 3] {
        let r = run(&opts(0, 200, 1, 30, probes), |_| 42.0);
        assert_eq!(r.best_value, 42.0);
        assert_eq!(r.best, 0);
        assert_eq!(r.stop, Stop::Converged);
    }
}

/// The minimum at either end of the range.
#[test]
fn minimum_at_an_end() {
    for probes in [1, 2, 4] {
        let r = run(&opts(0, 150, 1, 40, probes), |x| x as f64);
        assert_eq!((r.best, r.bracket), (0, (0, 1)));
        let r = run(&opts(7, 150, 1, 40, probes), |x| -(x as f64));
        assert_eq!((r.best, r.bracket), (150, (149, 150)));
    }
    // a one-point range: just that point
    let r = run(&opts(9, 9, 1, 3, 2), |x| x as f64);
    assert_eq!((r.best, r.samples.len()), (9, 1));
}

/// A noisy, multimodal objective: the result is the smallest value sampled (a local minimum of the sampled
/// curve, not necessarily the global one), and `max_runs` caps the runs.
#[test]
fn noisy_returns_a_sampled_minimum_within_max_runs() {
    // a bowl with deterministic noise of ±20 and a narrow deep well the search need not find
    let noise = |x: u64| ((x.wrapping_mul(2654435761) % 1000) as f64 / 1000.0 - 0.5) * 40.0;
    let f = |x: u64| 0.01 * (x as f64 - 120.0).powi(2) + noise(x) - if x == 271 { 500.0 } else { 0.0 };
    for (max_runs, probes) in [(6, 1), (7, 2), (10, 3), (12, 4), (60, 2)] {
        let r = run(&opts(0, 300, 1, max_runs, probes), f);
        if max_runs < 20 {
            assert_eq!(r.stop, Stop::MaxRuns, "max_runs {max_runs}");
            assert_eq!(r.samples.len(), max_runs);
        }
        // the sampled curve has no lower sample between the bracket's ends
        let inside: Vec<_> = r
            .samples
            .iter()
            .filter(|s| s.x >= r.bracket.0 && s.x <= r.bracket.1)
            .collect();
        assert!(inside.iter().all(|s| s.value >= r.best_value));
    }
    // too few runs for the ends: refused
    assert!(search(&opts(0, 10, 1, 1, 2), &[], |xs| Ok(xs.iter().map(|_| 0.0).collect())).is_err());
}

/// Samples given in advance are reused and counted.
#[test]
fn known_samples_are_reused() {
    let f = |x: u64| (x as f64 - 30.0).abs();
    let seen = RefCell::new(vec![]);
    let r = search(&opts(0, 100, 1, 30, 2), &[(0, f(0)), (1000, -5.0)], |xs| {
        seen.borrow_mut().extend_from_slice(xs);
        Ok(xs.iter().map(|&x| f(x)).collect())
    })
    .unwrap();
    assert_eq!(r.best, 30);
    assert!(!seen.borrow().contains(&0), "0 was known");
    assert_eq!(r.samples[0].round, 0);
    assert_eq!(r.samples.len(), seen.borrow().len() + 2, "the known ones count");
}
