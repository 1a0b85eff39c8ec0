//! Test helpers shared by the workspace's tests (dev-dependency only).
//!
//! The independent peer tools (the Python `mcap`, `cantools`,
//! `objective-rating-metrics`, `pyisomme` and `scipy` packages) live in a
//! private virtual environment under `target/py-peers`, created on first use
//! by `scripts/py-peers`. Tests call [`python`] and run their checks through
//! it, so the README's single test command needs no other set-up.
//!
//! HTML pages (reports, the atlas) are checked in a real browser: [`chromium`]
//! finds headless Chromium, installing Debian's `chromium` package on first use
//! (`scripts/chromium`); [`chromium_rendered`] lists every figure as laid out
//! after the page loaded; [`chromium_screenshot`] renders a PNG.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The workspace root (the directory holding the top-level `Cargo.toml`).
pub fn workspace_root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .ancestors()
            .nth(2)
            .expect("crates/sled-testkit sits two levels below the workspace root")
            .to_path_buf()
    })
}

/// The path of the peer tools' Python interpreter, creating its environment
/// on first use. Panics with the installer's output if it cannot be made:
/// a peer check that cannot run is a failure, not a skip.
pub fn python() -> &'static Path {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        let script = workspace_root().join("scripts/py-peers");
        let out = Command::new(&script)
            .output()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", script.display()));
        assert!(
            out.status.success(),
            "{} failed ({}):\n{}",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
    })
}

/// Runs a Python snippet with the peer tools, passing `args` as `sys.argv[1:]`;
/// returns its standard output. Panics (failing the test) with its standard
/// error if the script exits non-zero.
pub fn run_python(script: &str, args: &[&str]) -> String {
    let out = Command::new(python())
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "python peer check failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

/// The path of a headless-capable Chromium, installing Debian's `chromium`
/// package on first use (`scripts/chromium`, as root with apt-get). Panics
/// with the installer's output if no browser can be had: a rendering check
/// that cannot run is a failure, not a skip.
pub fn chromium() -> &'static Path {
    static BROWSER: OnceLock<PathBuf> = OnceLock::new();
    BROWSER.get_or_init(|| {
        let script = workspace_root().join("scripts/chromium");
        let out = Command::new(&script)
            .output()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", script.display()));
        assert!(
            out.status.success(),
            "{} failed ({}): no Chromium for the rendering tests:\n{}",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
    })
}

/// A fresh, empty directory under the system temp directory (removed by the caller).
fn fresh_dir(what: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let dir = std::env::temp_dir().join(format!(
        "sledctl-{what}-{}-{}-{nanos}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs headless Chromium on `page` (a local file) with `extra` arguments
/// (`--dump-dom`, `--screenshot=...`), a fresh profile and the flags that keep
/// it off the network and quiet; returns its standard output. Panics if it
/// fails or takes more than two minutes.
pub fn run_chromium(page: &Path, extra: &[&str]) -> String {
    let profile = fresh_dir("chromium-profile");
    let page = page
        .canonicalize()
        .unwrap_or_else(|e| panic!("{}: {e}", page.display()));
    let mut child = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--allow-file-access-from-files",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(format!("file://{}", page.display()))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", chromium().display()));
    // Read both pipes off this thread so a chatty browser never blocks on them.
    let mut stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let out_reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        std::io::Read::read_to_end(&mut stdout, &mut s).map(|_| s)
    });
    let err_reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        std::io::Read::read_to_end(&mut stderr, &mut s).map(|_| s)
    });
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            let _ = std::fs::remove_dir_all(&profile);
            panic!("chromium on {} took more than 120 s", page.display());
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let out = out_reader.join().unwrap().unwrap_or_default();
    let err = err_reader.join().unwrap().unwrap_or_default();
    let _ = std::fs::remove_dir_all(&profile);
    assert!(
        status.success(),
        "chromium failed on {} ({status}):\n{}",
        page.display(),
        String::from_utf8_lossy(&err)
    );
    String::from_utf8_lossy(&out).into_owned()
}

/// One image or inline SVG as Chromium laid it out.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// `img` or `svg`.
    pub tag: String,
    /// Its own id, or the id of its nearest ancestor that has one.
    pub id: String,
    /// Layout size, CSS px.
    pub width: f64,
    pub height: f64,
    /// An `<img>` finished loading with a non-zero natural size (always true for `<svg>`).
    pub loaded: bool,
}

