//! What the record says besides the data: its id, its bus topic, the
//! signal groups, the metadata written at the start and the end of a shot,
//! the peaks and the summary.

use super::*;

/// A unique record id: `<test>-<UTC yyyymmddThhmmss>` (with `-2`, … if taken).
pub fn record_id(dir: &Path, test_id: &str) -> String {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let days = now / 86_400;
    let secs = now % 86_400;
    let (y, m, d) = civil_from_days(days as i64);
    let base = format!(
        "{test_id}-{y:04}{m:02}{d:02}T{:02}{:02}{:02}",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    );
    let taken = |id: &str| {
        dir.join(format!("{id}.mcap")).exists() || dir.join(format!("{id}.mcap.partial")).exists()
    };
    if !taken(&base) {
        return base;
    }
    (2..)
        .map(|n| format!("{base}-{n}"))
        .find(|id| !taken(id))
        .unwrap_or(base)
}

/// Days since 1970-01-01 to (year, month, day) (H. Hinnant's algorithm).
pub(super) fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

pub(super) fn bus_topic(iface: &str) -> String {
    let name = sled_can::log_name(iface);
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect()
}

/// The channels of DAQ node `node`, in input order (the order of its
/// recorded group's signals).
pub fn node_channels(map: &ChannelMap, node: usize) -> Vec<usize> {
    map.daq
        .get(node)
        .map(|n| n.input_channel.iter().flatten().copied().collect())
        .unwrap_or_default()
}

pub(super) fn limiter_text(plan: &Plan) -> String {
    match plan.req.test.load_limiter {
        sled_config::LoadLimiter::Force { newtons } => {
            format!("{:.0} lbf", newtons / 4.448_221_615_260_5)
        }
        sled_config::LoadLimiter::Gs(g) => format!("{g} g"),
    }
}

pub fn sled_signals(map: &ChannelMap) -> Vec<Signal> {
    let with = |s: Signal, c: &Option<sled_config::ChannelConfig>| match c {
        Some(c) => {
            let mut s = s
                .with(shot::SIGNAL_META_CFC, c.cfc.class().to_string())
                .with(shot::SIGNAL_META_NODE, c.node.clone())
                .with("rig_channel", c.name.clone());
            // Full scale in the recorded unit.
            let fs =
                sled_units::convert_value(c.full_scale, &c.unit, &s.unit).unwrap_or(c.full_scale);
            s = s.with(shot::SIGNAL_META_FULL_SCALE, format!("{fs}"));
            if let Some(code) = &c.iso_mme {
                s = s.with(shot::SIGNAL_META_ISO_MME, code.clone());
            }
            s
        }
        None => s.with(shot::SIGNAL_META_NODE, "sled"),
    };
    vec![
        with(Signal::new(shot::SLED_ACCEL, "g"), &map.sled_accel),
        with(Signal::new(shot::SLED_VELOCITY, "m/s"), &map.sled_velocity),
        with(Signal::new(shot::SLED_POSITION, "m"), &map.sled_position),
    ]
}

pub(super) fn daq_signal(c: &sled_config::ChannelConfig, zero: f64, node: &str) -> Signal {
    let mut s = Signal::new(c.name.clone(), c.unit.clone())
        .with(shot::SIGNAL_META_CFC, c.cfc.class().to_string())
        .with(shot::SIGNAL_META_FULL_SCALE, format!("{}", c.full_scale))
        .with(shot::SIGNAL_META_ZERO_OFFSET, format!("{zero}"))
        .with(shot::SIGNAL_META_NODE, node);
    if let Some(sim) = c.sim {
        s = s.with(shot::SIGNAL_META_SIM, sim.name());
    }
    if let Some(code) = &c.iso_mme {
        s = s.with(shot::SIGNAL_META_ISO_MME, code.clone());
    }
    s
}

