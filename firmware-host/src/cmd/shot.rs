//! What `run`, `demo` and `tune` share: reading a rig and a test into a
//! plan (with the learned command, if `tune` left one), the terminal's view
//! of a shot (plan, confirmation, steps, a live status line, a progress bar
//! for the post-shot work), the report, and the summary as text or JSON.
//!
//! Exit status of a shot: 0 completed, 2 aborted, 3 declined (nothing was
//! touched), 1 an error before or around the shot.

use std::collections::BTreeMap;
use std::io::{BufRead, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use sled_config::{RigConfig, TestConfig, builtin, load};
use sled_host::learned::{self, Learned};
use sled_host::plan::{Plan, PlanRequest, Source};
use sled_host::rt::RtRequest;
use sled_host::runner::{LiveStatus, Observer, Outcome, RunOptions, ShotResult};
use sled_record::Level;

use super::common::{self, outln};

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

/// A rig, a test and everything they name, read once.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub rig: RigConfig,
    pub rig_source: Source,
    pub test: TestConfig,
    pub test_source: Source,
    pub seat: sled_config::SeatPreset,
    pub seat_source: Option<Source>,
    pub pulse: sled_pulse::Pulse,
    pub rule: Option<sled_pulse::AcceptanceRule>,
}

fn shipped_test(name: &str) -> Option<&'static str> {
    match name {
        "standard" => Some("rig-config/tests/standard.toml"),
        "far25-562-test2" => Some("rig-config/tests/far25-562-test2.toml"),
        _ => None,
    }
}

/// Reads `--rig` (a file, or `mock` / `lab-can0`) and `--test` (a file, or
/// `standard` / `far25-562-test2`).
pub fn load(rig_arg: &Path, test_arg: &Path) -> Result<Loaded> {
    let rig = common::rig(rig_arg)?;
    let rig_source = if rig_arg.exists() {
        Source {
            name: rig_arg.display().to_string(),
            text: load::read(rig_arg).with_context(|| format!("rig `{}`", rig_arg.display()))?,
        }
    } else {
        let name = format!("rig-config/rigs/{}.toml", rig_arg.display());
        Source {
            text: builtin::file(&name).unwrap_or_default().to_string(),
            name,
        }
    };
    let catalog = common::catalog(None)?;
    let (test, test_source, base_dir) = match test_arg.to_str().and_then(shipped_test) {
        Some(name) if !test_arg.exists() => {
            let text = builtin::file(name).unwrap_or_default();
            let test = match name {
                "rig-config/tests/standard.toml" => builtin::standard_test(),
                _ => builtin::far25_test2(),
            }
            .with_context(|| format!("the shipped test `{name}`"))?;
            (
                test,
                Source {
                    name: name.into(),
                    text: text.into(),
                },
                PathBuf::from("."),
            )
        }
        _ => {
            let test = load::load_test(test_arg, &catalog)
                .with_context(|| format!("test `{}`", test_arg.display()))?;
            let text = load::read(test_arg)?;
            (
                test,
                Source {
                    name: test_arg.display().to_string(),
                    text,
                },
                test_arg.parent().unwrap_or(Path::new(".")).to_path_buf(),
            )
        }
    };
    let base = load::resolve_seat(&test.seat, &base_dir)
        .with_context(|| format!("the seat of test `{}`", test.id))?;
    let seat = test.seat_with_overrides(&base);
    let seat_source = match &test.seat {
        sled_config::SeatRef::File(f) => {
            let path = base_dir.join(f);
            Some(Source {
                name: path.display().to_string(),
                text: load::read(&path)?,
            })
        }
        sled_config::SeatRef::Builtin(_) => None,
    };
    let pulse = load::resolve_pulse(test.pulse.as_str(), &catalog, &base_dir)
        .with_context(|| format!("the pulse `{}` of test `{}`", test.pulse.as_str(), test.id))?;
    let rule = match &test.acceptance {
        Some(id) => Some(
            catalog
                .resolve(id)
                .with_context(|| format!("the acceptance rule `{id}` of test `{}`", test.id))?
                .acceptance
                .with_context(|| {
                    format!(
                        "test `{}`: acceptance `{id}` names a pulse without an acceptance rule",
                        test.id
                    )
                })?,
        ),
        None => pulse.acceptance.clone(),
    };
    Ok(Loaded {
        rig,
        rig_source,
        test,
        test_source,
        seat,
        seat_source,
        pulse,
        rule,
    })
}

