//! Reading a rig file: one reader per section (`[can]`, `[control]`, `[acceptance]`,
//! `[security]`, `[record]`, `[nodes.X]`, `[sled]`) and [`parse`], which reads the root,
//! the channels and the `[mock]` section and checks the nodes and channels against each
//! other. Every problem goes to the [`Ctx`], located.

use std::collections::BTreeMap;

use sled_units::{Dimension, Expected};

use super::{
    CanConfig, CanMode, ControlConfig, DEFAULT_MAX_MISSING_PCT, DataAcceptance, KeySource,
    NodeConfig, NodeKind, RecordSection, RigConfig, SledConfig, Transport,
};
use crate::channel::{ChannelConfig, NodeInfo, parse_channel};
use crate::mock;
use crate::walk::{Ctx, Located, Table, check_nonneg, check_positive, check_range};

fn e(dim: Dimension) -> Expected {
    Expected::dim(dim)
}

fn parse_can(mut t: Table<'_, '_>, ctx: &mut Ctx<'_>) -> Option<CanConfig> {
    let interface = t.string(ctx, "interface");
    let mode = t.choice(ctx, "mode", &["classic", "fd"]);
    let rate = e(Dimension::DATA_RATE);
    let bitrate = t.quantity(ctx, "bitrate", &rate);
    let data = t.opt_quantity(ctx, "data_bitrate", &rate);
    let transport = interface.as_ref().and_then(|i| {
        let s = i.value.as_str();
        if let Some(name) = s.strip_prefix("vbus:") {
            if !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
                return Some(Transport::VirtualBus { name: name.to_string() });
            }
            ctx.error(&i.span, &t.field("interface"), format!("`{s}`: a virtual bus is `vbus:NAME` with NAME of letters, digits, `_` and `-`"));
            return None;
        }
        if !s.is_empty() && s.len() <= 15 && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.') {
            return Some(Transport::SocketCan { interface: s.to_string() });
        }
        ctx.error(&i.span, &t.field("interface"), format!("`{s}` is not a CAN interface: expected a SocketCAN name of at most 15 characters (`can0`, `vcan0`) or `vbus:NAME`"));
        None
    });
    if let Some(b) = &bitrate {
        check_range(
            ctx,
            &t.field("bitrate"),
            b,
            10e3,
            1e6,
            "kbit/s",
            "CAN nominal bitrates run from 10 kbit/s to 1 Mbit/s",
        );
    }
    let mode_v = mode.as_ref().map(|m| {
        if m.value == "fd" {
            CanMode::Fd
        } else {
            CanMode::Classic
        }
    });
    match (mode_v, &data) {
        (Some(CanMode::Fd), None) => {
            let span = mode.as_ref().map_or(t.span(), |m| m.span.clone());
            ctx.error(&span, &t.field("data_bitrate"), "missing field `data_bitrate`: mode = \"fd\" needs the data-phase bitrate (e.g. `data_bitrate = \"5 Mbit/s\"`)");
        }
        (Some(CanMode::Classic), Some(d)) => {
            ctx.error(&d.span, &t.field("data_bitrate"), "contradicts mode = \"classic\": only CAN FD has a data-phase bitrate (set mode = \"fd\" or remove data_bitrate)");
        }
        (Some(CanMode::Fd), Some(d)) => {
            if check_range(
                ctx,
                &t.field("data_bitrate"),
                d,
                10e3,
                8e6,
                "Mbit/s",
                "CAN FD data phases run up to 8 Mbit/s",
            ) && let Some(b) = &bitrate
                && d.value < b.value
            {
                ctx.error(&d.span, &t.field("data_bitrate"), format!("the data phase ({} Mbit/s) must not be slower than the nominal bitrate ({} Mbit/s)", d.value / 1e6, b.value / 1e6));
            }
        }
        _ => {}
    }
    t.finish(ctx);
    Some(CanConfig {
        interface: interface?.value,
        transport: transport?,
        mode: mode_v?,
        bitrate_bps: bitrate?.value,
        data_bitrate_bps: data.map(|d| d.value),
    })
}

