//! A shot's result for people and for programs: the summary `sledctl run`,
//! `demo` and `tune` print, the JSON object of `--json`, and the lines the
//! terminal shows during a shot (pre-shot checks, the live status, a tuning
//! shot). Pure text; the terminal (progress bars, prompts) is the binary's.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;
use sled_record::describe::gaps_lines;

use crate::corridor::ChannelBand;
use crate::plan::Plan;
use crate::preshot::ChannelZero;
use crate::runner::{LiveStatus, Outcome, ShotResult};
use crate::tune::{TuneResult, TuneShot};

/// One channel's peaks in the JSON.
#[derive(Debug, Serialize)]
pub struct PeakJson {
    pub unit: String,
    pub measured: Option<f64>,
    pub measured_time_s: Option<f64>,
    /// The lockstep simulation on the measured sled acceleration.
    pub simulated: Option<f64>,
    /// The simulator on the command pulse, before the shot.
    pub predicted: Option<f64>,
    pub sim_output: Option<String>,
    /// The prediction's 90 % band (with a corridor), in `unit`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band: Option<ChannelBand>,
    /// Whether `measured` lies in `band`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inside_band: Option<bool>,
}

/// The JSON object of a shot (`run --json`, `demo --json`).
pub fn json(r: &ShotResult, report: Option<&Path>, plan: &Plan) -> serde_json::Value {
    let mut peaks: BTreeMap<String, PeakJson> = BTreeMap::new();
    for p in &r.peaks {
        peaks.insert(
            p.channel.clone(),
            PeakJson {
                unit: p.unit.clone(),
                measured: p.measured,
                measured_time_s: p.measured_time_s,
                simulated: p.lockstep,
                predicted: p.prediction,
                sim_output: p.sim.clone(),
                band: p.band,
                inside_band: p.inside_band,
            },
        );
    }
    serde_json::json!({
        "outcome": r.outcome_word(),
        "abort_reason": r.abort_reason(),
        "safe_confirmation": r.safe_confirmation,
        "record": r.record,
        "report": report,
        "test": plan.req.test.id,
        "rig": plan.req.rig.name,
        "pulse": plan.req.pulse.id,
        "learned_command": plan.learned.as_ref().map(|l| &l.path),
        "peaks": peaks,
        "sled": {
            "peak_accel_g": r.sled_peak_accel_g,
            "peak_velocity_mps": r.sled_peak_velocity_mps,
            "peak_position_m": r.sled_peak_position_m,
        },
        "simulated": r.simulated,
        "corridor": r.corridor,
        "acceptance": r.acceptance,
        "realtime": r.realtime,
        "loop_timing": r.loop_timing,
        "setpoint_latency": r.setpoint_latency,
        "allocations_on_control_thread": r.allocations_on_control_thread,
        "preshot": r.preshot,
        "missing_samples": r.missing_samples,
        "warnings": r.warnings,
    })
}

