//! `[mock.seat] uncertain = true`: the mock's seat draws every uncertain
//! reading of the prediction corridor from the corridor's own
//! distributions, from its seed, and nothing else (issue 15's coverage
//! check flies such shots).
#![allow(clippy::unwrap_used)]

use sled_config::uncertainty::default_spec;
use sled_mock::{MockConfig, Overrides};

fn resolve(seed: u64, uncertain: bool) -> MockConfig {
    let mut rig = sled_config::builtin::mock_rig().unwrap();
    if uncertain {
        rig.mock.get_or_insert_default().seat.uncertain = Some(true);
    }
    MockConfig::resolve(
        &rig,
        std::path::Path::new("."),
        &Overrides {
            seed: Some(seed),
            ..Overrides::default()
        },
    )
    .unwrap()
}

#[test]
fn an_uncertain_seat_draws_each_reading_within_its_distribution_from_the_seed() {
    let plain = resolve(3, false);
    let a = resolve(3, true);
    // The corridor's spec of the unperturbed seat (a perturbed XSE is no
    // longer the reading the shipped default applies to).
    let preset = sled_config::builtin::seat_preset("B").unwrap();
    let test = sled_config::builtin::standard_test().unwrap();
    let (params, scenario) = test.model_inputs(&preset).unwrap();
    let spec = default_spec(&params, &scenario);
    assert!(spec.inputs.len() >= 8, "{:?}", spec.inputs);
    // Exactly the corridor's readings are drawn: the default perturbation
    // (CAB1, CAC1, U, …) is off.
    let drawn: Vec<&str> = a.seat.perturbed.iter().map(|p| p.code).collect();
    let wanted: Vec<&str> = spec.inputs.iter().map(|i| i.reading.name()).collect();
    assert_eq!(drawn, wanted);
    for (p, i) in a.seat.perturbed.iter().zip(&spec.inputs) {
        let (lo, hi) = i.distribution.bounds();
        assert!(
            lo <= p.value && p.value <= hi,
            "{}: {} not in [{lo}, {hi}]",
            p.code,
            p.value
        );
        if let sled_config::Reading::Code(c) = i.reading {
            assert_eq!(a.seat.params.code(c), Some(p.value), "{c}");
        }
    }
    // The same seed, the same seat; another seed, another.
    let b = resolve(3, true);
    assert_eq!(a.seat.perturbed, b.seat.perturbed);
    assert_eq!(a.seat.readings, b.seat.readings);
    let c = resolve(4, true);
    assert_ne!(a.seat.perturbed, c.seat.perturbed);
    // Over seeds, the readings of Eqs. 21–22 take both choices.
    let slips: std::collections::BTreeSet<String> = (1..=12)
        .map(|s| format!("{:?}", resolve(s, true).seat.readings.friction_slip))
        .collect();
    assert_eq!(slips.len(), 2, "{slips:?}");
    // Without the flag the seat keeps its default perturbation and readings.
    assert!(plain.seat.perturbed.iter().any(|p| p.code == "CAB1"));
    assert_eq!(plain.seat.readings, sled_model::Readings::default());
}
