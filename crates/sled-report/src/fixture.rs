//! A synthetic shot record in exactly the layout of `sled_record::shot`, for
//! the tests and benchmarks of reports, replay and export until (and beside)
//! real `sledctl demo` records.
//!
//! The standard test (Figure 17 pulse 3, seat B, 5660 lbf, QUO 0.2) on the
//! shipped mock rig: the profiler's command trajectory; a "real" sled that
//! follows it through a 3 ms first-order lag with 2 % more gain; the
//! measured channels made by running the simulator with perturbed
//! parameters (belt stiffness CAB1 +8 %, load limiter +3 %, QUO +0.02) on
//! that sled's acceleration, zeroed at rest like the host's pre-shot
//! zeroing, with Gaussian sensor noise, sampled at the rig's rates (sled
//! 1 kHz, seat DAQ 10 kHz, dummy DAQ 20 kHz); the prediction (nominal
//! parameters on the command pulse) and the lockstep simulation (nominal
//! parameters stepped on the recorded sled acceleration samples from the
//! fire command); raw CAN frames, setpoints, loop timing, state
//! transitions, the metadata records and the attached files.
//!
//! Deterministic for a seed. Not part of the public API.
#![allow(missing_docs)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sled_config::{ChannelConfig, builtin};
use sled_model::{FloorInput, LoadLimiter, Model, RunOptions, Stream};
use sled_record::names::META_SUMMARY;
use sled_record::shot as layout;
use sled_record::{
    Backpressure, CanFrame, FrameFlags, Level, LoopTiming, Outcome, Peak, RecordOptions,
    RecordSpec, RecordSummary, Recorder, Signal, SignalKind,
};

use crate::error::{ReportError, Result};
use crate::shot::design_signals;
use crate::sim::SimSetup;

/// Log time of the fire command in fixture records.
pub const ORIGIN_NS: u64 = 1_800_000_000_000_000_000;
/// The first recorded sample, s before the fire command.
pub const PRE_SHOT_S: f64 = 0.3;
/// The CAN bus of fixture records.
pub const BUS: &str = "sled-mock";

/// What to write.
#[derive(Debug, Clone, PartialEq)]
pub struct FixtureOptions {
    pub test_id: String,
    /// The shipped test file it is a shot of (`rig-config/tests/standard.toml`).
    pub test: String,
    pub seed: u64,
    pub outcome: Outcome,
    /// Seat-DAQ rows left out (as if lost), s on the record's clock.
    pub seat_gap_s: Option<(f64, f64)>,
    /// The host's missing-sample counts to write as `sledctl.gaps` (`None`: none written,
    /// like a record from before they were counted).
    pub gaps: Option<layout::GapsMeta>,
    /// Write raw CAN frames.
    pub can: bool,
}

impl Default for FixtureOptions {
    fn default() -> Self {
        FixtureOptions {
            test_id: "fixture-standard".into(),
            test: "rig-config/tests/standard.toml".into(),
            seed: 1,
            outcome: Outcome::Completed,
            seat_gap_s: None,
            gaps: None,
            can: true,
        }
    }
}

/// What was written, with the truths behind it.
#[derive(Debug, Clone)]
pub struct Fixture {
    pub path: PathBuf,
    /// The set-up of the prediction and the lockstep simulation (as recorded).
    pub nominal: SimSetup,
    /// The set-up that made the "measured" channels.
    pub truth: SimSetup,
    /// End of the pre-shot hold (the command pulse starts), s.
    pub hold_end_s: f64,
    /// Last sample, s.
    pub end_s: f64,
    /// Raw CAN frames written.
    pub frames: usize,
}

/// splitmix64 with Box–Muller normals: deterministic noise without a dependency.
struct Noise(u64);

impl Noise {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self, sigma: f64) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A uniformly sampled curve, linearly interpolated, held at its ends.
struct Grid {
    t0: f64,
    dt: f64,
    v: Vec<f64>,
}

