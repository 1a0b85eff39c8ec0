//! Prediction corridors (issue 15): how far to trust the simulator. The
//! uncertain readings of the reconstruction (docs/model.md: the OCR-damaged
//! Table II codes and the free choices) are sampled on a seeded Latin
//! hypercube, every sample is run through [`sled_model::Batch`] on the
//! caller's rayon pool, and each peak of `sledctl sim --json`'s `"peaks"`
//! gets its distribution (p05, p50, p95), a time band (p05–p95 of the curve
//! on the run's common output times) and the inputs that drive it (Spearman
//! rank correlations).
//!
//! - [`default_spec`]: the shipped distributions, one per damaged reading
//!   or free choice that applies to a seat and scenario, each with its
//!   reason (docs/model.md, "Uncertain readings").
//! - [`run`]: the Monte Carlo. Deterministic: the same seed gives the same
//!   result to the last digit, whatever the number of threads (the design
//!   is drawn before anything runs, the batch returns its members in order,
//!   and the statistics are folded in member order).
//! - [`Uncertainty::json`]: the `"uncertainty"` object of the issue.
//!
//! Pure: no clock, no I/O; progress goes to a callback.

mod design;
mod measured;
mod record;

use serde::Serialize;
use serde::ser::SerializeMap;
use sled_config::{Distribution, UncertainInput, UncertaintySpec};
use sled_model::{Batch, PulseInput, Readings, RunOptions, Scenario, SeatParams, Trace};

pub use design::{SplitMix64, latin_hypercube};
pub use measured::{DEFAULT_SAMPLES, MeasuredPulse, measured_corridor, replay_options};
pub use sled_config::uncertainty::{apply, default_spec, normal_cdf, normal_quantile, quantile};
pub use sled_model::stats::{p05_p50_p95, percentile, spearman};

use crate::error::{Context, Result, StudyError};
use crate::input::ShapePulse;
use crate::sim::{N_PEAK_KEYS, Setup, named_peaks, peak_quantities, peak_units};

/// The seed when the caller gives none.
pub const DEFAULT_SEED: u64 = 1967;

/// What a Monte Carlo run is asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Number of samples N (≥ 2).
    pub samples: usize,
    /// Seed of the design.
    pub seed: u64,
    /// How each sample is run; `output_interval_s` is the time base of the
    /// bands (0: peaks only, no time bands).
    pub run: RunOptions,
}

impl Options {
    /// `samples` runs with `seed`, 0.3 s simulated, bands every 1 ms.
    pub fn new(samples: usize, seed: u64) -> Options {
        Options {
            samples,
            seed,
            run: RunOptions {
                output_interval_s: 1e-3,
                ..RunOptions::default()
            },
        }
    }
}

/// A distribution's 5th, 50th and 95th percentiles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// 5th percentile.
    pub p05: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Band {
    fn of(values: &[f64]) -> Band {
        let [p05, p50, p95] = p05_p50_p95(values);
        Band { p05, p50, p95 }
    }

    /// Whether `x` lies in [p05, p95].
    pub fn contains(&self, x: f64) -> bool {
        self.p05 <= x && x <= self.p95
    }
}

/// How strongly one input drives one peak.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sensitivity {
    /// The input: a Table II code, `friction_slip` or `cushion_angle`.
    pub code: &'static str,
    /// Spearman's rank correlation of the input's samples with the peak's,
    /// −1 to 1 (0 for a fixed input or a constant peak).
    pub index: f64,
}

/// The band of one quantity over time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TimeBand {
    /// 5th percentile at each time of [`Uncertainty::t_s`].
    pub p05: Vec<f64>,
    /// Median.
    pub p50: Vec<f64>,
    /// 95th percentile.
    pub p95: Vec<f64>,
    /// Samples that reached each time (fewer after a seat collapsed).
    pub members: Vec<usize>,
}

/// The corridor of one peak key.
#[derive(Debug, Clone, PartialEq)]
pub struct PeakCorridor {
    /// The key of `"peaks"` (`belt_load_lbf`).
    pub key: &'static str,
    /// Its unit (`lb`).
    pub unit: &'static str,
    /// The peak of the run with every input at its nominal value (the
    /// deterministic run, on the same time base).
    pub nominal: f64,
    /// The peak's distribution over the samples (signed as the peak is).
    pub band: Band,
    /// Every input, most influential first (by |index|; ties in input order).
    pub sensitivity: Vec<Sensitivity>,
    /// The quantity's band over time (empty without an output interval).
    pub time_band: TimeBand,
}

