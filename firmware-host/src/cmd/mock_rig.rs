//! `sledctl mock-rig`: the mock rig as its own process on a bus — the sled
//! controller node and the DAQ nodes of `rig-config/sled.dbc`, the sled
//! plant, the seat and dummy (the simulator with perturbed parameters) and
//! the sensors, with faults injected from the command line or `[mock]`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use sled_can::OpenOptions;
use sled_can::clock::{Clock, MonotonicClock};
use sled_config::load;
use sled_config::mock::FaultSpec;
use sled_mock::config::TestSeat;
use sled_mock::runner::{self, StopWhen};
use sled_mock::{MockConfig, Overrides, Rig};
use sled_units::{Dimension, Expected, parse_as};

use super::common::{self, outln};

const AFTER_HELP: &str = "\
Faults (--fault SPEC, repeatable; also `faults = [...]` in the rig's [mock] section):
  TARGET:KIND[=VALUE][@START][+DURATION]
  START is the time after the sled accepts HOST_Fire (without it: from the start);
  DURATION limits the fault (without it: until the rig stops).

  NODE:silent            the node sends nothing              dummy_daq:silent@50ms
  NODE:drop=P            each frame lost with probability P  seat_daq:drop=20%
  NODE:delay=D           each frame sent D late, in order    sled:delay=3ms@0s
  NODE:bus_off           off the bus: no transmit, no receive dummy_daq:bus_off@0.1s+50ms
  CHANNEL:stuck          holds the reading it had            belt_load:stuck@20ms
  CHANNEL:saturated[=-]  reads its (negative) full scale     head_accel_x:saturated@0.2s
  brake:weak[=F]         the brake gives F of its capacity (default 30 %)
  brake:fail             no brake: the sled over-travels (Fault OverTravel) into the end stop
  stroke:short[=L]       the track ends L from the start (default half the stroke)
  interlock:open[=NAME]  estop, door (default), hydraulic, brake, home, track_clear

  NODE is a node of the rig (`sled`, `seat_daq`, `dummy_daq`) or its protocol name
  (`daq_seat`, `DAQ_DUMMY`); CHANNEL a DAQ channel of the rig.

The sled node follows docs/protocol.md: upload a profile (HOST_ProfileBegin +
HOST_ProfileData), arm (HOST_Arm with the test token and the profile CRC), say Armed
in HOST_Heartbeat, fire (HOST_Fire with the token and SLED_Status.ArmSession), stream
HOST_Setpoint; without a host heartbeat for the watchdog timeout it goes safe.
Ctrl-C or SIGTERM takes the sled safe, waits for it to stop, and exits.";

#[derive(Debug, clap::Args)]
#[command(after_help = AFTER_HELP)]
pub struct Args {
    /// Rig file (or `mock` / `lab-can0` for the shipped rigs).
    #[arg(long)]
    rig: PathBuf,
    /// Bus to join instead of the rig's [can] interface (vbus:NAME, can0, vcan0).
    #[arg(long)]
    bus: Option<String>,
    /// Inject a fault (repeatable); syntax below.
    #[arg(long = "fault", value_name = "SPEC")]
    faults: Vec<String>,
    /// Seed of every random draw: noise, offsets, node clocks, seat perturbation.
    #[arg(long)]
    seed: Option<u64>,
    /// Put this test definition's seat and scenario on the sled (default: [mock.seat]).
    #[arg(long, value_name = "FILE")]
    test: Option<PathBuf>,
    /// Stop after this long (e.g. `30 s`, `500 ms`); default: until Ctrl-C or SIGTERM.
    #[arg(long)]
    duration: Option<String>,
    /// Print the banner and errors only, not each event.
    #[arg(short, long)]
    quiet: bool,
    /// SCHED_FIFO priority of the rig's tick loop (1-99; 0: the ordinary
    /// scheduler). A sled controller is an embedded node with its own CPU; on
    /// a shared machine its loop runs real-time so the host's threads cannot
    /// starve it. Refused without the privilege, and said so.
    #[arg(long, value_name = "0-99", default_value_t = 70,
          value_parser = clap::value_parser!(i32).range(0..=99))]
    fifo_priority: i32,
    /// Serve the live view on ADDR (default 127.0.0.1:8765): the rig's events
    /// on `/mock/events`. It accepts no command.
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = sled_live::DEFAULT_ADDR)]
    live: Option<String>,
}

/// The live view's topic of the rig's events (`--live`).
const MOCK_EVENTS_TOPIC: &str = "/mock/events";