impl Grid {
    fn at(&self, t: f64) -> f64 {
        let x = (t - self.t0) / self.dt;
        if x <= 0.0 {
            return self.v[0];
        }
        let i = x.floor() as usize;
        if i + 1 >= self.v.len() {
            return self.v[self.v.len() - 1];
        }
        let w = x - i as f64;
        self.v[i] * (1.0 - w) + self.v[i + 1] * w
    }
}

fn config(e: sled_config::ConfigError) -> ReportError {
    ReportError::Config {
        context: "the fixture's shipped configuration".into(),
        cause: e,
    }
}

fn rec(e: sled_record::RecordError) -> ReportError {
    ReportError::Record(e)
}

fn push_err(e: sled_record::PushError) -> ReportError {
    ReportError::Invalid(format!("fixture: a push to the recorder failed: {e:?}"))
}

fn ns(t_s: f64) -> u64 {
    (ORIGIN_NS as i128 + (t_s * 1e9).round() as i128) as u64
}

fn signal_of(ch: &ChannelConfig, zero_offset: Option<f64>) -> Signal {
    let mut s = Signal::new(ch.name.clone(), ch.unit.clone())
        .with(layout::SIGNAL_META_CFC, ch.cfc.class().to_string())
        .with(layout::SIGNAL_META_FULL_SCALE, ch.full_scale.to_string())
        .with(layout::SIGNAL_META_NODE, ch.node.clone());
    if let Some(code) = &ch.iso_mme {
        s = s.with(layout::SIGNAL_META_ISO_MME, code.clone());
    }
    if let Some(sim) = ch.sim {
        s = s.with(layout::SIGNAL_META_SIM, sim.name());
    }
    if let Some(z) = zero_offset {
        s = s.with(layout::SIGNAL_META_ZERO_OFFSET, z.to_string());
    }
    s
}

/// What the shot's threads would push, collected and then pushed in log-time order, so the
/// record interleaves its topics as a real one does (and a cut copy loses the end of all).
#[derive(Default)]
struct Timeline {
    items: Vec<(u64, usize, Item)>,
}

enum Item {
    Row(sled_record::SignalGroup, Vec<f64>),
    Frame(sled_record::CanBus, CanFrame),
    Timing(sled_record::SignalGroup, LoopTiming),
    State(&'static str, &'static str),
}

impl Timeline {
    fn add(&mut self, t_ns: u64, item: Item) -> std::result::Result<(), sled_record::PushError> {
        let seq = self.items.len();
        self.items.push((t_ns, seq, item));
        Ok(())
    }
    fn push_row(
        &mut self,
        g: sled_record::SignalGroup,
        t_ns: u64,
        values: &[f64],
    ) -> std::result::Result<(), sled_record::PushError> {
        self.add(t_ns, Item::Row(g, values.to_vec()))
    }
    fn push_frame(
        &mut self,
        bus: sled_record::CanBus,
        t_ns: u64,
        frame: &CanFrame,
    ) -> std::result::Result<(), sled_record::PushError> {
        self.add(t_ns, Item::Frame(bus, *frame))
    }
    fn push_timing(
        &mut self,
        g: sled_record::SignalGroup,
        t_ns: u64,
        timing: &LoopTiming,
    ) -> std::result::Result<(), sled_record::PushError> {
        self.add(t_ns, Item::Timing(g, *timing))
    }
    fn push_state(
        &mut self,
        t_ns: u64,
        from: &'static str,
        to: &'static str,
    ) -> std::result::Result<(), sled_record::PushError> {
        self.add(t_ns, Item::State(from, to))
    }
    fn drain_into(mut self, p: &mut sled_record::Producer) -> Result<()> {
        self.items.sort_by_key(|(t, seq, _)| (*t, *seq));
        for (t, _, item) in self.items {
            match item {
                Item::Row(g, v) => p.push_row(g, t, &v),
                Item::Frame(bus, f) => p.push_frame(bus, t, &f),
                Item::Timing(g, x) => p.push_timing(g, t, &x),
                Item::State(a, b) => p.push_state(t, a, b),
            }
            .map_err(push_err)?;
        }
        Ok(())
    }
}

