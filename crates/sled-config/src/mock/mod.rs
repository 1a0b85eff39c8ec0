//! The mock rig's `[mock]` section of a rig file: the sled plant, the sled
//! node's own limits, the node clocks, the seat and dummy on the sled (with
//! their perturbed parameters), the sensors, and injected faults.
//!
//! ```toml
//! [mock]
//! seed = 1                  # every random draw; `sledctl mock-rig --seed` overrides
//! faults = ["brake:weak"]   # same syntax as `--fault` (see [`fault`])
//!
//! [mock.plant]              # SI inside; each key has a default (sled-mock)
//! payload_mass = "150 kg"   thrust_efficiency = 0.93   valve_delay = "2 ms"
//! valve_frequency = "100 Hz"   valve_damping = 0.7   coulomb_friction = 0.02
//! viscous_friction = "60 N*s/m"   brake_capacity = "10 g"
//! brake_time_constant = "15 ms"   stroke = "10 m"   end_stop_stiffness = "1000 kN/m"
//! end_stop_damping = "30 kN*s/m"   accel_noise = "0.05 m/s^2"
//!
//! [mock.sled]               # the sled controller node
//! watchdog = "50 ms"   over_speed = "26 m/s"   over_travel = "9.8 m"
//! setpoint_tolerance = "5 g"   setpoint_timeout = "3 ms"   profile_timeout = "500 ms"
//!
//! [mock.clocks]             # node clocks
//! drift = "50 ppm"   sync_jitter = "2 us"
//!
//! [mock.seat]               # the seat and dummy (the project's simulator)
//! preset = "B"   load_limiter = "5660 lbf"   quo = 0.2   belt_slack = "0 in"   harness = false
//! drive_braking = false     # feed the brake's deceleration to the model too
//! [mock.seat.overrides]     # Table II codes, with units
//! [mock.seat.perturb]       # Table II code = "±10 %": drawn once from the seed
//! # uncertain = true        # in [mock.seat]: draw every uncertain reading of the
//! #                         # prediction corridor from its distribution instead
//!
//! [mock.sensors]            # every DAQ input
//! noise = "0.05 %"   offset = "1 %"   adc_bits = 16
//! ringing_frequency = "400 Hz"   ringing_damping = 0.03
//!
//! [mock.channel.NAME]       # one channel: source = "-ACCY6", and the sensor keys
//! ```
//!
//! Everything is optional; what is absent is `None` here and gets its
//! default (which may depend on the rest of the rig) in `sled-mock`.

pub mod fault;

use std::collections::BTreeMap;

use sled_model::table2;
use sled_units::{Dimension, Expected, Unit};

pub use fault::{FaultKind, FaultSpec, FaultStart, FaultTarget, Interlock};

use crate::channel::{ChannelConfig, ChannelSource, SimOutput};
use crate::rig::NodeKind;
use crate::seat::parse_code;
use crate::test_def::LoadLimiter;
use crate::walk::{Ctx, Located, Table, check_range, child_table, quote_list, value_string};

/// `[mock.plant]`: the sled plant, SI.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlantSection {
    /// Payload actually on the sled, kg.
    pub payload_mass_kg: Option<f64>,
    /// Thrust delivered per thrust commanded.
    pub thrust_efficiency: Option<f64>,
    /// Transport delay from command to spool, s.
    pub valve_delay_s: Option<f64>,
    /// Servo-valve natural frequency, Hz.
    pub valve_frequency_hz: Option<f64>,
    /// Servo-valve damping ratio.
    pub valve_damping: Option<f64>,
    /// Coulomb friction coefficient of the carriage on the track.
    pub coulomb_friction: Option<f64>,
    /// Viscous friction, N·s/m.
    pub viscous_friction_n_s_per_m: Option<f64>,
    /// Strongest braking deceleration of the moving mass, m/s².
    pub brake_capacity_mps2: Option<f64>,
    /// Brake force lag, s.
    pub brake_time_constant_s: Option<f64>,
    /// Track length from the start to the end stop, m.
    pub stroke_m: Option<f64>,
    /// End-stop buffer stiffness, N/m.
    pub end_stop_stiffness_n_per_m: Option<f64>,
    /// End-stop buffer damping, N·s/m.
    pub end_stop_damping_n_s_per_m: Option<f64>,
    /// RMS noise of the sled accelerometer, m/s².
    pub accel_noise_mps2: Option<f64>,
}

