//! What the co-simulated shot tests share: the standard test's plan on the
//! shipped mock rig, and the mock rig's configuration with fault specs.
#![allow(clippy::unwrap_used, dead_code)]

use sled_config::builtin;
use sled_config::mock::fault::FaultSpec;
use sled_host::plan::{Plan, PlanRequest, Source};
use sled_mock::config::TestSeat;
use sled_mock::{MockConfig, Overrides};

/// The standard test (fig17:3, seat B) on the shipped mock rig.
pub fn plan() -> Plan {
    plan_with_window(None)
}

/// [`plan`] with another arm window, s.
pub fn plan_with_window(arm_window_s: Option<f64>) -> Plan {
    let catalog = builtin::catalog().unwrap();
    Plan::build(PlanRequest {
        rig: builtin::mock_rig().unwrap(),
        rig_source: Source {
            name: "rig-config/rigs/mock.toml".into(),
            text: builtin::file("rig-config/rigs/mock.toml").unwrap().into(),
        },
        test: builtin::standard_test().unwrap(),
        test_source: Source {
            name: "rig-config/tests/standard.toml".into(),
            text: builtin::file("rig-config/tests/standard.toml")
                .unwrap()
                .into(),
        },
        seat: builtin::seat_preset("B").unwrap(),
        seat_source: None,
        rule: None,
        pulse: catalog.resolve("fig17:3").unwrap(),
        learned: None,
        arm_window_s,
    })
    .unwrap()
}

/// The shipped mock rig on the co-simulation's bus, seeded, with the
/// standard test's seat (`with_seat`) and the given fault specs.
pub fn mock_config(seed: u64, faults: &[&str], with_seat: bool) -> MockConfig {
    let rig = builtin::mock_rig().unwrap();
    let faults = faults
        .iter()
        .map(|t| FaultSpec::parse_for(t, &rig).unwrap())
        .collect();
    MockConfig::resolve(
        &rig,
        ".".as_ref(),
        &Overrides {
            seed: Some(seed),
            bus: Some(sled_host::cosim::BUS_NAME.into()),
            faults,
            test_seat: with_seat.then(|| TestSeat {
                preset: builtin::seat_preset("B").unwrap(),
                test: builtin::standard_test().unwrap(),
            }),
        },
    )
    .unwrap()
}
