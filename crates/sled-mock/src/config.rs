//! The mock rig's resolved configuration: the rig file (its `[sled]` limits,
//! nodes and channels) and its `[mock]` section, with a default for every
//! value `[mock]` leaves out, and the command line's overrides (seed,
//! faults, a test definition's seat).
//!
//! Defaults (SI; `m` is carriage plus payload):
//!
//! | value | default |
//! | --- | --- |
//! | payload actually on the sled | the rig's `payload_mass` |
//! | full thrust | the rig's `max_thrust`, else 1.25 × m × `max_accel` |
//! | thrust efficiency | 0.93 |
//! | valve delay, natural frequency, damping | 2 ms, the rig's `actuator_bandwidth` (else 100 Hz), 0.7 |
//! | Coulomb friction, viscous friction | μ = 0.02, 60 N·s/m |
//! | brake capacity, lag | 1.25 × `braking_decel`, 15 ms |
//! | end stop | at the rig's `stroke`; 1000 kN/m, 30 kN·s/m |
//! | sled accelerometer noise | 0.05 m/s² RMS |
//! | `SLED_Status` period | the sled node's `heartbeat` (the DBC's 20 ms) |
//! | watchdog | the host node's `heartbeat_timeout` |
//! | over-speed, over-travel | 1.05 × `max_velocity`, `stroke − stroke_margin` |
//! | setpoint tolerance, timeout | 5 g, 3 control periods |
//! | profile upload timeout | 500 ms |
//! | node clocks | rate error within ±50 ppm, sync capture jitter ±2 µs |
//! | seat | preset B, 25 g load limiter, QUO 0.2, no slack, belt only |
//! | seat perturbation | ±10 % CAB1, CAC1, XSE, U; ±20 % CAX2; ±3 % W1, W6 |
//! | sensors | noise 0.05 % FS RMS, offset within ±1 % FS, 16 bits |
//! | load-cell ringing (force channels) | 400 Hz, ζ = 0.03 |

use std::collections::BTreeMap;
use std::path::Path;

use sled_config::mock::{FaultSpec, MockSection, OutputSource, SensorSection};
use sled_config::protocol::DaqLayout;
use sled_config::{ChannelSource, NodeKind, RigConfig, SeatPreset, TestConfig};
use sled_model::{Harness, Readings, Scenario, SeatParams};
use sled_units::Dimension;
use sled_units::constants::{INCH_M, STANDARD_GRAVITY_MPS2 as G};

use crate::Error;
use crate::channels::{Pick, pick, source_of};
use crate::plant::PlantParams;
use crate::rng::Rng;
use crate::sensor::SensorParams;
use sled_protocol::secoc::RigKey;

/// The sled node's own limits and timing.
#[derive(Debug, Clone, PartialEq)]
pub struct SledParams {
    /// Control period (SLED_Motion), s.
    pub tick_s: f64,
    /// `SLED_Status` period (the rig's sled-node heartbeat), s.
    pub status_period_s: f64,
    /// Host heartbeat timeout, s.
    pub watchdog_s: f64,
    pub over_speed_mps: f64,
    pub over_travel_m: f64,
    pub setpoint_tolerance_mps2: f64,
    pub setpoint_timeout_s: f64,
    pub profile_timeout_s: f64,
    /// The node's own limit on the arm window, s.
    pub arm_window_limit_s: u8,
    /// The mass the node converts acceleration demands with, kg.
    pub nominal_mass_kg: f64,
    /// Full thrust, N.
    pub max_thrust_n: f64,
    /// Braking used after the profile ends, m/s².
    pub braking_decel_mps2: f64,
    pub accel_noise_mps2: f64,
    /// Self-test time in Init after boot, s.
    pub init_s: f64,
    /// The rig key HOST_Arm and HOST_Fire must be signed with.
    pub key: RigKey,
    /// Where the node's challenges and sessions come from: `None` (always,
    /// outside tests) the OS random source; `Some(seed)` a seeded stream,
    /// only for a test that asks for repeatable values. No rig file or
    /// command line sets it.
    pub arming_seed: Option<u64>,
}