/// `[mock.sled]`: the sled controller node's own limits.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SledNodeSection {
    /// Host heartbeat timeout, s.
    pub watchdog_s: Option<f64>,
    /// Speed that trips over-speed, m/s.
    pub over_speed_mps: Option<f64>,
    /// Position that trips over-travel, m.
    pub over_travel_m: Option<f64>,
    /// Largest |setpoint − profile| accepted, m/s².
    pub setpoint_tolerance_mps2: Option<f64>,
    /// Setpoint gap after which the sled flies its profile, s.
    pub setpoint_timeout_s: Option<f64>,
    /// Upload gap that abandons a profile upload, s.
    pub profile_timeout_s: Option<f64>,
}

/// `[mock.clocks]`: the nodes' clocks.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClockSection {
    /// Each node's rate error is drawn from ±this (a fraction: 50 ppm = 5e-5).
    pub drift: Option<f64>,
    /// Capture jitter of `HOST_TimeSync`, s.
    pub sync_jitter_s: Option<f64>,
}

/// `[mock.seat]`: the seat and dummy the simulator puts on the sled.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SeatSection {
    /// A shipped preset (`A`, `B`, `C`) or a preset file relative to the rig file.
    pub preset: Option<String>,
    pub load_limiter: Option<LoadLimiter>,
    pub quo: Option<f64>,
    /// m.
    pub belt_slack_m: Option<f64>,
    pub harness: Option<bool>,
    /// m.
    pub harness_slack_m: Option<f64>,
    /// Table II codes replaced, in the report's units.
    pub overrides: BTreeMap<&'static str, f64>,
    /// Table II code → half-width of the uniform relative perturbation.
    pub perturb: BTreeMap<&'static str, f64>,
    /// Feed the sled's braking to the model as well.
    pub drive_braking: Option<bool>,
    /// Draw the seat's uncertain readings (the prediction corridor's
    /// shipped distributions, `crate::uncertainty::default_spec`) from the
    /// seed, instead of any perturbation (`perturb` is then not applied).
    pub uncertain: Option<bool>,
}

/// Sensor settings (`[mock.sensors]`, or one channel's in `[mock.channel.NAME]`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SensorSection {
    /// RMS noise, fraction of full scale.
    pub noise_fraction: Option<f64>,
    /// Zero offset drawn from ±this fraction of full scale.
    pub offset_fraction: Option<f64>,
    /// ADC resolution, bits (counts are left-justified in 16 bits).
    pub adc_bits: Option<u8>,
    /// Load-cell resonance, Hz.
    pub ringing_frequency_hz: Option<f64>,
    /// Load-cell resonance damping ratio.
    pub ringing_damping: Option<f64>,
}

/// Which simulator output feeds a channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputSource {
    /// A Table I channel of the simulator (`sled_model::CHANNELS`), times `sign`.
    Model { code: &'static str, sign: f64 },
    /// A design variable (`belt_load`, …) as `sim` names them, times `sign`.
    Sim { output: SimOutput, sign: f64 },
    /// Nothing: the input reads its noise and offset only.
    Zero,
}

/// `[mock.channel.NAME]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChannelSection {
    pub source: Option<OutputSource>,
    pub sensor: SensorSection,
}

/// The `[mock]` section.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MockSection {
    pub seed: Option<u64>,
    pub faults: Vec<FaultSpec>,
    pub plant: PlantSection,
    pub sled: SledNodeSection,
    pub clocks: ClockSection,
    pub seat: SeatSection,
    pub sensors: SensorSection,
    /// By channel name.
    pub channels: BTreeMap<String, ChannelSection>,
}

fn e(dim: Dimension) -> Expected {
    Expected::dim(dim)
}