/// The plan of a shot: with `learned` when given, else the profiler's.
pub fn plan(
    l: &Loaded,
    learned: Option<(Learned, PathBuf)>,
    bus: Option<&str>,
    arm_window_s: Option<f64>,
) -> Result<Plan> {
    let mut rig = l.rig.clone();
    if let Some(b) = bus {
        rig.can.interface = b.to_string();
    }
    Plan::build(PlanRequest {
        rig,
        rig_source: l.rig_source.clone(),
        test: l.test.clone(),
        test_source: l.test_source.clone(),
        seat: l.seat.clone(),
        seat_source: l.seat_source.clone(),
        rule: l.rule.clone(),
        pulse: l.pulse.clone(),
        learned,
        arm_window_s,
    })
    .with_context(|| format!("planning test `{}` on rig `{}`", l.test.id, l.rig.name))
}

/// Where the learned command of this rig, test and profile is kept.
pub fn learned_path(out_dir: &Path, plan: &Plan) -> PathBuf {
    let key = learned::key(&plan.req.rig.name, &plan.req.test.id, plan.base_crc);
    learned::path(out_dir, &key)
}

/// The plan for a `run`: the learned command if one fits, else the
/// profiler's (the plan says which, and why a learned one is not used).
pub fn plan_with_learned(
    l: &Loaded,
    out_dir: &Path,
    use_learned: bool,
    bus: Option<&str>,
    arm_window_s: Option<f64>,
) -> Result<Plan> {
    let base = plan(l, None, bus, arm_window_s)?;
    if !use_learned {
        return Ok(base);
    }
    let path = learned_path(out_dir, &base);
    match Learned::load(&path)? {
        Some(found) => plan(l, Some((found, path)), bus, arm_window_s),
        None => Ok(base),
    }
}

/// Run options from the command line.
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
        software: crate::cmd::version::software(),
        ..RunOptions::default()
    })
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
        let mut o = String::new();
        outln!(o, "  pre-shot checks (zero offset, noise RMS, range):");
        for z in results {
            outln!(
                o,
                "    {} {:20} offset {:+10.4} {:4} noise {:8.4} over {} samples{}",
                if z.failure.is_some() { "FAIL" } else { "ok  " },
                z.channel,
                z.offset,
                z.unit,
                z.noise_rms,
                z.samples,
                z.failure
                    .as_ref()
                    .map(|f| format!(": {f}"))
                    .unwrap_or_default()
            );
        }
        self.line(o.trim_end());
    }

    fn live(&mut self, s: &LiveStatus) {
        let peaks: Vec<String> = s
            .peaks
            .iter()
            .map(|(n, v, u)| format!("{n} {v:.0} {u}"))
            .collect();
        let text = format!(
            "{:8} t {:+7.3} s  v {:6.2} m/s  x {:6.3} m  a {:6.2} g  {}{}",
            s.state.to_string(),
            s.t_s,
            s.velocity_mps,
            s.position_m,
            s.accel_g,
            peaks.join("  "),
            if s.overruns > 0 {
                format!("  overruns {}", s.overruns)
            } else {
                String::new()
            }
        );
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
        let verdict = s
            .result
            .acceptance
            .as_ref()
            .map_or("not judged".to_string(), |v| {
                let failed: Vec<&str> = v
                    .checks
                    .iter()
                    .filter(|c| !c.ok)
                    .map(|c| c.name.as_str())
                    .collect();
                if let Some(why) = &v.invalid {
                    format!("not judged on {} ({why})", v.rule)
                } else if v.passed {
                    format!("meets {}", v.rule)
                } else {
                    format!("misses {} ({})", v.rule, failed.join(", "))
                }
            });
        self.line(&format!(
            "shot {}: {}; RMS error {:.3} g, peak error {:.3} g over the pulse; {verdict}{}",
            s.shot,
            s.result.outcome_word(),
            s.rms_error_g,
            s.peak_error_g,
            if s.flew_learned {
                " (flew the learned command)"
            } else {
                " (flew the profiler's command)"
            }
        ));
    }
}

/// The report of a record: the HTML page's path, or why there is none.
pub fn write_report(record: &Path) -> std::result::Result<PathBuf, String> {
    sled_report::report_file(record, None, &sled_report::ReportOptions::default())
        .map(|(_, w)| w.html)
        .map_err(|e| format!("the report of {} failed: {e}", record.display()))
}

