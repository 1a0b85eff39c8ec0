//! The shot runner against a stand-in rig on a private virtual bus: a whole
//! shot, and the aborts the runner must make on its own.
#![allow(clippy::unwrap_used)]

mod fake_rig;

use sled_config::builtin;
use sled_host::plan::{Plan, PlanRequest, Source};
use sled_host::rt::RtRequest;
use sled_host::runner::{Outcome, Quiet, RunOptions, run_shot};
use sled_record::{Ending, Record, SignalKind};

fn unique_bus(tag: &str) -> String {
    let n = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    format!("vbus:hosttest-{tag}-{}-{n}", std::process::id())
}

fn plan(bus: &str) -> Plan {
    let mut rig = builtin::mock_rig().unwrap();
    rig.can.interface = bus.to_string();
    // The stand-in sled sends SLED_Motion from a loop that wakes every
    // 0.9-2 ms, one sample per wake-up: about 40 % of a 1 kHz stream is
    // never sampled and counted missing. That is the stand-in's (the real
    // mock rig samples on its grid); these tests are about the runner, so
    // its sled channels are not judged on completeness.
    rig.acceptance.max_missing_sled_pct = 100.0;
    let test = builtin::standard_test().unwrap();
    let catalog = builtin::catalog().unwrap();
    let pulse = catalog.resolve("fig17:3").unwrap();
    Plan::build(PlanRequest {
        rig,
        rig_source: Source {
            name: "rig-config/rigs/mock.toml".into(),
            text: builtin::file("rig-config/rigs/mock.toml").unwrap().into(),
        },
        test,
        test_source: Source {
            name: "rig-config/tests/standard.toml".into(),
            text: builtin::file("rig-config/tests/standard.toml")
                .unwrap()
                .into(),
        },
        seat: builtin::seat_preset("B").unwrap(),
        seat_source: None,
        rule: None,
        pulse,
        learned: None,
        arm_window_s: None,
    })
    .unwrap()
}

fn options(dir: &std::path::Path, bus: &str) -> RunOptions {
    RunOptions {
        out_dir: dir.to_path_buf(),
        yes: true,
        countdown_s: 2.5,
        // As the binary does: SCHED_FIFO where the OS grants it, which
        // keeps a loaded test machine from starving the loop.
        rt: RtRequest {
            fifo_priority: Some(80),
            lock_memory: false,
            cpu: None,
        },
        bus: Some(bus.to_string()),
        // 20, not 5, consecutive overruns abort: the shared 2-core test VM
        // stalls for milliseconds now and then (docs/performance.md), and
        // these tests are about the other aborts.
        overrun_abort_streak: 20,
        ..RunOptions::default()
    }
}

#[test]
fn a_whole_shot_is_recorded_with_every_channel() {
    let bus = unique_bus("full");
    let _rig = fake_rig::start(&bus, fake_rig::Faults::default());
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&bus);
    let r = run_shot(&plan, &options(dir.path(), &bus), &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Completed, "{r:#?}");
    let path = r.record.clone().unwrap();
    let rec = Record::open(&path).unwrap();
    assert_eq!(rec.ending(), &Ending::Completed);
    // Every rig channel, the sled's kinematics, the command, the setpoints,
    // loop timing and both simulations are there with data.
    for ch in &plan.req.rig.channels {
        if matches!(ch.source, sled_config::ChannelSource::DaqInput(_)) {
            let s = rec.series(&ch.name).unwrap();
            assert!(
                s.values.len() > 1000,
                "{}: {} samples",
                ch.name,
                s.values.len()
            );
        }
    }
    for name in ["sled_accel", "sled_velocity", "sled_position"] {
        assert!(rec.series(name).unwrap().values.len() > 1000, "{name}");
    }
    for topic in [
        "/command/profile",
        "/command/setpoint",
        "/control/timing",
        "/sim/prediction/design",
        "/sim/lockstep/design",
    ] {
        // Rows, not messages: a loaded machine batches more rows per message.
        assert!(rec.topic(topic).is_some(), "no {topic}");
        let g = rec.group_series(topic).unwrap();
        assert!(!g.is_empty(), "{topic}");
        assert!(
            g[0].values.len() > 100,
            "{topic}: {} rows",
            g[0].values.len()
        );
    }
    // The lockstep simulation ran through the pulse.
    let lock = rec.group_series("/sim/lockstep/design").unwrap();
    let end = *lock[0].time_s.last().unwrap();
    assert!(
        end > 0.9 * plan.sim_end_s(),
        "lockstep ends at {end} s of {} s",
        plan.sim_end_s()
    );
    assert!(!rec.can_frames(None).is_empty());
    let belt = rec.series("belt_load").unwrap();
    assert_eq!(belt.kind, SignalKind::Measured);
    // Pre-shot samples at negative times, the shot after zero.
    assert!(belt.time_s[0] < 0.0 && *belt.time_s.last().unwrap() > 1.0);
    for a in ["rig.toml", "test.toml", "seat.toml", "sled.dbc"] {
        assert!(rec.attachment(a).is_some(), "{a}");
    }
    for m in [
        "sledctl.preshot",
        "sledctl.realtime",
        "sledctl.profile",
        "sledctl.timesync",
        "sledctl.scenario",
    ] {
        assert!(rec.metadata(m).is_some(), "{m}");
    }
    let states: Vec<String> = rec
        .state_transitions()
        .iter()
        .map(|s| s.to.clone())
        .collect();
    for s in ["Idle", "Armed", "Firing", "Braking", "Safe"] {
        assert!(states.iter().any(|x| x == s), "{states:?}");
    }
    // Peaks: measured belt load, lockstep and predicted.
    let belt_peak = r.peaks.iter().find(|p| p.channel == "belt_load").unwrap();
    assert!(belt_peak.measured.unwrap() > 1000.0, "{belt_peak:?}");
    assert!(belt_peak.lockstep.unwrap() > 1000.0 && belt_peak.prediction.unwrap() > 1000.0);
    assert!(r.acceptance.is_some());
    assert!(r.sled_peak_accel_g.unwrap() > 15.0);
}

