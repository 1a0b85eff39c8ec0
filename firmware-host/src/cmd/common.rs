//! What several subcommands share: the pulse catalog (shipped plus a lab's
//! own directory), resolving a pulse id or file, reading a rig, and starting
//! the live view (`--live`).

use std::path::Path;

use anyhow::{Context, Result};
use sled_config::{RigConfig, load};
use sled_pulse::{Catalog, Pulse};

/// The catalog: the shipped pulses plus those in `dir` (a lab's own).
pub fn catalog(dir: Option<&Path>) -> Result<Catalog> {
    Ok(sled_host::setup::catalog(dir)?)
}

/// A pulse by catalog id (`fig17:3`, `fig3:LL2(...)`, `far25.562:test2`) or
/// by a path to a `.csv` or `.toml` pulse file.
pub fn pulse(id: &str, catalog: &Catalog) -> Result<Pulse> {
    match load::resolve_pulse(id, catalog, Path::new(".")) {
        Ok(p) => Ok(p),
        // The catalog's own message names the id and what exists.
        Err(e @ sled_config::ConfigError::Pulse(_)) => Err(e.into()),
        Err(e) => Err(anyhow::Error::new(e).context(format!("pulse file `{id}`"))),
    }
}

/// Prints to standard output; a closed pipe (`| head`) ends quietly. Every
/// command prints through this or [`Lines`], never `println!` (which panics
/// on a closed pipe).
pub fn print(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// Standard output for a stream of lines (`can dump`, `can decode`), which
/// cannot be built first and printed once: [`Lines::line`] says whether the
/// reader is still there, so the stream ends at a closed pipe (`| head`) as
/// at its natural end.
pub struct Lines {
    out: std::io::StdoutLock<'static>,
}

impl std::fmt::Debug for Lines {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Lines(stdout)")
    }
}

impl Lines {
    /// Locks standard output for the stream.
    pub fn stdout() -> Lines {
        Lines {
            out: std::io::stdout().lock(),
        }
    }

    /// Writes `text` and a newline: `Ok(false)` once the pipe is closed.
    pub fn line(&mut self, text: &str) -> Result<bool> {
        use std::io::Write;
        match writeln!(self.out, "{text}") {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
            Err(e) => Err(e.into()),
        }
    }

    /// Flushes what is buffered (a closed pipe is not an error here either).
    pub fn finish(mut self) -> Result<()> {
        use std::io::Write;
        match self.out.flush() {
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
            _ => Ok(()),
        }
    }
}

/// A clap parser for the names of a library enum (its `NAMES`, the one
/// list of them), each with its help where `help` gives one: `--help` lists
/// them as a `clap::ValueEnum` would.
pub fn named<T: Copy + Send + Sync + 'static>(
    names: &'static [(&'static str, T)],
    help: fn(T) -> Option<&'static str>,
) -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    let values = names.iter().map(move |&(name, v)| match help(v) {
        Some(h) => PossibleValue::new(name).help(h),
        None => PossibleValue::new(name),
    });
    PossibleValuesParser::new(values).try_map(move |s: String| {
        (names.iter().find(|(n, _)| *n == s).map(|&(_, v)| v)).ok_or("not one of the names")
    })
}

/// A rig file, or the name of a shipped rig (`mock`, `lab-can0`) when no
/// such file exists.
pub fn rig(arg: &Path) -> Result<RigConfig> {
    Ok(sled_host::setup::rig(arg)?)
}

/// Writes `text` to `path`, `-` meaning standard output.
pub fn write_out(path: &Path, text: &str) -> Result<()> {
    if path == Path::new("-") {
        return print(text);
    }
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// Appends one formatted line to a `String` (output is built, then printed
/// once with [`print`]).
macro_rules! outln {
    ($out:expr) => {
        $out.push('\n')
    };
    ($out:expr, $($arg:tt)*) => {{
        $out.push_str(&format!($($arg)*));
        $out.push('\n');
    }};
}
pub(crate) use outln;

/// `--live [ADDR]`: starts the live view (`sled_live`) and says on stderr
/// where Foxglove finds it (with port 0, the port the OS chose).
pub fn live_view(addr: &str) -> Result<std::sync::Arc<sled_live::LiveServer>> {
    let server = sled_live::LiveServer::start(sled_live::parse_addr(addr)?, Default::default())?;
    eprintln!(
        "live view: {} (Foxglove: Open connection > Foxglove WebSocket; publish-only)",
        server.url()
    );
    Ok(server)
}
