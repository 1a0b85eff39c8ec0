//! Measurement channels of a rig: where each comes from, its unit,
//! calibration, range, SAE J211 channel frequency class, optional ISO-MME
//! code, the simulator output it is compared with, and the serial of its
//! sensor (`sensor = "LC-20417"`, checked against the rig's sensor file by
//! crate::sensor::resolve).

use std::collections::BTreeMap;

use sled_units::{Dimension, Expected, Unit};

use crate::walk::{Ctx, Located, Table, quote_list};

/// The simulator outputs a measured channel can be compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SimOutput {
    /// Seat displacement (load-limiter stroke).
    SeatDisplacement,
    /// Seat-belt load.
    BeltLoad,
    /// Vertical load on the front legs.
    FrontLegVertical,
    /// Vertical load on the rear legs.
    RearLegVertical,
    /// Horizontal (fore-aft) seat load.
    HorizontalSeat,
    /// Pelvis displacement relative to the seat.
    PelvisDisplacement,
    /// Pelvis fore-aft deceleration.
    PelvisDecel,
    /// Head velocity.
    HeadVelocity,
    /// Shoulder-harness load.
    HarnessLoad,
    /// Seat-belt stretch.
    BeltStretch,
}

impl SimOutput {
    /// All of them, in the order the names are listed.
    pub const ALL: [SimOutput; 10] = [
        SimOutput::SeatDisplacement,
        SimOutput::BeltLoad,
        SimOutput::FrontLegVertical,
        SimOutput::RearLegVertical,
        SimOutput::HorizontalSeat,
        SimOutput::PelvisDisplacement,
        SimOutput::PelvisDecel,
        SimOutput::HeadVelocity,
        SimOutput::HarnessLoad,
        SimOutput::BeltStretch,
    ];

    /// The name used in files (`belt_load`).
    pub fn name(self) -> &'static str {
        match self {
            SimOutput::SeatDisplacement => "seat_displacement",
            SimOutput::BeltLoad => "belt_load",
            SimOutput::FrontLegVertical => "front_leg_vertical",
            SimOutput::RearLegVertical => "rear_leg_vertical",
            SimOutput::HorizontalSeat => "horizontal_seat",
            SimOutput::PelvisDisplacement => "pelvis_displacement",
            SimOutput::PelvisDecel => "pelvis_decel",
            SimOutput::HeadVelocity => "head_velocity",
            SimOutput::HarnessLoad => "harness_load",
            SimOutput::BeltStretch => "belt_stretch",
        }
    }

    /// Parses a name.
    pub fn from_name(s: &str) -> Option<SimOutput> {
        SimOutput::ALL.into_iter().find(|o| o.name() == s)
    }

    /// All names.
    pub fn names() -> Vec<&'static str> {
        SimOutput::ALL.iter().map(|o| o.name()).collect()
    }

    /// The output's dimension.
    pub fn dimension(self) -> Dimension {
        match self {
            SimOutput::SeatDisplacement
            | SimOutput::PelvisDisplacement
            | SimOutput::BeltStretch => Dimension::LENGTH,
            SimOutput::BeltLoad
            | SimOutput::FrontLegVertical
            | SimOutput::RearLegVertical
            | SimOutput::HorizontalSeat
            | SimOutput::HarnessLoad => Dimension::FORCE,
            SimOutput::PelvisDecel => Dimension::ACCELERATION,
            SimOutput::HeadVelocity => Dimension::VELOCITY,
        }
    }
}

/// SAE J211-1 / ISO 6487 channel frequency class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Cfc {
    /// CFC 60 (sled acceleration for integration, belt and seat loads).
    C60,
    /// CFC 180.
    C180,
    /// CFC 600.
    C600,
    /// CFC 1000 (head and pelvis acceleration).
    C1000,
}

impl Cfc {
    /// The class number (60, 180, 600, 1000).
    pub fn class(self) -> u32 {
        match self {
            Cfc::C60 => 60,
            Cfc::C180 => 180,
            Cfc::C600 => 600,
            Cfc::C1000 => 1000,
        }
    }

