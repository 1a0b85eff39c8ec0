//! What `run`, `demo` and `tune` share: reading a rig and a test into a
//! plan (with the learned command, if `tune` left one), the terminal's view
//! of a shot (plan, confirmation, steps, a live status line, a progress bar
//! for the post-shot work), the report, and the summary as text or JSON.
//!
//! Exit status of a shot: 0 completed, 2 aborted, 3 declined (nothing was
//! touched), 1 an error before or around the shot.

use std::io::{BufRead, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use sled_host::plan::Plan;
use sled_host::rt::RtRequest;
use sled_host::runner::{LiveStatus, Observer, Outcome, RunOptions, ShotResult};
use sled_host::shot_summary;
use sled_record::Level;

use super::common;

/// Consecutive overruns that abort a shot on a rig.
pub const OVERRUN_ABORT_DEFAULT: u32 = 5;

/// The same for `demo`: the mock rig shares a possibly busy desktop or VM
/// whose stalls of 10–30 ms (docs/performance.md, "Control loop") would
/// otherwise abort the embedded default now and then; no sled is at stake.
pub const OVERRUN_ABORT_DEMO: u32 = 20;

/// Options every shot command takes.
#[derive(Debug, Clone, clap::Args)]
pub struct ShotOptions {
    /// Where the record goes (default `logs/`); learned commands live in
    /// `<DIR>/learned/`.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object at the end (the plan and progress go to stderr).
    #[arg(long)]
    pub json: bool,
    /// From the operator's confirmation to the fire (connect, upload,
    /// pre-shot checks and arming happen in it), e.g. `3 s`.
    #[arg(long, value_name = "TIME", default_value = "3 s")]
    pub countdown: String,
    /// The arm window (default: the rig's `control.arm_window`), e.g. `30 s`.
    #[arg(long, value_name = "TIME")]
    pub arm_window: Option<String>,
    /// Do not write the HTML report after the shot.
    #[arg(long)]
    pub no_report: bool,
    /// Fly the profiler's command even if `tune` saved a learned one.
    #[arg(long)]
    pub no_learned: bool,
    /// Clear latched sled faults (HOST_Reset) before the shot.
    #[arg(long)]
    pub reset_faults: bool,
    /// SCHED_FIFO priority of the control thread (0: the default scheduler).
    #[arg(long, value_name = "1-99", default_value_t = 80)]
    pub fifo_priority: i32,
    /// Do not lock the process's memory (mlockall).
    #[arg(long)]
    pub no_mlock: bool,
    /// Pin the control thread to this CPU.
    #[arg(long, value_name = "N")]
    pub cpu: Option<usize>,
    /// Consecutive control-loop overruns that abort a shot (default 5;
    /// `demo`, on the mock rig, 20).
    #[arg(long, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub overrun_abort: Option<u32>,
    /// Samples of the prediction corridor (the simulator's 90 % bands over
    /// its uncertain readings), computed beside the pre-shot checks; 0: none.
    #[arg(long, value_name = "N", default_value_t = 200,
          value_parser = corridor_samples)]
    pub corridor: usize,
    /// Seed of the corridor's Monte Carlo (same seed, same bands).
    #[arg(long, value_name = "S", default_value_t = sled_study::uncertainty::DEFAULT_SEED)]
    pub corridor_seed: u64,
    /// Shoot although a sensor's calibration is past due, for this reason
    /// (kept in the record, `sledctl log info` shows it).
    #[arg(long, value_name = "REASON")]
    pub calibration_override: Option<String>,
    /// Serve the live view during the shot: a Foxglove WebSocket server on
    /// ADDR (default 127.0.0.1:8765) publishing the record's topics as they
    /// are written. It accepts no command.
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = sled_live::DEFAULT_ADDR)]
    pub live: Option<String>,
}

/// `--corridor N`: 0 (none) or 2 to 100000 samples.
pub(crate) fn corridor_samples(text: &str) -> std::result::Result<usize, String> {
    let n: usize = text
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a number of samples"))?;
    if n == 1 || n > 100_000 {
        return Err(format!(
            "{n} samples: a corridor needs 2 to 100000 (0 for none)"
        ));
    }
    Ok(n)
}

impl ShotOptions {
    /// Where records (and `learned/`) go: `--out`, or `logs/`.
    pub fn out_dir(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| PathBuf::from("logs"))
    }

    /// `--arm-window` in seconds, when given (else the rig's).
    pub fn arm_window_s(&self) -> Result<Option<f64>> {
        self.arm_window
            .as_deref()
            .map(|t| seconds("arm-window", t))
            .transpose()
    }
}

/// A duration argument (`3 s`, `500 ms`), in seconds.
pub fn seconds(flag: &str, text: &str) -> Result<f64> {
    let v = sled_units::parse_in(text, "s")
        .with_context(|| format!("--{flag} {text:?}: expected a time, e.g. `3 s`"))?;
    if !(v.is_finite() && v > 0.0) {
        anyhow::bail!("--{flag} {text:?}: must be greater than zero");
    }
    Ok(v)
}

