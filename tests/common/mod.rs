//! What the integration tests share: the binary under test, a run's JSON, and the rule for the Debian tools a test
//! needs (there, or the test fails saying how to install it — unless its skip variable is set to 1).
#![allow(dead_code)] // each test file uses a part

use std::path::Path;
use std::process::Command;

/// The `seepdem` binary of this build.
pub fn seepdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_seepdem"))
}

/// A JSON file (a run's `summary.json`).
pub fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Whether `tool` is on PATH.
pub fn on_path(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

/// `tool` is on PATH: true. Otherwise false with a SKIPPED line where `skip_var` is 1, else a panic that names
/// the Debian package to install (`./test.sh` installs them all).
pub fn tool_or_skip(tool: &str, package: &str, skip_var: &str) -> bool {
    if on_path(tool) {
        return true;
    }
    if std::env::var(skip_var).is_ok_and(|v| v == "1") {
        println!("SKIPPED: {tool} is not on PATH ({skip_var}=1)");
        return false;
    }
    panic!("{tool} is not on PATH: apt-get install {package} (or {skip_var}=1 to skip)");
}
