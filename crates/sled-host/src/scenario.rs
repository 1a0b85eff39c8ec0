//! From a test definition and its seat preset to the simulator's inputs.
//!
//! `sled-config` hands out the seat preset in Table II's units (code →
//! value) and the test in SI; `sled-model` takes [`SeatParams`] and a
//! [`Scenario`] in the report's units (lb, in). This is the one place the
//! two meet.

use sled_config::{SeatPreset, TestConfig};
use sled_model::{Harness, Model, Scenario, SeatParams};

use crate::error::Result;

/// The simulator's inputs for `test` on `preset` (the preset *before* the
/// test's overrides; they are applied here).
pub fn model_inputs(test: &TestConfig, preset: &SeatPreset) -> Result<(SeatParams, Scenario)> {
    let seat = test.seat_with_overrides(preset);
    let params = SeatParams::from_codes(seat.values.iter().map(|(k, v)| (*k, *v)))?;
    let scenario = Scenario {
        load_limiter: test.load_limiter.model(),
        belt_slack_in: test.belt_slack_in(),
        harness: test.harness.then(|| Harness {
            slack_in: test.harness_slack_in(),
        }),
        quo: test.quo,
        ..Scenario::default()
    };
    Ok((params, scenario))
}

/// The model for `test` on `preset`.
pub fn model(test: &TestConfig, preset: &SeatPreset) -> Result<Model> {
    let (p, s) = model_inputs(test, preset)?;
    Ok(Model::new(p, s)?)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use sled_config::builtin;
    use sled_model::LoadLimiter;
    use sled_model::table2::Column;

    #[test]
    fn the_standard_test_is_the_reports_standard_case() {
        let test = builtin::standard_test().unwrap();
        let preset = builtin::seat_preset("B").unwrap();
        let (params, scenario) = model_inputs(&test, &preset).unwrap();
        assert_eq!(params, SeatParams::report_column(Column::B));
        match scenario.load_limiter {
            LoadLimiter::Lbf(f) => assert!((f - 5660.0).abs() < 1e-6, "{f}"),
            other => panic!("{other:?}"),
        }
        // 5660 lbf is 25 G of column B's occupied weight (226.4 lb).
        assert!((LoadLimiter::G(25.0).lbf(&params) - 5660.0).abs() < 0.5);
        assert_eq!(scenario.quo, 0.2);
        assert_eq!(scenario.belt_slack_in, 0.0);
        assert!(scenario.harness.is_none());
    }

    #[test]
    fn overrides_and_g_limiters_reach_the_model() {
        let mut test = builtin::far25_test2().unwrap();
        test.seat_overrides.insert("CAY2F", 1.5);
        test.harness = true;
        test.harness_slack_m = 0.0254;
        let preset = builtin::seat_preset("B").unwrap();
        let (params, scenario) = model_inputs(&test, &preset).unwrap();
        assert_eq!(params.cay2f, 1.5);
        assert_eq!(scenario.load_limiter, LoadLimiter::G(25.0));
        assert_eq!(scenario.quo, 0.0);
        assert!((scenario.harness.unwrap().slack_in - 1.0).abs() < 1e-12);
    }
}