pub(super) fn write_metadata(
    rec: &Recorder,
    plan: &Plan,
    opts: &RunOptions,
    iface: &str,
    virtual_time: bool,
    t0_ns: u64,
) -> Result<()> {
    let r = &plan.req;
    let test = &r.test;
    let mut t = BTreeMap::new();
    t.insert("id".to_string(), test.id.clone());
    t.insert("description".into(), test.description.clone());
    t.insert("pulse".into(), test.pulse.as_str().to_string());
    t.insert("seat".into(), r.seat.name.clone());
    t.insert("load_limiter".into(), limiter_text(plan));
    t.insert("quo".into(), format!("{}", test.quo));
    t.insert("belt_slack".into(), format!("{} in", test.belt_slack_in()));
    t.insert("harness".into(), test.harness.to_string());
    t.insert(
        "harness_slack".into(),
        format!("{} in", test.harness_slack_in()),
    );
    t.insert("acceptance".into(), plan.acceptance.name());
    for (code, v) in &test.seat_overrides {
        t.insert(format!("seat_overrides.{code}"), format!("{v}"));
    }
    for (out, v) in &test.limits {
        t.insert(format!("limits.{}", out.name()), format!("{v} (SI)"));
    }
    t.insert("token".into(), format!("{:08x}", plan.token));
    t.insert("file".into(), r.test_source.name.clone());
    rec.add_metadata(sled_record::names::META_TEST, t)?;

    let rig = &r.rig;
    #[derive(Serialize)]
    struct RigMeta<'a> {
        name: &'a str,
        description: &'a str,
        file: &'a str,
        interface: String,
        control_rate_hz: f64,
        arm_window_s: u8,
        limits: sled_pulse::RigLimits,
        channels: Vec<String>,
    }
    rec.add_metadata_from(
        sled_record::names::META_RIG,
        &RigMeta {
            name: &rig.name,
            description: &rig.description,
            file: &r.rig_source.name,
            interface: iface.to_string(),
            control_rate_hz: rig.control.rate_hz,
            arm_window_s: plan.arm_window_s,
            limits: rig.rig_limits(),
            channels: rig
                .channels
                .iter()
                .map(|c| format!("{} ({}, {})", c.name, c.node, c.unit))
                .collect(),
        },
    )?;
    let mut seat = BTreeMap::new();
    seat.insert("name".to_string(), r.seat.name.clone());
    seat.insert("description".into(), r.seat.description.clone());
    seat.insert("source".into(), r.seat.source.clone());
    for (code, v) in &test.seat_with_overrides(&r.seat).values {
        seat.insert(format!("codes.{code}"), format!("{v}"));
    }
    rec.add_metadata(sled_record::names::META_SEAT, seat)?;
    rec.add_metadata_from(sled_record::names::META_PULSE, &r.pulse.summary())?;
    let mut sw = BTreeMap::new();
    sw.insert("software".to_string(), opts.software.clone());
    sw.insert("sled-host".into(), env!("CARGO_PKG_VERSION").into());
    sw.insert(
        "protocol_version".into(),
        sled_protocol::msg::PROTOCOL_VERSION.to_string(),
    );
    rec.add_metadata(sled_record::names::META_SOFTWARE, sw)?;
    let mut host = BTreeMap::new();
    host.insert(
        "hostname".to_string(),
        std::fs::read_to_string("/proc/sys/kernel/hostname")
            .unwrap_or_default()
            .trim()
            .to_string(),
    );
    host.insert(
        "kernel".into(),
        std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .unwrap_or_default()
            .trim()
            .to_string(),
    );
    host.insert(
        "cpus".into(),
        std::thread::available_parallelism()
            .map_or(0, |n| n.get())
            .to_string(),
    );
    host.insert("pid".into(), std::process::id().to_string());
    rec.add_metadata(sled_record::names::META_HOST, host)?;
    let mut clock = BTreeMap::new();
    clock.insert(
        "clock".to_string(),
        if virtual_time {
            "the simulated clock of a deterministic co-simulation (ns, virtual time); log times of every topic"
        } else {
            "CLOCK_MONOTONIC (ns); log times of every topic"
        }
        .to_string(),
    );
    clock.insert(
        "pacing".into(),
        if virtual_time {
            "virtual time (co-simulation)"
        } else {
            "real time"
        }
        .into(),
    );
    clock.insert("time_origin_ns".into(), t0_ns.to_string());
    clock.insert(
        "time_origin".into(),
        "the HOST_Fire tick of the control loop (planned one countdown after the record opened)"
            .into(),
    );
    clock.insert("countdown_s".into(), format!("{}", opts.countdown_s));
    clock.insert("control_period_ns".into(), plan.period_ns.to_string());
    rec.add_metadata(sled_record::names::META_CLOCK, clock)?;
    #[derive(Serialize)]
    struct ProfileMeta<'a> {
        #[serde(flatten)]
        profile: &'a sled_pulse::Profile,
        upload_crc: String,
        base_profile_crc: String,
        sample_period_us: u16,
        learned: &'a Option<crate::plan::LearnedUse>,
        warnings: &'a [String],
    }
    rec.add_metadata_from(
        shot::META_PROFILE,
        &ProfileMeta {
            profile: &plan.profile,
            upload_crc: format!("{:08x}", plan.upload.crc()),
            base_profile_crc: format!("{:08x}", plan.base_crc),
            sample_period_us: plan.sample_period_us,
            learned: &plan.learned,
            warnings: &plan.warnings,
        },
    )?;
    let (params, scenario) = test.model_inputs(&r.seat)?;
    let mut sc = BTreeMap::new();
    sc.insert("scenario".to_string(), format!("{scenario:?}"));
    for (code, v) in params.to_codes() {
        sc.insert(format!("params.{code}"), format!("{v}"));
    }
    sc.insert(
        "prediction_window".into(),
        format!(
            "{:.3} s to {:.3} s after fire (the pulse and coast of the command)",
            plan.hold_end as f64 * plan.period_ns as f64 * 1e-9,
            plan.sim_end_s()
        ),
    );
    rec.add_metadata(shot::META_SCENARIO, sc)?;
    // The shot's sensors and their calibrations (crate::setup).
    let check = crate::setup::calibrations(rig, opts.today, opts.calibration_override.as_deref());
    rec.add_metadata_from(shot::META_SENSORS, &crate::setup::sensors_meta(rig, &check))?;

    rec.attach(
        shot::ATTACH_RIG,
        "application/toml",
        r.rig_source.text.clone().into_bytes(),
    )?;
    rec.attach(
        shot::ATTACH_TEST,
        "application/toml",
        r.test_source.text.clone().into_bytes(),
    )?;
    let seat_text = match &r.seat_source {
        Some(s) => Some(s.text.clone()),
        None => sled_config::builtin::file(&format!("rig-config/seats/{}.toml", r.seat.name))
            .map(str::to_string),
    };
    if let Some(text) = seat_text {
        rec.attach(shot::ATTACH_SEAT, "application/toml", text.into_bytes())?;
    }
    rec.attach(
        shot::ATTACH_DBC,
        "text/plain",
        sled_protocol::DBC_TEXT.as_bytes().to_vec(),
    )?;
    Ok(())
}

