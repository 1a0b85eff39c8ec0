//! The shot plan: everything decided before the rig is touched.
//!
//! [`Plan::build`] checks that the rig fits the CAN database (channels,
//! nodes, control rate, CAN FD), builds the profile and refuses an
//! infeasible one, chooses the command (the profiler's, or a learned one
//! from `sledctl tune` when it fits this rig, test and profile), computes
//! the upload and its CRC and the test token, runs the simulator on the
//! command pulse (the prediction), and compares its peaks with the channels'
//! ranges and the test's load limits: those are warnings the operator sees
//! before confirming. A plan that does not validate returns an error and
//! nothing arms.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;
use sled_config::{CanMode, LoadLimiter};
use sled_config::{RigConfig, SeatPreset, TestConfig};
use sled_model::{Model, RunOptions, Stream};
use sled_protocol::integrity::test_token;
use sled_protocol::profile::ProfileUpload;
use sled_pulse::{Profile, Pulse, profile};
use sled_units::STANDARD_GRAVITY_MPS2 as G;
use sled_units::convert_value;

use crate::acceptance::Acceptance;
use crate::channels::ChannelMap;
use crate::error::{HostError, Result};
use crate::learned::Learned;
use crate::limits::{self, Limits};
use crate::lockstep::design_signals;

/// A configuration file as it was read: its name and its text (attached to
/// the record as it was at the shot).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Source {
    pub name: String,
    pub text: String,
}

/// What a plan is built from.
#[derive(Debug, Clone)]
pub struct PlanRequest {
    pub rig: RigConfig,
    pub rig_source: Source,
    pub test: TestConfig,
    pub test_source: Source,
    /// The seat preset before the test's overrides.
    pub seat: SeatPreset,
    pub seat_source: Option<Source>,
    pub pulse: Pulse,
    /// The test's acceptance rule (its own, else the pulse's), if any.
    pub rule: Option<sled_pulse::AcceptanceRule>,
    /// A learned command to fly instead of the profiler's, if one was found.
    pub learned: Option<(Learned, std::path::PathBuf)>,
    /// Override of the rig's arm window, s.
    pub arm_window_s: Option<f64>,
}

/// One predicted peak.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictedPeak {
    /// Design variable base name (`belt_load`).
    pub name: String,
    pub unit: String,
    pub value: f64,
    /// s after fire.
    pub time_s: f64,
}

/// The simulator on the command pulse.
#[derive(Debug, Clone)]
pub struct Prediction {
    /// Times, s after fire, and the design variables there.
    pub times_s: Vec<f64>,
    pub design: Vec<[f64; 10]>,
    pub peaks: Vec<PredictedPeak>,
    pub seat_failed_s: Option<f64>,
}

/// How the learned command is used (for the plan text and the record).
#[derive(Debug, Clone, Serialize)]
pub struct LearnedUse {
    pub path: String,
    pub shots: u32,
    /// RMS of the command's change against the profiler's, g.
    pub change_rms_g: f64,
}

/// The plan of one shot.
#[derive(Debug, Clone)]
pub struct Plan {
    pub req: PlanRequest,
    pub channels: ChannelMap,
    pub profile: Profile,
    /// The command the sled is sent (the profiler's or the learned one),
    /// after wire quantisation, m/s², one sample per control period.
    pub command_mps2: Vec<f64>,
    pub upload: ProfileUpload,
    /// The upload of the profiler's own command: its CRC keys learned commands.
    pub base_crc: u32,
    pub sample_period_us: u16,
    pub period_ns: u64,
    pub token: u32,
    pub model: Model,
    pub prediction: Prediction,
    /// The distributions the prediction corridor samples: the shipped ones
    /// with the seat preset's and the test's `[uncertainty]` over them.
    pub uncertainty: sled_config::UncertaintySpec,
    pub warnings: Vec<String>,
    pub learned: Option<LearnedUse>,
    pub limits: Limits,
    pub acceptance: Acceptance,
    pub arm_window_s: u8,
    /// Profile samples where the pulse starts, braking starts and ends.
    pub hold_end: usize,
    pub brake_start: usize,
    pub brake_end: usize,
}