/// One DAQ input that a channel uses.
#[derive(Debug, Clone, PartialEq)]
pub struct InputSetup {
    pub channel: String,
    pub unit: String,
    pub source: OutputSource,
    pub pick: Pick,
    pub sensor: SensorParams,
}

/// One DAQ node.
#[derive(Debug, Clone, PartialEq)]
pub struct DaqSetup {
    /// Its name in the rig file.
    pub name: String,
    pub layout: DaqLayout,
    /// Base steps per sample.
    pub decimation: u32,
    /// By input; `None` for an input no channel uses (it reads noise).
    pub inputs: Vec<Option<InputSetup>>,
}

/// A perturbed seat parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Perturbed {
    pub code: &'static str,
    pub preset_value: f64,
    pub value: f64,
}

/// The seat and dummy on the sled.
#[derive(Debug, Clone, PartialEq)]
pub struct SeatSetup {
    pub preset: String,
    pub params: SeatParams,
    pub scenario: Scenario,
    pub perturbed: Vec<Perturbed>,
    /// The model's readings of Eqs. 21–22 (drawn with an uncertain seat).
    pub readings: Readings,
    /// Feed the brake's deceleration to the model too (default false: the
    /// report's model has no rebound; with the 8 g brake fed to it the
    /// head acceleration of the standard shot reaches 456 G, 106 G without).
    pub drive_braking: bool,
}

/// Everything the rig runs with.
#[derive(Debug, Clone, PartialEq)]
pub struct MockConfig {
    pub rig_name: String,
    /// The bus the rig joins.
    pub bus: String,
    pub seed: u64,
    /// Plant and sensor step rate, Hz.
    pub base_rate_hz: f64,
    /// Base steps per control tick.
    pub substeps: u32,
    pub plant: PlantParams,
    pub sled: SledParams,
    /// The sled node's name in the rig file.
    pub sled_node: String,
    pub clock_drift: f64,
    pub sync_jitter_s: f64,
    pub seat: SeatSetup,
    pub daqs: Vec<DaqSetup>,
    pub faults: Vec<FaultSpec>,
}

/// The seat and scenario of a test definition (`sledctl mock-rig --test`).
#[derive(Debug, Clone, PartialEq)]
pub struct TestSeat {
    pub preset: SeatPreset,
    pub test: TestConfig,
}

/// What the command line changes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    pub seed: Option<u64>,
    pub bus: Option<String>,
    /// Added to the rig file's faults (already resolved against the rig).
    pub faults: Vec<FaultSpec>,
    pub test_seat: Option<TestSeat>,
}

const DEFAULT_PERTURB: [(&str, f64); 7] = [
    ("CAB1", 0.10),
    ("CAC1", 0.10),
    ("XSE", 0.10),
    ("U", 0.10),
    ("CAX2", 0.20),
    ("W1", 0.03),
    ("W6", 0.03),
];

fn rate_divides(base: f64, rate: f64) -> bool {
    let n = base / rate;
    (n - n.round()).abs() < 1e-9 && n >= 1.0
}

