//! `sledctl demo [--out DIR] [--json] [--real-time]`: the whole product in
//! one command.
//!
//! Runs the standard test (Figure 17 pulse 3, seat preset B, 5660 lbf load
//! limiter) on the mock rig (`sled_mock`) in this process exactly as
//! `sledctl run` would — plan, pre-shot checks, arm, fire, control, record,
//! lockstep simulation — writes the report (`sledctl report`) and prints
//! where everything is. Exit status as `run`'s.
//!
//! **Virtual time by default.** The demo flies the shot on the deterministic
//! co-simulation (`sled_host::cosim`): the host's engines and the mock rig
//! stepped together on one simulated clock, the same code as a real shot
//! except the OS timer and the threads. A demo is for seeing the product
//! work, and on a shared machine that misses 1 ms deadlines (the VM this was
//! built on misses 6 % of them by more than 1 ms at times) a real-time
//! demo aborts on timing the product would refuse on a real rig anyway.
//! `--real-time` runs the mock rig and the host on threads on a private
//! virtual bus in real time, as a lab's first check of its machine.

use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use sled_can::OpenOptions;
use sled_can::clock::{Clock, MonotonicClock};
use sled_can::vbus::BusConfig;
use sled_config::builtin;
use sled_host::cosim::CoSim;
use sled_mock::config::TestSeat;
use sled_mock::runner::{self as mock_runner, SimRig, StopWhen};
use sled_mock::{MockConfig, Overrides, Rig};

use super::common::{self, outln};
use super::shot::{self, ShotOptions, Terminal};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Seed of the mock rig's random draws (noise, offsets, seat perturbation).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Let the mock rig's seat draw every uncertain reading of the
    /// prediction corridor from its distribution (seeded by `--seed`)
    /// instead of its default perturbation: over many seeds, the measured
    /// peaks should fall inside their 90 % bands about 90 % of the time.
    #[arg(long)]
    pub mock_uncertain: bool,
    /// Fly the shot in real time (the mock rig and the host's 1 kHz loops
    /// on threads, on a private virtual bus) instead of virtual time.
    #[arg(long)]
    pub real_time: bool,
    #[command(flatten)]
    pub shot: ShotOptions,
}

/// The mock rig running in a thread of this process.
struct MockThread {
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<Result<String>>>,
    bus: String,
}

/// The shipped mock rig with the standard test's seat, on `bus`.
fn mock_config(bus: &str, seed: Option<u64>, uncertain: bool) -> Result<MockConfig> {
    let mut rig = builtin::mock_rig().context("the shipped mock rig")?;
    if uncertain {
        rig.mock.get_or_insert_default().seat.uncertain = Some(true);
    }
    let test = builtin::standard_test().context("the shipped standard test")?;
    let preset = builtin::seat_preset("B").context("seat preset B")?;
    MockConfig::resolve(
        &rig,
        std::path::Path::new("."),
        &Overrides {
            seed,
            bus: Some(bus.to_string()),
            faults: Vec::new(),
            test_seat: Some(TestSeat { preset, test }),
        },
    )
    .context("configuring the mock rig")
}

/// What the mock rig says of itself at the end.
fn mock_text(mock: &Rig, stats: &mock_runner::RunStats) -> String {
    format!(
        "sled {} ({}), {} ticks, {} late",
        mock.sled().state(),
        mock.sled().safe_reason(),
        stats.ticks,
        stats.late_ticks
    )
}

impl MockThread {
    fn start(bus: &str, seed: Option<u64>, uncertain: bool) -> Result<MockThread> {
        let cfg = mock_config(bus, seed, uncertain)?;
        let transport = sled_can::open(bus, &OpenOptions::default())
            .with_context(|| format!("the mock rig joining {bus}"))?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = std::thread::Builder::new()
            .name("mock-rig".into())
            .spawn(move || -> Result<String> {
                // As `sledctl mock-rig` does: the nodes' tick loop at
                // SCHED_FIFO 70 where granted (below the host's control
                // loop), standing for nodes with CPUs of their own.
                let _ = sled_host::rt::apply(&sled_host::rt::RtRequest {
                    fifo_priority: Some(70),
                    lock_memory: false,
                    cpu: None,
                });
                let clock = MonotonicClock;
                let mut mock = Rig::new(cfg, clock.now())?;
                let stats = mock_runner::run(
                    &mut mock,
                    transport.as_ref(),
                    &clock,
                    StopWhen {
                        flag: &flag,
                        at: None,
                    },
                    &mut |_| {},
                )?;
                Ok(mock_text(&mock, &stats))
            })
            .context("starting the mock rig thread")?;
        Ok(MockThread {
            stop,
            handle: Some(handle),
            bus: bus.to_string(),
        })
    }