fn parse_record(t: Option<Table<'_, '_>>, ctx: &mut Ctx<'_>) -> RecordSection {
    let Some(mut t) = t else {
        return RecordSection::default();
    };
    let dir = t.opt_string(ctx, "fallback_dir");
    if let Some(d) = &dir {
        let v = d.value.as_str();
        if !(v.starts_with('/') || v.starts_with("~/")) {
            ctx.error(
                &d.span,
                &t.field("fallback_dir"),
                format!(
                    "`{v}` is not an absolute path: write it from `/` (or `~/` for your home), so it does not depend on where sledctl is started"
                ),
            );
        }
    }
    t.finish(ctx);
    RecordSection {
        fallback_dir: dir.map(|d| d.value),
    }
}

fn parse_control(t: Option<Table<'_, '_>>, ctx: &mut Ctx<'_>) -> Option<ControlConfig> {
    let Some(mut t) = t else {
        return Some(ControlConfig {
            rate_hz: 1000.0,
            arm_window_s: 30.0,
            pre_shot_hold_s: 0.5,
            late_tick_s: 1e-3,
            max_late_fraction: 0.01,
        });
    };
    let rate = t.quantity_or(ctx, "rate", &e(Dimension::FREQUENCY), 1000.0);
    let arm = t.quantity_or(ctx, "arm_window", &e(Dimension::TIME), 30.0);
    let hold = t.quantity_or(ctx, "pre_shot_hold", &e(Dimension::TIME), 0.5);
    if let Some(r) = &rate {
        check_range(ctx, &t.field("rate"), r, 10.0, 20e3, "Hz", "");
    }
    if let Some(a) = &arm {
        check_range(ctx, &t.field("arm_window"), a, 1.0, 600.0, "s", "");
    }
    if let Some(h) = &hold {
        check_range(ctx, &t.field("pre_shot_hold"), h, 0.0, 10.0, "s", "");
    }
    let late = t.quantity_or(ctx, "late_tick", &e(Dimension::TIME), 1e-3);
    if let Some(l) = &late {
        check_range(ctx, &t.field("late_tick"), l, 1e-5, 0.1, "s", "");
    }
    let fraction = t.quantity_or(ctx, "max_late_fraction", &e(Dimension::NONE), 0.01);
    if let Some(f) = &fraction {
        check_range(ctx, &t.field("max_late_fraction"), f, 0.0, 1.0, "", "");
    }
    t.finish(ctx);
    Some(ControlConfig {
        rate_hz: rate?.value,
        arm_window_s: arm?.value,
        pre_shot_hold_s: hold?.value,
        late_tick_s: late?.value,
        max_late_fraction: fraction?.value,
    })
}

fn parse_acceptance(t: Option<Table<'_, '_>>, ctx: &mut Ctx<'_>) -> Option<DataAcceptance> {
    let Some(mut t) = t else {
        return Some(DataAcceptance::default());
    };
    let pct = Expected::described(Dimension::NONE, "a share in % (\"0.1 %\")", "0.1 %");
    let limit = |t: &mut Table<'_, '_>, ctx: &mut Ctx<'_>, key: &'static str| {
        // Only with its unit: a bare `0.1` would be a fraction (10 %) to the unit reader
        // but reads as 0.1 % to a person.
        if let Some(v) = t.peek(key)
            && !matches!(v, toml::de::DeValue::String(_))
        {
            let span = t.peek_span(key);
            ctx.error(
                &span,
                &t.field(key),
                "write the limit with its unit, e.g. \"0.1 %\"",
            );
            let _ = t.lookup(key);
            return None;
        }
        let v = t.quantity_or(ctx, key, &pct, DEFAULT_MAX_MISSING_PCT / 100.0)?;
        check_range(
            ctx,
            &t.field(key),
            &v,
            0.0,
            1.0,
            "%",
            "a share of the channel's expected samples",
        )
        .then_some(v.value * 100.0)
    };
    let sled = limit(&mut t, ctx, "max_missing_sled");
    let seat = limit(&mut t, ctx, "max_missing_seat");
    let dummy = limit(&mut t, ctx, "max_missing_dummy");
    t.finish(ctx);
    Some(DataAcceptance {
        max_missing_sled_pct: sled?,
        max_missing_seat_pct: seat?,
        max_missing_dummy_pct: dummy?,
    })
}