/// The summary for people.
pub fn summary(r: &ShotResult, report: Option<&Path>, report_error: Option<&str>) -> String {
    let mut o = String::new();
    match &r.outcome {
        Outcome::Completed => _ = writeln!(o, "shot COMPLETED"),
        Outcome::Aborted { reason } => _ = writeln!(o, "shot ABORTED: {reason}"),
        Outcome::Declined => _ = writeln!(o, "shot declined: nothing was sent to the rig"),
    }
    if let Some(c) = &r.safe_confirmation {
        _ = writeln!(o, "  safe: {c}");
    }
    if let (Some(a), Some(v), Some(x)) = (
        r.sled_peak_accel_g,
        r.sled_peak_velocity_mps,
        r.sled_peak_position_m,
    ) {
        _ = writeln!(o, "  sled: peak {a:.2} g, {v:.2} m/s, travel {x:.3} m");
    }
    if let Some(v) = &r.acceptance {
        _ = writeln!(
            o,
            "  pulse acceptance ({}): {}",
            v.rule,
            match &v.invalid {
                Some(why) => format!("INVALID ({why})"),
                None => v.word().to_string(),
            }
        );
        for c in &v.checks {
            _ = writeln!(
                o,
                "    {} {:15} {} (required {})",
                if c.ok { "ok  " } else { "FAIL" },
                c.name,
                c.measured,
                c.required
            );
        }
    }
    if r.peaks.iter().any(|p| p.measured.is_some()) {
        let banded = r.peaks.iter().any(|p| p.band.is_some());
        _ = writeln!(
            o,
            "  {:20} {:>12} {:>12} {:>12}{}",
            "channel",
            "measured",
            "simulated",
            "predicted",
            if banded {
                format!(" {:>23} unit    verdict", "90 % band")
            } else {
                String::new()
            }
        );
        let f = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.1}"));
        for p in &r.peaks {
            let band = match (banded, p.band) {
                (false, _) => String::new(),
                (true, None) => format!(" {:>23}", "-"),
                (true, Some(b)) => format!(" {:>23}", format!("{:.1} to {:.1}", b.p05, b.p95)),
            };
            let verdict = match (p.inside_band, p.band) {
                (Some(true), _) => "  inside the band",
                // The limiter's load at its setting, a harness not worn:
                // a band of no width holds no measurement.
                (Some(false), Some(b)) if b.p05 == b.p95 => {
                    "  OUTSIDE the band (it has no width: no uncertain reading moves this peak)"
                }
                (Some(false), _) => "  OUTSIDE the band",
                (None, _) => "",
            };
            let line = format!(
                "  {:20} {:>12} {:>12} {:>12}{band} {:7}{verdict}",
                p.channel,
                f(p.measured),
                f(p.lockstep),
                f(p.prediction),
                p.unit
            );
            _ = writeln!(o, "{}", line.trim_end());
        }
    }
    if let Some(g) = &r.missing_samples {
        o.push_str(&gaps_lines(g, "  missing: "));
    }
    if let Some(t) = &r.loop_timing {
        _ = writeln!(
            o,
            "  control loop: {}",
            serde_json::to_string(t).unwrap_or_default()
        );
    }
    if !r.realtime.is_empty() {
        _ = writeln!(o, "  real time: {}", r.realtime);
    }
    for w in &r.warnings {
        _ = writeln!(o, "  warning: {w}");
    }
    if let Some(p) = &r.record {
        _ = writeln!(o, "  record: {}", p.display());
    }
    match (report, report_error) {
        (Some(p), _) => _ = writeln!(o, "  report: {}", p.display()),
        (None, Some(e)) => _ = writeln!(o, "  report: none ({e})"),
        _ => {}
    }
    o
}

/// The pre-shot checks, one line a channel, under a heading.
pub fn preshot_lines(results: &[ChannelZero]) -> String {
    let mut o = String::new();
    _ = writeln!(o, "  pre-shot checks (zero offset, noise RMS, range):");
    for z in results {
        _ = writeln!(
            o,
            "    {} {:20} offset {:+10.4} {:4} noise {:8.4} over {} samples{}",
            if z.failure.is_some() { "FAIL" } else { "ok  " },
            z.channel,
            z.offset,
            z.unit,
            z.noise_rms,
            z.samples,
            z.failure
                .as_ref()
                .map(|f| format!(": {f}"))
                .unwrap_or_default()
        );
    }
    o.trim_end().to_string()
}

/// The live status line: state, time, sled motion, peaks, overruns.
pub fn live_line(s: &LiveStatus) -> String {
    let peaks: Vec<String> = s
        .peaks
        .iter()
        .map(|(n, v, u)| format!("{n} {v:.0} {u}"))
        .collect();
    format!(
        "{:8} t {:+7.3} s  v {:6.2} m/s  x {:6.3} m  a {:6.2} g  {}{}",
        s.state.to_string(),
        s.t_s,
        s.velocity_mps,
        s.position_m,
        s.accel_g,
        peaks.join("  "),
        if s.overruns > 0 {
            format!("  overruns {}", s.overruns)
        } else {
            String::new()
        }
    )
}

