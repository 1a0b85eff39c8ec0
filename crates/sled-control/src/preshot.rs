//! Pre-shot checks: before arming, every load cell and accelerometer is
//! zeroed (its offset measured and recorded) and its noise and range are
//! checked on a quiet window of samples. A channel that fails blocks arming
//! and says why. Pure: the caller collects the window. The sensors'
//! calibration due dates are checked by [`check_calibrations`]
//! (crate::calibration).
//!
//! Values are in each channel's engineering unit (the one its calibration
//! produces); limits are fractions of the channel's full scale so one rule
//! fits a 50 kN load cell and a 500 g accelerometer alike.

pub use crate::calibration::{CalibrationCheck, SensorDue, check_calibrations};
use crate::state::ArmBlocker;

/// How one channel is judged.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    pub name: String,
    /// The engineering unit, for messages.
    pub unit: String,
    /// ± full scale of the channel, in its unit.
    pub full_scale: f64,
    /// The largest acceptable zero offset, as a fraction of full scale.
    pub max_offset_fraction: f64,
    /// The largest acceptable RMS noise about the mean, as a fraction of full scale.
    pub max_noise_fraction: f64,
    /// The fewest samples a window must hold.
    pub min_samples: usize,
}

impl ChannelSpec {
    /// A spec with the project's defaults: offset ≤ 5 % FS, noise ≤ 0.5 % FS, ≥ 100 samples.
    pub fn with_defaults(
        name: impl Into<String>,
        unit: impl Into<String>,
        full_scale: f64,
    ) -> Self {
        ChannelSpec {
            name: name.into(),
            unit: unit.into(),
            full_scale,
            max_offset_fraction: 0.05,
            max_noise_fraction: 0.005,
            min_samples: 100,
        }
    }
}

/// What the check found on one channel; the offset is what zeroing removes
/// from every later sample, and goes into the record.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelZero {
    pub channel: String,
    pub unit: String,
    pub samples: usize,
    pub offset: f64,
    pub noise_rms: f64,
    pub min: f64,
    pub max: f64,
    /// `None` when the channel passed; otherwise why it did not.
    pub failure: Option<String>,
}

impl ChannelZero {
    /// The blocker this result raises, if it failed.
    pub fn blocker(&self) -> Option<ArmBlocker> {
        self.failure.as_ref().map(|why| ArmBlocker::ChannelFailed {
            channel: self.channel.clone(),
            why: why.clone(),
        })
    }
}

/// Judges one channel's quiet window.
pub fn check_channel(spec: &ChannelSpec, window: &[f64]) -> ChannelZero {
    let mut z = ChannelZero {
        channel: spec.name.clone(),
        unit: spec.unit.clone(),
        samples: window.len(),
        offset: 0.0,
        noise_rms: 0.0,
        min: 0.0,
        max: 0.0,
        failure: None,
    };
    let u = &spec.unit;
    if !(spec.full_scale.is_finite() && spec.full_scale > 0.0) {
        z.failure = Some(format!(
            "full scale {} {u} is not a positive number",
            spec.full_scale
        ));
        return z;
    }
    if window.len() < spec.min_samples.max(1) {
        z.failure = Some(format!(
            "only {} samples in the zeroing window, need {} (is the node sending?)",
            window.len(),
            spec.min_samples.max(1)
        ));
        return z;
    }
    if let Some(i) = window.iter().position(|v| !v.is_finite()) {
        z.failure = Some(format!("sample {i} of the zeroing window is not a number"));
        return z;
    }
    let n = window.len() as f64;
    let mean = window.iter().sum::<f64>() / n;
    let var = window.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    z.offset = mean;
    z.noise_rms = var.sqrt();
    z.min = window.iter().copied().fold(f64::INFINITY, f64::min);
    z.max = window.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let fs = spec.full_scale;
    // Saturation first: a railed channel also shows a huge offset, and
    // "at its range" is the more useful diagnosis.
    let rail = 0.999 * fs;
    let railed = window.iter().filter(|v| v.abs() >= rail).count();
    z.failure = if railed > 0 {
        Some(format!(
            "{railed} of {} samples at the range limit ±{fs} {u} (sensor disconnected or saturated?)",
            window.len()
        ))
    } else if mean.abs() > spec.max_offset_fraction * fs {
        Some(format!(
            "zero offset {mean:.4} {u} exceeds {:.4} {u} ({:.1} % of full scale)",
            spec.max_offset_fraction * fs,
            spec.max_offset_fraction * 100.0
        ))
    } else if z.noise_rms > spec.max_noise_fraction * fs {
        Some(format!(
            "noise {:.4} {u} RMS exceeds {:.4} {u} ({:.2} % of full scale)",
            z.noise_rms,
            spec.max_noise_fraction * fs,
            spec.max_noise_fraction * 100.0
        ))
    } else if z.min == z.max && window.len() > 1 {
        // Every sample the same (the computed RMS of a constant is not
        // exactly zero in floating point, so compare the samples).
        Some(format!(
            "the channel reads exactly {mean} {u} on every sample: stuck sensor or dead input"
        ))
    } else {
        None
    };
    z
}

