//! Helpers shared by integration tests (included with `#[path = ".../tests/support/mod.rs"]`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace root.
pub fn workspace_root() -> PathBuf {
    let mut p = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    while !p.join("Cargo.lock").exists() {
        assert!(
            p.pop(),
            "workspace root not found above {}",
            env!("CARGO_MANIFEST_DIR")
        );
    }
    p
}

/// `../shared/data/<rel>` beside the workspace (or `$FRUITCLOUD_SHARED/data/<rel>`).
pub fn shared_data(rel: &str) -> PathBuf {
    let base = std::env::var_os("FRUITCLOUD_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("../shared"));
    base.join("data").join(rel)
}

/// True when peers are required (CI and `scripts/test.sh` set `FRUITCLOUD_REQUIRE_PEERS=1`).
pub fn peers_required() -> bool {
    std::env::var_os("FRUITCLOUD_REQUIRE_PEERS").is_some_and(|v| v != "0")
}

/// The Python of the test venv (`$FRUITCLOUD_PYTHON` or `<root>/.venv/bin/python`) when it can
/// import every module in `modules`. Without it the test is skipped with a message, unless peers
/// are required, in which case it panics.
pub fn peer_python(modules: &[&str]) -> Option<PathBuf> {
    let py = std::env::var_os("FRUITCLOUD_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join(".venv/bin/python"));
    let ok = py.exists()
        && Command::new(&py)
            .arg("-c")
            .arg(format!("import {}", modules.join(", ")))
            .status()
            .is_ok_and(|s| s.success());
    if ok {
        return Some(py);
    }
    if peers_required() {
        panic!(
            "peer modules {modules:?} not importable by {} (run scripts/setup-venv.sh)",
            py.display()
        );
    }
    eprintln!(
        "skipping: peer modules {modules:?} not importable by {}",
        py.display()
    );
    None
}

/// Runs `python script args...`, panicking with its stderr on failure; returns stdout.
pub fn run_python(py: &Path, script: &str, args: &[&str]) -> String {
    let out = Command::new(py)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("spawn python");
    assert!(
        out.status.success(),
        "python failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 stdout")
}

/// The `metrics` keys of `fruitcloud detect --gt` and `fruitcloud project --gt` (issue contract).
pub const METRIC_KEYS: &[&str] = &[
    "dr",
    "recall",
    "precision",
    "fpr",
    "mdr",
    "f1",
    "tp",
    "fp",
    "md",
    "detections",
    "fruits",
];

/// The P4 keys `fruitcloud detect` and `eval` add to [`METRIC_KEYS`].
pub const P4_METRIC_KEYS: &[&str] = &["success_l", "fdr_l", "success_id", "fdr_id"];

/// Asserts that a `metrics` JSON object has every key of `keys`.
pub fn assert_has_keys(m: &serde_json::Value, keys: &[&str]) {
    for key in keys {
        assert!(m.get(key).is_some(), "metrics lack {key}: {m}");
    }
}

/// Waits for `child` (its stdout/stderr piped) for at most `deadline`, killing it past that
/// with its stderr in the panic message.
pub fn wait_until(
    mut child: std::process::Child,
    what: &str,
    deadline: std::time::Duration,
) -> std::process::Output {
    let t0 = std::time::Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if t0.elapsed() > deadline {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "{what} still running after {deadline:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}