pub(super) fn write_end_metadata(
    rec: &Recorder,
    result: &ShotResult,
    ctl: Option<&CtlReport>,
    rx: &RxSummary,
    sim: &LockstepSummary,
) -> Result<()> {
    #[derive(Serialize)]
    struct Realtime<'a> {
        granted: &'a str,
        fifo: String,
        mlock: String,
        affinity: String,
        loop_timing: Option<LoopSummary>,
        setpoint_latency_from_sled_frame: Option<LoopSummary>,
        send_failures: Option<u64>,
        allocations_on_control_thread_after_start: Option<u64>,
        receive_thread: Option<String>,
    }
    let g = |x: &Option<std::result::Result<String, String>>| match x {
        None => "not requested".to_string(),
        Some(Ok(w)) => format!("granted: {w}"),
        Some(Err(w)) => format!("refused: {w}"),
    };
    rec.add_metadata_from(
        shot::META_REALTIME,
        &Realtime {
            granted: &result.realtime,
            fifo: ctl.map_or_else(String::new, |c| g(&c.grant.fifo)),
            mlock: ctl.map_or_else(String::new, |c| g(&c.grant.mlock)),
            affinity: ctl.map_or_else(String::new, |c| g(&c.grant.affinity)),
            loop_timing: ctl.map(|c| c.timing),
            setpoint_latency_from_sled_frame: ctl.map(|c| c.latency),
            send_failures: ctl.map(|c| c.send_failures),
            allocations_on_control_thread_after_start: ctl.and_then(|c| c.allocations_after_start),
            receive_thread: rx.realtime.clone(),
        },
    )?;
    #[derive(Serialize)]
    struct TimeSync<'a> {
        method: &'static str,
        clocks: &'a [rx::ClockSummary],
        stamps_mapped_by_receive_time: u64,
        frames: u64,
        decoded: u64,
        refused: u64,
        decode: &'a str,
        frames_lost_by_sequence: &'a [(String, u64)],
        record_drops: u64,
        bus_errors: u64,
        lockstep: &'a LockstepSummary,
    }
    rec.add_metadata_from(
        shot::META_TIMESYNC,
        &TimeSync {
            method: "reference broadcast: HOST_TimeSync every 100 ms, each node's (SyncSeq, SyncRxTime_us) paired with the host's receive stamp of the same frame; per-node least-squares offset and drift (sled_protocol::timesync)",
            clocks: &rx.clocks,
            stamps_mapped_by_receive_time: rx.time_fallbacks,
            frames: rx.frames,
            decoded: rx.decoded,
            refused: rx.refused,
            decode: &rx.decode_detail,
            frames_lost_by_sequence: &rx.seq_lost,
            record_drops: rx.record_drops,
            bus_errors: rx.bus_errors,
            lockstep: sim,
        },
    )?;
    Ok(())
}