    fn stop(&mut self) -> String {
        self.stop.store(true, Ordering::Release);
        let text = match self.handle.take().map(|h| h.join()) {
            Some(Ok(Ok(t))) => t,
            Some(Ok(Err(e))) => format!("stopped with an error: {e:#}"),
            Some(Err(_)) => "its thread panicked".into(),
            None => "already stopped".into(),
        };
        let _ = sled_can::vbus::Vbus::remove(self.bus.trim_start_matches("vbus:"));
        text
    }
}

impl Drop for MockThread {
    fn drop(&mut self) {
        if self.handle.is_some() {
            self.stop();
        }
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let out_dir = args.shot.out_dir();
    let bus = if args.real_time {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        format!("vbus:sledctl-demo-{}-{nanos}", std::process::id())
    } else {
        sled_host::cosim::BUS_NAME.to_string()
    };
    let loaded = shot::load(
        std::path::Path::new("mock"),
        std::path::Path::new("standard"),
    )?;
    let arm_window = args.shot.arm_window_s()?;
    // The demo flies the profiler's command (a learned one is `tune`'s
    // business on a real rig; --no-learned is implied).
    let plan = shot::plan(&loaded, None, Some(&bus), arm_window)?;
    let opts = shot::run_options(&args.shot, &out_dir, true, shot::OVERRUN_ABORT_DEMO)?;
    shot::calibration_gate(&loaded, &opts)?;
    let mut term = Terminal::new(args.shot.json, Some(opts.abort_flag.clone()));
    let (result, mock_end) = if args.real_time {
        let mut mock = MockThread::start(&bus, args.seed, args.mock_uncertain)?;
        let result = sled_host::runner::run_shot(&plan, &opts, &mut term);
        (result, mock.stop())
    } else {
        let mut world = CoSim::new(BusConfig::default()).context("the co-simulation's bus")?;
        let member = world
            .join()
            .context("the mock rig joining the co-simulation")?;
        let node = SimRig::new(
            mock_config(&bus, args.seed, args.mock_uncertain)?,
            member,
            world.clock().now(),
        )
        .context("starting the mock rig")?;
        world.add_node(Box::new(node));
        let result = sled_host::runner::run_shot_cosim(&plan, &opts, &mut world, &mut term);
        let end = match world
            .nodes()
            .first()
            .and_then(|n| n.as_any().downcast_ref::<SimRig>())
        {
            Some(m) => mock_text(m.rig(), &m.stats()),
            None => "not found".into(),
        };
        let mut end = format!("{end} (virtual time)");
        for e in world.node_errors() {
            end.push_str(&format!("; it stopped: {e}"));
        }
        (result, end)
    };
    let result = result?;
    let (code, report) = shot::finish(&result, &plan, &args.shot, &mut term)?;
    let mut o = String::new();
    if args.real_time {
        outln!(
            o,
            "demo: the standard test (fig17:3, seat B, 5660 lbf) on the mock rig, in real time on the private bus {bus}"
        );
    } else {
        outln!(
            o,
            "demo: the standard test (fig17:3, seat B, 5660 lbf) on the mock rig, in virtual time (co-simulation; --real-time for a real-time shot)"
        );
    }
    outln!(o, "  mock rig stopped: {mock_end}");
    if let Some(r) = &result.record {
        outln!(o, "  record:  {}", r.display());
        outln!(
            o,
            "           (sledctl log info {0}; sledctl replay {0})",
            r.display()
        );
    }
    if let Some(r) = &report {
        outln!(o, "  report:  {}", r.display());
    }
    if args.shot.json {
        eprint!("{o}");
    } else {
        common::print(&o)?;
    }
    Ok(code)
}
