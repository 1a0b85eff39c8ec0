//! `sledctl replay LOG [--seat PRESET] [--set CODE=VALUE]... [--out DIR] [--json]`:
//! re-simulates a recorded test on its recorded sled acceleration with the
//! recorded simulator set-up, or with another seat preset and changed
//! values (what-if without a new shot), and re-scores the measured channels
//! against it. With no changes it reproduces the recorded lockstep
//! simulation; the design-variable peaks of both are printed side by side.
//!
//! Works on truncated records: the re-simulation runs on the sled
//! acceleration that was recovered, and says so.
//!
//! The prediction corridor is recomputed on the measured sled acceleration
//! with the replay's set-up (`--corridor N`, default the recorded one's
//! samples and seed), and every channel with a simulated counterpart is
//! judged against it.
//!
//! `sledctl replay LOG --to-bus BUS [--speed X] [--from-bus NAME]` instead
//! plays the recorded raw frames back onto a bus with their original timing
//! (recorded bus timestamps; `--speed 2` twice as fast), so a downstream
//! tool sees the rig's traffic. The host's own frames (arm, fire, abort,
//! reset, state requests, time sync, setpoints, profile upload, heartbeats)
//! are left out and counted unless `--include-host-commands` is given: a
//! replayed command is never meant for a live rig, and a replayed heartbeat
//! would feed a live sled's watchdog for a host that is not there. A live
//! rig refuses a replayed arm or fire even then (docs/protocol.md).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use sled_host::playback;
use sled_report::Shot;
use sled_report::replay::replay;
use sled_report::sim::SimSetup;
use sled_study::uncertainty;

use crate::cmd::common::print;
use crate::cmd::report::AnalysisArgs;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The record (`logs/<test-id>.mcap`, or a `.mcap.partial` left by a crash).
    pub log: PathBuf,
    /// Another seat preset: a shipped one (`A`, `B`, `C`) or a preset file.
    #[arg(long, value_name = "PRESET")]
    pub seat: Option<String>,
    /// Change one value: a Table II code (`CAB1=1.1e4`, `W6=12 lb`) or RA (load
    /// limiter, lbf), RAG (G), SB (belt slack), SH (harness slack, puts the
    /// harness on), QUO. A bare number is in the code's report unit.
    #[arg(long = "set", value_name = "CODE=VALUE")]
    pub set: Vec<String>,
    /// Also write the full report against the re-simulation into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Samples of the prediction corridor recomputed on the measured sled
    /// acceleration with the replay's set-up (default: the recorded
    /// corridor's, else 200); 0: none (the recorded corridor is used).
    #[arg(long, value_name = "N", value_parser = crate::cmd::shot::corridor_samples)]
    pub corridor: Option<usize>,
    /// Seed of that corridor (default: the recorded corridor's, else 1967).
    #[arg(long, value_name = "S")]
    pub corridor_seed: Option<u64>,
    /// Play the recorded CAN frames onto this bus (`can0`, `vcan0`,
    /// `vbus:NAME`) with their original timing instead of re-simulating.
    #[arg(long, value_name = "BUS", conflicts_with_all = ["seat", "set", "out", "corridor", "corridor_seed"])]
    pub to_bus: Option<String>,
    /// Playback speed factor for `--to-bus` (1: original timing).
    #[arg(long, value_name = "X", default_value_t = 1.0, requires = "to_bus")]
    pub speed: f64,
    /// Play only the frames recorded on this bus (default: every recorded bus).
    #[arg(long, value_name = "NAME", requires = "to_bus")]
    pub from_bus: Option<String>,
    /// Also play the host's frames (arm, fire, abort, reset, setpoints,
    /// profile upload, heartbeats, time sync), left out by default. A live
    /// rig still refuses a replayed arm or fire.
    #[arg(long, requires = "to_bus")]
    pub include_host_commands: bool,
    #[command(flatten)]
    pub options: AnalysisArgs,
}

