//! Replay: a recorded shot re-simulated on its recorded sled acceleration
//! with the same or other model parameters, and re-scored (what-if without
//! a new shot). With the recorded set-up it reproduces the recorded lockstep
//! simulation, which [`ReplayReport::peaks`] shows design variable by design
//! variable.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;
use sled_record::SignalKind;

use crate::analysis::{ChannelReport, Report, ReportOptions, Simulations, analyze_with};
use crate::error::Result;
use crate::shot::{Channel, Shot};
use crate::sim::{Resim, SetupSummary, SimSetup, resimulate};

/// A prediction corridor recomputed on the shot's measured sled
/// acceleration (`sled_study::uncertainty::measured_corridor`): the record's
/// form of it and its time bands as channels on the record's clock, one
/// `<design variable>_p05` and `_p95` per design variable, in its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredCorridor {
    pub meta: sled_record::shot::CorridorMeta,
    pub bands: Vec<Channel>,
}

/// What a replay says of its corridor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorridorSummary {
    /// `measured`: recomputed on the measured pulse; `command`: the one the
    /// host recorded on the command pulse (no corridor was recomputed).
    pub pulse: String,
    pub samples: usize,
    pub seed: u64,
    /// Samples left out because their run failed.
    pub failed: usize,
    /// Channels whose measured peak lies inside their band, and those with a band.
    pub inside: usize,
    pub banded: usize,
}

/// A peak on the record's clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimedPeak {
    pub value: f64,
    pub time_s: f64,
}

/// One design variable: the recorded lockstep run against the replay, over
/// the span both cover within the report's evaluation interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeakComparison {
    pub name: String,
    pub unit: String,
    pub recorded: Option<TimedPeak>,
    pub replayed: Option<TimedPeak>,
    /// `(|replayed| − |recorded|)/|recorded|`, %.
    pub difference_pct: Option<f64>,
}

/// A span of samples, s on the record's clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Span {
    pub samples: usize,
    pub start_s: f64,
    pub end_s: f64,
}

/// What `sledctl replay --json` prints (with the re-scored channels).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    pub test_id: String,
    pub record: String,
    /// `completed`, `aborted` or `truncated`.
    pub ending: String,
    pub setup: SetupSummary,
    pub input: String,
    pub replayed: Span,
    pub recorded_lockstep: Option<Span>,
    /// Where the peaks are compared: time zero to the end of the report's
    /// evaluation interval, s on the record's clock.
    pub peak_window_s: (f64, f64),
    pub seat_failed_s: Option<f64>,
    pub stopped: Option<String>,
    pub peaks: Vec<PeakComparison>,
    /// The largest |difference| over the design variables, %.
    pub max_peak_difference_pct: Option<f64>,
    /// The corridor each channel's `band` comes from, if any.
    pub corridor: Option<CorridorSummary>,
    /// Every measured channel against the prediction and the replay.
    pub channels: Vec<ChannelReport>,
    /// What was missing or cut short.
    pub notes: Vec<String>,
}

fn peak_between(c: &Channel, from_s: f64, to_s: f64) -> Option<TimedPeak> {
    c.time_s
        .iter()
        .zip(&c.values)
        .filter(|(t, v)| **t >= from_s - 1e-12 && **t <= to_s + 1e-12 && v.is_finite())
        .fold(None::<TimedPeak>, |best, (t, v)| match best {
            Some(b) if b.value.abs() >= v.abs() => Some(b),
            _ => Some(TimedPeak {
                value: *v,
                time_s: *t,
            }),
        })
}