/// The test definition's canonical bytes, for the token: every field that
/// changes the shot, in a fixed order, numbers at full precision, one
/// `key=value` line each. Comments, spacing and key order in the file do
/// not change it; any value that changes the test does.
pub fn canonical_test_bytes(test: &TestConfig) -> Vec<u8> {
    let mut s = String::new();
    let _ = writeln!(s, "id={}", test.id);
    let _ = writeln!(s, "pulse={}", test.pulse.as_str());
    let seat = match &test.seat {
        sled_config::SeatRef::Builtin(c) => format!("builtin:{c:?}"),
        sled_config::SeatRef::File(f) => format!("file:{f}"),
    };
    let _ = writeln!(s, "seat={seat}");
    for (code, v) in &test.seat_overrides {
        let _ = writeln!(s, "seat_override.{code}={v:e}");
    }
    match test.load_limiter {
        LoadLimiter::Force { newtons } => {
            let _ = writeln!(s, "load_limiter_n={newtons:e}");
        }
        LoadLimiter::Gs(g) => {
            let _ = writeln!(s, "load_limiter_g={g:e}");
        }
    }
    let _ = writeln!(s, "quo={:e}", test.quo);
    let _ = writeln!(s, "belt_slack_m={:e}", test.belt_slack_m);
    let _ = writeln!(s, "harness={}", test.harness);
    let _ = writeln!(s, "harness_slack_m={:e}", test.harness_slack_m);
    let _ = writeln!(s, "acceptance={}", test.acceptance.as_deref().unwrap_or(""));
    for (out, v) in &test.limits {
        let _ = writeln!(s, "limit.{}={v:e}", out.name());
    }
    s.into_bytes()
}