fn to_bus(args: &Args, bus_spec: &str) -> anyhow::Result<ExitCode> {
    let rec = sled_record::Record::open(&args.log)
        .with_context(|| format!("reading {}", args.log.display()))?;
    let frames = playback::frames(
        &rec,
        &args.log,
        args.from_bus.as_deref(),
        args.include_host_commands,
    )?;
    let schedule = sled_can::player::schedule(frames.frames, args.speed).context("--speed")?;
    let bus = sled_can::open(bus_spec, &sled_can::OpenOptions::default())
        .with_context(|| format!("--to-bus {bus_spec}"))?;
    let integrity = rec.integrity().describe();
    if !args.json {
        eprintln!(
            "sledctl: playing {} frames ({:.3} s at speed {}) from {} onto {} ({})",
            schedule.len(),
            schedule.last().map_or(0.0, |s| s.offset_ns as f64 * 1e-9),
            args.speed,
            args.log.display(),
            sled_can::log_name(bus_spec),
            integrity
        );
    }
    // The player keeps deadlines like the control loop does: SCHED_FIFO
    // where the OS grants it (a busy machine otherwise delays sends by
    // milliseconds), said in the output either way.
    let grant = sled_host::rt::apply(&sled_host::rt::RtRequest {
        fifo_priority: Some(70),
        lock_memory: false,
        cpu: None,
    });
    let stop = std::sync::atomic::AtomicBool::new(false);
    let stats = sled_can::player::play(
        &schedule,
        bus.as_ref(),
        &sled_can::clock::MonotonicClock,
        std::time::Duration::from_millis(50),
        &stop,
    )
    .with_context(|| format!("playing onto {bus_spec}"))?;
    bus.flush(std::time::Duration::from_secs(5))
        .with_context(|| format!("waiting for {bus_spec} to send"))?;
    let played = playback::Played {
        log: &args.log,
        bus: sled_can::log_name(bus_spec),
        speed: args.speed,
        ending: rec.ending(),
        integrity: &integrity,
        stats: &stats,
        skipped_error_frames: frames.skipped_error_frames,
        left_out: &frames.left_out,
        realtime: grant.to_string(),
    };
    if args.json {
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&played.json())?
        ))?;
    } else {
        print(&played.text())?;
    }
    Ok(if stats.refused > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

fn seat_preset(arg: &str) -> anyhow::Result<sled_config::SeatPreset> {
    let path = Path::new(arg);
    if path.exists() {
        return sled_config::load::load_seat(path).with_context(|| format!("--seat {arg}"));
    }
    sled_config::builtin::seat_preset(arg).with_context(|| {
        format!("--seat {arg}: neither a preset file nor a shipped preset (A, B, C)")
    })
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if let Some(bus) = &args.to_bus {
        return to_bus(&args, bus);
    }
    let options = args.options.options()?;
    let shot = Shot::open(&args.log).with_context(|| format!("reading {}", args.log.display()))?;
    let mut setup = SimSetup::from_shot(&shot)?;
    if let Some(seat) = &args.seat {
        setup = setup.with_seat(&seat_preset(seat)?)?;
    }
    for assignment in &args.set {
        setup = setup.with_override(assignment)?;
    }
    // A corridor that cannot be computed (a `--set` outside a file's
    // distribution, a record too short) is said as a note: the replay
    // itself stands without it.
    let (corridor, corridor_note) =
        match uncertainty::replay_options(&shot, args.corridor, args.corridor_seed) {
            Some((samples, seed)) => {
                match uncertainty::measured_corridor(
                    &shot,
                    &setup,
                    &options,
                    samples,
                    seed,
                    &|_, _| {},
                ) {
                    Ok(c) => (Some(c), None),
                    Err(e) => (
                        None,
                        Some(format!(
                            "no corridor on the measured pulse: {:#}",
                            anyhow::Error::from(e)
                        )),
                    ),
                }
            }
            None => (None, None),
        };
    let (mut summary, mut report) = replay(&shot, &setup, &options, corridor.as_ref())
        .with_context(|| format!("replay of {}", args.log.display()))?;
    if let Some(note) = corridor_note {
        summary.notes.push(note.clone());
        report.notes.push(note);
    }
    let written = match &args.out {
        Some(dir) => Some(sled_report::write_report(&report, dir)?),
        None => None,
    };
    if args.json {
        let mut v = serde_json::to_value(&summary)?;
        v["files"] = serde_json::to_value(&written)?;
        print(&format!("{}\n", serde_json::to_string_pretty(&v)?))?;
        return Ok(ExitCode::SUCCESS);
    }
    print(&summary.text(written.as_ref().map(|w| w.html.as_path())))?;
    Ok(ExitCode::SUCCESS)
}