/// One tuning shot: how it ended, its errors, its verdict, what it flew.
pub fn tune_shot_line(s: &TuneShot) -> String {
    let verdict = s
        .result
        .acceptance
        .as_ref()
        .map_or("not judged".to_string(), |v| {
            let failed: Vec<&str> = v
                .checks
                .iter()
                .filter(|c| !c.ok)
                .map(|c| c.name.as_str())
                .collect();
            if let Some(why) = &v.invalid {
                format!("not judged on {} ({why})", v.rule)
            } else if v.passed {
                format!("meets {}", v.rule)
            } else {
                format!("misses {} ({})", v.rule, failed.join(", "))
            }
        });
    format!(
        "shot {}: {}; RMS error {:.3} g, peak error {:.3} g over the pulse; {verdict}{}",
        s.shot,
        s.result.outcome_word(),
        s.rms_error_g,
        s.peak_error_g,
        if s.flew_learned {
            " (flew the learned command)"
        } else {
            " (flew the profiler's command)"
        }
    )
}

/// The JSON object of `tune --json`: whether it converged, each shot, the
/// learned command's file, and why it stopped.
pub fn tune_json(r: &TuneResult) -> serde_json::Value {
    let shots: Vec<serde_json::Value> = r
        .shots
        .iter()
        .map(|s| {
            serde_json::json!({
                "shot": s.shot,
                "outcome": s.result.outcome_word(),
                "abort_reason": s.result.abort_reason(),
                "record": s.result.record,
                "rms_error_g": s.rms_error_g,
                "peak_error_g": s.peak_error_g,
                "accepted": s.accepted,
                "flew_learned": s.flew_learned,
                "acceptance": s.result.acceptance,
            })
        })
        .collect();
    serde_json::json!({
        "converged": r.converged,
        "shots": shots,
        "learned": r.learned,
        "stopped": r.stopped,
    })
}

