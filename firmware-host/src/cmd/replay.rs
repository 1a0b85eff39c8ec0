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
use sled_report::Shot;
use sled_report::replay::replay;
use sled_report::sim::SimSetup;

use crate::cmd::common::{outln, print};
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
    /// Play the recorded CAN frames onto this bus (`can0`, `vcan0`,
    /// `vbus:NAME`) with their original timing instead of re-simulating.
    #[arg(long, value_name = "BUS", conflicts_with_all = ["seat", "set", "out"])]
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

/// A recorded frame as the transport sends it; error frames are not
/// replayed (a controller reports them, nobody sends them).
fn wire_frame(f: &sled_record::CanFrame) -> anyhow::Result<Option<sled_can::Frame>> {
    use sled_record::FrameFlags as F;
    if f.flags.contains(F::ERROR) {
        return Ok(None);
    }
    let id = if f.flags.contains(F::EXTENDED) {
        sled_can::CanId::extended(f.id)?
    } else {
        sled_can::CanId::standard(u16::try_from(f.id).context("11-bit id out of range")?)?
    };
    let data = &f.data[..usize::from(f.len).min(f.data.len())];
    let frame = if f.flags.contains(F::RTR) {
        sled_can::Frame::remote(id, f.len.min(8))?
    } else if f.flags.contains(F::FD) {
        sled_can::Frame::fd_padded(id, data, f.flags.contains(F::BRS))?
            .with_esi(f.flags.contains(F::ESI))
    } else {
        sled_can::Frame::classic(id, data)?
    };
    Ok(Some(frame))
}

fn to_bus(args: &Args, bus_spec: &str) -> anyhow::Result<ExitCode> {
    let rec = sled_record::Record::open(&args.log)
        .with_context(|| format!("reading {}", args.log.display()))?;
    let recorded = rec.can_frames(args.from_bus.as_deref());
    if recorded.is_empty() {
        let buses: Vec<&str> = rec
            .topics()
            .iter()
            .filter(|t| t.kind == "can")
            .map(|t| t.topic.as_str())
            .collect();
        anyhow::bail!(
            "{}: no raw CAN frames to play{} (recorded CAN topics: {})",
            args.log.display(),
            args.from_bus
                .as_deref()
                .map_or(String::new(), |b| format!(" on bus {b}")),
            if buses.is_empty() {
                "none".to_string()
            } else {
                buses.join(", ")
            }
        );
    }
    let mut skipped_error_frames = 0u64;
    let mut pairs = Vec::with_capacity(recorded.len());
    for r in &recorded {
        match wire_frame(&r.frame).with_context(|| {
            format!(
                "{}: recorded frame id 0x{:X} on {}",
                args.log.display(),
                r.frame.id,
                r.bus
            )
        })? {
            Some(f) => pairs.push((r.frame.bus_time_ns, f)),
            None => skipped_error_frames += 1,
        }
    }
    let (pairs, left_out) = if args.include_host_commands {
        (pairs, sled_can::player::LeftOut::default())
    } else {
        let db = sled_protocol::builtin().context("the built-in DBC")?;
        sled_can::player::leave_out_host_frames(pairs, db)
    };
    let schedule = sled_can::player::schedule(pairs, args.speed).context("--speed")?;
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
    if args.json {
        let v = serde_json::json!({
            "log": args.log,
            "bus": sled_can::log_name(bus_spec),
            "speed": args.speed,
            "ending": rec.ending().word(),
            "integrity": integrity,
            "frames_sent": stats.sent,
            "frames_refused": stats.refused,
            "error_frames_skipped": skipped_error_frames,
            "host_frames_left_out": left_out.total,
            "host_frames_left_out_by_message": left_out.by_message,
            "duration_s": stats.duration_s,
            "late_p50_us": stats.late_p50_ns as f64 * 1e-3,
            "late_p99_us": stats.late_p99_ns as f64 * 1e-3,
            "late_max_us": stats.late_max_ns as f64 * 1e-3,
            "realtime": grant.to_string(),
        });
        print(&format!("{}\n", serde_json::to_string_pretty(&v)?))?;
    } else {
        let mut out = String::new();
        outln!(
            out,
            "played {} frames in {:.3} s onto {}; late p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
            stats.sent,
            stats.duration_s,
            sled_can::log_name(bus_spec),
            stats.late_p50_ns as f64 * 1e-3,
            stats.late_p99_ns as f64 * 1e-3,
            stats.late_max_ns as f64 * 1e-3
        );
        if stats.refused > 0 {
            outln!(
                out,
                "note: {} frames refused by the bus (CAN FD frames on a classic bus)",
                stats.refused
            );
        }
        if left_out.total > 0 {
            outln!(
                out,
                "left out {} frames the host sent ({}); --include-host-commands plays them",
                left_out.total,
                left_out.describe()
            );
        }
        if skipped_error_frames > 0 {
            outln!(
                out,
                "note: {skipped_error_frames} recorded error frames not replayed"
            );
        }
        if !matches!(rec.ending(), sled_record::Ending::Completed) {
            outln!(
                out,
                "note: the record ended {}: {}",
                rec.ending().word(),
                integrity
            );
        }
        print(&out)?;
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
    let (summary, report) = replay(&shot, &setup, &options)
        .with_context(|| format!("replay of {}", args.log.display()))?;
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
    let mut out = String::new();
    let s = &summary.setup;
    outln!(
        out,
        "replay of {} ({}): seat {}, load limiter {:.0} lbf, belt slack {} in, {}, QUO {}",
        summary.test_id,
        summary.ending,
        s.seat,
        s.load_limiter_lbf,
        s.belt_slack_in,
        s.harness_slack_in
            .map_or("no harness".to_string(), |h| format!(
                "harness slack {h} in"
            )),
        s.quo
    );
    outln!(out, "  set-up from {}", s.source);
    for c in &s.changes {
        outln!(
            out,
            "  changed {}: {} {} -> {} {}",
            c.code,
            c.recorded,
            c.unit,
            c.new,
            c.unit
        );
    }
    outln!(
        out,
        "  input {}: {} samples, {:.4} s to {:.4} s",
        summary.input,
        summary.replayed.samples,
        summary.replayed.start_s,
        summary.replayed.end_s
    );
    outln!(
        out,
        "  {:<20} {:>26} {:>26} {:>9}",
        "design variable",
        "recorded lockstep",
        "replay",
        "diff"
    );
    for p in &summary.peaks {
        let fmt = |x: Option<sled_report::replay::TimedPeak>| {
            x.map_or("-".to_string(), |x| {
                format!("{:.4} {} @ {:.4} s", x.value, p.unit, x.time_s)
            })
        };
        outln!(
            out,
            "  {:<20} {:>26} {:>26} {:>9}",
            p.name,
            fmt(p.recorded),
            fmt(p.replayed),
            p.difference_pct
                .map_or("-".to_string(), |d| format!("{d:+.3} %"))
        );
    }
    for c in &summary.channels {
        if let Some(x) = &c.lockstep {
            outln!(
                out,
                "  {:<20} measured {:.4} {} against replay {:.4} {} ({:+.1} %), R {:.3}",
                c.name,
                x.measured_peak.value,
                c.unit,
                x.simulated_peak.value,
                c.unit,
                x.peak_difference_pct.unwrap_or(f64::NAN),
                x.rating.total
            );
        }
    }
    for n in &summary.notes {
        outln!(out, "note: {n}");
    }
    if let Some(w) = &written {
        outln!(out, "report: {}", w.html.display());
    }
    print(&out)?;
    Ok(ExitCode::SUCCESS)
}