/// An observer that does not implement `confirm` must not fire: without
/// `--yes` the shot is declined before anything touches the bus or the disk.
#[test]
fn an_observer_that_does_not_ask_declines_the_shot() {
    // No rig on this bus: a shot that went ahead would fail to connect
    // (and leave a record); a declined one does neither.
    let bus = unique_bus("noask");
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&bus);
    let mut opts = options(dir.path(), &bus);
    opts.yes = false;
    let r = run_shot(&plan, &opts, &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Declined, "{r:#?}");
    assert!(r.record.is_none());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    let _ = sled_can::vbus::Vbus::remove(bus.trim_start_matches("vbus:"));
}

fn aborted_with(faults: fake_rig::Faults, tag: &str) -> (String, sled_host::runner::ShotResult) {
    let bus = unique_bus(tag);
    let _rig = fake_rig::start(&bus, faults);
    let dir = tempfile::tempdir().unwrap();
    let r = run_shot(&plan(&bus), &options(dir.path(), &bus), &mut Quiet).unwrap();
    let Outcome::Aborted { reason } = &r.outcome else {
        panic!("expected an abort: {r:#?}");
    };
    let rec = Record::open(r.record.as_ref().unwrap()).unwrap();
    assert!(matches!(rec.ending(), Ending::Aborted { .. }));
    (reason.clone(), r)
}

#[test]
fn an_open_interlock_blocks_arming() {
    let (why, _) = aborted_with(
        fake_rig::Faults {
            door_open: true,
            ..Default::default()
        },
        "door",
    );
    assert!(why.contains("interlock open: door"), "{why}");
}

#[test]
fn a_stuck_belt_load_cell_aborts_the_shot() {
    let (why, r) = aborted_with(
        fake_rig::Faults {
            stuck_belt: true,
            ..Default::default()
        },
        "stuck",
    );
    // A constant reading fails the pre-shot check already.
    assert!(why.contains("belt_load"), "{why}");
    assert!(
        r.preshot
            .iter()
            .any(|z| z.channel == "belt_load" && z.failure.is_some()),
        "{why}: {:#?}",
        r.preshot
    );
}

#[test]
fn a_silent_daq_node_aborts_with_heartbeat_lost() {
    let (why, r) = aborted_with(
        fake_rig::Faults {
            seat_daq_silent_after_fire_s: Some(0.6),
            ..Default::default()
        },
        "silent",
    );
    assert!(why.contains("heartbeat lost: seat_daq"), "{why}");
    assert_eq!(
        r.safe_confirmation.as_deref(),
        Some("the sled confirmed Safe")
    );
}

struct NoTuneView;
impl sled_host::runner::Observer for NoTuneView {}
impl sled_host::tune::TuneObserver for NoTuneView {}

#[test]
fn tuning_brings_the_pulse_inside_its_rule_and_a_later_plan_flies_it() {
    use sled_host::learned::Learned;
    use sled_host::tune::{TuneOptions, tune};
    let bus = unique_bus("tune");
    // The stand-in sled follows its setpoint with an 8 ms lag and 88 %
    // thrust: the profiler's command alone misses the tracking tolerances.
    let _rig = fake_rig::start(
        &bus,
        fake_rig::Faults {
            lag_s: Some(0.008),
            efficiency: Some(0.88),
            ..Default::default()
        },
    );
    let dir = tempfile::tempdir().unwrap();
    let mut opts = options(dir.path(), &bus);
    opts.countdown_s = 1.5;
    let first = plan(&bus);
    let key = sled_host::learned::key(&first.req.rig.name, &first.req.test.id, first.base_crc);
    let path = sled_host::learned::path(dir.path(), &key);
    let build = |learned: Option<(Learned, std::path::PathBuf)>| {
        let mut p = plan(&bus);
        if learned.is_some() {
            let mut req = p.req.clone();
            req.learned = learned;
            p = sled_host::plan::Plan::build(req)?;
        }
        Ok(p)
    };
    let r = tune(
        build,
        path.clone(),
        &opts,
        &TuneOptions::default(),
        &mut NoTuneView,
    )
    .unwrap();
    let errors: Vec<f64> = r.shots.iter().map(|s| s.rms_error_g).collect();
    eprintln!("RMS errors by shot, g: {errors:?}");
    assert!(
        r.converged,
        "{:?} {:?} {errors:?}",
        r.stopped,
        r.shots
            .iter()
            .map(|s| &s.result.acceptance)
            .collect::<Vec<_>>()
    );
    assert!(r.shots.len() <= 5 && r.shots.len() >= 2, "{errors:?}");
    assert!(!r.shots[0].accepted);
    assert!(errors.last().unwrap() < &(0.8 * errors[0]), "{errors:?}");
    for s in &r.shots {
        assert!(s.result.record.as_ref().unwrap().exists());
    }
    let l = Learned::load(&path).unwrap().unwrap();
    assert!(l.converged && l.shots as usize == r.shots.len());
    let mut req = plan(&bus).req;
    req.learned = Some((l, path));
    let later = sled_host::plan::Plan::build(req).unwrap();
    assert!(later.learned.is_some(), "{:?}", later.warnings);
}