    /// From the class number.
    pub fn from_class(n: i64) -> Option<Cfc> {
        match n {
            60 => Some(Cfc::C60),
            180 => Some(Cfc::C180),
            600 => Some(Cfc::C600),
            1000 => Some(Cfc::C1000),
            _ => None,
        }
    }

    /// The lowest sample rate this project accepts for the class: 10 × the
    /// class number in Hz (so CFC 1000 needs 10 kHz or more).
    pub fn min_sample_rate_hz(self) -> f64 {
        10.0 * f64::from(self.class())
    }
}

/// A signal the sled controller node reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SledSignal {
    /// Sled acceleration.
    Accel,
    /// Sled velocity.
    Velocity,
    /// Sled position on the track.
    Position,
}

impl SledSignal {
    /// Name in files.
    pub fn name(self) -> &'static str {
        match self {
            SledSignal::Accel => "accel",
            SledSignal::Velocity => "velocity",
            SledSignal::Position => "position",
        }
    }

    /// Dimension of the signal.
    pub fn dimension(self) -> Dimension {
        match self {
            SledSignal::Accel => Dimension::ACCELERATION,
            SledSignal::Velocity => Dimension::VELOCITY,
            SledSignal::Position => Dimension::LENGTH,
        }
    }
}

/// Where a channel's samples come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelSource {
    /// Input `n` (0-based) of a DAQ node's sample block.
    DaqInput(u16),
    /// A signal of the sled node.
    Sled(SledSignal),
}

/// Electrical calibration of a DAQ input: the input's voltage is
/// `offset_v + sensitivity_v_per_unit × value` (value in the channel unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Volts per channel unit (`0.2 mV/lbf` → 0.0002).
    pub sensitivity_v_per_unit: f64,
    /// Zero offset, V.
    pub offset_v: f64,
}

impl Calibration {
    /// The channel value of a voltage.
    pub fn value_of(&self, volts: f64) -> f64 {
        (volts - self.offset_v) / self.sensitivity_v_per_unit
    }
}

/// One measurement channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelConfig {
    /// Unique name.
    pub name: String,
    /// The node it comes from.
    pub node: String,
    /// The input or signal.
    pub source: ChannelSource,
    /// The unit values are expressed in (`lbf`, `g`, `m/s`).
    pub unit: String,
    /// The unit's dimension.
    pub dimension: Dimension,
    /// Calibration of a DAQ input (None for sled signals, which arrive in
    /// physical units).
    pub calibration: Option<Calibration>,
    /// Full scale (sensor range), in `unit`.
    pub full_scale: f64,
    /// Channel frequency class.
    pub cfc: Cfc,
    /// ISO-MME channel code for export.
    pub iso_mme: Option<String>,
    /// The simulator output it is compared with.
    pub sim: Option<SimOutput>,
    /// Sample rate, Hz (the node's).
    pub sample_rate_hz: f64,
    /// The serial of the sensor on it, in the rig's sensor file (crate::sensor).
    pub sensor: Option<String>,
}

/// What the channel parser needs to know about nodes.
pub(crate) struct NodeInfo {
    pub kind: crate::rig::NodeKind,
    pub inputs: Option<u16>,
    pub sample_rate_hz: f64,
}

const SLED_SIGNALS: [&str; 3] = ["accel", "velocity", "position"];