/// The result of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct Uncertainty {
    /// Samples asked for.
    pub samples: usize,
    /// Seed of the design.
    pub seed: u64,
    /// Samples whose run failed (an integration failure; a collapsed seat is
    /// a result): left out of every statistic.
    pub failed: usize,
    /// The inputs sampled, in design order.
    pub inputs: Vec<UncertainInput>,
    /// Each input's value in each sample (`values[input][sample]`, choices
    /// as indices).
    pub values: Vec<Vec<f64>>,
    /// One per key of `"peaks"`, in its order.
    pub peaks: Vec<PeakCorridor>,
    /// The common time base of the time bands, s.
    pub t_s: Vec<f64>,
}

impl Uncertainty {
    /// The corridor of a peak key (`belt_load_lbf`).
    pub fn peak(&self, key: &str) -> Option<&PeakCorridor> {
        self.peaks.iter().find(|p| p.key == key)
    }

    /// The `"uncertainty"` object of `sledctl sim --uncertainty N --json`:
    /// `{"samples", "seed", "failed", "peaks": {key: {p05, p50, p95}},
    /// "sensitivity": {key: [{code, index}, …]}}`.
    pub fn json(&self) -> UncertaintyOut<'_> {
        UncertaintyOut {
            samples: self.samples,
            seed: self.seed,
            failed: self.failed,
            peaks: PeakBands(&self.peaks),
            sensitivity: PeakSensitivities(&self.peaks),
        }
    }
}

/// The JSON form of [`Uncertainty`] ([`Uncertainty::json`]).
#[derive(Debug, Serialize)]
pub struct UncertaintyOut<'a> {
    /// Samples asked for.
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// Samples left out because their run failed.
    pub failed: usize,
    /// Key → band, in the order of `"peaks"`.
    pub peaks: PeakBands<'a>,
    /// Key → inputs by influence.
    pub sensitivity: PeakSensitivities<'a>,
}

/// Bands as a JSON object in the order of `"peaks"`.
#[derive(Debug)]
pub struct PeakBands<'a>(&'a [PeakCorridor]);

impl Serialize for PeakBands<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for p in self.0 {
            m.serialize_entry(p.key, &p.band)?;
        }
        m.end()
    }
}

/// Sensitivities as a JSON object in the order of `"peaks"`.
#[derive(Debug)]
pub struct PeakSensitivities<'a>(&'a [PeakCorridor]);

impl Serialize for PeakSensitivities<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for p in self.0 {
            m.serialize_entry(p.key, &p.sensitivity)?;
        }
        m.end()
    }
}

// ---------------------------------------------------------------- the run

/// Checks a spec against the seat it will vary: each input once, each
/// distribution valid ([`Reading::check`]), and the seat still valid at
/// each input's bounds (every reading of a discrete one).
pub fn check_spec(spec: &UncertaintySpec, params: &SeatParams) -> Result<()> {
    for (k, i) in spec.inputs.iter().enumerate() {
        let name = i.reading.name();
        if spec.inputs[..k].iter().any(|j| j.reading == i.reading) {
            return Err(StudyError::Invalid(format!(
                "uncertainty input `{name}` is given twice"
            )));
        }
        i.reading
            .check(&i.distribution)
            .map_err(|why| StudyError::Invalid(format!("uncertainty input `{name}`: {why}")))?;
        let probes: Vec<f64> = match &i.distribution {
            Distribution::Discrete { values } => values.clone(),
            d => {
                let (lo, hi) = d.bounds();
                vec![lo, hi]
            }
        };
        for x in probes {
            apply(params, std::slice::from_ref(i), &[x]).with_context(|| {
                format!(
                    "uncertainty input `{name}` at {x} {}: the seat is invalid there",
                    i.reading.unit()
                )
            })?;
        }
    }
    Ok(())
}

/// What a finished member keeps: its peaks and its curves on the time base.
struct Reduced {
    peaks: [f64; N_PEAK_KEYS],
    series: Vec<[f64; N_PEAK_KEYS]>,
}

fn reduce(tr: Trace) -> Reduced {
    let named = named_peaks(&tr.peaks);
    let mut peaks = [0.0; N_PEAK_KEYS];
    for (slot, (_, p)) in peaks.iter_mut().zip(named) {
        *slot = p.value;
    }
    Reduced {
        peaks,
        series: tr.samples.iter().map(peak_quantities).collect(),
    }
}

