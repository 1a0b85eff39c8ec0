//! Whole shots on the deterministic co-simulation (`sled_host::cosim`): the
//! host's supervisor and engines and the mock rig stepped together on one
//! simulated clock. Nothing here depends on the machine's timing: the same
//! plan, seed and faults give the same shot, to the bit, at any load.
#![allow(clippy::unwrap_used)]

use sled_can::vbus::BusConfig;
mod common;

use common::{mock_config, plan, plan_with_window};
use sled_host::cosim::CoSim;
use sled_host::plan::Plan;
use sled_host::runner::{Outcome, Quiet, RunOptions, ShotResult, run_shot_cosim};
use sled_mock::runner::SimRig;
use sled_record::{Ending, Record, SignalKind};

/// A world with the shipped mock rig in it (seat B, the standard test),
/// seeded, with the given fault specs.
fn world(seed: u64, faults: &[&str]) -> CoSim {
    let cfg = mock_config(seed, faults, true);
    let mut w = CoSim::new(BusConfig::default()).unwrap();
    let bus = w.join().unwrap();
    let node = SimRig::new(cfg, bus, w.clock().now()).unwrap();
    w.add_node(Box::new(node));
    w
}

fn options(dir: &std::path::Path) -> RunOptions {
    RunOptions {
        out_dir: dir.to_path_buf(),
        yes: true,
        record_id: Some("cosim".into()),
        ..RunOptions::default()
    }
}

fn shot(seed: u64, faults: &[&str]) -> (ShotResult, tempfile::TempDir, CoSim) {
    let dir = tempfile::tempdir().unwrap();
    let mut w = world(seed, faults);
    let r = run_shot_cosim(&plan(), &options(dir.path()), &mut w, &mut Quiet).unwrap();
    (r, dir, w)
}

fn sim_rig(w: &CoSim) -> &SimRig {
    w.nodes()[0].as_any().downcast_ref::<SimRig>().unwrap()
}

#[test]
fn a_whole_shot_completes_in_virtual_time_with_every_channel() {
    let (r, _dir, w) = shot(1, &[]);
    assert_eq!(r.outcome, Outcome::Completed, "{:?}", r.warnings);
    let rig = sim_rig(&w);
    assert_eq!(rig.stats().send_errors, 0);
    assert_eq!(rig.rig().sled().state().to_string(), "Safe");
    // Every stream is whole: on the simulated clock no tick is late.
    let gaps = r.missing_samples.as_ref().unwrap();
    assert!(gaps.invalid().is_none(), "{gaps:?}");
    let timing = r.loop_timing.unwrap();
    assert_eq!(timing.overruns, 0);
    // The record holds every kind of channel and says how it was paced.
    let rec = Record::open(r.record.as_ref().unwrap()).unwrap();
    assert_eq!(rec.ending(), &Ending::Completed);
    let plan = plan();
    for ch in &plan.req.rig.channels {
        if matches!(ch.source, sled_config::ChannelSource::DaqInput(_)) {
            let s = rec.series(&ch.name).unwrap();
            assert_eq!(s.kind, SignalKind::Measured);
            assert!(s.values.len() > 10_000, "{}: {}", ch.name, s.values.len());
        }
    }
    for topic in [
        "/command/profile",
        "/command/setpoint",
        "/sim/prediction/design",
        "/sim/lockstep/design",
    ] {
        assert!(!rec.group_series(topic).unwrap().is_empty(), "{topic}");
    }
    let clock = rec.metadata(sled_record::names::META_CLOCK).unwrap();
    assert_eq!(
        clock.get("pacing").map(String::as_str),
        Some("virtual time (co-simulation)")
    );
    // Measured and lockstep belt loads agree as on a real-time shot.
    let belt = r.peaks.iter().find(|p| p.channel == "belt_load").unwrap();
    let (m, s) = (belt.measured.unwrap(), belt.lockstep.unwrap());
    assert!(
        (m - s).abs() < 0.1 * s.abs(),
        "belt measured {m}, lockstep {s}"
    );
}