/// What `tune` prints at the end: converged or not, a line per shot, why it
/// stopped, where the learned command is.
pub fn tune_text(r: &TuneResult) -> String {
    let mut o = String::new();
    _ = writeln!(
        o,
        "tuning {} after {} shot(s)",
        if r.converged {
            "CONVERGED: the measured pulse meets its acceptance rule"
        } else {
            "did NOT converge"
        },
        r.shots.len()
    );
    for s in &r.shots {
        _ = writeln!(
            o,
            "  shot {}: {}, RMS error {:.3} g, peak error {:.3} g, {} — {}",
            s.shot,
            s.result.outcome_word(),
            s.rms_error_g,
            s.peak_error_g,
            if s.accepted {
                "accepted"
            } else {
                "not accepted"
            },
            s.result
                .record
                .as_ref()
                .map_or("no record".to_string(), |p| p.display().to_string())
        );
    }
    if let Some(why) = &r.stopped {
        _ = writeln!(o, "  stopped: {why}");
    }
    _ = writeln!(
        o,
        "  learned command: {} (used by later `sledctl run`s)",
        r.learned.display()
    );
    o
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::runner::ChannelPeaks;

    fn ended(outcome: Outcome) -> ShotResult {
        ShotResult {
            outcome,
            record: None,
            safe_confirmation: None,
            peaks: Vec::new(),
            sled_peak_accel_g: Some(9.5),
            sled_peak_velocity_mps: Some(12.25),
            sled_peak_position_m: Some(1.5),
            simulated: Vec::new(),
            corridor: None,
            acceptance: None,
            realtime: String::new(),
            loop_timing: None,
            setpoint_latency: None,
            allocations_on_control_thread: None,
            preshot: Vec::new(),
            missing_samples: None,
            warnings: vec!["a warning".into()],
            measured_sled: Vec::new(),
            command_mps2: Vec::new(),
        }
    }

    #[test]
    fn summary_gives_each_banded_channel_its_band_and_verdict() {
        let mut r = ended(Outcome::Completed);
        let peak = |channel: &str, measured: f64, band: Option<(f64, f64)>| ChannelPeaks {
            channel: channel.into(),
            unit: "lbf".into(),
            sim: band.map(|_| channel.to_string()),
            measured: Some(measured),
            measured_time_s: Some(0.1),
            lockstep: band.map(|_| measured),
            prediction: band.map(|_| measured),
            band: band.map(|(p05, p95)| ChannelBand {
                p05,
                p50: 0.5 * (p05 + p95),
                p95,
            }),
            inside_band: band.map(|(a, b)| a <= measured && measured <= b),
        };
        r.peaks = vec![
            peak("belt_load", 5100.0, Some((5000.0, 5200.0))),
            peak("rear_leg_vertical", 4000.0, Some((4100.0, 4500.0))),
            peak("head_accel_x", 90.0, None),
        ];
        let text = summary(&r, None, None);
        assert!(text.contains("90 % band"), "{text}");
        let line = |name: &str| text.lines().find(|l| l.contains(name)).unwrap().to_string();
        assert!(line("belt_load").contains("5000.0 to 5200.0"), "{text}");
        assert!(line("belt_load").ends_with("inside the band"), "{text}");
        assert!(
            line("rear_leg_vertical").ends_with("OUTSIDE the band"),
            "{text}"
        );
        assert!(!line("head_accel_x").contains("band"), "{text}");
    }

    #[test]
    fn summary_says_how_the_shot_ended_and_why_there_is_no_report() {
        let r = ended(Outcome::Aborted {
            reason: "heartbeat lost: sled".into(),
        });
        assert_eq!(
            summary(&r, None, Some("no record")),
            "shot ABORTED: heartbeat lost: sled\n  sled: peak 9.50 g, 12.25 m/s, travel 1.500 m\n  \
             warning: a warning\n  report: none (no record)\n"
        );
        let declined = summary(&ended(Outcome::Declined), Some(Path::new("r.html")), None);
        assert!(declined.starts_with("shot declined: nothing was sent to the rig\n"));
        assert!(declined.ends_with("  report: r.html\n"), "{declined}");
    }

    #[test]
    fn tuning_says_whether_it_converged_and_each_shot() {
        let r = TuneResult {
            shots: vec![TuneShot {
                shot: 1,
                result: ended(Outcome::Completed),
                rms_error_g: 0.25,
                peak_error_g: 0.5,
                accepted: true,
                flew_learned: false,
            }],
            converged: true,
            learned: "logs/learned/x.json".into(),
            stopped: None,
        };
        assert_eq!(
            tune_text(&r),
            "tuning CONVERGED: the measured pulse meets its acceptance rule after 1 shot(s)\n  \
             shot 1: completed, RMS error 0.250 g, peak error 0.500 g, accepted — no record\n  \
             learned command: logs/learned/x.json (used by later `sledctl run`s)\n"
        );
        let v = tune_json(&r);
        assert_eq!(v["converged"], true);
        assert_eq!(v["shots"][0]["outcome"], "completed");
        assert!(tune_shot_line(&r.shots[0]).ends_with("not judged (flew the profiler's command)"));
    }

    #[test]
    fn pre_shot_lines_flag_the_failures() {
        let zero = |channel: &str, failure: Option<&str>| ChannelZero {
            channel: channel.into(),
            unit: "lbf".into(),
            samples: 400,
            offset: 0.5,
            noise_rms: 0.25,
            min: 0.0,
            max: 1.0,
            failure: failure.map(String::from),
        };
        let text = preshot_lines(&[zero("belt_load", None), zero("seat_x", Some("noisy"))]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3, "{text}");
        assert!(lines[1].starts_with("    ok   belt_load "), "{text}");
        assert!(lines[2].starts_with("    FAIL seat_x ") && lines[2].ends_with(": noisy"));
    }

    #[test]
    fn the_live_line_shows_overruns_only_when_there_are_some() {
        let mut s = LiveStatus {
            state: sled_protocol::msg::HostState::Firing,
            t_s: 0.125,
            velocity_mps: 3.5,
            position_m: 0.25,
            accel_g: 8.0,
            peaks: vec![("belt_load".into(), 1234.4, "lbf".into())],
            overruns: 0,
        };
        assert!(
            live_line(&s).ends_with("g  belt_load 1234 lbf"),
            "{}",
            live_line(&s)
        );
        s.overruns = 2;
        assert!(live_line(&s).ends_with("  overruns 2"));
    }
}