impl Plan {
    /// Builds the plan; an error names the file and the problem.
    pub fn build(req: PlanRequest) -> Result<Plan> {
        let rig = &req.rig;
        let rig_file = req.rig_source.name.clone();
        let bad = |why: String| HostError::config(&rig_file, why);
        if rig.can.mode != CanMode::Fd {
            return Err(bad(
                "the sled protocol needs CAN FD (mode = \"fd\"): sample blocks are 64-byte frames"
                    .into(),
            ));
        }
        let rate = rig.control.rate_hz;
        let period_us = 1e6 / rate;
        if !(100.0..=10_000.0).contains(&period_us) || (period_us - period_us.round()).abs() > 1e-6
        {
            return Err(bad(format!(
                "control rate {rate} Hz: the profile's sample period must be a whole number of microseconds from 100 to 10000 (100 Hz to 10 kHz)"
            )));
        }
        let sample_period_us = period_us.round() as u16;
        let period_ns = u64::from(sample_period_us) * 1000;
        let channels = ChannelMap::new(rig, &rig_file)?;

        let limits_rig = rig.rig_limits();
        let profile = profile(&req.pulse.shape, &limits_rig)?;
        if !profile.feasible {
            return Err(HostError::config(
                &req.test_source.name,
                format!(
                    "pulse {} cannot be flown on rig `{}`: {}",
                    req.pulse.id,
                    rig.name,
                    profile.failures().join("; ")
                ),
            ));
        }
        let traj = &profile.trajectory;
        let dt = traj.dt_s;
        let base_upload = ProfileUpload::new(&traj.accel_mps2, sample_period_us)?;
        let base_crc = base_upload.crc();
        let idx = |t: f64| ((t / dt).round() as usize).min(traj.len());
        let hold_end = idx(profile.phases.hold_end_s);
        let brake_start = idx(profile.phases.brake_start_s);
        let brake_end = idx(profile.phases.brake_end_s);

        let mut warnings = Vec::new();
        let mut learned_use = None;
        let mut command = traj.accel_mps2.clone();
        if let Some((l, path)) = &req.learned {
            match l.fits(rig, &req.test, base_crc, &command, &limits_rig) {
                Ok(()) => {
                    let change = l
                        .command_mps2
                        .iter()
                        .zip(&command)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>()
                        / command.len().max(1) as f64;
                    learned_use = Some(LearnedUse {
                        path: path.display().to_string(),
                        shots: l.shots,
                        change_rms_g: change.sqrt() / G,
                    });
                    command = l.command_mps2.clone();
                }
                Err(why) => warnings.push(format!(
                    "the learned command {} is not used: {why}",
                    path.display()
                )),
            }
        }
        let upload = ProfileUpload::new(&command, sample_period_us)?;
        let command_mps2 = upload.quantized_mps2().to_vec();
        let token = test_token(&canonical_test_bytes(&req.test), upload.crc());

        // The prediction: the simulator on the command pulse.
        let (params, scenario) = req.test.model_inputs(&req.seat)?;
        let model = sled_model::Model::new(params, scenario)?;
        let prediction = predict(
            &model,
            &CommandPulse::new(&command_mps2, dt, hold_end, brake_start),
            hold_end,
        )?;
        warnings.extend(prediction_warnings(&prediction, &channels, &req.test));
        // What the prediction corridor varies. Checked with the plan, so a
        // seat or test whose `[uncertainty]` cannot hold the prediction is
        // refused before anything touches the rig, corridor or not.
        let uncertainty = sled_config::uncertainty::resolve(
            model.params(),
            model.scenario(),
            &req.test.uncertainty_layers(&req.seat),
        )
        .map_err(|e| HostError::config("the prediction corridor's inputs", e.to_string()))?;

        // Limits in force during the shot: over-travel a little past the
        // planned travel (and never past the end stop's margin), over-speed
        // a little past the planned top speed.
        // Planned from the command flown (a learned command goes further
        // than the profiler's when the sled is weaker than modelled).
        let (mut planned_travel, mut planned_speed) = (
            traj.position_m.iter().copied().fold(0.0f64, f64::max),
            traj.velocity_mps
                .iter()
                .copied()
                .fold(0.0f64, |a, v| a.max(v.abs())),
        );
        let (mut v, mut x) = (0.0f64, 0.0f64);
        for a in &command_mps2 {
            let v_next = v + a * dt;
            x += 0.5 * (v + v_next) * dt;
            v = v_next;
            planned_travel = planned_travel.max(x);
            planned_speed = planned_speed.max(v.abs());
        }
        let s = &rig.sled;
        let max_position_m =
            (planned_travel * 1.05 + 0.10).min(s.stroke_m - 0.5 * s.stroke_margin_m);
        let max_velocity_mps = (planned_speed * 1.10 + 0.5).min(s.max_velocity_mps);
        let limits = Limits {
            max_position_m,
            max_velocity_mps,
            // A stuck channel does not change by a single count.
            stuck_band_fraction: 1.5 / crate::channels::FULL_SCALE_COUNTS,
            ..Limits::default()
        };
        let window = req.arm_window_s.unwrap_or(rig.control.arm_window_s);
        if !(1.0..=60.0).contains(&window) {
            return Err(bad(format!(
                "arm window {window} s: the protocol carries 1 to 60 s"
            )));
        }
        let acceptance = Acceptance::choose(req.rule.clone(), &req.pulse.id, &req.pulse.shape);
        Ok(Plan {
            channels,
            command_mps2,
            upload,
            base_crc,
            sample_period_us,
            period_ns,
            token,
            model,
            prediction,
            warnings,
            learned: learned_use,
            limits,
            acceptance,
            arm_window_s: window.round() as u8,
            uncertainty,
            hold_end,
            brake_start,
            brake_end,
            profile,
            req,
        })
    }

    /// The monitor's view of the DAQ channels (all checked for saturation
    /// and for a stuck reading).
    pub fn monitor_channels(&self) -> Vec<limits::Channel> {
        self.channels
            .channels
            .iter()
            .map(|c| limits::Channel {
                name: c.config.name.clone(),
                full_scale: c.config.full_scale,
                check_stuck: true,
            })
            .collect()
    }

    /// The command pulse the prediction runs on.
    pub fn command_pulse(&self) -> CommandPulse {
        CommandPulse::new(
            &self.command_mps2,
            self.profile.trajectory.dt_s,
            self.hold_end,
            self.brake_start,
        )
    }

    /// Start of the command pulse, s after fire (the prediction's origin).
    pub fn pulse_start_s(&self) -> f64 {
        self.hold_end as f64 * self.profile.trajectory.dt_s
    }