/// One simulated instant: the outputs the fixture's channels are made from.
#[derive(Clone, Copy)]
struct Truth {
    design: [f64; 10],
    pelvis_ax_g: f64,
    head_ax_g: f64,
    head_ay_g: f64,
}

fn truth_of(s: &sled_model::Sample) -> Truth {
    Truth {
        design: s.design().values(),
        pelvis_ax_g: s.accx_g[1],
        head_ax_g: s.accx_g[6],
        head_ay_g: s.accy_g[6],
    }
}

/// Everything a fixture is made from that costs no simulation.
struct Plan {
    rig: sled_config::RigConfig,
    pulse: sled_pulse::Pulse,
    seat_name: String,
    profile: sled_pulse::Profile,
    nominal: SimSetup,
    truth: SimSetup,
}

fn plan(options: &FixtureOptions) -> Result<Plan> {
    let rig = builtin::mock_rig().map_err(config)?;
    let catalog = builtin::catalog().map_err(config)?;
    let test_text = builtin::file(&options.test).ok_or_else(|| {
        ReportError::Invalid(format!("fixture: no shipped test {}", options.test))
    })?;
    let test = sled_config::parse_test(&options.test, test_text, &catalog).map_err(config)?;
    let pulse = catalog
        .resolve(test.pulse.as_str())
        .map_err(|e| ReportError::Invalid(format!("fixture pulse: {e}")))?;
    let seat_name = match &test.seat {
        sled_config::SeatRef::Builtin(col) => sled_config::SeatPreset::from_column(*col).name,
        sled_config::SeatRef::File(f) => {
            return Err(ReportError::Invalid(format!(
                "fixture: the test's seat is a file ({f})"
            )));
        }
    };
    let seat = builtin::seat_preset(&seat_name).map_err(config)?;
    let profile = sled_pulse::profile(&pulse.shape, &rig.rig_limits())
        .map_err(|e| ReportError::Invalid(format!("fixture profile: {e}")))?;

    // The nominal set-up (prediction and lockstep), as the host would record it.
    let preset = test.seat_with_overrides(&seat);
    let mut nominal = SimSetup::from_meta(
        &sled_record::shot::ScenarioMeta {
            seat: preset.name.clone(),
            codes: preset
                .values
                .iter()
                .map(|(k, v)| (k.to_string(), *v))
                .collect(),
            load_limiter_lbf: test.load_limiter.force_lbf(&preset),
            belt_slack_in: test.belt_slack_in(),
            harness_slack_in: test.harness.then(|| test.harness_slack_in()),
            quo: test.quo,
            seat_law: "ratchet".into(),
            method: "predictor-corrector".into(),
            lockstep_input: format!("/measured/{}.{}", layout::GROUP_SLED, layout::SLED_ACCEL),
            lockstep_start_s: 0.0,
        },
        "fixture",
    )?;
    nominal.source = "fixture".into();
    // The "real" seat and passenger.
    let mut truth = nominal.clone();
    let cab1 = truth.params.code("CAB1").unwrap_or(0.0);
    truth
        .params
        .set_code("CAB1", cab1 * 1.08)
        .map_err(|e| ReportError::model("fixture truth", e))?;
    truth.scenario.load_limiter =
        LoadLimiter::Lbf(nominal.scenario.load_limiter.lbf(&nominal.params) * 1.03);
    truth.scenario.quo = nominal.scenario.quo + 0.02;

    Ok(Plan {
        rig,
        pulse,
        seat_name,
        profile,
        nominal,
        truth,
    })
}

/// The [`Fixture`] a record written by [`write_shot`] with `options` at `path`
/// describes (no simulation: for tests that reuse a record).
pub fn describe(path: &Path, options: &FixtureOptions, frames: usize) -> Result<Fixture> {
    let plan = plan(options)?;
    let traj = &plan.profile.trajectory;
    Ok(Fixture {
        path: path.to_path_buf(),
        nominal: plan.nominal,
        truth: plan.truth,
        hold_end_s: plan.profile.phases.hold_end_s,
        end_s: traj.time_s(traj.len().saturating_sub(1)),
        frames,
    })
}