impl MockConfig {
    /// Resolves the rig's mock configuration. `rig_dir` is where a seat
    /// preset file named in `[mock.seat]` is looked for.
    pub fn resolve(rig: &RigConfig, rig_dir: &Path, ov: &Overrides) -> Result<MockConfig, Error> {
        let m = rig.mock.clone().unwrap_or_default();
        let s = &rig.sled;
        let seed = ov.seed.or(m.seed).unwrap_or(1);
        let sled_node = rig
            .node_of_kind(NodeKind::Sled)
            .ok_or_else(|| Error::Config("the rig has no sled node".into()))?;
        let tick_hz = sled_node.sample_rate_hz.unwrap_or(rig.control.rate_hz);
        let p = &m.plant;
        let payload = p.payload_mass_kg.unwrap_or(s.payload_mass_kg);
        let mass = s.carriage_mass_kg + payload;
        let nominal_mass = s.carriage_mass_kg + s.payload_mass_kg;
        let max_thrust = s
            .max_thrust_n
            .unwrap_or(1.25 * nominal_mass * s.max_accel_mps2);
        let plant = PlantParams {
            moving_mass_kg: mass,
            max_thrust_n: max_thrust,
            thrust_efficiency: p.thrust_efficiency.unwrap_or(0.93),
            valve_delay_s: p.valve_delay_s.unwrap_or(0.002),
            valve_frequency_hz: p
                .valve_frequency_hz
                .or(s.actuator_bandwidth_hz)
                .unwrap_or(100.0),
            valve_damping: p.valve_damping.unwrap_or(0.7),
            coulomb_friction: p.coulomb_friction.unwrap_or(0.02),
            viscous_n_s_per_m: p.viscous_friction_n_s_per_m.unwrap_or(60.0),
            brake_capacity_n: mass * p.brake_capacity_mps2.unwrap_or(1.25 * s.braking_decel_mps2),
            brake_time_constant_s: p.brake_time_constant_s.unwrap_or(0.015),
            stroke_m: p.stroke_m.unwrap_or(s.stroke_m),
            end_stop_stiffness_n_per_m: p.end_stop_stiffness_n_per_m.unwrap_or(1e6),
            end_stop_damping_n_s_per_m: p.end_stop_damping_n_s_per_m.unwrap_or(3e4),
        };
        let host_timeout = rig
            .node_of_kind(NodeKind::Host)
            .map_or(0.05, |h| h.heartbeat_timeout_s);
        let margin = if s.stroke_margin_m > 0.0 {
            s.stroke_margin_m
        } else {
            0.01 * s.stroke_m
        };
        let sled = SledParams {
            tick_s: 1.0 / tick_hz,
            status_period_s: sled_node.heartbeat_period_s,
            watchdog_s: m.sled.watchdog_s.unwrap_or(host_timeout),
            over_speed_mps: m.sled.over_speed_mps.unwrap_or(1.05 * s.max_velocity_mps),
            over_travel_m: m.sled.over_travel_m.unwrap_or(s.stroke_m - margin),
            setpoint_tolerance_mps2: m.sled.setpoint_tolerance_mps2.unwrap_or(5.0 * G),
            setpoint_timeout_s: m.sled.setpoint_timeout_s.unwrap_or(3.0 / tick_hz),
            profile_timeout_s: m.sled.profile_timeout_s.unwrap_or(0.5),
            arm_window_limit_s: rig.control.arm_window_s.round().clamp(1.0, 60.0) as u8,
            nominal_mass_kg: nominal_mass,
            max_thrust_n: max_thrust,
            braking_decel_mps2: s.braking_decel_mps2,
            accel_noise_mps2: p.accel_noise_mps2.unwrap_or(0.05),
            init_s: 0.1,
            // The same key the host reads: a bad key file stops the rig
            // before it joins the bus.
            key: sled_config::key::key_for_interface(
                rig,
                ov.bus.as_deref().unwrap_or(&rig.can.interface),
            )
            .map_err(|e| Error::Config(e.to_string()))?,
            arming_seed: None,
        };

        // DAQ nodes: the protocol's layout, and the rate everything steps at.
        let mut layouts = Vec::new();
        for n in rig.nodes.iter().filter(|n| n.kind == NodeKind::Daq) {
            let l = sled_config::protocol::daq_layout_for(&n.name).ok_or_else(|| {
                Error::Config(format!(
                    "DAQ node `{}` is not a DAQ node of the protocol",
                    n.name
                ))
            })?;
            layouts.push((n.name.clone(), l));
        }
        let base_rate = layouts
            .iter()
            .map(|(_, l)| l.sample_rate_hz)
            .fold(tick_hz, f64::max);
        for (name, l) in &layouts {
            if !rate_divides(base_rate, l.sample_rate_hz) {
                return Err(Error::Config(format!(
                    "DAQ node `{name}` samples at {} Hz, which does not divide the rig's step rate {base_rate} Hz",
                    l.sample_rate_hz
                )));
            }
        }
        if !rate_divides(base_rate, tick_hz) {
            return Err(Error::Config(format!(
                "the sled node's rate {tick_hz} Hz does not divide the step rate {base_rate} Hz"
            )));
        }
        let mut daqs = Vec::new();
        for (name, l) in layouts {
            let mut inputs: Vec<Option<InputSetup>> = vec![None; l.inputs];
            for ch in rig.channels.iter().filter(|c| c.node == name) {
                let ChannelSource::DaqInput(i) = ch.source else {
                    continue;
                };
                let over = m.channels.get(&ch.name);
                let source = source_of(ch, over.and_then(|o| o.source))?;
                let pick = pick(ch, &source)?;
                let sensor = sensor_params(
                    seed,
                    &ch.name,
                    ch.full_scale,
                    ch.dimension,
                    &m.sensors,
                    over.map(|o| &o.sensor),
                );
                if let Some(slot) = inputs.get_mut(usize::from(i)) {
                    *slot = Some(InputSetup {
                        channel: ch.name.clone(),
                        unit: ch.unit.clone(),
                        source,
                        pick,
                        sensor,
                    });
                }
            }
            daqs.push(DaqSetup {
                decimation: (base_rate / l.sample_rate_hz).round() as u32,
                name,
                layout: l,
                inputs,
            });
        }

        let seat = seat_setup(&m, rig_dir, seed, ov.test_seat.as_ref())?;
        let mut faults = m.faults.clone();
        faults.extend(ov.faults.iter().cloned());
        Ok(MockConfig {
            rig_name: rig.name.clone(),
            bus: ov.bus.clone().unwrap_or_else(|| rig.can.interface.clone()),
            seed,
            base_rate_hz: base_rate,
            substeps: (base_rate / tick_hz).round() as u32,
            plant,
            sled,
            sled_node: sled_node.name.clone(),
            clock_drift: m.clocks.drift.unwrap_or(50e-6),
            sync_jitter_s: m.clocks.sync_jitter_s.unwrap_or(2e-6),
            seat,
            daqs,
            faults,
        })
    }

