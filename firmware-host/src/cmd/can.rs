//! `sledctl can dump|send|decode|budget`: candump/cansend-style bus tools on
//! SocketCAN (`can0`, `vcan0`) or the userspace bus (`vbus:NAME`), decoded
//! through the DBC.

use std::io::BufRead;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Subcommand;
use sled_can::clock::monotonic_to_realtime_ns;
use sled_can::{Error as BusError, Filter, OpenOptions, Transport};
use sled_protocol::busload::{BusTiming, Rates, parse_message_rate};
use sled_protocol::candump::{format_line_ns, parse_frame, parse_line};
use sled_protocol::describe::{Budget, DecodedLine, signals_text};
use sled_protocol::{Database, DecodeStats};

use super::common::{self, Lines};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: CanCommand,
}

#[derive(Debug, Subcommand)]
enum CanCommand {
    /// Print every frame on a bus as candump log lines
    /// (`(1700000000.123456) vcan0 123#DEADBEEF`, CAN FD as `123##1...`).
    Dump(DumpArgs),
    /// Send frames written in cansend syntax (`123#DEADBEEF`, `123##1AABB`, `123#R`).
    Send(SendArgs),
    /// Decode a candump log through the DBC, signal by signal.
    Decode(DecodeArgs),
    /// The worst-case bus load of the DBC's messages at their rates.
    Budget(BudgetArgs),
}

#[derive(Debug, clap::Args)]
struct DumpArgs {
    /// Bus: a SocketCAN interface (can0, vcan0) or vbus:NAME[?bitrate=..&dbitrate=..&fd=..].
    bus: String,
    /// Stop after this many frames.
    #[arg(short = 'n', long)]
    count: Option<u64>,
    /// Stop after this long, e.g. 10s, 500ms.
    #[arg(long, value_parser = sled_units::parse_duration)]
    duration: Option<Duration>,
    /// Only frames passing these filters (ID:MASK, ID~MASK inverted; hex).
    #[arg(long = "filter", value_name = "ID:MASK")]
    filters: Vec<String>,
    /// Also print each frame's signals, decoded through the DBC, on an indented line.
    #[arg(long)]
    decode: bool,
    /// DBC for --decode (default: the built-in rig-config/sled.dbc).
    #[arg(long, value_name = "FILE")]
    dbc: Option<PathBuf>,
}

#[derive(Debug, clap::Args)]
struct SendArgs {
    /// Bus: can0, vcan0 or vbus:NAME.
    bus: String,
    /// Frames, e.g. 123#DEADBEEF 1F0##1001122 12345678#00.
    #[arg(required = true, value_name = "ID#DATA")]
    frames: Vec<String>,
    /// Send the whole list this many times.
    #[arg(long, default_value_t = 1)]
    count: u64,
    /// Pause between rounds, e.g. 10ms.
    #[arg(long, value_parser = sled_units::parse_duration, default_value = "0ms")]
    interval: Duration,
}

#[derive(Debug, clap::Args)]
struct DecodeArgs {
    /// candump log file (`-`: standard input).
    log: PathBuf,
    /// DBC to decode with (default: the built-in rig-config/sled.dbc).
    #[arg(long, value_name = "FILE")]
    dbc: Option<PathBuf>,
    /// One JSON object per frame instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct BudgetArgs {
    /// DBC to budget (default: the built-in rig-config/sled.dbc).
    #[arg(long, value_name = "FILE")]
    dbc: Option<PathBuf>,
    /// Nominal bit rate, e.g. 1M, 500k (default: the DBC's SledNominalBitrate).
    #[arg(long, value_parser = sled_units::parse_bit_rate_bps)]
    nominal: Option<f64>,
    /// CAN FD data-phase bit rate, e.g. 5M (default: the DBC's SledDataBitrate).
    #[arg(long, value_parser = sled_units::parse_bit_rate_bps)]
    data: Option<f64>,
    /// Frames per second of a message, e.g. HOST_Setpoint=2000Hz (the control rate).
    #[arg(long = "rate", value_name = "MESSAGE=HZ")]
    rates: Vec<String>,
    /// Sample rate of a sample-block message, e.g. DAQ_SEAT_Samples=10kHz.
    #[arg(long = "sample-rate", value_name = "MESSAGE=HZ")]
    sample_rates: Vec<String>,
    /// One JSON object instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    match args.command {
        CanCommand::Dump(a) => dump(a),
        CanCommand::Send(a) => send(a),
        CanCommand::Decode(a) => decode(a),
        CanCommand::Budget(a) => budget(a),
    }
}

fn load_dbc(path: &Option<PathBuf>) -> anyhow::Result<Database> {
    match path {
        None => Ok(sled_protocol::builtin()?.clone()),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            Database::parse(&text).with_context(|| format!("{} is not a usable DBC", p.display()))
        }
    }
}

fn open_bus(bus: &str) -> anyhow::Result<Box<dyn Transport>> {
    sled_can::open(bus, &OpenOptions::default()).with_context(|| format!("cannot open {bus}"))
}