/// One channel's peaks in the JSON.
#[derive(Debug, Serialize)]
pub struct PeakJson {
    pub unit: String,
    pub measured: Option<f64>,
    pub measured_time_s: Option<f64>,
    /// The lockstep simulation on the measured sled acceleration.
    pub simulated: Option<f64>,
    /// The simulator on the command pulse, before the shot.
    pub predicted: Option<f64>,
    pub sim_output: Option<String>,
}

/// The JSON object of a shot (`run --json`, `demo --json`).
pub fn json(r: &ShotResult, report: Option<&Path>, plan: &Plan) -> serde_json::Value {
    let mut peaks: BTreeMap<String, PeakJson> = BTreeMap::new();
    for p in &r.peaks {
        peaks.insert(
            p.channel.clone(),
            PeakJson {
                unit: p.unit.clone(),
                measured: p.measured,
                measured_time_s: p.measured_time_s,
                simulated: p.lockstep,
                predicted: p.prediction,
                sim_output: p.sim.clone(),
            },
        );
    }
    serde_json::json!({
        "outcome": r.outcome_word(),
        "abort_reason": r.abort_reason(),
        "safe_confirmation": r.safe_confirmation,
        "record": r.record,
        "report": report,
        "test": plan.req.test.id,
        "rig": plan.req.rig.name,
        "pulse": plan.req.pulse.id,
        "learned_command": plan.learned.as_ref().map(|l| &l.path),
        "peaks": peaks,
        "sled": {
            "peak_accel_g": r.sled_peak_accel_g,
            "peak_velocity_mps": r.sled_peak_velocity_mps,
            "peak_position_m": r.sled_peak_position_m,
        },
        "simulated": r.simulated,
        "acceptance": r.acceptance,
        "realtime": r.realtime,
        "loop_timing": r.loop_timing,
        "setpoint_latency": r.setpoint_latency,
        "allocations_on_control_thread": r.allocations_on_control_thread,
        "preshot": r.preshot,
        "missing_samples": r.missing_samples,
        "warnings": r.warnings,
    })
}

/// The summary for people.
pub fn summary(r: &ShotResult, report: Option<&Path>, report_error: Option<&str>) -> String {
    let mut o = String::new();
    match &r.outcome {
        Outcome::Completed => outln!(o, "shot COMPLETED"),
        Outcome::Aborted { reason } => outln!(o, "shot ABORTED: {reason}"),
        Outcome::Declined => outln!(o, "shot declined: nothing was sent to the rig"),
    }
    if let Some(c) = &r.safe_confirmation {
        outln!(o, "  safe: {c}");
    }
    if let (Some(a), Some(v), Some(x)) = (
        r.sled_peak_accel_g,
        r.sled_peak_velocity_mps,
        r.sled_peak_position_m,
    ) {
        outln!(o, "  sled: peak {a:.2} g, {v:.2} m/s, travel {x:.3} m");
    }
    if let Some(v) = &r.acceptance {
        outln!(
            o,
            "  pulse acceptance ({}): {}",
            v.rule,
            match &v.invalid {
                Some(why) => format!("INVALID ({why})"),
                None => v.word().to_string(),
            }
        );
        for c in &v.checks {
            outln!(
                o,
                "    {} {:15} {} (required {})",
                if c.ok { "ok  " } else { "FAIL" },
                c.name,
                c.measured,
                c.required
            );
        }
    }
    if r.peaks.iter().any(|p| p.measured.is_some()) {
        outln!(
            o,
            "  {:20} {:>12} {:>12} {:>12}",
            "channel",
            "measured",
            "simulated",
            "predicted"
        );
        let f = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.1}"));
        for p in &r.peaks {
            outln!(
                o,
                "  {:20} {:>12} {:>12} {:>12} {}",
                p.channel,
                f(p.measured),
                f(p.lockstep),
                f(p.prediction),
                p.unit
            );
        }
    }
    if let Some(g) = &r.missing_samples {
        o.push_str(&sled_record::describe::gaps_lines(g, "  missing: "));
    }
    if let Some(t) = &r.loop_timing {
        outln!(
            o,
            "  control loop: {}",
            serde_json::to_string(t).unwrap_or_default()
        );
    }
    if !r.realtime.is_empty() {
        outln!(o, "  real time: {}", r.realtime);
    }
    for w in &r.warnings {
        outln!(o, "  warning: {w}");
    }
    if let Some(p) = &r.record {
        outln!(o, "  record: {}", p.display());
    }
    match (report, report_error) {
        (Some(p), _) => outln!(o, "  report: {}", p.display()),
        (None, Some(e)) => outln!(o, "  report: none ({e})"),
        _ => {}
    }
    o
}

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
