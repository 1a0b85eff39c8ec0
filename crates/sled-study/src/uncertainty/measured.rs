//! A replay's corridor (issue 15): the Monte Carlo of [`super::run_on`] on
//! the shot's *measured* sled acceleration — the input the replay's
//! re-simulation runs on (`sled_report::sim::lockstep_input`) — with the
//! replay's set-up, so a replay judges each measured peak against the band
//! of what the simulator says on the pulse the sled really flew, not on the
//! one it was commanded. The host's corridor on the command pulse stays in
//! the record.

use sled_config::uncertainty::resolve;
use sled_model::{PulseInput, RunOptions};
use sled_record::SignalKind;
use sled_record::shot::{CORRIDOR_HIGH, CORRIDOR_LOW};
use sled_report::analysis::evaluation_window_s;
use sled_report::replay::MeasuredCorridor;
use sled_report::shot::Channel;
use sled_report::sim::{SimSetup, lockstep_input};
use sled_report::{ReportOptions, Shot};

use super::{DEFAULT_SEED, Options, run_on};
use crate::error::{Context, Result, StudyError};

/// The samples of a corridor when nothing says otherwise (the host's default).
pub const DEFAULT_SAMPLES: usize = 200;

/// A recorded pulse as the simulator's floor input: g of pulse, linear
/// between samples, t = 0 at the first sample; the last sample's value after.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredPulse {
    t_s: Vec<f64>,
    pulse_g: Vec<f64>,
}

impl MeasuredPulse {
    /// From samples (s on the record's clock, g), in time order; the first
    /// is time zero.
    pub fn new(samples: &[(f64, f64)]) -> MeasuredPulse {
        let t0 = samples.first().map_or(0.0, |s| s.0);
        MeasuredPulse {
            t_s: samples.iter().map(|s| s.0 - t0).collect(),
            pulse_g: samples.iter().map(|s| s.1).collect(),
        }
    }

    /// Its span, s.
    pub fn duration_s(&self) -> f64 {
        self.t_s.last().copied().unwrap_or(0.0)
    }

    /// The median interval between samples, s (the time base of the bands).
    pub fn median_interval_s(&self) -> Option<f64> {
        let mut d: Vec<f64> = self
            .t_s
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .collect();
        if d.is_empty() {
            return None;
        }
        d.sort_by(f64::total_cmp);
        Some(d[d.len() / 2])
    }
}

impl PulseInput for MeasuredPulse {
    fn pulse_g(&self, t_s: f64) -> f64 {
        let n = self.t_s.len();
        if n == 0 {
            return 0.0;
        }
        // The first sample at or after t.
        let i = self.t_s.partition_point(|x| *x < t_s);
        if i == 0 {
            return self.pulse_g[0];
        }
        if i >= n {
            return self.pulse_g[n - 1];
        }
        let (ta, tb) = (self.t_s[i - 1], self.t_s[i]);
        let w = (t_s - ta) / (tb - ta);
        self.pulse_g[i - 1] * (1.0 - w) + self.pulse_g[i] * w
    }
}

/// Samples and seed of a replay's corridor: those asked for, else the
/// recorded corridor's (so a replay with the recorded set-up draws the same
/// design), else [`DEFAULT_SAMPLES`] and [`DEFAULT_SEED`]. `None`: no
/// corridor (0 samples asked for).
pub fn replay_options(
    shot: &Shot,
    samples: Option<usize>,
    seed: Option<u64>,
) -> Option<(usize, u64)> {
    let recorded = shot.corridor.as_ref();
    let n = samples
        .or(recorded.map(|c| c.samples))
        .unwrap_or(DEFAULT_SAMPLES);
    let seed = seed.or(recorded.map(|c| c.seed)).unwrap_or(DEFAULT_SEED);
    (n > 0).then_some((n, seed))
}

/// The corridor of `shot` replayed with `setup`: `samples` runs with
/// `seed` on the measured pulse from the replay's first input sample to the
/// end of the evaluation interval `options` give (where the replay compares
/// its peaks), bands on the input's sample interval. The distributions are the shipped ones with
/// the set-up's seat preset's and test's `[uncertainty]` over them.
pub fn measured_corridor(
    shot: &Shot,
    setup: &SimSetup,
    options: &ReportOptions,
    samples: usize,
    seed: u64,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<MeasuredCorridor> {
    let (input, recorded) =
        lockstep_input(shot, setup).context("the corridor on the measured pulse")?;
    let start_s = recorded.first().map_or(0.0, |s| s.0);
    let pulse = MeasuredPulse::new(&recorded);
    let interval_s = pulse.median_interval_s().ok_or_else(|| {
        StudyError::Invalid(format!(
            "{}: fewer than two samples after {} s: no corridor on the measured pulse",
            input.path(),
            setup.lockstep_start_s
        ))
    })?;
    // To the end of the evaluation interval, where the replay compares its
    // peaks (after it the sled brakes, outside the model's domain).
    let (_, window_end_s) = evaluation_window_s(shot, options);
    let t_end_s = (window_end_s - start_s).clamp(interval_s, pulse.duration_s().max(interval_s));
    let spec = resolve(&setup.params, &setup.scenario, &setup.uncertainty_layers())?;
    let opts = Options {
        samples,
        seed,
        run: RunOptions {
            method: setup.method,
            t_end_s,
            output_interval_s: interval_s,
        },
    };
    let result = run_on(
        &setup.params,
        &setup.scenario,
        &pulse,
        &spec,
        &opts,
        progress,
    )?;
    let rows = result.band_rows(start_s);
    let time_s: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let mut bands = Vec::new();
    for (k, (name, unit)) in sled_model::DesignVariables::signals().iter().enumerate() {
        for (suffix, high) in [(CORRIDOR_LOW, false), (CORRIDOR_HIGH, true)] {
            bands.push(Channel {
                name: format!("{name}{suffix}"),
                unit: unit.to_string(),
                kind: SignalKind::SimLockstep,
                topic: format!("/replay/corridor{suffix}"),
                metadata: Default::default(),
                time_s: time_s.clone(),
                values: rows
                    .iter()
                    .map(|r| if high { r.2[k] } else { r.1[k] })
                    .collect(),
            });
        }
    }
    Ok(MeasuredCorridor {
        meta: result.meta("measured", start_s),
        bands,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_measured_pulse_is_linear_between_samples_and_held_outside() {
        let p = MeasuredPulse::new(&[(1.0, 0.0), (1.001, 2.0), (1.003, 4.0)]);
        assert_eq!(p.pulse_g(-1.0), 0.0);
        assert!((p.pulse_g(0.0005) - 1.0).abs() < 1e-9);
        assert!((p.pulse_g(0.002) - 3.0).abs() < 1e-9);
        assert_eq!(p.pulse_g(0.01), 4.0);
        assert!((p.duration_s() - 0.003).abs() < 1e-12);
        assert!((p.median_interval_s().unwrap() - 0.002).abs() < 1e-9);
        assert_eq!(MeasuredPulse::new(&[(0.0, 1.0)]).median_interval_s(), None);
    }
}