#[test]
fn the_same_seed_gives_the_same_shot_to_the_bit() {
    let (a, _da, _) = shot(7, &[]);
    let (b, _db, _) = shot(7, &[]);
    assert_eq!(a.outcome, Outcome::Completed);
    let key = |r: &ShotResult| {
        r.peaks
            .iter()
            .map(|p| {
                (
                    p.channel.clone(),
                    p.measured.map(f64::to_bits),
                    p.lockstep.map(f64::to_bits),
                )
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(key(&a), key(&b));
    assert_eq!(a.measured_sled.len(), b.measured_sled.len());
    assert!(
        a.measured_sled
            .iter()
            .zip(&b.measured_sled)
            .all(|(x, y)| x.0.to_bits() == y.0.to_bits() && x.1.to_bits() == y.1.to_bits())
    );
    let belt = |r: &ShotResult| {
        let rec = Record::open(r.record.as_ref().unwrap()).unwrap();
        let s = rec.series("belt_load").unwrap();
        (
            s.time_s.iter().map(|t| t.to_bits()).collect::<Vec<_>>(),
            s.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            rec.can_frames(None).len(),
        )
    };
    assert_eq!(belt(&a), belt(&b));
}

/// Everything a recorded shot must hold, whoever flew it.
#[test]
fn the_record_of_a_shot_holds_every_topic_attachment_and_state() {
    let (r, _dir, _) = shot(2, &[]);
    assert_eq!(r.outcome, Outcome::Completed, "{:?}", r.warnings);
    let plan = plan();
    let rec = Record::open(r.record.as_ref().unwrap()).unwrap();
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
        let g = rec.group_series(topic).unwrap();
        assert!(
            g[0].values.len() > 100,
            "{topic}: {} rows",
            g[0].values.len()
        );
    }
    // The lockstep simulation ran through the pulse.
    let lock = rec.group_series("/sim/lockstep/design").unwrap();
    let end = *lock[0].time_s.last().unwrap();
    assert!(end > 0.9 * plan.sim_end_s(), "lockstep ends at {end} s");
    assert!(!rec.can_frames(None).is_empty());
    // Pre-shot samples at negative times, the shot after zero.
    let belt = rec.series("belt_load").unwrap();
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
    let belt_peak = r.peaks.iter().find(|p| p.channel == "belt_load").unwrap();
    assert!(belt_peak.measured.unwrap() > 1000.0, "{belt_peak:?}");
    assert!(belt_peak.prediction.unwrap() > 1000.0);
    assert!(r.acceptance.as_ref().is_some_and(|v| v.passed));
    assert!(r.sled_peak_accel_g.unwrap() > 15.0);
}

/// An observer that does not implement `confirm` must not fire: without
/// `--yes` the shot is declined before anything touches the bus or the disk.
#[test]
fn an_observer_that_does_not_ask_declines_the_shot() {
    let dir = tempfile::tempdir().unwrap();
    let mut w = world(3, &[]);
    let mut opts = options(dir.path());
    opts.yes = false;
    let r = run_shot_cosim(&plan(), &opts, &mut w, &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Declined, "{r:#?}");
    assert!(r.record.is_none());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    // Not a frame from the host: the rig never heard an arm.
    assert_eq!(sim_rig(&w).stats().frames_received, 0);
}

fn aborted_with(faults: &[&str]) -> (String, ShotResult, CoSim) {
    let (r, _dir, w) = shot(4, faults);
    let Outcome::Aborted { reason } = &r.outcome else {
        panic!("expected an abort: {r:#?}");
    };
    let rec = Record::open(r.record.as_ref().unwrap()).unwrap();
    assert!(matches!(rec.ending(), Ending::Aborted { .. }));
    (reason.clone(), r, w)
}

#[test]
fn an_open_interlock_blocks_arming() {
    let (why, r, w) = aborted_with(&["interlock:open=door"]);
    assert!(why.contains("interlock open: door"), "{why}");
    assert!(r.acceptance.is_none(), "never fired");
    assert_ne!(sim_rig(&w).rig().sled().state().to_string(), "Firing");
}

#[test]
fn a_stuck_belt_load_cell_fails_the_preshot_check() {
    let (why, r, _) = aborted_with(&["belt_load:stuck"]);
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
fn a_silent_daq_node_aborts_with_heartbeat_lost_and_the_sled_goes_safe() {
    let (why, r, w) = aborted_with(&["seat_daq:silent@0.1s"]);
    assert!(why.contains("heartbeat lost: seat_daq"), "{why}");
    assert_eq!(
        r.safe_confirmation.as_deref(),
        Some("the sled confirmed Safe")
    );
    assert_eq!(sim_rig(&w).rig().sled().state().to_string(), "Safe");
}

#[test]
fn a_sensor_that_sticks_mid_pulse_aborts_the_shot_and_the_sled_confirms_safe() {
    let (why, r, w) = aborted_with(&["belt_load:stuck@50ms"]);
    assert!(why.contains("stuck") && why.contains("belt_load"), "{why}");
    assert_eq!(
        r.safe_confirmation.as_deref(),
        Some("the sled confirmed Safe")
    );
    assert_eq!(sim_rig(&w).rig().sled().state().to_string(), "Safe");
}

#[test]
fn a_weak_brake_over_travels_and_aborts_the_shot() {
    let (why, r, _) = aborted_with(&["brake:weak=40%"]);
    assert!(why.contains("over-travel"), "{why}");
    assert_eq!(
        r.safe_confirmation.as_deref(),
        Some("the sled confirmed Safe")
    );
}

#[test]
fn the_arm_window_expires_before_a_late_fire() {
    // Armed about 1 s into a 5 s countdown; the window is 2 s.
    let dir = tempfile::tempdir().unwrap();
    let mut w = world(6, &[]);
    let mut opts = options(dir.path());
    opts.countdown_s = 5.0;
    let r = run_shot_cosim(&plan_with_window(Some(2.0)), &opts, &mut w, &mut Quiet).unwrap();
    let Outcome::Aborted { reason } = &r.outcome else {
        panic!("expected an abort: {r:#?}");
    };
    assert!(reason.contains("arm window expired"), "{reason}");
    let rec = Record::open(r.record.as_ref().unwrap()).unwrap();
    let states: Vec<String> = rec
        .state_transitions()
        .iter()
        .map(|s| s.to.clone())
        .collect();
    assert!(states.iter().any(|s| s == "Armed"), "{states:?}");
    assert!(!states.iter().any(|s| s == "Firing"), "{states:?}");
    // The sled never fired, and is disarmed.
    let events = sim_rig(&w).events();
    assert!(
        !events.iter().any(|e| e.text.contains("fired")),
        "{events:?}"
    );
    assert_eq!(sim_rig(&w).rig().sled().state().to_string(), "Idle");
}

struct NoTuneView;
impl sled_host::runner::Observer for NoTuneView {}
impl sled_host::tune::TuneObserver for NoTuneView {}

#[test]
fn tuning_brings_the_pulse_inside_its_rule_and_a_later_plan_flies_it() {
    use sled_host::learned::Learned;
    use sled_host::tune::{TuneOptions, tune_cosim};
    // A rig whose sled gives 85 % of the thrust the host expects and
    // follows its valve 6 ms late: the profiler's command alone misses
    // the tracking tolerances.
    let mut w = {
        let mut cfg = mock_config(5, &[], false);
        cfg.plant.thrust_efficiency = 0.85;
        cfg.plant.valve_delay_s = 0.006;
        let mut w = CoSim::new(BusConfig::default()).unwrap();
        let bus = w.join().unwrap();
        w.add_node(Box::new(SimRig::new(cfg, bus, w.clock().now()).unwrap()));
        w
    };
    let dir = tempfile::tempdir().unwrap();
    let mut opts = options(dir.path());
    opts.record_id = None; // one record per shot
    let first = plan();
    let key = sled_host::learned::key(&first.req.rig.name, &first.req.test.id, first.base_crc);
    let path = sled_host::learned::path(dir.path(), &key);
    let build = |learned: Option<(Learned, std::path::PathBuf)>| {
        let mut p = plan();
        if learned.is_some() {
            let mut req = p.req.clone();
            req.learned = learned;
            p = Plan::build(req)?;
        }
        Ok(p)
    };
    let r = tune_cosim(
        build,
        path.clone(),
        &opts,
        &TuneOptions::default(),
        &mut w,
        &mut NoTuneView,
    )
    .unwrap();
    let errors: Vec<f64> = r.shots.iter().map(|s| s.rms_error_g).collect();
    assert!(
        r.converged,
        "{:?} {:?} {errors:?}",
        r.stopped,
        r.shots
            .iter()
            .map(|s| (&s.result.outcome, &s.result.acceptance))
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
    let mut req = plan().req;
    req.learned = Some((l, path));
    let later = Plan::build(req).unwrap();
    assert!(later.learned.is_some(), "{:?}", later.warnings);
}

/// Shows the plan, then the corridor, then asks: the order the operator
/// sees them in.
#[derive(Default)]
struct Seen(Vec<&'static str>);

impl sled_host::runner::Observer for Seen {
    fn plan(&mut self, _plan: &Plan) {
        self.0.push("plan");
    }
    fn corridor(&mut self, _plan: &Plan, _c: &sled_host::corridor::Corridor) {
        self.0.push("corridor");
    }
    fn confirm(&mut self, _plan: &Plan) -> bool {
        self.0.push("confirm");
        true
    }
}

#[test]
fn a_shot_with_a_corridor_shows_it_before_the_confirmation_and_judges_every_simulated_channel() {
    let dir = tempfile::tempdir().unwrap();
    let mut w = world(4, &[]);
    let mut opts = options(dir.path());
    opts.yes = false;
    opts.corridor = Some(sled_host::corridor::CorridorOptions {
        samples: 30,
        seed: 11,
    });
    let mut seen = Seen::default();
    let plan = plan();
    let r = run_shot_cosim(&plan, &opts, &mut w, &mut seen).unwrap();
    assert_eq!(r.outcome, Outcome::Completed, "{:?}", r.warnings);
    assert_eq!(seen.0, ["plan", "corridor", "confirm"]);
    // Every channel with a simulated counterpart has a band and a verdict,
    // the others neither.
    for p in &r.peaks {
        assert_eq!(p.band.is_some(), p.sim.is_some(), "{}", p.channel);
        assert_eq!(p.inside_band.is_some(), p.sim.is_some(), "{}", p.channel);
        if let (Some(b), Some(m), Some(inside)) = (p.band, p.measured, p.inside_band) {
            assert_eq!(inside, b.p05 <= m && m <= b.p95, "{}", p.channel);
        }
    }
    let belt = r.peaks.iter().find(|p| p.channel == "belt_load").unwrap();
    let b = belt.band.unwrap();
    assert!(b.p05 < belt.prediction.unwrap() && belt.prediction.unwrap() < b.p95);
    // The record keeps the corridor: its metadata and both time bands.
    let meta = r.corridor.clone().unwrap();
    assert_eq!(
        (meta.samples, meta.seed, meta.pulse.as_str()),
        (30, 11, "command")
    );
    let rec = Record::open(r.record.as_ref().unwrap()).unwrap();
    let kept: sled_record::shot::CorridorMeta = rec
        .metadata_as(sled_record::shot::META_CORRIDOR)
        .unwrap()
        .unwrap();
    assert_eq!(kept, meta);
    let low = rec.series("belt_load_p05").unwrap();
    let high = rec.series("belt_load_p95").unwrap();
    assert_eq!(low.kind, SignalKind::SimPrediction);
    assert_eq!(low.values.len(), high.values.len());
    assert!(low.values.len() > 100, "{} rows", low.values.len());
    assert!(low.values.iter().zip(&high.values).all(|(a, b)| a <= b));
    // The band rows start at the pulse, like the prediction.
    assert!((low.time_s[0] - plan.pulse_start_s()).abs() < 1e-6);
}

#[test]
fn a_shot_without_a_corridor_has_no_bands() {
    let (r, _dir, _) = shot(5, &[]);
    assert!(r.corridor.is_none());
    assert!(
        r.peaks
            .iter()
            .all(|p| p.band.is_none() && p.inside_band.is_none())
    );
    let rec = Record::open(r.record.as_ref().unwrap()).unwrap();
    assert!(rec.metadata(sled_record::shot::META_CORRIDOR).is_none());
    assert!(rec.series("belt_load_p05").is_err());
}