pub(super) fn channel_peaks(
    plan: &Plan,
    rx: &RxSummary,
    sim: &LockstepSummary,
    fired: bool,
    corridor: Option<&Corridor>,
) -> Vec<ChannelPeaks> {
    let design_unit = |name: &str| {
        design_signals()
            .into_iter()
            .find(|(n, _)| n == name)
            .map(|(_, u)| u)
    };
    plan.channels
        .channels
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let sim_name = c.config.sim.map(|s| s.name().to_string());
            let conv = |v: f64, name: &str| {
                design_unit(name)
                    .and_then(|u| sled_units::convert_value(v, &u, &c.config.unit).ok())
                    .unwrap_or(v)
            };
            let lock = sim_name.as_ref().and_then(|n| {
                sim.peaks
                    .iter()
                    .find(|(m, ..)| m == n)
                    .map(|(_, _, v, _)| conv(*v, n))
            });
            let pred = sim_name.as_ref().and_then(|n| {
                plan.prediction
                    .peaks
                    .iter()
                    .find(|p| &p.name == n)
                    .map(|p| conv(p.value, n))
            });
            let m = rx.channel_peaks.get(i).copied().filter(|p| p.seen && fired);
            let band = corridor.and_then(|k| k.channel_band(plan, &c.config.name));
            let inside_band = band.zip(m).map(|(b, m)| b.contains(m.value));
            ChannelPeaks {
                channel: c.config.name.clone(),
                unit: c.config.unit.clone(),
                sim: sim_name,
                measured: m.map(|p| p.value),
                measured_time_s: m.map(|p| p.time_s),
                lockstep: lock.filter(|_| fired),
                prediction: pred,
                band,
                inside_band,
            }
        })
        .collect()
}

pub(super) fn summary(r: &ShotResult, sled: rx::PeakAt) -> RecordSummary {
    let mut peaks = Vec::new();
    if sled.seen {
        peaks.push(Peak {
            channel: shot::SLED_ACCEL.into(),
            kind: SignalKind::Measured,
            value: sled.value,
            unit: "g".into(),
            time_s: sled.time_s,
        });
    }
    for p in &r.peaks {
        if let (Some(v), Some(t)) = (p.measured, p.measured_time_s) {
            peaks.push(Peak {
                channel: p.channel.clone(),
                kind: SignalKind::Measured,
                value: v,
                unit: p.unit.clone(),
                time_s: t,
            });
        }
    }
    for p in &r.simulated {
        if let (Some(v), Some(t)) = (p.lockstep, p.lockstep_time_s) {
            peaks.push(Peak {
                channel: p.name.clone(),
                kind: SignalKind::SimLockstep,
                value: v,
                unit: p.unit.clone(),
                time_s: t,
            });
        }
        peaks.push(Peak {
            channel: p.name.clone(),
            kind: SignalKind::SimPrediction,
            value: p.prediction,
            unit: p.unit.clone(),
            time_s: p.prediction_time_s,
        });
    }
    let mut notes = BTreeMap::new();
    notes.insert("outcome".to_string(), r.outcome_word().to_string());
    if let Some(reason) = r.abort_reason() {
        notes.insert("abort_reason".into(), reason.to_string());
    }
    if let Some(v) = &r.acceptance {
        notes.insert(
            "pulse_acceptance".into(),
            format!(
                "{} {}: peak {:.2} g, rise {:.4} s, ΔV {:.3} m/s{}",
                v.word().to_uppercase(),
                v.rule,
                v.peak_g,
                v.rise_time_s,
                v.delta_v_mps,
                v.invalid
                    .as_ref()
                    .map_or_else(String::new, |w| format!(" ({w})"))
            ),
        );
    }
    if let Some(g) = &r.missing_samples {
        notes.insert("missing_samples".into(), g.total_missing().to_string());
    }
    RecordSummary { peaks, notes }
}