    /// A new lockstep engine for this plan's model.
    pub fn stream(&self) -> Stream {
        Stream::new(self.model.clone(), sled_model::Method::default())
    }

    /// The end of the simulated window, s after fire (the pulse and coast).
    pub fn sim_end_s(&self) -> f64 {
        self.brake_start as f64 * self.profile.trajectory.dt_s
    }

    /// The plan as text for the operator.
    pub fn describe(&self) -> String {
        let mut o = String::new();
        let r = &self.req;
        let p = &self.profile;
        let _ = writeln!(o, "test `{}`: {}", r.test.id, r.test.description);
        let _ = writeln!(o, "  rig `{}` on {}", r.rig.name, r.rig.can.interface);
        let _ = writeln!(
            o,
            "  pulse {}: {:.2} g peak, ΔV {:.3} m/s, {:.3} s",
            r.pulse.id,
            r.pulse.shape.peak().1,
            r.pulse.shape.delta_v_mps(),
            r.pulse.shape.duration_s()
        );
        let ll = match r.test.load_limiter {
            LoadLimiter::Force { newtons } => format!("{:.0} lbf", newtons / 4.448_221_615_260_5),
            LoadLimiter::Gs(g) => format!("{g} g"),
        };
        let _ = writeln!(
            o,
            "  seat {} ({}), load limiter {ll}, QUO {}, belt slack {:.2} in, harness {}",
            r.seat.name,
            r.seat.description,
            r.test.quo,
            r.test.belt_slack_in(),
            if r.test.harness { "worn" } else { "not worn" }
        );
        let _ = writeln!(o, "profile (the rig's limits and margins):");
        for l in &p.limits {
            let mark = if l.ok { "ok  " } else { "FAIL" };
            let _ = writeln!(o, "  {mark} {:15} {}", l.name, l.message);
        }
        let d = &p.distortion;
        let _ = writeln!(
            o,
            "  command peak {:.2} g (target {:.2} g, {:+.2} %), ΔV {:.3} m/s, stroke needed {:.2} m of {:.2} m",
            d.command_peak_g,
            d.target_peak_g,
            d.peak_change_pct,
            d.command_delta_v_mps,
            p.stroke_needed_m,
            p.stroke_available_m
        );
        match &self.learned {
            Some(l) => {
                let _ = writeln!(
                    o,
                    "  command: LEARNED by `sledctl tune` over {} shot(s), from {} (RMS change {:.3} g against the profiler's)",
                    l.shots, l.path, l.change_rms_g
                );
            }
            None => {
                let _ = writeln!(
                    o,
                    "  command: the profiler's (no learned command for this rig, test and profile)"
                );
            }
        }
        let _ = writeln!(
            o,
            "  upload {} samples at {} µs, CRC {:08x}; test token {:08x}; arm window {} s",
            self.command_mps2.len(),
            self.sample_period_us,
            self.upload.crc(),
            self.token,
            self.arm_window_s
        );
        let _ = writeln!(
            o,
            "  in-shot limits: over-travel {:.2} m, over-speed {:.2} m/s, acceleration off the command by {:.1} g for {:.0} ms",
            self.limits.max_position_m,
            self.limits.max_velocity_mps,
            self.limits.accel_error_mps2 / G,
            self.limits.accel_error_duration_s * 1e3
        );
        let _ = writeln!(o, "  pulse acceptance: {}", self.acceptance.name());
        let _ = writeln!(o, "predicted peaks (simulator on the command pulse):");
        for pk in &self.prediction.peaks {
            let _ = writeln!(
                o,
                "  {:20} {:>10.1} {:5} at {:.3} s",
                pk.name, pk.value, pk.unit, pk.time_s
            );
        }
        if self.warnings.is_empty() {
            let _ = writeln!(o, "warnings: none");
        } else {
            for w in &self.warnings {
                let _ = writeln!(o, "WARNING: {w}");
            }
        }
        o
    }
}