/// An optional quantity checked to lie in `lo..=hi` (SI), shown in `unit`.
fn q_in(
    t: &mut Table<'_, '_>,
    ctx: &mut Ctx<'_>,
    key: &'static str,
    dim: Dimension,
    (lo, hi): (f64, f64),
    unit: &str,
) -> Option<f64> {
    let v = t.opt_quantity(ctx, key, &e(dim))?;
    check_range(ctx, &t.field(key), &v, lo, hi, unit, "").then_some(v.value)
}

fn num_in(
    t: &mut Table<'_, '_>,
    ctx: &mut Ctx<'_>,
    key: &'static str,
    (lo, hi): (f64, f64),
) -> Option<f64> {
    let v = t.opt_number(ctx, key)?;
    check_range(ctx, &t.field(key), &v, lo, hi, "", "").then_some(v.value)
}

fn parse_plant(mut t: Table<'_, '_>, ctx: &mut Ctx<'_>) -> PlantSection {
    let p = PlantSection {
        payload_mass_kg: q_in(
            &mut t,
            ctx,
            "payload_mass",
            Dimension::MASS,
            (0.0, 1e5),
            "kg",
        ),
        thrust_efficiency: num_in(&mut t, ctx, "thrust_efficiency", (0.05, 1.5)),
        valve_delay_s: q_in(
            &mut t,
            ctx,
            "valve_delay",
            Dimension::TIME,
            (0.0, 0.05),
            "ms",
        ),
        valve_frequency_hz: q_in(
            &mut t,
            ctx,
            "valve_frequency",
            Dimension::FREQUENCY,
            (1.0, 2000.0),
            "Hz",
        ),
        valve_damping: num_in(&mut t, ctx, "valve_damping", (0.05, 5.0)),
        coulomb_friction: num_in(&mut t, ctx, "coulomb_friction", (0.0, 1.0)),
        viscous_friction_n_s_per_m: q_in(
            &mut t,
            ctx,
            "viscous_friction",
            Dimension::DAMPING,
            (0.0, 1e6),
            "N*s/m",
        ),
        brake_capacity_mps2: q_in(
            &mut t,
            ctx,
            "brake_capacity",
            Dimension::ACCELERATION,
            (0.01, 1000.0),
            "g",
        ),
        brake_time_constant_s: q_in(
            &mut t,
            ctx,
            "brake_time_constant",
            Dimension::TIME,
            (0.0, 1.0),
            "ms",
        ),
        stroke_m: q_in(
            &mut t,
            ctx,
            "stroke",
            Dimension::LENGTH,
            (0.01, 1000.0),
            "m",
        ),
        end_stop_stiffness_n_per_m: q_in(
            &mut t,
            ctx,
            "end_stop_stiffness",
            Dimension::STIFFNESS,
            (1.0, 1e10),
            "kN/m",
        ),
        end_stop_damping_n_s_per_m: q_in(
            &mut t,
            ctx,
            "end_stop_damping",
            Dimension::DAMPING,
            (0.0, 1e9),
            "N*s/m",
        ),
        accel_noise_mps2: q_in(
            &mut t,
            ctx,
            "accel_noise",
            Dimension::ACCELERATION,
            (0.0, 100.0),
            "m/s^2",
        ),
    };
    t.finish(ctx);
    p
}

fn parse_sled(mut t: Table<'_, '_>, ctx: &mut Ctx<'_>) -> SledNodeSection {
    let s = SledNodeSection {
        watchdog_s: q_in(&mut t, ctx, "watchdog", Dimension::TIME, (1e-3, 10.0), "ms"),
        over_speed_mps: q_in(
            &mut t,
            ctx,
            "over_speed",
            Dimension::VELOCITY,
            (0.01, 1000.0),
            "m/s",
        ),
        over_travel_m: q_in(
            &mut t,
            ctx,
            "over_travel",
            Dimension::LENGTH,
            (0.01, 1000.0),
            "m",
        ),
        setpoint_tolerance_mps2: q_in(
            &mut t,
            ctx,
            "setpoint_tolerance",
            Dimension::ACCELERATION,
            (0.01, 1000.0),
            "g",
        ),
        setpoint_timeout_s: q_in(
            &mut t,
            ctx,
            "setpoint_timeout",
            Dimension::TIME,
            (1e-4, 1.0),
            "ms",
        ),
        profile_timeout_s: q_in(
            &mut t,
            ctx,
            "profile_timeout",
            Dimension::TIME,
            (1e-3, 60.0),
            "ms",
        ),
    };
    t.finish(ctx);
    s
}