pub use sled_host::setup::{Loaded, learned_path, plan, plan_with_learned};

/// Reads `--rig` (a file, or `mock` / `lab-can0`) and `--test` (a file, or
/// `standard` / `far25-562-test2`) and what the test names.
pub fn load(rig_arg: &Path, test_arg: &Path) -> Result<Loaded> {
    Ok(sled_host::setup::load_shot(rig_arg, test_arg)?)
}

/// The runner's options from the command line; `overrun_default` is the
/// command's own default for `--overrun-abort` ([`OVERRUN_ABORT_DEFAULT`] on
/// a rig, [`OVERRUN_ABORT_DEMO`] for the demo).
pub fn run_options(
    o: &ShotOptions,
    out_dir: &Path,
    yes: bool,
    overrun_default: u32,
) -> Result<RunOptions> {
    let abort = Arc::new(AtomicBool::new(false));
    if let Err(e) = sled_host::signal::abort_on_interrupt(&abort) {
        eprintln!("warning: Ctrl-C will not abort the shot: {e}");
    }
    Ok(RunOptions {
        out_dir: out_dir.to_path_buf(),
        yes,
        countdown_s: seconds("countdown", &o.countdown)?,
        rt: RtRequest {
            fifo_priority: (o.fifo_priority > 0).then_some(o.fifo_priority.min(99)),
            lock_memory: !o.no_mlock,
            cpu: o.cpu,
        },
        abort_flag: abort,
        reset_faults: o.reset_faults,
        overrun_abort_streak: o.overrun_abort.unwrap_or(overrun_default),
        corridor: (o.corridor > 0).then_some(sled_host::corridor::CorridorOptions {
            samples: o.corridor,
            seed: o.corridor_seed,
        }),
        calibration_override: o.calibration_override.clone(),
        live: match &o.live {
            Some(addr) => Some(common::live_view(addr)? as sled_record::SharedTap),
            None => None,
        },
        software: crate::cmd::version::software(),
        ..RunOptions::default()
    })
}

/// The sensors' calibrations on the shot's day (`opts.today`): each warning
/// on stderr, and an error naming every expired sensor unless overridden, so
/// a refused shot touches nothing (the supervisor refuses to arm on the same
/// rule).
pub fn calibration_gate(loaded: &Loaded, opts: &RunOptions) -> Result<()> {
    if let Some(r) = &opts.calibration_override
        && r.trim().is_empty()
    {
        anyhow::bail!("--calibration-override needs a reason (it goes into the record)");
    }
    let check = sled_host::setup::calibrations(
        &loaded.rig,
        opts.today,
        opts.calibration_override.as_deref(),
    );
    for w in &check.warnings {
        eprintln!("warning: {w}");
    }
    Ok(sled_host::setup::refuse_expired(&loaded.rig, &check)?)
}

/// `abort` typed on stdin (a line) aborts the shot, like Ctrl-C.
pub fn abort_on_stdin(flag: Arc<AtomicBool>) {
    let _ = std::thread::Builder::new()
        .name("stdin-abort".into())
        .spawn(move || {
            let stdin = std::io::stdin();
            for line in stdin.lock().lines() {
                match line {
                    Ok(l) if l.trim().eq_ignore_ascii_case("abort") => {
                        flag.store(true, Ordering::Release);
                    }
                    Ok(_) => {}
                    Err(_) => break,
                }
            }
        });
}

/// The terminal's view of a shot. With `--json`, everything but the final
/// object goes to stderr.
pub struct Terminal {
    json: bool,
    tty: bool,
    live: Option<ProgressBar>,
    post: Option<ProgressBar>,
    last_line: Option<Instant>,
    started_stdin: Option<Arc<AtomicBool>>,
}

impl std::fmt::Debug for Terminal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Terminal")
            .field("json", &self.json)
            .finish()
    }
}

impl Terminal {
    pub fn new(json: bool, abort: Option<Arc<AtomicBool>>) -> Terminal {
        Terminal {
            json,
            tty: std::io::stderr().is_terminal(),
            live: None,
            post: None,
            last_line: None,
            started_stdin: abort,
        }
    }

    fn out(&self, text: &str) {
        if self.json {
            eprint!("{text}");
        } else {
            let _ = common::print(text);
        }
    }

    fn line(&mut self, text: &str) {
        match &self.live {
            Some(pb) => pb.println(text),
            None => eprintln!("{text}"),
        }
    }
}

impl Observer for Terminal {
    fn plan(&mut self, plan: &Plan) {
        self.out(&plan.describe());
    }