/// The command between the end of the hold and the start of braking as the
/// simulator's floor pulse: G of deceleration, linear between the control
/// periods' samples, t = 0 at the end of the hold. The one input of the
/// prediction and of its corridor ([`crate::corridor`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CommandPulse {
    pulse_g: Vec<f64>,
    dt_s: f64,
}

impl CommandPulse {
    fn new(command_mps2: &[f64], dt_s: f64, hold_end: usize, brake_start: usize) -> CommandPulse {
        let pulse_g = command_mps2
            .get(hold_end..brake_start.min(command_mps2.len()))
            .unwrap_or(&[])
            .iter()
            .map(|a| a / G)
            .collect();
        CommandPulse { pulse_g, dt_s }
    }

    /// How the simulator runs on it: to its end (at least one period),
    /// output every control period.
    pub fn run_options(&self) -> RunOptions {
        RunOptions {
            t_end_s: (self.pulse_g.len() as f64 * self.dt_s).max(self.dt_s),
            output_interval_s: self.dt_s,
            ..RunOptions::default()
        }
    }
}

impl sled_model::PulseInput for CommandPulse {
    fn pulse_g(&self, t_s: f64) -> f64 {
        let n = self.pulse_g.len();
        if n == 0 || t_s < 0.0 {
            return 0.0;
        }
        let x = t_s / self.dt_s;
        let i = x.floor() as usize;
        if i + 1 >= n {
            return self.pulse_g.last().copied().unwrap_or(0.0);
        }
        let w = x - i as f64;
        self.pulse_g[i] * (1.0 - w) + self.pulse_g[i + 1] * w
    }
}

/// Runs the simulator on the command pulse ([`CommandPulse`]); times in the
/// result are s after fire.
fn predict(model: &Model, pulse: &CommandPulse, hold_end: usize) -> Result<Prediction> {
    let dt = pulse.dt_s;
    let trace = sled_model::run(model, pulse, &pulse.run_options())?;
    let offset = hold_end as f64 * dt;
    let names = design_signals();
    let peaks = names
        .iter()
        .zip(trace.peaks.design.iter())
        .map(|((n, u), p)| PredictedPeak {
            name: n.clone(),
            unit: u.clone(),
            value: p.value,
            time_s: p.t_s + offset,
        })
        .collect();
    Ok(Prediction {
        times_s: trace.samples.iter().map(|s| s.t_s + offset).collect(),
        design: trace.samples.iter().map(|s| s.design().values()).collect(),
        peaks,
        seat_failed_s: trace.seat_failed_s.map(|t| t + offset),
    })
}

fn prediction_warnings(p: &Prediction, channels: &ChannelMap, test: &TestConfig) -> Vec<String> {
    let mut w = Vec::new();
    let by_name: BTreeMap<&str, &PredictedPeak> =
        p.peaks.iter().map(|pk| (pk.name.as_str(), pk)).collect();
    for ch in &channels.channels {
        let Some(sim) = ch.config.sim else { continue };
        let Some(pk) = by_name.get(sim.name()) else {
            continue;
        };
        let Some(unit) = sled_model::DesignVariables::signal_unit(&pk.name) else {
            continue;
        };
        let Ok(v) = convert_value(pk.value, unit, &ch.config.unit) else {
            continue;
        };
        let fs = ch.config.full_scale;
        if v.abs() >= 0.999 * fs {
            w.push(format!(
                "the prediction saturates `{}`: {:.0} {u} predicted at {:.3} s, its range is ±{:.0} {u}",
                ch.config.name,
                v,
                pk.time_s,
                fs,
                u = ch.config.unit
            ));
        } else if v.abs() >= 0.8 * fs {
            w.push(format!(
                "`{}` is predicted at {:.0} % of its range ({:.0} of ±{:.0} {u})",
                ch.config.name,
                100.0 * v.abs() / fs,
                v,
                fs,
                u = ch.config.unit
            ));
        }
    }
    for (out, limit_si) in &test.limits {
        let Some(pk) = by_name.get(out.name()) else {
            continue;
        };
        let Some(unit) = sled_model::DesignVariables::signal_unit(&pk.name) else {
            continue;
        };
        let Ok(v_si) = sled_units::Unit::parse(unit).map(|u| u.to_si(pk.value)) else {
            continue;
        };
        if v_si.abs() > *limit_si {
            let limit_shown =
                sled_units::Unit::parse(unit).map_or(*limit_si, |u| u.from_si(*limit_si));
            w.push(format!(
                "the prediction exceeds the test's limit on `{}`: {:.0} {unit} predicted, limit {:.0} {unit}",
                out.name(),
                pk.value.abs(),
                limit_shown
            ));
        }
    }
    if let Some(t) = p.seat_failed_s {
        w.push(format!(
            "the simulator predicts the seat fails (its front legs collapse) at {t:.3} s"
        ));
    }
    w
}