fn parse_clocks(mut t: Table<'_, '_>, ctx: &mut Ctx<'_>) -> ClockSection {
    // `ppm` is not a unit of sled-units; it is read here (a pure number).
    let drift = t.lookup("drift").and_then(|v| {
        let field = t.field("drift");
        let s = value_string(ctx, &field, v)?;
        let text = s.value.trim();
        let parsed = match text.strip_suffix("ppm") {
            Some(n) => n.trim().parse::<f64>().ok().map(|x| x * 1e-6),
            None => sled_units::parse_as(text, &e(Dimension::NONE))
                .ok()
                .map(|q| q.value_si()),
        };
        match parsed {
            Some(x) if (0.0..=1e-3).contains(&x) => Some(x),
            Some(_) => {
                ctx.error(
                    &s.span,
                    &field,
                    format!("`{text}` is out of range: expected 0 to 1000 ppm"),
                );
                None
            }
            None => {
                ctx.error(
                    &s.span,
                    &field,
                    format!("`{text}`: expected a clock rate error such as `50 ppm` or `0.005 %`"),
                );
                None
            }
        }
    });
    let c = ClockSection {
        drift,
        sync_jitter_s: q_in(
            &mut t,
            ctx,
            "sync_jitter",
            Dimension::TIME,
            (0.0, 1e-3),
            "us",
        ),
    };
    t.finish(ctx);
    c
}

fn parse_sensor(t: &mut Table<'_, '_>, ctx: &mut Ctx<'_>) -> SensorSection {
    SensorSection {
        noise_fraction: num_in(t, ctx, "noise", (0.0, 0.5)),
        offset_fraction: num_in(t, ctx, "offset", (0.0, 0.5)),
        adc_bits: t.opt_integer(ctx, "adc_bits", 4, 16).map(|b| b.value as u8),
        ringing_frequency_hz: q_in(
            t,
            ctx,
            "ringing_frequency",
            Dimension::FREQUENCY,
            (1.0, 100e3),
            "Hz",
        ),
        ringing_damping: num_in(t, ctx, "ringing_damping", (0.001, 2.0)),
    }
}