pub(crate) fn parse_channel(
    mut t: Table<'_, '_>,
    ctx: &mut Ctx<'_>,
    nodes: &BTreeMap<String, NodeInfo>,
) -> Option<ChannelConfig> {
    use crate::rig::NodeKind;
    let name = t.string(ctx, "name");
    let node = t.string(ctx, "node");
    let unit_text = t.string(ctx, "unit");
    let input = t.opt_integer(ctx, "input", 0, 4095);
    let signal = t.opt_choice(ctx, "signal", &SLED_SIGNALS);
    let sim_names = SimOutput::names();
    let sim = t.opt_choice(ctx, "sim", &sim_names);
    let cfc_raw = t.integer(ctx, "cfc", 1, 100_000);
    let iso = t.opt_string(ctx, "iso_mme");
    let sensor = t.opt_string(ctx, "sensor");

    if let Some(n) = &name
        && (n.value.is_empty()
            || !n
                .value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'))
    {
        ctx.error(
            &n.span,
            &t.field("name"),
            format!(
                "`{}` is not a channel name: use letters, digits, `_` and `-`",
                n.value
            ),
        );
    }

    // The unit decides how full scale and sensitivity are read.
    let unit = unit_text
        .as_ref()
        .and_then(|u| match Unit::parse(&u.value) {
            Ok(unit) => Some(unit),
            Err(e) => {
                ctx.error(&u.span, &t.field("unit"), e.to_string());
                None
            }
        });
    let full_scale = match &unit {
        Some(u) => {
            let exp = Expected::unit_like(u.text()).ok()?;
            t.quantity(ctx, "full_scale", &exp).map(|q| Located {
                value: u.from_si(q.value),
                span: q.span,
            })
        }
        None => {
            let _ = t.lookup("full_scale");
            None
        }
    };
    if let Some(fs) = &full_scale
        && fs.value <= 0.0
    {
        ctx.error(&fs.span, &t.field("full_scale"), "full scale must be > 0");
    }

    let cfc = cfc_raw.as_ref().and_then(|c| {
        let v = Cfc::from_class(c.value);
        if v.is_none() {
            ctx.error(
                &c.span,
                &t.field("cfc"),
                format!(
                    "{} is not an SAE J211 channel frequency class: expected 60, 180, 600 or 1000",
                    c.value
                ),
            );
        }
        v
    });

    if let Some(code) = &iso {
        let ok = code.value.chars().count() == 16
            && code
                .value
                .chars()
                .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '?');
        if !ok {
            ctx.error(&code.span, &t.field("iso_mme"), format!("`{}` is not an ISO-MME channel code: expected 16 characters of A-Z, 0-9 or `?`", code.value));
        }
    }

    // Node, input/signal and calibration.
    let info = node.as_ref().and_then(|n| {
        let i = nodes.get(&n.value);
        if i.is_none() {
            let mut names: Vec<&str> = nodes.keys().map(String::as_str).collect();
            names.sort_unstable();
            ctx.error(
                &n.span,
                &t.field("node"),
                format!(
                    "no node `{}` in [nodes]: expected one of {}",
                    n.value,
                    quote_list(&names)
                ),
            );
        }
        i
    });
    let mut source = None;
    let mut calibration = None;
    let volts = Expected::dim(Dimension::VOLTAGE);
    match info.map(|i| (i.kind, i.inputs)) {
        Some((NodeKind::Daq, inputs)) => {
            if let Some(s) = &signal {
                ctx.error(
                    &s.span,
                    &t.field("signal"),
                    "`signal` names a sled-node signal; a DAQ channel gives its `input` instead",
                );
            }
            match &input {
                Some(i) => {
                    let n_inputs = inputs.unwrap_or(0);
                    if i.value >= i64::from(n_inputs) {
                        ctx.error(&i.span, &t.field("input"), format!("input {} does not exist: node `{}` has {n_inputs} inputs (0 to {})", i.value, node.as_ref().map_or("", |n| n.value.as_str()), n_inputs.saturating_sub(1)));
                    } else {
                        source = Some(ChannelSource::DaqInput(i.value as u16));
                    }
                }
                None => {
                    let span = t.span();
                    ctx.error(&span, &t.field("input"), "missing field `input`: a DAQ channel needs the input index on its node's sample block (0-based)");
                }
            }
            if let Some(u) = &unit {
                let sens_dim = Dimension::VOLTAGE / u.dimension();
                let exp = Expected::described(
                    sens_dim,
                    format!(
                        "a sensitivity in volts per {} (e.g. `0.2 mV/{}`)",
                        u.text(),
                        u.text()
                    ),
                    format!("mV/{}", u.text()),
                );
                let sens = t.quantity(ctx, "sensitivity", &exp);
                let offset = t.quantity_or(ctx, "offset", &volts, 0.0);
                if let Some(s) = &sens
                    && s.value == 0.0
                {
                    ctx.error(
                        &s.span,
                        &t.field("sensitivity"),
                        "sensitivity must not be zero",
                    );
                }
                if let (Some(s), Some(o)) = (sens, offset) {
                    calibration = Some(Calibration {
                        // V per SI unit → V per channel unit.
                        sensitivity_v_per_unit: s.value * u.scale(),
                        offset_v: o.value,
                    });
                }
            } else {
                let _ = (t.lookup("sensitivity"), t.lookup("offset"));
            }
        }
        Some((NodeKind::Sled, _)) => {
            if let Some(i) = &input {
                ctx.error(&i.span, &t.field("input"), "`input` is for DAQ nodes; a sled-node channel names its `signal` (accel, velocity or position)");
            }
            for key in ["sensitivity", "offset"] {
                if t.has(key) {
                    let span = t.span_of(key);
                    ctx.error(
                        &span,
                        &t.field(key),
                        "the sled node reports physical values; calibration is for DAQ inputs",
                    );
                }
            }
            match &signal {
                Some(s) => {
                    let sig = match s.value.as_str() {
                        "accel" => SledSignal::Accel,
                        "velocity" => SledSignal::Velocity,
                        _ => SledSignal::Position,
                    };
                    if let (Some(u), Some(ut)) = (&unit, &unit_text)
                        && u.dimension() != sig.dimension()
                    {
                        ctx.error(
                            &ut.span,
                            &t.field("unit"),
                            format!(
                                "signal `{}` is {}, but `{}` is {}",
                                sig.name(),
                                sig.dimension().describe(),
                                u.text(),
                                u.dimension().describe()
                            ),
                        );
                    }
                    source = Some(ChannelSource::Sled(sig));
                }
                None => {
                    let span = t.span();
                    ctx.error(&span, &t.field("signal"), "missing field `signal`: a sled-node channel names `accel`, `velocity` or `position`");
                }
            }
        }
        Some((NodeKind::Host, _)) => {
            if let Some(n) = &node {
                ctx.error(
                    &n.span,
                    &t.field("node"),
                    format!(
                        "`{}` is the host: channels come from the sled node or DAQ nodes",
                        n.value
                    ),
                );
            }
            let _ = (t.lookup("sensitivity"), t.lookup("offset"));
        }
        None => {
            let _ = (t.lookup("sensitivity"), t.lookup("offset"));
        }
    }

    // The simulated output must be the same kind of quantity.
    let sim_out = sim.as_ref().and_then(|s| SimOutput::from_name(&s.value));
    if let (Some(o), Some(u), Some(s)) = (sim_out, &unit, &sim)
        && o.dimension() != u.dimension()
    {
        ctx.error(
            &s.span,
            &t.field("sim"),
            format!(
                "`{}` is {}, but the channel's unit `{}` is {}",
                o.name(),
                o.dimension().describe(),
                u.text(),
                u.dimension().describe()
            ),
        );
    }

    // CFC and sampling: SAE J211 classes need sampling well above the class.
    let rate = info.map(|i| i.sample_rate_hz);
    if let (Some(c), Some(r), Some(raw)) = (cfc, rate, &cfc_raw)
        && r < c.min_sample_rate_hz()
    {
        ctx.error(&raw.span, &t.field("cfc"), format!("CFC {} needs sampling at {} Hz or more (10 × the class), but node `{}` samples at {} Hz", c.class(), c.min_sample_rate_hz(), node.as_ref().map_or("", |n| n.value.as_str()), r));
    }
    t.finish(ctx);
    Some(ChannelConfig {
        name: name?.value,
        node: node?.value,
        source: source?,
        unit: unit_text?.value,
        dimension: unit?.dimension(),
        calibration,
        full_scale: full_scale?.value,
        cfc: cfc?,
        iso_mme: iso.map(|i| i.value),
        sim: sim_out,
        sample_rate_hz: rate?,
        sensor: sensor.map(|s| s.value),
    })
}
