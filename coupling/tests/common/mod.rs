//! What the coupling crate's test files share: the stored test data, the readers' fuzzing (mutations of a valid
//! file, as many cases as `READERS_FUZZ_CASES` says) and running Debian's OpenFOAM.
#![allow(dead_code)] // each test file uses its own part

use proptest::prelude::*;
use std::path::{Path, PathBuf};

pub fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(p)
}

/// 1000 mutated files per reader test; `READERS_FUZZ_CASES=100000` for a longer run.
pub fn fuzz_config() -> ProptestConfig {
    let cases = std::env::var("READERS_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// One mutation of a file's bytes: a flipped byte, an inserted byte, an inserted token (of the test's list), a
/// deleted run, a cut.
#[derive(Debug, Clone)]
pub enum Op {
    Flip(usize, u8),
    Insert(usize, u8),
    Token(usize, usize),
    Delete(usize, usize),
    Truncate(usize),
}

/// Mutations drawing tokens from a list of `tokens` entries.
pub fn op(tokens: usize) -> impl Strategy<Value = Op> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Op::Flip(p, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Op::Insert(p, b)),
        (any::<usize>(), 0..tokens).prop_map(|(p, t)| Op::Token(p, t)),
        (any::<usize>(), 1usize..64).prop_map(|(p, n)| Op::Delete(p, n)),
        any::<usize>().prop_map(Op::Truncate),
    ]
}

pub fn mutate(src: &[u8], ops: &[Op], tokens: &[&str]) -> Vec<u8> {
    let mut b = src.to_vec();
    for o in ops {
        let n = b.len().max(1);
        match *o {
            Op::Flip(p, x) if !b.is_empty() => b[p % n] ^= x | 1,
            Op::Insert(p, x) => b.insert(p % (b.len() + 1), x),
            Op::Token(p, t) => {
                let at = p % (b.len() + 1);
                b.splice(at..at, tokens[t].bytes());
            }
            Op::Delete(p, k) if !b.is_empty() => {
                let at = p % n;
                let end = (at + k).min(b.len());
                b.drain(at..end);
            }
            Op::Truncate(p) => b.truncate(p % (b.len() + 1)),
            _ => {}
        }
    }
    b
}

/// `WM_PROJECT_DIR` as the user set it, or Debian's (all the binaries need it; reference §1).
pub fn wm_project_dir() -> String {
    std::env::var("WM_PROJECT_DIR").unwrap_or_else(|_| "/usr/share/openfoam".into())
}

/// An OpenFOAM application with its environment (`WM_PROJECT_DIR`, a `USER`).
pub fn foam_command(app: &str) -> std::process::Command {
    let mut c = std::process::Command::new(app);
    c.env("WM_PROJECT_DIR", wm_project_dir())
        .env("USER", std::env::var("USER").unwrap_or_else(|_| "seepdem".into()));
    c
}

/// `Ok` when `app -help` runs.
pub fn foam_app_available(app: &str) -> Result<(), String> {
    match foam_command(app).arg("-help").output() {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!("`{app} -help` failed: {}", String::from_utf8_lossy(&o.stderr))),
        Err(e) => Err(format!(
            "`{app}` not found ({e}); install with `apt-get install -y openfoam`"
        )),
    }
}

/// Run `app args -case case`; a failure fails the test with OpenFOAM's output.
pub fn run_foam(case: &Path, app: &str, args: &[&str]) {
    let out = foam_command(app).args(args).arg("-case").arg(case).output().unwrap();
    assert!(
        out.status.success(),
        "{app} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