/// `[security]`: the rig key. `vbus`: whether the interface is the
/// userspace virtual bus (`None`: the interface itself is in error).
fn parse_security(
    t: Option<Table<'_, '_>>,
    ctx: &mut Ctx<'_>,
    vbus: Option<bool>,
    root_span: std::ops::Range<usize>,
) -> Option<KeySource> {
    let Some(mut t) = t else {
        if vbus == Some(false) {
            ctx.error(&root_span, "security.key_file", "missing: a rig on a SocketCAN interface needs the key it shares with its sled node (`[security] key_file = \"~/.config/sledctl/keys/NAME.key\"`, 32 hex digits, chmod 600; see docs/safety.md)");
            return None;
        }
        return Some(KeySource::Test);
    };
    let file = t.opt_string(ctx, "key_file");
    let key = t.opt_string(ctx, "key");
    let span = t.span();
    t.finish(ctx);
    match (file, key) {
        (Some(f), None) if f.value.trim().is_empty() => {
            ctx.error(
                &f.span,
                "security.key_file",
                "empty: expected the path of the rig's key file",
            );
            None
        }
        (Some(f), None) => Some(KeySource::File(f.value.into())),
        (None, Some(k)) if k.value == "test" => {
            if vbus == Some(false) {
                ctx.error(&k.span, "security.key", "the public test key is accepted on a `vbus:` interface only: anyone can sign with it; give this rig its own key_file");
                return None;
            }
            Some(KeySource::Test)
        }
        (None, Some(k)) => {
            ctx.error(&k.span, "security.key", format!("`{}`: the only key written in a rig file is \"test\" (the public test key of the virtual bus); a real key goes in key_file", k.value));
            None
        }
        (Some(f), Some(_)) => {
            ctx.error(&f.span, "security", "give key_file or key, not both");
            None
        }
        (None, None) => {
            if vbus == Some(false) {
                ctx.error(
                    &span,
                    "security.key_file",
                    "missing: a rig on a SocketCAN interface needs its key file",
                );
                return None;
            }
            Some(KeySource::Test)
        }
    }
}

/// Where a node's id and kind are, for cross-node checks.
struct NodeSpans {
    id: std::ops::Range<usize>,
    kind: std::ops::Range<usize>,
}

