//! Whole shots on the deterministic co-simulation (`sled_host::cosim`): the
//! host's supervisor and engines and the mock rig stepped together on one
//! simulated clock. Nothing here depends on the machine's timing: the same
//! plan, seed and faults give the same shot, to the bit, at any load.
#![allow(clippy::unwrap_used)]

use sled_can::vbus::BusConfig;
use sled_config::builtin;
use sled_config::mock::fault::FaultSpec;
use sled_host::cosim::CoSim;
use sled_host::plan::{Plan, PlanRequest, Source};
use sled_host::runner::{Outcome, Quiet, RunOptions, ShotResult, run_shot_cosim};
use sled_mock::config::TestSeat;
use sled_mock::runner::SimRig;
use sled_mock::{MockConfig, Overrides};
use sled_record::{Ending, Record, SignalKind};

fn plan() -> Plan {
    let rig = builtin::mock_rig().unwrap();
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

/// A world with the shipped mock rig in it (seat B, the standard test),
/// seeded, with the given fault specs.
fn world(seed: u64, faults: &[&str]) -> CoSim {
    let rig = builtin::mock_rig().unwrap();
    let nodes: Vec<_> = rig.nodes.iter().map(|n| (n.name.clone(), n.kind)).collect();
    let faults = faults
        .iter()
        .map(|t| {
            let mut f = FaultSpec::parse(t).unwrap();
            f.resolve(&nodes, &rig.channels).unwrap();
            f
        })
        .collect();
    let cfg = MockConfig::resolve(
        &rig,
        ".".as_ref(),
        &Overrides {
            seed: Some(seed),
            bus: Some(sled_host::cosim::BUS_NAME.into()),
            faults,
            test_seat: Some(TestSeat {
                preset: builtin::seat_preset("B").unwrap(),
                test: builtin::standard_test().unwrap(),
            }),
        },
    )
    .unwrap();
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
    assert!((m - s).abs() < 0.1 * s.abs(), "belt measured {m}, lockstep {s}");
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
        (s.time_s.iter().map(|t| t.to_bits()).collect::<Vec<_>>(), s.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), rec.can_frames(None).len())
    };
    assert_eq!(belt(&a), belt(&b));
}