fn parse_seat(mut t: Table<'_, '_>, ctx: &mut Ctx<'_>) -> SeatSection {
    let preset = t.opt_string(ctx, "preset").map(|p| p.value);
    let ll = if t.has("load_limiter") {
        t.quantity_one_of(
            ctx,
            "load_limiter",
            &[
                e(Dimension::FORCE),
                Expected::described(
                    Dimension::ACCELERATION,
                    "G's of passenger-plus-seat weight (e.g. `25 g`)",
                    "g",
                ),
            ],
        )
        .and_then(|q| {
            let v = Located {
                value: q.value.value_si(),
                span: q.span.clone(),
            };
            if q.value.dimension() == Dimension::FORCE {
                check_range(ctx, &t.field("load_limiter"), &v, 1.0, 200e3, "lbf", "")
                    .then(|| LoadLimiter::from_quantity(&q.value))
            } else {
                let g = sled_units::constants::STANDARD_GRAVITY_MPS2;
                check_range(
                    ctx,
                    &t.field("load_limiter"),
                    &v,
                    0.1 * g,
                    100.0 * g,
                    "g",
                    "",
                )
                .then(|| LoadLimiter::from_quantity(&q.value))
            }
        })
    } else {
        None
    };
    let quo = num_in(&mut t, ctx, "quo", (0.0, 2.0));
    let belt_slack_m = q_in(
        &mut t,
        ctx,
        "belt_slack",
        Dimension::LENGTH,
        (0.0, 0.3048),
        "in",
    );
    let harness = t.opt_bool(ctx, "harness").map(|h| h.value);
    let drive_braking = t.opt_bool(ctx, "drive_braking").map(|h| h.value);
    let uncertain = t.opt_bool(ctx, "uncertain").map(|h| h.value);
    let harness_slack_m = q_in(
        &mut t,
        ctx,
        "harness_slack",
        Dimension::LENGTH,
        (0.0, 0.3048),
        "in",
    );
    if harness_slack_m.is_some() && harness != Some(true) {
        let span = t.peek_span("harness_slack");
        ctx.error(
            &span,
            &t.field("harness_slack"),
            "only meaningful with a shoulder harness (set harness = true or remove harness_slack)",
        );
    }
    let mut overrides = BTreeMap::new();
    if let Some(mut o) = t.opt_table(ctx, "overrides") {
        let path = o.path().to_string();
        for (key, v) in o.entries() {
            if let Some((spec, value)) = parse_code(ctx, &path, &key, v) {
                overrides.insert(spec.code, value);
            }
        }
        o.finish(ctx);
    }
    let mut perturb = BTreeMap::new();
    if let Some(mut p) = t.opt_table(ctx, "perturb") {
        let path = p.path().to_string();
        let codes: Vec<&str> = table2::CODES.iter().map(|s| s.code).collect();
        for (key, v) in p.entries() {
            let field = format!("{path}.{}", key.value);
            let Some(spec) = table2::spec(&key.value) else {
                let hint = match crate::walk::suggest(&key.value, &codes) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => "codes are Table II's, upper case (CAB1, CAY2F, W1, …)".into(),
                };
                ctx.error(
                    &key.span,
                    &field,
                    format!("unknown Table II code `{}`; {hint}", key.value),
                );
                continue;
            };
            let Some(x) = crate::walk::value_quantity(ctx, &field, v, &e(Dimension::NONE)) else {
                continue;
            };
            if check_range(
                ctx,
                &field,
                &x,
                0.0,
                0.9,
                "",
                "a relative half-width, e.g. \"10 %\"",
            ) {
                perturb.insert(spec.code, x.value);
            }
        }
        p.finish(ctx);
    }
    t.finish(ctx);
    SeatSection {
        preset,
        load_limiter: ll,
        quo,
        belt_slack_m,
        harness,
        harness_slack_m,
        overrides,
        perturb,
        drive_braking,
        uncertain,
    }
}

/// The unit a simulator channel is in, as `sled-units` reads it.
fn model_unit(code: &str) -> Option<Unit> {
    let i = sled_model::CHANNELS.iter().position(|c| *c == code)?;
    Unit::parse(sled_model::UNITS[i]).ok()
}

/// Parses a channel's `source`: `[-]CODE` (a Table I channel of the
/// simulator), `[-]sim_output` (`belt_load`) or `0`.
pub fn parse_source(text: &str) -> Result<OutputSource, String> {
    let t = text.trim();
    if t == "0" || t == "zero" {
        return Ok(OutputSource::Zero);
    }
    let (sign, name) = match t.strip_prefix('-') {
        Some(r) => (-1.0, r.trim()),
        None => (1.0, t.strip_prefix('+').unwrap_or(t).trim()),
    };
    if let Some(code) = sled_model::CHANNELS.iter().find(|c| **c == name) {
        return Ok(OutputSource::Model { code, sign });
    }
    if let Some(output) = SimOutput::from_name(name) {
        return Ok(OutputSource::Sim { output, sign });
    }
    Err(format!(
        "`{t}` is not a simulator output: expected a Table I channel such as `ACCX6`, `-ACCY6`, `PB`, a design variable such as `belt_load`, or `0`"
    ))
}

impl OutputSource {
    /// The dimension of what the source gives (None for `Zero`).
    pub fn dimension(&self) -> Option<Dimension> {
        match self {
            OutputSource::Model { code, .. } => model_unit(code).map(|u| u.dimension()),
            OutputSource::Sim { output, .. } => Some(output.dimension()),
            OutputSource::Zero => None,
        }
    }
}