fn parse_node(
    name: &Located<String>,
    mut t: Table<'_, '_>,
    ctx: &mut Ctx<'_>,
    control_rate: f64,
) -> Option<(NodeConfig, NodeSpans)> {
    let kind = t.choice(ctx, "kind", &["host", "sled", "daq"]);
    let id = t.integer(ctx, "id", 1, 127);
    let time = e(Dimension::TIME);
    let period = t.quantity(ctx, "heartbeat", &time);
    let timeout = t.opt_quantity(ctx, "heartbeat_timeout", &time);
    let kind_v = kind.as_ref().map(|k| match k.value.as_str() {
        "host" => NodeKind::Host,
        "sled" => NodeKind::Sled,
        _ => NodeKind::Daq,
    });
    if let Some(p) = &period {
        check_range(ctx, &t.field("heartbeat"), p, 1e-3, 10.0, "ms", "");
    }
    if let (Some(p), Some(to)) = (&period, &timeout)
        && to.value <= p.value
    {
        ctx.error(&to.span, &t.field("heartbeat_timeout"), format!("a timeout of {} ms is not longer than the heartbeat period ({} ms): no heartbeat could ever arrive in time", to.value * 1e3, p.value * 1e3));
    }
    let (inputs, rate) = match kind_v {
        Some(NodeKind::Daq) => {
            let inputs = t.integer(ctx, "inputs", 1, 256);
            let rate = t.quantity(ctx, "sample_rate", &e(Dimension::FREQUENCY));
            if let Some(r) = &rate {
                check_range(ctx, &t.field("sample_rate"), r, 10.0, 1e6, "Hz", "");
            }
            (
                inputs.map(|i| Some(i.value as u16)),
                rate.map(|r| Some(r.value)),
            )
        }
        Some(NodeKind::Sled) => {
            if t.has("inputs") {
                let span = t.span_of("inputs");
                ctx.error(&span, &t.field("inputs"), "only DAQ nodes have inputs");
            }
            let rate = t.quantity_or(ctx, "sample_rate", &e(Dimension::FREQUENCY), control_rate);
            (Some(None), rate.map(|r| Some(r.value)))
        }
        Some(NodeKind::Host) => {
            for key in ["inputs", "sample_rate"] {
                if t.has(key) {
                    let span = t.span_of(key);
                    ctx.error(
                        &span,
                        &t.field(key),
                        "the host node has no inputs or sample rate",
                    );
                }
            }
            (Some(None), Some(None))
        }
        None => {
            let _ = (t.lookup("inputs"), t.lookup("sample_rate"));
            (None, None)
        }
    };
    if kind_v == Some(NodeKind::Daq) {
        crate::protocol::check_daq_node(
            &name.value,
            inputs.flatten(),
            rate.flatten(),
            period.as_ref().map(|p| p.value),
            &t,
            ctx,
        );
    }
    t.finish(ctx);
    let period = period?.value;
    let id = id?;
    let kind = kind?;
    Some((
        NodeConfig {
            name: name.value.clone(),
            kind: kind_v?,
            id: id.value as u8,
            heartbeat_period_s: period,
            heartbeat_timeout_s: timeout.map_or(3.0 * period, |t| t.value),
            inputs: inputs?,
            sample_rate_hz: rate?,
        },
        NodeSpans {
            id: id.span,
            kind: kind.span,
        },
    ))
}

fn parse_sled(mut t: Table<'_, '_>, ctx: &mut Ctx<'_>, control_rate: f64) -> Option<SledConfig> {
    let accel = e(Dimension::ACCELERATION);
    let time = e(Dimension::TIME);
    let len = e(Dimension::LENGTH);
    let mass = e(Dimension::MASS);
    let max_accel = t.quantity(ctx, "max_accel", &accel);
    let jerk = t.opt_quantity(ctx, "max_jerk", &e(Dimension::JERK));
    let bw = t.opt_quantity(ctx, "actuator_bandwidth", &e(Dimension::FREQUENCY));
    let vmax = t.quantity(ctx, "max_velocity", &e(Dimension::VELOCITY));
    let stroke = t.quantity(ctx, "stroke", &len);
    let margin = t.quantity_or(ctx, "stroke_margin", &len, 0.0);
    let carriage = t.quantity(ctx, "carriage_mass", &mass);
    let payload = t.quantity(ctx, "payload_mass", &mass);
    let thrust = t.opt_quantity(ctx, "max_thrust", &e(Dimension::FORCE));
    let brake = t.quantity(ctx, "braking_decel", &accel);
    let coast = t.quantity_or(ctx, "coast", &time, 0.1);
    let post = t.quantity_or(ctx, "post_hold", &time, 0.2);
    for (key, v, unit) in [
        ("max_accel", &max_accel, "g"),
        ("max_jerk", &jerk, "g/s"),
        ("actuator_bandwidth", &bw, "Hz"),
        ("max_velocity", &vmax, "m/s"),
        ("stroke", &stroke, "m"),
        ("carriage_mass", &carriage, "kg"),
        ("max_thrust", &thrust, "kN"),
        ("braking_decel", &brake, "g"),
    ] {
        if let Some(v) = v {
            check_positive(ctx, &t.field(key), v, unit);
        }
    }
    for (key, v, unit) in [
        ("stroke_margin", &margin, "m"),
        ("payload_mass", &payload, "kg"),
        ("coast", &coast, "s"),
        ("post_hold", &post, "s"),
    ] {
        if let Some(v) = v {
            check_nonneg(ctx, &t.field(key), v, unit);
        }
    }
    if let (Some(m), Some(s)) = (&margin, &stroke)
        && s.value > 0.0
        && m.value >= s.value
    {
        ctx.error(
            &m.span,
            &t.field("stroke_margin"),
            format!(
                "a margin of {} m leaves nothing of the {} m stroke",
                m.value, s.value
            ),
        );
    }
    if let Some(b) = &bw
        && b.value >= control_rate / 2.0
    {
        ctx.error(&b.span, &t.field("actuator_bandwidth"), format!("{} Hz is not below half the control rate ({} Hz): the control loop could not command it", b.value, control_rate / 2.0));
    }
    t.finish(ctx);
    Some(SledConfig {
        max_accel_mps2: max_accel?.value,
        max_jerk_mps3: jerk.map(|j| j.value),
        actuator_bandwidth_hz: bw.map(|b| b.value),
        max_velocity_mps: vmax?.value,
        stroke_m: stroke?.value,
        stroke_margin_m: margin?.value,
        carriage_mass_kg: carriage?.value,
        payload_mass_kg: payload?.value,
        max_thrust_n: thrust.map(|t| t.value),
        braking_decel_mps2: brake?.value,
        coast_s: coast?.value,
        post_hold_s: post?.value,
    })
}