fn banner(cfg: &MockConfig) -> String {
    let mut out = String::new();
    outln!(
        out,
        "mock rig `{}` on {} (seed {})",
        cfg.rig_name,
        cfg.bus,
        cfg.seed
    );
    let p = &cfg.plant;
    outln!(
        out,
        "  sled node `{}`: SLED_Motion every {} ms, watchdog {} ms, over-travel {} m, over-speed {} m/s",
        cfg.sled_node,
        cfg.sled.tick_s * 1e3,
        cfg.sled.watchdog_s * 1e3,
        cfg.sled.over_travel_m,
        cfg.sled.over_speed_mps
    );
    outln!(
        out,
        "  plant: {:.0} kg moving, {:.0} kN full thrust at {:.0} % efficiency, valve {} ms + {} Hz (ζ {}), friction μ {} + {} N·s/m, brake {:.1} g, stroke {} m",
        p.moving_mass_kg,
        p.max_thrust_n / 1e3,
        p.thrust_efficiency * 100.0,
        p.valve_delay_s * 1e3,
        p.valve_frequency_hz,
        p.valve_damping,
        p.coulomb_friction,
        p.viscous_n_s_per_m,
        p.brake_capacity_n / p.moving_mass_kg / sled_units::STANDARD_GRAVITY_MPS2,
        p.stroke_m
    );
    for d in &cfg.daqs {
        outln!(
            out,
            "  {} ({}): {} inputs at {} Hz, {} sets per frame",
            d.name,
            d.layout.node,
            d.layout.inputs,
            d.layout.sample_rate_hz,
            d.layout.sets_per_frame
        );
        for (i, input) in d.inputs.iter().enumerate() {
            match input {
                Some(s) => {
                    let src = s.pick.describe(&s.source);
                    outln!(
                        out,
                        "    input {i}: {} ({}) ← {src}; full scale {} {}, offset {:+.3} {}",
                        s.channel,
                        s.unit,
                        s.sensor.full_scale,
                        s.unit,
                        s.sensor.offset,
                        s.unit
                    );
                }
                None => outln!(out, "    input {i}: unused (noise)"),
            }
        }
    }
    let seat = &cfg.seat;
    let perturbed: Vec<String> = seat
        .perturbed
        .iter()
        .map(|x| {
            format!(
                "{} {:+.1} %",
                x.code,
                (x.value / x.preset_value - 1.0) * 100.0
            )
        })
        .collect();
    outln!(
        out,
        "  seat: preset {} ({}), perturbed: {}",
        seat.preset,
        match seat.scenario.load_limiter {
            sled_model::LoadLimiter::Lbf(f) => format!("{f:.0} lbf load limiter"),
            sled_model::LoadLimiter::G(g) => format!("{g} g load limiter"),
        },
        if perturbed.is_empty() {
            "nothing".to_string()
        } else {
            perturbed.join(", ")
        }
    );
    if cfg.faults.is_empty() {
        outln!(out, "  faults: none");
    } else {
        let f: Vec<String> = cfg.faults.iter().map(ToString::to_string).collect();
        outln!(out, "  faults: {}", f.join(", "));
    }
    out
}

fn parse_time(text: &str) -> anyhow::Result<Duration> {
    let q = parse_as(text, &Expected::dim(Dimension::TIME))
        .map_err(|e| anyhow::anyhow!("--duration {text}: {e}"))?;
    let s = q.value_si();
    if !s.is_finite() || s <= 0.0 {
        bail!("--duration {text}: must be > 0");
    }
    Ok(Duration::from_secs_f64(s))
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let rig = common::rig(&args.rig)?;
    let rig_dir = if args.rig.exists() {
        args.rig.parent().map(Path::to_path_buf).unwrap_or_default()
    } else {
        PathBuf::from(".")
    };
    let faults = args
        .faults
        .iter()
        .map(|text| FaultSpec::parse_for(text, &rig).map_err(|e| anyhow::anyhow!("--fault: {e}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let test_seat = match &args.test {
        Some(path) => {
            let cat = common::catalog(None)?;
            let test = load::load_test(path, &cat)
                .with_context(|| format!("test `{}`", path.display()))?;
            let base = path.parent().unwrap_or(Path::new("."));
            let preset = load::resolve_seat(&test.seat, base)
                .with_context(|| format!("the seat of test `{}`", path.display()))?;
            Some(TestSeat { preset, test })
        }
        None => None,
    };
    let until = args.duration.as_deref().map(parse_time).transpose()?;
    let cfg = MockConfig::resolve(
        &rig,
        &rig_dir,
        &Overrides {
            seed: args.seed,
            bus: args.bus.clone(),
            faults,
            test_seat,
        },
    )?;
    let bus = sled_can::open(&cfg.bus, &OpenOptions::default())
        .with_context(|| format!("joining {}", cfg.bus))?;
    common::print(&banner(&cfg))?;
    let clock = MonotonicClock;
    let t0 = clock.now();
    let mut mock = Rig::new(cfg, t0)?;
    let stop = runner::stop_on_signals()?;
    let grant = sled_host::rt::apply(&sled_host::rt::RtRequest {
        fifo_priority: (args.fifo_priority > 0).then_some(args.fifo_priority),
        lock_memory: false,
        cpu: None,
    });
    common::print(&format!("  tick loop: {grant}\n"))?;
    let quiet = args.quiet;
    let mut live = match &args.live {
        Some(addr) => Some(sled_live::EventFeed::new(
            common::live_view(addr)?,
            "mock-rig",
            MOCK_EVENTS_TOPIC,
        )),
        None => None,
    };
    let mut on_event = |e: &sled_mock::RigEvent| {
        if let Some(feed) = &mut live {
            let t_ns = sled_live::unix_now_ns();
            feed.publish(t_ns, sled_record::Level::Info, "mock-rig", &e.text);
        }
        if !quiet {
            let _ = common::print(&format!("[{:10.3} s] {}\n", e.t_s, e.text));
        }
    };
    let stats = runner::run(
        &mut mock,
        bus.as_ref(),
        &clock,
        StopWhen {
            flag: stop,
            at: until.map(|d| t0 + d),
        },
        &mut on_event,
    )?;
    let mut out = String::new();
    outln!(
        out,
        "mock rig stopped: sled {} ({}); {} ticks, {} late, {} missed, largest lateness {:.3} ms, tick work {:.1} µs mean / {:.1} µs max; {} frames sent, {} received, {} refused by the bus",
        mock.sled().state(),
        mock.sled().safe_reason(),
        stats.ticks,
        stats.late_ticks,
        stats.missed_ticks,
        stats.max_lateness_ns as f64 / 1e6,
        stats.total_work_ns as f64 / stats.ticks.max(1) as f64 / 1e3,
        stats.max_work_ns as f64 / 1e3,
        stats.frames_sent,
        stats.frames_received,
        stats.send_errors
    );
    common::print(&out)?;
    Ok(ExitCode::SUCCESS)
}