fn parse_channels(
    mut t: Table<'_, '_>,
    ctx: &mut Ctx<'_>,
    channels: &[ChannelConfig],
) -> BTreeMap<String, ChannelSection> {
    let mut out = BTreeMap::new();
    for (key, v) in t.entries() {
        let path = format!("mock.channel.{}", key.value);
        let Some(ch) = channels.iter().find(|c| c.name == key.value) else {
            let names: Vec<&str> = channels.iter().map(|c| c.name.as_str()).collect();
            ctx.error(
                &key.span,
                &path,
                format!(
                    "no channel `{}` in this rig: expected one of {}",
                    key.value,
                    quote_list(&names)
                ),
            );
            continue;
        };
        let Some(mut ct) = child_table(path.clone(), v) else {
            ctx.error(
                &v.span(),
                &path,
                "expected a table (`[mock.channel.NAME]`) with source and sensor settings",
            );
            continue;
        };
        if !matches!(ch.source, ChannelSource::DaqInput(_)) {
            ctx.error(
                &key.span,
                &path,
                format!(
                    "`{}` is a sled-node signal: its noise is [mock.plant] accel_noise; only DAQ inputs have sensor settings",
                    ch.name
                ),
            );
        }
        let source = ct
            .opt_string(ctx, "source")
            .and_then(|s| match parse_source(&s.value) {
                Ok(src) => {
                    if let Some(d) = src.dimension()
                        && d != ch.dimension
                    {
                        ctx.error(
                            &s.span,
                            &ct.field("source"),
                            format!(
                                "`{}` is {}, but channel `{}` is {} (`{}`)",
                                s.value,
                                d.describe(),
                                ch.name,
                                ch.dimension.describe(),
                                ch.unit
                            ),
                        );
                        return None;
                    }
                    Some(src)
                }
                Err(why) => {
                    ctx.error(&s.span, &ct.field("source"), why);
                    None
                }
            });
        let sensor = parse_sensor(&mut ct, ctx);
        ct.finish(ctx);
        out.insert(ch.name.clone(), ChannelSection { source, sensor });
    }
    t.finish(ctx);
    out
}

/// Reads `[mock]`; the nodes and channels read before it are what fault
/// targets and channel settings may name.
pub(crate) fn parse(
    mut t: Table<'_, '_>,
    ctx: &mut Ctx<'_>,
    nodes: &[(String, NodeKind)],
    channels: &[ChannelConfig],
) -> Option<MockSection> {
    let seed = t
        .opt_integer(ctx, "seed", 0, i64::MAX)
        .map(|s| s.value as u64);
    let mut faults = Vec::new();
    if let Some(items) = t.opt_array(ctx, "faults") {
        let field = t.field("faults");
        for (i, v) in items.into_iter().enumerate() {
            let f = format!("{field}[{i}]");
            let Some(s) = value_string(ctx, &f, v) else {
                continue;
            };
            match FaultSpec::parse(&s.value).and_then(|mut spec| {
                spec.resolve(nodes, channels)?;
                Ok(spec)
            }) {
                Ok(spec) => faults.push(spec),
                Err(why) => ctx.error(&s.span, &f, why),
            }
        }
    }
    let plant = t
        .opt_table(ctx, "plant")
        .map(|p| parse_plant(p, ctx))
        .unwrap_or_default();
    let sled = t
        .opt_table(ctx, "sled")
        .map(|s| parse_sled(s, ctx))
        .unwrap_or_default();
    let clocks = t
        .opt_table(ctx, "clocks")
        .map(|c| parse_clocks(c, ctx))
        .unwrap_or_default();
    let seat = t
        .opt_table(ctx, "seat")
        .map(|s| parse_seat(s, ctx))
        .unwrap_or_default();
    let sensors = t
        .opt_table(ctx, "sensors")
        .map(|mut s| {
            let v = parse_sensor(&mut s, ctx);
            s.finish(ctx);
            v
        })
        .unwrap_or_default();
    let chans = t
        .opt_table(ctx, "channel")
        .map(|c| parse_channels(c, ctx, channels))
        .unwrap_or_default();
    t.finish(ctx);
    Some(MockSection {
        seed,
        faults,
        plant,
        sled,
        clocks,
        seat,
        sensors,
        channels: chans,
    })
}