    fn corridor(&mut self, plan: &Plan, c: &sled_host::corridor::Corridor) {
        let text = c.describe(plan);
        match &self.live {
            Some(pb) => pb.println(text.trim_end()),
            None => self.out(&text),
        }
    }

    fn confirm(&mut self, plan: &Plan) -> bool {
        eprint!(
            "Arm and fire test `{}` on rig `{}` ({})? Type `fire` to go on: ",
            plan.req.test.id, plan.req.rig.name, plan.req.rig.can.interface
        );
        let _ = std::io::stderr().flush();
        let mut answer = String::new();
        let ok = std::io::stdin().lock().read_line(&mut answer).is_ok()
            && answer.trim().eq_ignore_ascii_case("fire");
        if !ok {
            eprintln!("not confirmed: nothing was sent to the rig");
        }
        ok
    }

    fn step(&mut self, text: &str) {
        // Once past the confirmation, `abort` on stdin aborts.
        if let Some(flag) = self.started_stdin.take() {
            abort_on_stdin(flag);
        }
        if self.live.is_none() && self.tty {
            let pb = ProgressBar::new_spinner();
            pb.set_style(
                ProgressStyle::with_template("{spinner} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            pb.enable_steady_tick(Duration::from_millis(100));
            self.live = Some(pb);
        }
        self.line(&format!("  · {text}"));
    }

    fn note(&mut self, level: Level, text: &str) {
        let tag = match level {
            Level::Error => "ERROR",
            Level::Warning => "warning",
            _ => "note",
        };
        self.line(&format!("  {tag}: {text}"));
    }

    fn preshot(&mut self, results: &[sled_host::preshot::ChannelZero]) {
        self.line(&shot_summary::preshot_lines(results));
    }

    fn live(&mut self, s: &LiveStatus) {
        let text = shot_summary::live_line(s);
        match &self.live {
            Some(pb) => pb.set_message(text),
            None => {
                // Not a terminal: a line a second while the sled moves.
                let moving = s.t_s >= 0.0 && s.velocity_mps.abs() > 0.01;
                if moving
                    && self
                        .last_line
                        .is_none_or(|t| t.elapsed() >= Duration::from_secs(1))
                {
                    self.last_line = Some(Instant::now());
                    eprintln!("  {text}");
                }
            }
        }
    }

    fn post_start(&mut self, total: u64) {
        if let Some(pb) = self.live.take() {
            pb.finish_and_clear();
        }
        if self.tty {
            let pb = ProgressBar::new(total);
            pb.set_style(
                ProgressStyle::with_template("  post-shot [{bar:30}] {pos}/{len} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            self.post = Some(pb);
        }
    }

    fn post_step(&mut self, done: u64, what: &str) {
        if let Some(pb) = &self.post {
            pb.set_position(done);
            pb.set_message(what.to_string());
        }
    }

    fn post_end(&mut self) {
        if let Some(pb) = self.post.take() {
            pb.finish_and_clear();
        }
    }
}

impl sled_host::tune::TuneObserver for Terminal {
    fn shot_done(&mut self, s: &sled_host::tune::TuneShot) {
        self.line(&shot_summary::tune_shot_line(s));
    }
}

/// The report of a record: the HTML page's path, or why there is none.
pub fn write_report(record: &Path) -> std::result::Result<PathBuf, String> {
    sled_report::report_file(record, None, &sled_report::ReportOptions::default())
        .map(|(_, w)| w.html)
        .map_err(|e| format!("the report of {} failed: {e}", record.display()))
}

pub use sled_host::shot_summary::{json, summary};

/// The exit status of a shot.
pub fn exit_code(r: &ShotResult) -> ExitCode {
    match r.outcome {
        Outcome::Completed => ExitCode::SUCCESS,
        Outcome::Aborted { .. } => ExitCode::from(2),
        Outcome::Declined => ExitCode::from(3),
    }
}

/// Prints the result and writes the report; returns the exit status.
pub fn finish(
    r: &ShotResult,
    plan: &Plan,
    opts: &ShotOptions,
    obs: &mut Terminal,
) -> Result<(ExitCode, Option<PathBuf>)> {
    if let Some(rec) = &r.record {
        super::log::index_record(rec, plan.req.rig.catalog.url.as_deref());
    }
    let (report, report_error) = match (&r.record, opts.no_report) {
        (Some(rec), false) => {
            obs.line("  · writing the report");
            match write_report(rec) {
                Ok(p) => (Some(p), None),
                Err(e) => (None, Some(e)),
            }
        }
        _ => (None, None),
    };
    if opts.json {
        let mut v = json(r, report.as_deref(), plan);
        if let Some(e) = &report_error {
            v["report_error"] = serde_json::Value::String(e.clone());
        }
        common::print(&format!("{}\n", serde_json::to_string_pretty(&v)?))?;
    } else {
        common::print(&summary(r, report.as_deref(), report_error.as_deref()))?;
    }
    Ok((exit_code(r), report))
}