/// Checks every channel; returns each result (to record) and the blockers
/// (to hand to the state machine's arm request).
pub fn check_all<'a>(
    channels: impl IntoIterator<Item = (&'a ChannelSpec, &'a [f64])>,
) -> (Vec<ChannelZero>, Vec<ArmBlocker>) {
    let results: Vec<ChannelZero> = channels
        .into_iter()
        .map(|(spec, w)| check_channel(spec, w))
        .collect();
    let blockers = results.iter().filter_map(ChannelZero::blocker).collect();
    (results, blockers)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noisy(offset: f64, amp: f64, n: usize) -> Vec<f64> {
        // Deterministic pseudo-noise, zero mean over whole periods.
        (0..n)
            .map(|i| offset + amp * ((i as f64) * 1.7).sin())
            .collect()
    }

    fn spec() -> ChannelSpec {
        ChannelSpec::with_defaults("belt_load", "N", 20_000.0)
    }

    #[test]
    fn a_healthy_channel_passes_and_its_offset_is_measured() {
        let z = check_channel(&spec(), &noisy(37.0, 10.0, 1000));
        assert_eq!(z.failure, None);
        assert!((z.offset - 37.0).abs() < 0.05, "{}", z.offset);
        assert!(
            (z.noise_rms - 10.0 / 2f64.sqrt()).abs() < 0.2,
            "{}",
            z.noise_rms
        );
    }

    #[test]
    fn each_failure_says_why() {
        let cases: Vec<(Vec<f64>, &str)> = vec![
            (noisy(2000.0, 1.0, 1000), "zero offset"),
            (noisy(0.0, 500.0, 1000), "noise"),
            (vec![20_000.0; 1000], "range limit"),
            (vec![12.5; 1000], "stuck"),
            // A constant whose computed RMS is not exactly 0 (a stuck cell
            // at 40 lbf through the count scaling).
            (vec![40.040284432508315; 1441], "stuck"),
            (noisy(0.0, 1.0, 10), "only 10 samples"),
        ];
        for (w, expect) in cases {
            let z = check_channel(&spec(), &w);
            let why = z.failure.clone().unwrap_or_default();
            assert!(why.contains(expect), "expected '{expect}' in '{why}'");
            assert!(
                matches!(z.blocker(), Some(ArmBlocker::ChannelFailed { channel, .. }) if channel == "belt_load")
            );
        }
        let mut w = noisy(0.0, 1.0, 200);
        w[17] = f64::NAN;
        assert!(
            check_channel(&spec(), &w)
                .failure
                .unwrap()
                .contains("sample 17")
        );
    }

    #[test]
    fn check_all_collects_every_blocker() {
        let a = spec();
        let b = ChannelSpec::with_defaults("pelvis_ax", "g", 500.0);
        let wa = noisy(0.0, 2.0, 500);
        let wb = vec![500.0; 500];
        let (results, blockers) = check_all([(&a, wa.as_slice()), (&b, wb.as_slice())]);
        assert_eq!(results.len(), 2);
        assert_eq!(blockers.len(), 1);
        assert!(blockers[0].to_string().contains("pelvis_ax"));
    }
}