/// The Monte Carlo of `setup` under `spec`: `opts.samples` runs on a Latin
/// hypercube drawn from `opts.seed`, plus the nominal run, as one batch on
/// the current rayon pool (`pool.install(|| run(..))` picks the threads).
/// `progress(done, total)` is called after each run, from the worker that
/// ran it. Refused before anything runs: fewer than 2 samples, an input
/// given twice, a bad distribution, a bound at which the seat is invalid.
pub fn run(
    setup: &Setup,
    spec: &UncertaintySpec,
    opts: &Options,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Uncertainty> {
    let pulse = ShapePulse::new(&setup.pulse.shape);
    run_on(&setup.params, &setup.scenario, &pulse, spec, opts, progress)
}

/// [`run`] on any floor pulse: a shot's command pulse (`sled_host`'s
/// prediction corridor) as well as a catalog pulse. The seat `params` and
/// `scenario` are the nominal run's; `spec`'s inputs vary them.
pub fn run_on<P: PulseInput + Sync>(
    params: &SeatParams,
    scenario: &Scenario,
    pulse: &P,
    spec: &UncertaintySpec,
    opts: &Options,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Uncertainty> {
    if opts.samples < 2 {
        return Err(StudyError::Invalid(format!(
            "--uncertainty needs at least 2 samples, got {}",
            opts.samples
        )));
    }
    check_spec(spec, params)?;
    let inputs = &spec.inputs;
    let n = opts.samples;
    let design = latin_hypercube(n, inputs.len(), opts.seed);
    let values: Vec<Vec<f64>> = (0..inputs.len())
        .map(|j| {
            (0..n)
                .map(|i| quantile(&inputs[j].distribution, design[i][j]))
                .collect()
        })
        .collect();
    // Member 0 is the nominal run; member i + 1 is sample i.
    let mut sets = Vec::with_capacity(n + 1);
    sets.push((params.clone(), Readings::default()));
    for i in 0..n {
        let row: Vec<f64> = values.iter().map(|v| v[i]).collect();
        sets.push(apply(params, inputs, &row).with_context(|| format!("uncertainty sample {i}"))?);
    }
    let batch = Batch::with_readings(sets.iter().map(|(p, r)| (p, scenario, *r)));
    let total = batch.len();
    let results = batch.run(
        |_| pulse,
        |_| Ok(opts.run),
        |_, tr| reduce(tr),
        |_, done, _| progress(done, total),
    );
    let mut results = results.into_iter();
    let nominal = match results.next() {
        Some(r) => r.context("the nominal run of the uncertainty study")?,
        None => return Err(StudyError::Invalid("empty uncertainty batch".into())),
    };
    let mut ok: Vec<(usize, Reduced)> = Vec::with_capacity(n);
    for (i, r) in results.enumerate() {
        if let Ok(red) = r {
            ok.push((i, red));
        }
    }
    if ok.len() < 2 {
        return Err(StudyError::Invalid(format!(
            "only {} of {n} uncertainty samples ran to a result",
            ok.len()
        )));
    }
    let failed = n - ok.len();
    let t_s: Vec<f64> = if opts.run.output_interval_s > 0.0 {
        let steps = (opts.run.t_end_s / opts.run.output_interval_s).round() as usize;
        (0..=steps)
            .map(|k| (k as f64 * opts.run.output_interval_s).min(opts.run.t_end_s))
            .collect()
    } else {
        Vec::new()
    };
    let units = peak_units();
    let names = named_peaks(&sled_model::Peaks::default());
    let mut peaks = Vec::with_capacity(N_PEAK_KEYS);
    for k in 0..N_PEAK_KEYS {
        let y: Vec<f64> = ok.iter().map(|(_, r)| r.peaks[k]).collect();
        let mut sensitivity: Vec<Sensitivity> = inputs
            .iter()
            .zip(&values)
            .map(|(input, v)| {
                let x: Vec<f64> = ok.iter().map(|(i, _)| v[*i]).collect();
                Sensitivity {
                    code: input.reading.name(),
                    index: spearman(&x, &y),
                }
            })
            .collect();
        sensitivity.sort_by(|a, b| b.index.abs().total_cmp(&a.index.abs()));
        let mut time_band = TimeBand::default();
        let mut at = Vec::with_capacity(ok.len());
        for j in 0..t_s.len() {
            at.clear();
            at.extend(ok.iter().filter_map(|(_, r)| r.series.get(j).map(|s| s[k])));
            if at.is_empty() {
                break;
            }
            let b = Band::of(&at);
            time_band.p05.push(b.p05);
            time_band.p50.push(b.p50);
            time_band.p95.push(b.p95);
            time_band.members.push(at.len());
        }
        peaks.push(PeakCorridor {
            key: names[k].0,
            unit: units[k],
            nominal: nominal.peaks[k],
            band: Band::of(&y),
            sensitivity,
            time_band,
        });
    }
    Ok(Uncertainty {
        samples: n,
        seed: opts.seed,
        failed,
        inputs: inputs.clone(),
        values,
        peaks,
        t_s,
    })
}

#[cfg(test)]
mod tests;