fn dump(a: DumpArgs) -> anyhow::Result<ExitCode> {
    let filters = a
        .filters
        .iter()
        .map(|f| Filter::parse(f))
        .collect::<Result<Vec<_>, _>>()
        .context("bad --filter")?;
    let db = if a.decode {
        Some(load_dbc(&a.dbc)?)
    } else {
        None
    };
    let bus = open_bus(&a.bus)?;
    bus.set_filters(&filters)
        .with_context(|| format!("cannot set filters on {}", a.bus))?;
    let name = sled_can::log_name(&a.bus).to_string();
    eprintln!("sledctl: dumping {name} (Ctrl-C to stop)");
    let start = Instant::now();
    let mut n = 0u64;
    let mut out = Lines::stdout();
    loop {
        if a.count.is_some_and(|c| n >= c) {
            break;
        }
        let wait = match a.duration {
            Some(d) => match d.checked_sub(start.elapsed()) {
                Some(left) => left.min(Duration::from_millis(200)),
                None => break,
            },
            None => Duration::from_millis(200),
        };
        let r = match bus.recv_timeout(wait) {
            Ok(Some(r)) => r,
            Ok(None) => continue,
            Err(e) if e.is_transient() => {
                eprintln!("sledctl: {e}");
                continue;
            }
            Err(e) => return Err(e).with_context(|| format!("receiving from {}", a.bus)),
        };
        n += 1;
        let line = format_line_ns(monotonic_to_realtime_ns(r.timestamp), &name, &r.frame);
        let open = match &db {
            None => out.line(&line)?,
            Some(db) => {
                let (msg, text) = signals_text(db, &r.frame);
                out.line(&format!(
                    "{line}\n    {} {text}",
                    msg.as_deref().unwrap_or("?")
                ))?
            }
        };
        if !open {
            break; // the reader went away (`| head`)
        }
    }
    out.finish()?;
    let st = bus.stats();
    eprintln!(
        "sledctl: {n} frames from {name}{}",
        if st.rx_overruns > 0 {
            format!(", {} lost (reader too slow)", st.rx_overruns)
        } else {
            String::new()
        }
    );
    Ok(ExitCode::SUCCESS)
}

fn send(a: SendArgs) -> anyhow::Result<ExitCode> {
    let frames = a
        .frames
        .iter()
        .map(|f| parse_frame(f))
        .collect::<Result<Vec<_>, _>>()
        .context("cannot parse the frames to send")?;
    let bus = open_bus(&a.bus)?;
    for round in 0..a.count {
        if round > 0 && !a.interval.is_zero() {
            std::thread::sleep(a.interval);
        }
        for f in &frames {
            let deadline = Instant::now() + Duration::from_secs(2);
            loop {
                match bus.send(f) {
                    Ok(()) => break,
                    Err(BusError::TxQueueFull { .. }) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_micros(500));
                    }
                    Err(e) => return Err(e).with_context(|| format!("sending {f} on {}", a.bus)),
                }
            }
        }
    }
    bus.flush(Duration::from_secs(5))
        .with_context(|| format!("waiting for {} to send", a.bus))?;
    Ok(ExitCode::SUCCESS)
}

fn decode(a: DecodeArgs) -> anyhow::Result<ExitCode> {
    let db = load_dbc(&a.dbc)?;
    let label = a.log.display().to_string();
    let reader: Box<dyn BufRead> = if label == "-" {
        Box::new(std::io::BufReader::new(std::io::stdin()))
    } else {
        Box::new(std::io::BufReader::new(
            std::fs::File::open(&a.log).with_context(|| format!("cannot open {label}"))?,
        ))
    };
    let mut stats = DecodeStats::default();
    let mut bad_lines = 0u64;
    let mut out = Lines::stdout();
    for (i, line) in reader.lines().enumerate() {
        let line = line.with_context(|| format!("reading {label}"))?;
        if line.trim().is_empty() {
            continue;
        }
        let entry = match parse_line(&line) {
            Ok(e) => e,
            Err(e) => {
                bad_lines += 1;
                eprintln!("{label}:{}: not a candump log line: {e}", i + 1);
                continue;
            }
        };
        let line = DecodedLine::of(&db, &entry);
        match &line.error {
            None => stats.decoded += 1,
            Some(e) => stats.count(e),
        }
        let open = if a.json {
            out.line(&serde_json::to_string(&line.doc)?)?
        } else {
            out.line(&line.text)?
        };
        if !open {
            break; // the reader went away (`| head`)
        }
    }
    out.finish()?;
    eprintln!("sledctl: {label}: {stats}");
    if bad_lines > 0 {
        eprintln!("sledctl: {label}: {bad_lines} lines were not candump log lines");
        return Ok(ExitCode::from(2));
    }
    Ok(ExitCode::SUCCESS)
}

fn budget(a: BudgetArgs) -> anyhow::Result<ExitCode> {
    let db = load_dbc(&a.dbc)?;
    let mut timing = BusTiming::of(&db);
    if let Some(n) = a.nominal {
        timing.nominal_bps = n;
    }
    if let Some(d) = a.data {
        timing.data_bps = d;
    }
    let mut rates = Rates::default();
    for r in &a.rates {
        let (name, hz) = parse_message_rate(r)?;
        (rates.set_frame_rate(&db, &name, hz)).with_context(|| format!("--rate {r}"))?;
    }
    for r in &a.sample_rates {
        let (name, hz) = parse_message_rate(r)?;
        (rates.set_sample_rate(&db, &name, hz)).with_context(|| format!("--sample-rate {r}"))?;
    }
    let budget = Budget::of(&db, timing, &rates);
    if a.json {
        common::print(&(serde_json::to_string_pretty(&budget.doc())? + "\n"))?;
        return Ok(ExitCode::SUCCESS);
    }
    common::print(&budget.text())?;
    Ok(ExitCode::SUCCESS)
}