/// Re-simulates `shot` with `setup` and re-scores it. Returns the replay's
/// summary and the full report against the replay (figures included).
/// With `corridor` (computed on the measured pulse with the same set-up)
/// every banded channel is judged against it and the figures shade it;
/// without, against the corridor the host recorded, if any.
pub fn replay(
    shot: &Shot,
    setup: &SimSetup,
    options: &ReportOptions,
    corridor: Option<&MeasuredCorridor>,
) -> Result<(ReplayReport, Report)> {
    let resim: Resim = resimulate(shot, setup)?;
    let mut notes = Vec::new();
    if !shot.integrity.is_whole() {
        notes.push(format!(
            "the record is {} ({}); the replay runs on the {} samples of {} that were recovered, to {:.4} s",
            shot.integrity.state.word(),
            shot.integrity.describe(),
            resim.samples,
            resim.input,
            resim.end_s
        ));
    }
    if let Some(why) = &resim.stopped {
        notes.push(format!("the re-simulation stopped early {why}"));
    }
    let recorded: Vec<&Channel> = shot.of_kind(SignalKind::SimLockstep).collect();
    let recorded_span = recorded.first().and_then(|c| {
        let (a, b) = c.span_s()?;
        Some(Span {
            samples: c.finite_samples(),
            start_s: a,
            end_s: b,
        })
    });
    if recorded.is_empty() {
        notes.push("the record has no lockstep simulation to compare the replay with".into());
    } else if let Some(s) = recorded_span
        && s.end_s + 1e-9 < resim.end_s
    {
        notes.push(format!(
            "the recorded lockstep simulation ends at {:.4} s, before the input ({:.4} s): peaks are compared up to {:.4} s",
            s.end_s, resim.end_s, s.end_s
        ));
    }
    let sims = Simulations {
        runs: vec![
            (
                "prediction",
                shot.of_kind(SignalKind::SimPrediction).collect(),
            ),
            (
                "replay",
                resim
                    .channels
                    .iter()
                    .chain(corridor.iter().flat_map(|c| c.bands.iter()))
                    .collect(),
            ),
        ],
        corridor: match corridor {
            Some(c) => Some(("replay", &c.meta)),
            None => shot.corridor.as_ref().map(|m| ("prediction", m)),
        },
    };
    let (mut report, curves) = analyze_with(shot, &sims, options)?;
    report.test.simulator = Some(setup.summary());
    report.figures = crate::figures::figures(shot, &report, &curves, &sims, options);
    report.notes.extend(notes.iter().cloned());
    // Peaks where the report takes them: from time zero to the end of the
    // evaluation interval (after it the sled brakes, outside the model's domain).
    let window = match report.time_zero.measured_s {
        Some(t0) => (
            t0.max(resim.start_s),
            (t0 + report.time_zero.evaluation_end_ms / 1e3).min(resim.end_s),
        ),
        None => (resim.start_s, resim.end_s),
    };
    let mut peaks = Vec::new();
    for r in &resim.channels {
        let rec = recorded.iter().find(|c| c.name == r.name);
        let (from, to) = match rec.and_then(|c| c.span_s()) {
            Some((a, b)) => (a.max(window.0), b.min(window.1)),
            None => window,
        };
        let recorded_peak = rec.and_then(|c| peak_between(c, from, to));
        let replayed = peak_between(r, from, to);
        let difference_pct = match (recorded_peak, replayed) {
            (Some(a), Some(b)) if a.value != 0.0 => {
                Some((b.value.abs() - a.value.abs()) / a.value.abs() * 100.0)
            }
            (Some(a), Some(b)) if a.value == 0.0 && b.value == 0.0 => Some(0.0),
            _ => None,
        };
        peaks.push(PeakComparison {
            name: r.name.clone(),
            unit: rec.map_or_else(|| r.unit.clone(), |c| c.unit.clone()),
            recorded: recorded_peak,
            replayed,
            difference_pct,
        });
    }
    let max_peak_difference_pct = peaks
        .iter()
        .filter_map(|p| p.difference_pct.map(f64::abs))
        .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.max(d))));

    let corridor_summary = report.corridor.as_ref().map(|m| CorridorSummary {
        pulse: m.pulse.clone(),
        samples: m.samples,
        seed: m.seed,
        failed: m.failed,
        inside: report
            .channels
            .iter()
            .filter(|c| c.band.and_then(|b| b.inside) == Some(true))
            .count(),
        banded: report.channels.iter().filter(|c| c.band.is_some()).count(),
    });
    let summary = ReplayReport {
        test_id: shot.spec.test_id.clone(),
        record: shot.path.display().to_string(),
        ending: shot.ending.word().to_string(),
        setup: setup.summary(),
        input: resim.input.clone(),
        replayed: Span {
            samples: resim.samples,
            start_s: resim.start_s,
            end_s: resim.end_s,
        },
        recorded_lockstep: recorded_span,
        peak_window_s: window,
        seat_failed_s: resim.seat_failed_s,
        stopped: resim.stopped.clone(),
        peaks,
        max_peak_difference_pct,
        corridor: corridor_summary,
        channels: report.channels.clone(),
        notes,
    };
    Ok((summary, report))
}