/// Writes a synthetic shot record into `dir` and returns where and how.
pub fn write_shot(dir: &Path, options: &FixtureOptions) -> Result<Fixture> {
    let Plan {
        rig,
        pulse,
        seat_name,
        profile,
        nominal,
        truth,
    } = plan(options)?;
    let traj = &profile.trajectory;
    let g = sled_units::constants::STANDARD_GRAVITY_MPS2;
    let dt_cmd = traj.dt_s;
    let command_g = Grid {
        t0: 0.0,
        dt: dt_cmd,
        v: traj.accel_mps2.iter().map(|a| a / g).collect(),
    };
    let end_s = traj.time_s(traj.len().saturating_sub(1));
    let hold_end_s = profile.phases.hold_end_s;

    let mut noise = Noise(options.seed.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 0x5eed);

    // The real sled: a 3 ms lag on the command with 2 % more gain, at 10 kHz.
    let fine_dt = 1e-4;
    let n_fine = (end_s / fine_dt).round() as usize + 1;
    let tau = 0.003;
    let alpha = 1.0 - (-fine_dt / tau).exp();
    let mut state = 0.0;
    let mut sled_true = Vec::with_capacity(n_fine);
    for k in 0..n_fine {
        let target = 1.02 * command_g.at(k as f64 * fine_dt);
        state += alpha * (target - state);
        sled_true.push(state);
    }
    let sled_true = Grid {
        t0: 0.0,
        dt: fine_dt,
        v: sled_true,
    };
    let mut v_true = vec![0.0; n_fine];
    let mut x_true = vec![0.0; n_fine];
    for k in 1..n_fine {
        let a = 0.5 * (sled_true.v[k] + sled_true.v[k - 1]) * g;
        v_true[k] = v_true[k - 1] + a * fine_dt;
        x_true[k] = x_true[k - 1] + 0.5 * (v_true[k] + v_true[k - 1]) * fine_dt;
    }
    let v_true = Grid {
        t0: 0.0,
        dt: fine_dt,
        v: v_true,
    };
    let x_true = Grid {
        t0: 0.0,
        dt: fine_dt,
        v: x_true,
    };

    // The passenger's response to the real sled, from just before the pulse.
    let sim_start = (hold_end_s - 0.02).max(0.0);
    let true_model = Model::new(truth.params.clone(), truth.scenario)
        .map_err(|e| ReportError::model("fixture truth model", e))?;
    let run_opts = RunOptions {
        t_end_s: end_s - sim_start,
        output_interval_s: 1e-4,
        ..RunOptions::default()
    };
    let trace = sled_model::run(
        &true_model,
        &|t: f64| sled_true.at(t + sim_start),
        &run_opts,
    )
    .map_err(|e| ReportError::model("fixture truth run", e))?;
    let truths: Vec<Truth> = trace.samples.iter().map(truth_of).collect();
    let rest = truths[0];
    let truth_at = |t: f64| -> Truth {
        let x = (t - sim_start) / 1e-4;
        if x <= 0.0 {
            return rest;
        }
        let i = x.floor() as usize;
        if i + 1 >= truths.len() {
            return truths[truths.len() - 1];
        }
        let w = x - i as f64;
        let (a, b) = (truths[i], truths[i + 1]);
        let mut design = [0.0; 10];
        for (d, (p, q)) in design.iter_mut().zip(a.design.iter().zip(&b.design)) {
            *d = p * (1.0 - w) + q * w;
        }
        Truth {
            design,
            pelvis_ax_g: a.pelvis_ax_g * (1.0 - w) + b.pelvis_ax_g * w,
            head_ax_g: a.head_ax_g * (1.0 - w) + b.head_ax_g * w,
            head_ay_g: a.head_ay_g * (1.0 - w) + b.head_ay_g * w,
        }
    };
    let design_index = |name: &str| design_signals().iter().position(|(n, _)| *n == name);

    // The record.
    let spec = RecordSpec {
        test_id: options.test_id.clone(),
        rig: rig.name.clone(),
        pulse: pulse.id.clone(),
        seat: format!(
            "B (load limiter {:.0} lbf)",
            nominal.scenario.load_limiter.lbf(&nominal.params)
        ),
        software: format!("sledctl {} (report fixture)", env!("CARGO_PKG_VERSION")),
        started_unix_ns: 1_797_206_400_000_000_000,
        time_origin_ns: ORIGIN_NS,
    };
    let mut recorder = Recorder::create(
        dir,
        &spec,
        RecordOptions {
            sync_chunks: false,
            ..RecordOptions::default()
        },
    )
    .map_err(rec)?;
    let channel = |name: &str| {
        rig.channel(name).cloned().ok_or_else(|| {
            ReportError::Invalid(format!("fixture: the mock rig has no channel {name}"))
        })
    };
    let sled_ch: Vec<ChannelConfig> = [
        layout::SLED_ACCEL,
        layout::SLED_VELOCITY,
        layout::SLED_POSITION,
    ]
    .iter()
    .map(|n| channel(n))
    .collect::<Result<_>>()?;
    let seat_names = [
        "front_leg_vertical",
        "rear_leg_vertical",
        "horizontal_seat",
        "belt_load",
        "harness_load",
    ];
    let seat_ch: Vec<ChannelConfig> = seat_names
        .iter()
        .map(|n| channel(n))
        .collect::<Result<_>>()?;
    let dummy_names = [
        "pelvis_accel_x",
        "head_accel_x",
        "head_accel_y",
        "head_accel_z",
    ];
    let dummy_ch: Vec<ChannelConfig> = dummy_names
        .iter()
        .map(|n| channel(n))
        .collect::<Result<_>>()?;

    // Sensor offsets the zeroing removes: rest load plus the transducer's own.
    let seat_rest: Vec<f64> = seat_names
        .iter()
        .map(|n| design_index(n).map_or(0.0, |i| rest.design[i]))
        .collect();
    let seat_offsets: Vec<f64> = seat_rest.iter().map(|r| r + noise.normal(15.0)).collect();
    let dummy_rest = [rest.pelvis_ax_g, rest.head_ax_g, 0.0, -rest.head_ay_g];
    let dummy_offsets: Vec<f64> = dummy_rest.iter().map(|r| r + noise.normal(0.3)).collect();
    let sled_offset = noise.normal(0.05);

    let sled_group = recorder
        .add_group(
            SignalKind::Measured,
            layout::GROUP_SLED,
            &[
                signal_of(&sled_ch[0], Some(sled_offset)),
                signal_of(&sled_ch[1], None),
                signal_of(&sled_ch[2], None),
            ],
        )
        .map_err(rec)?;
    let seat_signals: Vec<Signal> = seat_ch
        .iter()
        .zip(&seat_offsets)
        .map(|(c, z)| signal_of(c, Some(*z)))
        .collect();
    let seat_group = recorder
        .add_group(SignalKind::Measured, "seat_daq", &seat_signals)
        .map_err(rec)?;
    let dummy_signals: Vec<Signal> = dummy_ch
        .iter()
        .zip(&dummy_offsets)
        .map(|(c, z)| {
            let s = signal_of(c, Some(*z));
            if c.name == "pelvis_accel_x" {
                s.with(layout::SIGNAL_META_SIM_SIGN, "-1")
            } else {
                s
            }
        })
        .collect();
    let dummy_group = recorder
        .add_group(SignalKind::Measured, "dummy_daq", &dummy_signals)
        .map_err(rec)?;
    let profile_group = recorder
        .add_group(
            SignalKind::Command,
            layout::GROUP_PROFILE,
            &[
                Signal::new(layout::TARGET_ACCEL, "g"),
                Signal::new(layout::COMMAND_ACCEL, "g"),
                Signal::new(layout::COMMAND_VELOCITY, "m/s"),
                Signal::new(layout::COMMAND_POSITION, "m"),
            ],
        )
        .map_err(rec)?;
    let setpoint_group = recorder
        .add_group(
            SignalKind::Command,
            layout::GROUP_SETPOINT,
            &[
                Signal::new(layout::SETPOINT_ACCEL, "g"),
                Signal::new(layout::FEEDBACK_ACCEL, "g"),
            ],
        )
        .map_err(rec)?;
    let design: Vec<Signal> = design_signals()
        .iter()
        .map(|(n, u)| Signal::new(*n, *u))
        .collect();
    let prediction_group = recorder
        .add_group(SignalKind::SimPrediction, layout::GROUP_SIM_DESIGN, &design)
        .map_err(rec)?;
    let lockstep_group = recorder
        .add_group(SignalKind::SimLockstep, layout::GROUP_SIM_DESIGN, &design)
        .map_err(rec)?;
    let timing_group = recorder.add_loop_timing().map_err(rec)?;
    let bus = recorder.add_can_bus(BUS).map_err(rec)?;
    let mut p = recorder
        .producer_with("fixture", 1 << 16, Backpressure::Wait)
        .map_err(rec)?;

    recorder
        .add_metadata_from(layout::META_SCENARIO, &nominal.to_meta())
        .map_err(rec)?;
    if let Some(g) = &options.gaps {
        recorder
            .add_metadata_from(layout::META_GAPS, g)
            .map_err(rec)?;
    }
    let mut preshot = Vec::new();
    for (c, z) in sled_ch[..1]
        .iter()
        .zip([sled_offset])
        .chain(seat_ch.iter().zip(seat_offsets.iter().copied()))
        .chain(dummy_ch.iter().zip(dummy_offsets.iter().copied()))
    {
        preshot.push(serde_json::json!({
            "channel": c.name, "unit": c.unit, "samples": 1000, "offset": z,
            "noise_rms": c.full_scale * 2e-4, "failure": null,
        }));
    }
    recorder
        .add_metadata_from(layout::META_PRESHOT, &preshot)
        .map_err(rec)?;
    recorder
        .add_metadata(
            layout::META_REALTIME,
            BTreeMap::from([
                (
                    "sched_fifo".to_string(),
                    "refused (Operation not permitted)".to_string(),
                ),
                (
                    "mlockall".to_string(),
                    "granted (current and future pages)".to_string(),
                ),
                ("cpu_affinity".to_string(), "not requested".to_string()),
            ]),
        )
        .map_err(rec)?;
    recorder
        .add_metadata_from(layout::META_PROFILE, &profile)
        .map_err(rec)?;
    for (name, path) in [
        (layout::ATTACH_RIG, "rig-config/rigs/mock.toml"),
        (layout::ATTACH_TEST, options.test.as_str()),
        (
            layout::ATTACH_SEAT,
            &format!("rig-config/seats/{seat_name}.toml"),
        ),
    ] {
        let text = builtin::file(path)
            .ok_or_else(|| ReportError::Invalid(format!("fixture: no shipped {path}")))?;
        recorder
            .attach(name, "application/toml", text.as_bytes().to_vec())
            .map_err(rec)?;
    }

    p.push_state(ns(-2.0), "Idle", "Armed").map_err(push_err)?;
    p.push_event(ns(-2.0), Level::Info, "host", "armed")
        .map_err(push_err)?;
    p.push_state(ns(0.0), "Armed", "Firing").map_err(push_err)?;
    p.push_event(ns(0.0), Level::Info, "host", "fire")
        .map_err(push_err)?;

    // The command trajectory, written before firing.
    for k in 0..traj.len() {
        p.push_row(
            profile_group,
            ns(traj.time_s(k)),
            &[
                traj.target_accel_mps2[k] / g,
                traj.accel_mps2[k] / g,
                traj.velocity_mps[k],
                traj.position_m[k],
            ],
        )
        .map_err(push_err)?;
    }

    let mut tl = Timeline::default();
    // The sled node at 1 kHz, setpoints, loop timing and the frames they travel in.
    let mut frames = 0usize;
    let mut sled_samples: Vec<(f64, f64)> = Vec::new();
    let n_sled_pre = (PRE_SHOT_S * 1e3).round() as i64;
    let n_sled = (end_s * 1e3).round() as i64;
    let mut last_measured = 0.0;
    for k in -n_sled_pre..=n_sled {
        let t = k as f64 * 1e-3;
        let (a, v, x) = if t < 0.0 {
            (0.0, 0.0, 0.0)
        } else {
            (sled_true.at(t), v_true.at(t), x_true.at(t))
        };
        let accel = a + noise.normal(0.02);
        let velocity = v + noise.normal(0.002);
        let position = x + noise.normal(0.0002);
        tl.push_row(sled_group, ns(t), &[accel, velocity, position])
            .map_err(push_err)?;
        sled_samples.push((t, accel));
        if options.can {
            let mut data = [0u8; 8];
            data[..2].copy_from_slice(&((accel * 100.0) as i16).to_le_bytes());
            data[2..4].copy_from_slice(&((velocity * 1000.0) as i16).to_le_bytes());
            data[4..8].copy_from_slice(&((position * 1e5) as i32).to_le_bytes());
            let t_rx = ns(t) + 180_000;
            tl.push_frame(
                bus,
                t_rx,
                &CanFrame::new(0x110, FrameFlags::FD, &data, t_rx),
            )
            .map_err(push_err)?;
            frames += 1;
        }
        if t >= 0.0 {
            let command = command_g.at(t);
            let feedback = 0.3 * (command - last_measured);
            tl.push_row(setpoint_group, ns(t), &[command + feedback, feedback])
                .map_err(push_err)?;
            tl.push_timing(
                timing_group,
                ns(t),
                &LoopTiming {
                    period_s: 1e-3 + noise.normal(5e-6),
                    jitter_s: noise.normal(5e-6).abs(),
                    compute_s: 4e-5 + noise.normal(2e-6).abs(),
                    overruns: 0,
                },
            )
            .map_err(push_err)?;
            if options.can {
                let data = ((command + feedback) as f32).to_le_bytes();
                let t_tx = ns(t) + 60_000;
                tl.push_frame(
                    bus,
                    t_tx,
                    &CanFrame::new(0x101, FrameFlags::FD | FrameFlags::TX, &data, t_tx),
                )
                .map_err(push_err)?;
                frames += 1;
            }
        }
        last_measured = accel;
    }

    // The seat DAQ at 10 kHz and the dummy DAQ at 20 kHz.
    let seat_idx: Vec<Option<usize>> = seat_names.iter().map(|n| design_index(n)).collect();
    let seat_noise: Vec<f64> = seat_ch.iter().map(|c| c.full_scale * 8e-4).collect();
    let n_seat_pre = (PRE_SHOT_S * 1e4).round() as i64;
    let n_seat = (end_s * 1e4).round() as i64;
    let mut seat_block = 0usize;
    for k in -n_seat_pre..=n_seat {
        let t = k as f64 * 1e-4 + 37e-6;
        if options.seat_gap_s.is_some_and(|(a, b)| t >= a && t < b) {
            continue;
        }
        let tr = truth_at(t);
        let mut row = [0.0; 5];
        for (j, slot) in row.iter_mut().enumerate() {
            let value = seat_idx[j].map_or(0.0, |i| tr.design[i]);
            *slot = value - seat_rest[j] + noise.normal(seat_noise[j]);
        }
        tl.push_row(seat_group, ns(t), &row).map_err(push_err)?;
        seat_block += 1;
        if options.can && seat_block.is_multiple_of(8) {
            let t_rx = ns(t) + 250_000;
            tl.push_frame(
                bus,
                t_rx,
                &CanFrame::new(0x120, FrameFlags::FD | FrameFlags::BRS, &[0x5a; 48], t_rx),
            )
            .map_err(push_err)?;
            frames += 1;
        }
    }
    let n_dummy_pre = (PRE_SHOT_S * 2e4).round() as i64;
    let n_dummy = (end_s * 2e4).round() as i64;
    for k in -n_dummy_pre..=n_dummy {
        let t = k as f64 * 5e-5 + 11e-6;
        let tr = truth_at(t);
        let raw = [tr.pelvis_ax_g, tr.head_ax_g, 0.0, -tr.head_ay_g];
        let mut row = [0.0; 4];
        for (j, slot) in row.iter_mut().enumerate() {
            *slot = raw[j] - dummy_rest[j] + noise.normal(0.15);
        }
        tl.push_row(dummy_group, ns(t), &row).map_err(push_err)?;
        if options.can && k.rem_euclid(8) == 0 {
            let t_rx = ns(t) + 310_000;
            tl.push_frame(
                bus,
                t_rx,
                &CanFrame::new(0x121, FrameFlags::FD | FrameFlags::BRS, &[0xa5; 64], t_rx),
            )
            .map_err(push_err)?;
            frames += 1;
        }
    }

    // The prediction: nominal parameters on the command pulse, 1 ms rows.
    let nominal_model = Model::new(nominal.params.clone(), nominal.scenario)
        .map_err(|e| ReportError::model("fixture prediction model", e))?;
    let prediction = sled_model::run(
        &nominal_model,
        &|t: f64| command_g.at(t + sim_start),
        &RunOptions {
            t_end_s: end_s - sim_start,
            output_interval_s: 1e-3,
            ..RunOptions::default()
        },
    )
    .map_err(|e| ReportError::model("fixture prediction", e))?;
    for s in &prediction.samples {
        p.push_row(
            prediction_group,
            ns(sim_start + s.t_s),
            &s.design().values(),
        )
        .map_err(push_err)?;
    }

    // The lockstep simulation: nominal parameters stepped on the recorded sled samples.
    let stream = Stream::new(nominal_model, nominal.method);
    let fed: Vec<&(f64, f64)> = sled_samples
        .iter()
        .filter(|(t, _)| *t >= nominal.lockstep_start_s)
        .collect();
    let mut lockstep_peaks = [0.0f64; 10];
    if let Some(&&(t0, p0)) = fed.first() {
        let mut st = stream
            .start(t0, p0)
            .map_err(|e| ReportError::model("fixture lockstep", e))?;
        for &&(t, a) in &fed {
            let Ok(sample) = stream.step(&mut st, FloorInput { t_s: t, pulse_g: a }) else {
                break;
            };
            let values = sample.design().values();
            for (peak, v) in lockstep_peaks.iter_mut().zip(values) {
                if v.abs() > peak.abs() {
                    *peak = v;
                }
            }
            tl.push_row(lockstep_group, ns(t), &values)
                .map_err(push_err)?;
        }
    }

    let brake = profile.phases.brake_start_s;
    tl.push_state(ns(brake), "Firing", "Braking")
        .map_err(push_err)?;
    tl.push_state(ns(end_s), "Braking", "Safe")
        .map_err(push_err)?;
    tl.drain_into(&mut p)?;
    recorder.flush().map_err(rec)?;
    let summary = RecordSummary {
        peaks: design_signals()
            .iter()
            .zip(lockstep_peaks)
            .map(|((n, u), v)| Peak {
                channel: n.to_string(),
                kind: SignalKind::SimLockstep,
                value: v,
                unit: u.to_string(),
                time_s: 0.0,
            })
            .collect(),
        notes: BTreeMap::new(),
    };
    recorder
        .add_metadata_from(META_SUMMARY, &summary)
        .map_err(rec)?;
    drop(p);
    let finished = recorder.finish(options.outcome.clone()).map_err(rec)?;
    Ok(Fixture {
        path: finished.path,
        nominal,
        truth,
        hold_end_s,
        end_s,
        frames,
    })
}

/// A copy of `record` cut to `fraction` of its bytes, as a crash leaves it:
/// `<dir>/<stem>.mcap.partial`.
pub fn truncated_copy(record: &Path, fraction: f64, dir: &Path) -> Result<PathBuf> {
    let bytes =
        std::fs::read(record).map_err(|e| ReportError::io(record, "reading the record", e))?;
    let keep = ((bytes.len() as f64) * fraction.clamp(0.0, 1.0)) as usize;
    let stem = record
        .file_name()
        .and_then(|n| n.to_str())
        .and_then(|n| n.strip_suffix(".mcap"))
        .unwrap_or("record");
    let out = dir.join(format!("{stem}.mcap.partial"));
    std::fs::write(&out, &bytes[..keep])
        .map_err(|e| ReportError::io(&out, "writing the cut copy", e))?;
    Ok(out)
}