    /// Base step, s.
    pub fn base_dt_s(&self) -> f64 {
        1.0 / self.base_rate_hz
    }
}

fn sensor_params(
    seed: u64,
    channel: &str,
    full_scale: f64,
    dim: Dimension,
    all: &SensorSection,
    own: Option<&SensorSection>,
) -> SensorParams {
    let get = |f: fn(&SensorSection) -> Option<f64>| own.and_then(f).or_else(|| f(all));
    let noise = get(|s| s.noise_fraction).unwrap_or(0.0005);
    let offset = get(|s| s.offset_fraction).unwrap_or(0.01);
    let bits = own.and_then(|s| s.adc_bits).or(all.adc_bits).unwrap_or(16);
    let is_load = dim == Dimension::FORCE;
    let f = get(|s| s.ringing_frequency_hz).or(is_load.then_some(400.0));
    let z = get(|s| s.ringing_damping).unwrap_or(0.03);
    let mut rng = Rng::derive(seed, &format!("offset:{channel}"));
    SensorParams {
        full_scale,
        noise_rms: noise * full_scale,
        offset: rng.symmetric(offset * full_scale),
        adc_bits: bits,
        ringing: f.map(|f| (f, z)),
    }
}

fn seat_setup(
    m: &MockSection,
    rig_dir: &Path,
    seed: u64,
    test: Option<&TestSeat>,
) -> Result<SeatSetup, Error> {
    let sec = &m.seat;
    let (preset, mut scenario) = match test {
        Some(ts) => {
            let preset = ts.test.seat_with_overrides(&ts.preset);
            (preset, ts.test.scenario())
        }
        None => {
            let name = sec.preset.clone().unwrap_or_else(|| "B".into());
            let preset = if name.trim().len() == 1 {
                sled_config::builtin::seat_preset(&name)
                    .map_err(|e| Error::Config(e.to_string()))?
            } else {
                sled_config::load::load_seat(&rig_dir.join(&name))
                    .map_err(|e| Error::Config(e.to_string()))?
            };
            (preset, Scenario::default())
        }
    };
    // A test definition's seat and scenario replace [mock.seat]'s; only the
    // rig's perturbation applies to both.
    let own = test.is_none();
    if let Some(ll) = sec.load_limiter.filter(|_| own) {
        scenario.load_limiter = ll.model();
    }
    if let Some(q) = sec.quo.filter(|_| own) {
        scenario.quo = q;
    }
    if let Some(b) = sec.belt_slack_m.filter(|_| own) {
        scenario.belt_slack_in = b / INCH_M;
    }
    match sec.harness.filter(|_| own) {
        Some(true) => {
            scenario.harness = Some(Harness {
                slack_in: sec.harness_slack_m.unwrap_or(0.0) / INCH_M,
            })
        }
        Some(false) => scenario.harness = None,
        None => {}
    }
    let mut values: BTreeMap<&'static str, f64> = if own {
        preset.with_overrides(&sec.overrides).values
    } else {
        preset.values.clone()
    };
    // In code order, whether from the file or the defaults. A seat drawn
    // from the corridor's distributions replaces the perturbation (the
    // file's and the default), so its spread is exactly the one the
    // corridor assumes.
    let uncertain = sec.uncertain.unwrap_or(false);
    let perturb: BTreeMap<&'static str, f64> = if uncertain {
        BTreeMap::new()
    } else if sec.perturb.is_empty() {
        DEFAULT_PERTURB.into_iter().collect()
    } else {
        sec.perturb.clone()
    };
    let mut perturbed = Vec::new();
    for (code, h) in perturb {
        let Some(v) = values.get_mut(code) else {
            continue;
        };
        let mut rng = Rng::derive(seed, &format!("perturb:{code}"));
        let new = *v * (1.0 + rng.symmetric(h));
        perturbed.push(Perturbed {
            code,
            preset_value: *v,
            value: new,
        });
        *v = new;
    }
    let mut params = SeatParams::from_codes(values.iter().map(|(k, v)| (*k, *v)))
        .map_err(|e| Error::Config(format!("the mock rig's seat: {e}")))?;
    let mut readings = Readings::default();
    if uncertain {
        // One draw per reading, each from its own labelled stream of the
        // seed, so adding a reading does not change the others' draws.
        let spec = sled_config::uncertainty::default_spec(&params, &scenario);
        let drawn: Vec<f64> = spec
            .inputs
            .iter()
            .map(|i| {
                let mut rng = Rng::derive(seed, &format!("uncertain:{}", i.reading.name()));
                sled_config::uncertainty::quantile(&i.distribution, rng.uniform())
            })
            .collect();
        let (p, r) = sled_config::uncertainty::apply(&params, &spec.inputs, &drawn)
            .map_err(|e| Error::Config(format!("the mock rig's uncertain seat: {e}")))?;
        for (i, x) in spec.inputs.iter().zip(&drawn) {
            let code = i.reading.name();
            perturbed.push(Perturbed {
                code,
                preset_value: params.code(code).unwrap_or(0.0),
                value: *x,
            });
        }
        params = p;
        readings = r;
    }
    Ok(SeatSetup {
        preset: preset.name.clone(),
        params,
        scenario,
        perturbed,
        readings,
        drive_braking: sec.drive_braking.unwrap_or(false),
    })
}