const PROBE: &str = r#"<script>
window.addEventListener('load', function () {
  var out = [];
  var els = document.querySelectorAll('img, svg');
  for (var i = 0; i < els.length; i++) {
    var e = els[i];
    var tag = e.tagName.toLowerCase();
    if (tag === 'svg' && e.parentElement && e.parentElement.closest('svg')) continue;
    var r = e.getBoundingClientRect();
    var loaded = tag === 'img' ? (e.complete && e.naturalWidth > 0 && e.naturalHeight > 0) : true;
    var holder = e.id ? e : e.closest('[id]');
    out.push([tag, holder ? holder.id : '', r.width.toFixed(2), r.height.toFixed(2), loaded ? '1' : '0'].join('|'));
  }
  var pre = document.createElement('pre');
  // The markers are put together here so that the script's own text never contains them.
  var mark = 'SLEDCTL-' + 'PROBE-';
  pre.textContent = mark + 'BEGIN\n' + out.join('\n') + '\n' + mark + 'END';
  document.body.appendChild(pre);
});
</script>"#;

/// Opens an HTML page in headless Chromium and reports every `<img>` and
/// (outermost) `<svg>` as laid out after the page's `load` event: the check
/// that a report's figures are really there. The page is probed through a
/// copy beside it (so relative links resolve) with a small measuring script
/// appended; the page itself is not changed.
pub fn chromium_rendered(page: &Path) -> Vec<Rendered> {
    let html = std::fs::read_to_string(page).unwrap_or_else(|e| panic!("{}: {e}", page.display()));
    let probe = page.with_file_name(format!(
        ".probe-{}-{}",
        std::process::id(),
        page.file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("page.html")
    ));
    let injected = match html.rfind("</body>") {
        Some(i) => format!("{}{PROBE}{}", &html[..i], &html[i..]),
        None => format!("{html}{PROBE}"),
    };
    std::fs::write(&probe, injected).unwrap();
    let dom = run_chromium(&probe, &["--dump-dom", "--virtual-time-budget=10000"]);
    let _ = std::fs::remove_file(&probe);
    let begin = dom.find("SLEDCTL-PROBE-BEGIN").unwrap_or_else(|| {
        panic!(
            "the probe did not run in {}: the page never loaded",
            page.display()
        )
    });
    let end = dom[begin..]
        .find("SLEDCTL-PROBE-END")
        .map(|e| begin + e)
        .expect("the probe's output is cut");
    dom[begin + "SLEDCTL-PROBE-BEGIN".len()..end]
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.trim().split('|').collect();
            assert_eq!(f.len(), 5, "probe line {l:?}");
            Rendered {
                tag: f[0].to_string(),
                id: f[1].to_string(),
                width: f[2].parse().unwrap(),
                height: f[3].parse().unwrap(),
                loaded: f[4] == "1",
            }
        })
        .collect()
}

/// Renders `page` to a PNG screenshot of `width`×`height` px at `out`.
pub fn chromium_screenshot(page: &Path, out: &Path, width: u32, height: u32) {
    let shot = format!("--screenshot={}", out.display());
    let size = format!("--window-size={width},{height}");
    run_chromium(page, &[&shot, &size, "--hide-scrollbars"]);
    assert!(
        out.exists(),
        "chromium wrote no screenshot at {}",
        out.display()
    );
}

/// What anyhow's `{:#}` prints of an error: its text and each source's,
/// joined by `": "` (the tests that check a cause is said once).
pub fn error_chain_text(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut next = e.source();
    while let Some(s) = next {
        text.push_str(": ");
        text.push_str(&s.to_string());
        next = s.source();
    }
    text
}

/// Runs this test binary's `postgres::` tests against a real PostgreSQL from
/// the README's test command: `scripts/pg-test` (Debian's `postgresql`,
/// installed if missing and possible) starts a throwaway cluster, runs the
/// binary with `SLEDCTL_TEST_POSTGRES` set, and removes the cluster. Asserts
/// that exactly `expected` tests passed; where PostgreSQL cannot be
/// installed the script says the tests were SKIPPED, and so does this. Does
/// nothing when already inside the script (the `postgres::` tests run there).
pub fn run_postgres_tests_of_this_binary(expected: usize) {
    if std::env::var_os("SLEDCTL_TEST_POSTGRES").is_some() {
        return;
    }
    let script = workspace_root().join("scripts/pg-test");
    let exe = std::env::current_exe().unwrap();
    let out = Command::new(&script)
        .arg(&exe)
        .args(["postgres::", "--test-threads", "2"])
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
    if stderr.contains("the PostgreSQL tests are SKIPPED") {
        eprintln!("{stderr}");
        return;
    }
    // libtest's summary: every postgres:: test ran, and none skipped itself.
    assert!(
        stdout.contains(&format!("test result: ok. {expected} passed; 0 failed")),
        "{stdout}\n{stderr}"
    );
    assert!(!stderr.contains("SKIPPED"), "{stderr}");
}