impl ReplayReport {
    /// What `sledctl replay` prints: the set-up and what changed, the
    /// design-variable peaks of the recorded lockstep simulation and of the
    /// replay side by side, each measured channel against the replay, the
    /// notes, and `report_html` when the full report was written.
    pub fn text(&self, report_html: Option<&Path>) -> String {
        let mut out = String::new();
        let s = &self.setup;
        _ = writeln!(
            out,
            "replay of {} ({}): seat {}, load limiter {:.0} lbf, belt slack {} in, {}, QUO {}",
            self.test_id,
            self.ending,
            s.seat,
            s.load_limiter_lbf,
            s.belt_slack_in,
            s.harness_slack_in
                .map_or("no harness".to_string(), |h| format!(
                    "harness slack {h} in"
                )),
            s.quo
        );
        _ = writeln!(out, "  set-up from {}", s.source);
        for c in &s.changes {
            _ = writeln!(
                out,
                "  changed {}: {} {} -> {} {}",
                c.code, c.recorded, c.unit, c.new, c.unit
            );
        }
        _ = writeln!(
            out,
            "  input {}: {} samples, {:.4} s to {:.4} s",
            self.input, self.replayed.samples, self.replayed.start_s, self.replayed.end_s
        );
        _ = writeln!(
            out,
            "  {:<20} {:>26} {:>26} {:>9}",
            "design variable", "recorded lockstep", "replay", "diff"
        );
        for p in &self.peaks {
            let fmt = |x: Option<TimedPeak>| {
                x.map_or("-".to_string(), |x| {
                    format!("{:.4} {} @ {:.4} s", x.value, p.unit, x.time_s)
                })
            };
            _ = writeln!(
                out,
                "  {:<20} {:>26} {:>26} {:>9}",
                p.name,
                fmt(p.recorded),
                fmt(p.replayed),
                p.difference_pct
                    .map_or("-".to_string(), |d| format!("{d:+.3} %"))
            );
        }
        for c in &self.channels {
            if let Some(x) = &c.lockstep {
                _ = writeln!(
                    out,
                    "  {:<20} measured {:.4} {} against replay {:.4} {} ({:+.1} %), R {:.3}",
                    c.name,
                    x.measured_peak.value,
                    c.unit,
                    x.simulated_peak.value,
                    c.unit,
                    x.peak_difference_pct.unwrap_or(f64::NAN),
                    x.rating.total
                );
            }
        }
        if let Some(c) = &self.corridor {
            _ = writeln!(
                out,
                "  corridor on the {} pulse: 90 % bands from {} samples (seed {}){}; {} of {} banded channels inside",
                c.pulse,
                c.samples,
                c.seed,
                if c.failed > 0 {
                    format!(", {} failed and left out", c.failed)
                } else {
                    String::new()
                },
                c.inside,
                c.banded
            );
            for ch in &self.channels {
                let Some(b) = ch.band else { continue };
                let verdict = match b.inside {
                    Some(true) => "inside the band",
                    Some(false) if b.p05 == b.p95 => {
                        "OUTSIDE the band (it has no width: no uncertain reading moves this peak)"
                    }
                    Some(false) => "OUTSIDE the band",
                    None => "no measured peak",
                };
                _ = writeln!(
                    out,
                    "  {:<20} measured {} band {:.4} to {:.4} {} (p50 {:.4}): {verdict}",
                    ch.name,
                    ch.peak
                        .map_or("-".to_string(), |p| format!("{:.4} {}", p.value, ch.unit)),
                    b.p05,
                    b.p95,
                    ch.unit,
                    b.p50
                );
            }
        }
        for n in &self.notes {
            _ = writeln!(out, "note: {n}");
        }
        if let Some(html) = report_html {
            _ = writeln!(out, "report: {}", html.display());
        }
        out
    }
}