#[cfg(test)]
pub(crate) mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use sled_config::{SimOutput, builtin};

    pub(crate) fn standard_request() -> PlanRequest {
        let rig = builtin::mock_rig().unwrap();
        let test = builtin::standard_test().unwrap();
        let catalog = builtin::catalog().unwrap();
        let pulse = catalog.resolve("fig17:3").unwrap();
        PlanRequest {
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
            rule: pulse.acceptance.clone(),
            pulse,
            learned: None,
            arm_window_s: None,
        }
    }

    #[test]
    fn the_standard_test_plans_on_the_mock_rig() {
        let plan = Plan::build(standard_request()).unwrap();
        assert_eq!(plan.sample_period_us, 1000);
        assert_eq!(plan.command_mps2.len(), plan.profile.trajectory.len());
        assert!(plan.hold_end < plan.brake_start && plan.brake_start < plan.brake_end);
        // The belt load of the report's standard case peaks well above 1000 lbf.
        let belt = plan
            .prediction
            .peaks
            .iter()
            .find(|p| p.name == "belt_load")
            .unwrap();
        assert!(belt.value > 1000.0, "{belt:?}");
        assert!(belt.time_s > plan.hold_end as f64 * 1e-3);
        assert!(
            plan.limits.max_position_m < 10.0
                && plan.limits.max_position_m > plan.profile.stroke_needed_m - 1.0
        );
        let text = plan.describe();
        assert!(
            text.contains("predicted peaks") && text.contains("belt_load"),
            "{text}"
        );
        assert!(text.contains("the profiler's"));
    }

    #[test]
    fn the_token_binds_test_and_profile() {
        let a = Plan::build(standard_request()).unwrap();
        let mut req = standard_request();
        req.test.quo = 0.3;
        let b = Plan::build(req).unwrap();
        assert_eq!(a.upload.crc(), b.upload.crc());
        assert_ne!(a.token, b.token);
        // Comments, spacing and key order in the file do not change it.
        let text = builtin::file("rig-config/tests/standard.toml").unwrap();
        let reordered = format!(
            "# a comment\n{}\n",
            text.replace("quo = 0.2", "quo   =   0.2   # spaced")
        );
        let catalog = builtin::catalog().unwrap();
        let reparsed = sled_config::parse_test("other.toml", &reordered, &catalog).unwrap();
        assert_eq!(
            canonical_test_bytes(&reparsed),
            canonical_test_bytes(&standard_request().test)
        );
    }

    #[test]
    fn a_prediction_beyond_a_channel_range_warns() {
        let mut req = standard_request();
        let i = req
            .rig
            .channels
            .iter()
            .position(|c| c.name == "belt_load")
            .unwrap();
        req.rig.channels[i].full_scale = 500.0;
        req.test.limits.insert(SimOutput::BeltLoad, 1000.0);
        let plan = Plan::build(req).unwrap();
        let w = plan.warnings.join("\n");
        assert!(w.contains("saturates `belt_load`"), "{w}");
        assert!(w.contains("exceeds the test's limit on `belt_load`"), "{w}");
    }

    #[test]
    fn an_infeasible_pulse_or_a_classic_bus_is_refused() {
        let mut req = standard_request();
        req.rig.sled.stroke_m = 3.0;
        let e = Plan::build(req).unwrap_err().to_string();
        assert!(e.contains("cannot be flown") && e.contains("stroke"), "{e}");
        let mut req = standard_request();
        req.rig.can.mode = CanMode::Classic;
        assert!(Plan::build(req).unwrap_err().to_string().contains("CAN FD"));
    }
}
