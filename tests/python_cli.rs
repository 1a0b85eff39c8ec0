//! The sledctl Python package (python/) from the README's test command:
//! `scripts/py-test` builds its wheel (release, cached by a hash of its
//! sources), installs it in a private virtual environment under
//! `target/py-test` and runs the pytest suite `python/tests`, which compares
//! the package with this build's `sledctl` (simulate against `sim --json`,
//! read_record against `log export`, filter_cfc against `filter`, a Dask
//! LocalCluster sweep against `sweep --json`, bad input as ValueError).
//! A failing pytest fails this test, with its output.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::Command;

#[test]
fn the_python_package_passes_its_pytest_suite() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let script = root.join("scripts/py-test");
    let out = Command::new(&script)
        .env("SLEDCTL_BIN", env!("CARGO_BIN_EXE_sledctl"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", script.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{} failed ({}):\n--- stdout\n{stdout}\n--- stderr\n{stderr}",
        script.display(),
        out.status
    );
    // pytest's closing line: a suite that ran nothing is a failure too.
    let last = stdout
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("");
    assert!(
        last.contains(" passed") && !last.contains("failed") && !last.contains("error"),
        "pytest's summary: {last}\n{stdout}"
    );
}