/// Reads a rig from its root table; every problem goes to `ctx`.
pub(crate) fn parse(mut root: Table<'_, '_>, ctx: &mut Ctx<'_>) -> Option<RigConfig> {
    let (name, description) = match root.table(ctx, "rig") {
        Some(mut t) => {
            let n = t.string(ctx, "name");
            let d = t.opt_string(ctx, "description");
            t.finish(ctx);
            (n, d)
        }
        None => (None, None),
    };
    let can = root.table(ctx, "can").and_then(|t| parse_can(t, ctx));
    let control_table = root.opt_table(ctx, "control");
    let control = parse_control(control_table, ctx);
    let acceptance_table = root.opt_table(ctx, "acceptance");
    let acceptance = parse_acceptance(acceptance_table, ctx);
    let control_rate = control.as_ref().map_or(1000.0, |c| c.rate_hz);

    // Nodes: a table of tables keyed by name.
    let mut nodes = Vec::new();
    let mut node_ok = true;
    let mut infos = BTreeMap::new();
    match root.table(ctx, "nodes") {
        Some(mut nt) => {
            let entries = nt.entries();
            if entries.is_empty() {
                ctx.error(
                    &nt.span(),
                    "nodes",
                    "no nodes: a rig needs a host node and a sled node",
                );
            }
            for (key, v) in entries {
                let path = format!("nodes.{}", key.value);
                let Some(t) = crate::walk::child_table(path.clone(), v) else {
                    ctx.error(
                        &v.span(),
                        &path,
                        "expected a table (`[nodes.NAME]`) with kind, id and heartbeat",
                    );
                    node_ok = false;
                    continue;
                };
                match parse_node(&key, t, ctx, control_rate) {
                    Some((n, spans)) => {
                        infos.insert(
                            n.name.clone(),
                            NodeInfo {
                                kind: n.kind,
                                inputs: n.inputs,
                                sample_rate_hz: n.sample_rate_hz.unwrap_or(control_rate),
                            },
                        );
                        nodes.push((key, n, spans));
                    }
                    None => node_ok = false,
                }
            }
            // Ids unique; one host and one sled.
            for (i, (key, n, spans)) in nodes.iter().enumerate() {
                if let Some((other, _, _)) = nodes[..i].iter().find(|(_, m, _)| m.id == n.id) {
                    ctx.error(
                        &spans.id,
                        &format!("nodes.{}.id", key.value),
                        format!("id {} is already used by node `{}`", n.id, other.value),
                    );
                }
            }
            for (kind, word) in [(NodeKind::Host, "host"), (NodeKind::Sled, "sled")] {
                let of_kind: Vec<_> = nodes.iter().filter(|(_, n, _)| n.kind == kind).collect();
                if node_ok && of_kind.is_empty() {
                    ctx.error(
                        &nt.span(),
                        "nodes",
                        format!(
                            "no {word} node: a rig needs exactly one node with kind = \"{word}\""
                        ),
                    );
                }
                for (key, _, spans) in of_kind.iter().skip(1) {
                    ctx.error(
                        &spans.kind,
                        &format!("nodes.{}.kind", key.value),
                        format!("a second {word} node: a rig has exactly one"),
                    );
                }
            }
            nt.finish(ctx);
        }
        None => node_ok = false,
    }

    let sled = root
        .table(ctx, "sled")
        .and_then(|t| parse_sled(t, ctx, control_rate));

    let mut channels = Vec::new();
    let mut channels_ok = true;
    let tables = root.array_of_tables(ctx, "channel");
    for (i, t) in tables.into_iter().enumerate() {
        let name_span = t.peek_span("name");
        let sim_span = t.peek_span("sim");
        match parse_channel(t, ctx, &infos) {
            Some(c) => channels.push((i, c, name_span, sim_span)),
            None => channels_ok = false,
        }
    }
    // Names unique; each simulated output compared with one channel.
    let mut seen_names: BTreeMap<String, usize> = BTreeMap::new();
    let mut seen_sim: BTreeMap<crate::channel::SimOutput, String> = BTreeMap::new();
    for (i, c, name_span, sim_span) in &channels {
        if let Some(j) = seen_names.insert(c.name.clone(), *i) {
            ctx.error(
                name_span,
                &format!("channel[{i}].name"),
                format!("channel name `{}` is already used by channel[{j}]", c.name),
            );
        }
        if let Some(s) = c.sim
            && let Some(prev) = seen_sim.insert(s, c.name.clone())
        {
            ctx.error(sim_span, &format!("channel[{i}].sim"), format!("`{}` is already compared with channel `{prev}`; each simulated output maps to one channel", s.name()));
        }
    }
    let channels: Vec<ChannelConfig> = channels.into_iter().map(|(_, c, _, _)| c).collect();

    let node_kinds: Vec<(String, NodeKind)> = nodes
        .iter()
        .map(|(_, n, _)| (n.name.clone(), n.kind))
        .collect();
    let mock = root
        .opt_table(ctx, "mock")
        .and_then(|t| mock::parse(t, ctx, &node_kinds, &channels));
    let vbus = can
        .as_ref()
        .map(|c| matches!(c.transport, Transport::VirtualBus { .. }));
    let root_span = root.span();
    let key = parse_security(root.opt_table(ctx, "security"), ctx, vbus, root_span);
    let record_table = root.opt_table(ctx, "record");
    let record = parse_record(record_table, ctx);
    let sensor_file = root.opt_table(ctx, "sensors").and_then(|mut t| {
        let f = t.string(ctx, "file");
        t.finish(ctx);
        f.map(|f| f.value)
    });
    let catalog = crate::catalog::parse(root.opt_table(ctx, "catalog"), ctx);
    root.finish(ctx);
    if !node_ok || !channels_ok {
        return None;
    }
    Some(RigConfig {
        name: name?.value,
        description: description.map(|d| d.value).unwrap_or_default(),
        can: can?,
        control: control?,
        nodes: nodes.into_iter().map(|(_, n, _)| n).collect(),
        sled: sled?,
        channels,
        acceptance: acceptance?,
        mock: if ctx.has_errors() { None } else { mock },
        key: key?,
        record,
        sensor_file,
        sensors: Vec::new(),
        catalog,
    })
}
