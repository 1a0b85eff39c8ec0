//! The sensor file: one `[[sensor]]` per transducer the lab owns, with its
//! calibration; and how a rig's channels refer to them by serial.
//!
//! ```toml
//! [[sensor]]
//! serial = "LC-20417"              # unique in the file; what a channel's `sensor` names
//! model = "Interface 1210AF-10K"
//! kind = "load_cell"               # load_cell | accelerometer | displacement | velocity
//! sensitivity = "0.25 mV/lbf"      # calibrated output per measured unit (magnitude)
//! excitation = "10 V"
//! range = "8000 lbf"               # ± rated range
//! polarity = "positive"            # positive | negative: the sign of the output for a positive input
//! calibrated = 2026-07-01          # TOML date (or "2026-07-01")
//! due = 2027-07-01                 # next calibration due
//! certificate = "CAL-2026-0711"    # the calibration certificate
//! ```
//!
//! A rig names its sensor file in `[sensors] file = "…"` (relative to the rig
//! file) and each channel its sensor (`sensor = "LC-20417"`). Parsing either
//! file is pure; [`resolve`] checks the rig against the sensors (a channel
//! names one that exists, of the channel's kind of quantity, with the
//! channel's sensitivity, a range that covers its full scale, and no sensor
//! on two channels; a channel without a sensor is allowed, and the pre-shot
//! check warns that its calibration is not checked) and reports each
//! problem at the rig's `channel[i].sensor` (or `.sensitivity`). Dates are
//! checked against "today" only by the pre-shot check
//! (`sled_control::preshot::check_calibrations`), which gets today from its
//! caller.

use std::collections::BTreeMap;

use serde::Serialize;
use sled_time::Date;
use sled_units::{Dimension, Expected, Unit};
use toml::de::DeValue;

use crate::error::{ConfigError, Diagnostic};
use crate::rig::RigConfig;
use crate::source::Source;
use crate::walk::{Ctx, Located, Table, parse_document};

/// What a sensor measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// A force transducer.
    LoadCell,
    /// An accelerometer.
    Accelerometer,
    /// A displacement transducer (string pot, LVDT).
    Displacement,
    /// A velocity transducer.
    Velocity,
}

impl SensorKind {
    const NAMES: [&'static str; 4] = ["load_cell", "accelerometer", "displacement", "velocity"];

    /// The name in files.
    pub fn name(self) -> &'static str {
        match self {
            SensorKind::LoadCell => "load_cell",
            SensorKind::Accelerometer => "accelerometer",
            SensorKind::Displacement => "displacement",
            SensorKind::Velocity => "velocity",
        }
    }

    fn from_name(s: &str) -> Option<SensorKind> {
        match s {
            "load_cell" => Some(SensorKind::LoadCell),
            "accelerometer" => Some(SensorKind::Accelerometer),
            "displacement" => Some(SensorKind::Displacement),
            "velocity" => Some(SensorKind::Velocity),
            _ => None,
        }
    }

    /// The dimension of what it measures.
    pub fn dimension(self) -> Dimension {
        match self {
            SensorKind::LoadCell => Dimension::FORCE,
            SensorKind::Accelerometer => Dimension::ACCELERATION,
            SensorKind::Displacement => Dimension::LENGTH,
            SensorKind::Velocity => Dimension::VELOCITY,
        }
    }
}

/// One sensor and its calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensor {
    /// Serial number: unique in the file, what channels name.
    pub serial: String,
    /// Maker and model.
    pub model: String,
    /// What it measures.
    pub kind: SensorKind,
    /// Calibrated sensitivity as written (`0.25 mV/lbf`).
    pub sensitivity: String,
    /// The same, in V per SI unit of the measured quantity (magnitude).
    pub sensitivity_v_per_si: f64,
    /// Excitation voltage, V.
    pub excitation_v: f64,
    /// ± rated range as written (`8000 lbf`).
    pub range: String,
    /// The same, SI.
    pub range_si: f64,
    /// `true` when a positive input gives a negative output.
    pub inverted: bool,
    /// Date of the last calibration.
    #[serde(serialize_with = "date_text")]
    pub calibrated: Date,
    /// Date the next calibration is due.
    #[serde(serialize_with = "date_text")]
    pub due: Date,
    /// Calibration certificate reference.
    pub certificate: String,
}

fn date_text<S: serde::Serializer>(d: &Date, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(d)
}

/// A sensor file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SensorFile {
    /// The sensors, in file order.
    pub sensors: Vec<Sensor>,
}

impl SensorFile {
    /// A sensor by serial.
    pub fn get(&self, serial: &str) -> Option<&Sensor> {
        self.sensors.iter().find(|s| s.serial == serial)
    }
}

/// A rig channel's sensor, once resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UsedSensor {
    /// The rig channel.
    pub channel: String,
    /// Its sensor.
    #[serde(flatten)]
    pub sensor: Sensor,
}

fn read_date(t: &mut Table<'_, '_>, ctx: &mut Ctx<'_>, key: &'static str) -> Option<Located<Date>> {
    let field = t.field(key);
    let Some(v) = t.lookup(key) else {
        let span = t.span();
        ctx.error(
            &span,
            &field,
            format!("missing field `{key}`: expected a date (`{key} = 2026-07-01`)"),
        );
        return None;
    };
    let span = v.span();
    let parsed = match v.get_ref() {
        DeValue::String(s) => Date::parse(s),
        DeValue::Datetime(dt) => match (dt.date, dt.time, dt.offset) {
            (Some(d), None, None) => {
                Date::new(i32::from(d.year), u32::from(d.month), u32::from(d.day))
            }
            _ => None,
        },
        _ => None,
    };
    if parsed.is_none() {
        ctx.error(
            &span,
            &field,
            "expected a calendar date YYYY-MM-DD (`2026-07-01`, no time of day)",
        );
    }
    parsed.map(|value| Located { value, span })
}

fn parse_sensor(mut t: Table<'_, '_>, ctx: &mut Ctx<'_>) -> Option<(Sensor, Located<String>)> {
    let serial = t.string(ctx, "serial");
    let model = t.string(ctx, "model");
    let kind = t.choice(ctx, "kind", &SensorKind::NAMES);
    let kind_v = kind.as_ref().and_then(|k| SensorKind::from_name(&k.value));
    let (sens, range) = match kind_v {
        Some(k) => {
            let dim = k.dimension();
            let unit = dim
                .examples()
                .and_then(|ex| ex.split(',').next().map(|u| u.trim().to_string()))
                .unwrap_or_default();
            let exp = Expected::described(
                Dimension::VOLTAGE / dim,
                format!("a sensitivity in volts per {unit} (e.g. `0.2 mV/{unit}`)"),
                format!("mV/{unit}"),
            );
            let sens = t.quantity(ctx, "sensitivity", &exp);
            let text = t.peek("sensitivity").and_then(|v| match v {
                DeValue::String(s) => Some(s.to_string()),
                _ => None,
            });
            let range = t.quantity(ctx, "range", &Expected::dim(dim));
            let range_text = t.peek("range").and_then(|v| match v {
                DeValue::String(s) => Some(s.to_string()),
                _ => None,
            });
            (sens.zip(text), range.zip(range_text))
        }
        None => {
            let _ = (t.lookup("sensitivity"), t.lookup("range"));
            (None, None)
        }
    };
    if let Some((s, _)) = &sens
        && s.value <= 0.0
    {
        ctx.error(
            &s.span,
            &t.field("sensitivity"),
            "the sensitivity is a magnitude and must be > 0 (write the sign as `polarity`)",
        );
    }
    if let Some((r, _)) = &range
        && r.value <= 0.0
    {
        ctx.error(&r.span, &t.field("range"), "the range must be > 0");
    }
    let excitation = t.quantity(ctx, "excitation", &Expected::dim(Dimension::VOLTAGE));
    if let Some(x) = &excitation
        && !(x.value > 0.0 && x.value <= 50.0)
    {
        ctx.error(
            &x.span,
            &t.field("excitation"),
            format!(
                "{} V is not an excitation: expected more than 0 V and at most 50 V",
                x.value
            ),
        );
    }
    let polarity = t.choice(ctx, "polarity", &["positive", "negative"]);
    let calibrated = read_date(&mut t, ctx, "calibrated");
    let due = read_date(&mut t, ctx, "due");
    if let (Some(c), Some(d)) = (&calibrated, &due)
        && d.value <= c.value
    {
        ctx.error(
            &d.span,
            &t.field("due"),
            format!(
                "the calibration is due {} but was done {}: the due date must be after the calibration",
                d.value, c.value
            ),
        );
    }
    let certificate = t.string(ctx, "certificate");
    for (key, v) in [
        ("serial", &serial),
        ("model", &model),
        ("certificate", &certificate),
    ] {
        if let Some(v) = v
            && v.value.trim().is_empty()
        {
            ctx.error(&v.span, &t.field(key), format!("`{key}` must not be empty"));
        }
    }
    t.finish(ctx);
    let serial = serial?;
    let ((sens, sens_text), (range, range_text)) = (sens?, range?);
    Some((
        Sensor {
            serial: serial.value.clone(),
            model: model?.value,
            kind: kind_v?,
            sensitivity: sens_text,
            sensitivity_v_per_si: sens.value,
            excitation_v: excitation?.value,
            range: range_text,
            range_si: range.value,
            inverted: polarity?.value == "negative",
            calibrated: calibrated?.value,
            due: due?.value,
            certificate: certificate?.value,
        },
        serial,
    ))
}

/// Reads a sensor file's root; every problem goes to `ctx`.
pub(crate) fn parse(mut root: Table<'_, '_>, ctx: &mut Ctx<'_>) -> Option<SensorFile> {
    let tables = root.array_of_tables(ctx, "sensor");
    if tables.is_empty() && !ctx.has_errors() {
        ctx.error(&(0..0), "sensor", "no `[[sensor]]` entries");
    }
    let mut out = Vec::new();
    let mut ok = true;
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for (i, t) in tables.into_iter().enumerate() {
        match parse_sensor(t, ctx) {
            Some((s, serial)) => {
                if let Some(j) = seen.insert(s.serial.clone(), i) {
                    ctx.error(
                        &serial.span,
                        &format!("sensor[{i}].serial"),
                        format!("serial `{}` is already used by sensor[{j}]", s.serial),
                    );
                }
                out.push(s);
            }
            None => ok = false,
        }
    }
    root.finish(ctx);
    ok.then_some(SensorFile { sensors: out })
}

/// Where each channel's `sensor` and `sensitivity` are in the rig file.
fn channel_spans(src: &Source) -> Vec<(usize, usize, usize)> {
    let mut ctx = Ctx::new(src);
    let Some(doc) = parse_document(src, &mut ctx) else {
        return Vec::new();
    };
    let mut root = Table::root(&doc);
    root.array_of_tables(&mut ctx, "channel")
        .into_iter()
        .map(|t| {
            (
                t.peek_span("sensor").start,
                t.peek_span("sensitivity").start,
                t.span().start,
            )
        })
        .collect()
}

/// Checks a rig's channels against its sensor file and keeps the sensors in
/// the rig ([`RigConfig::sensors`]). `rig_name`/`rig_text`: the rig file, for
/// locating problems; `sensor_file`: the sensor file's name, for messages.
pub fn resolve(
    rig: &mut RigConfig,
    rig_name: &str,
    rig_text: &str,
    sensor_file: &str,
    sensors: SensorFile,
) -> Result<(), ConfigError> {
    let src = Source::new(rig_name, rig_text);
    let spans = channel_spans(&src);
    let mut diags = Vec::new();
    let mut at = |pos: usize, field: String, message: String| {
        let (line, column) = src.line_col(pos);
        diags.push(Diagnostic {
            file: rig_name.to_string(),
            line,
            column,
            field,
            message,
        });
    };
    let mut used: BTreeMap<&str, &str> = BTreeMap::new();
    for (i, c) in rig.channels.iter().enumerate() {
        let (sensor_pos, sens_pos, _) = spans.get(i).copied().unwrap_or((0, 0, 0));
        let Some(serial) = &c.sensor else {
            // Allowed (the pre-shot check warns that its calibration is not checked).
            continue;
        };
        let Some(s) = sensors.get(serial) else {
            let mut serials: Vec<&str> =
                sensors.sensors.iter().map(|s| s.serial.as_str()).collect();
            serials.sort_unstable();
            at(
                sensor_pos,
                format!("channel[{i}].sensor"),
                format!(
                    "no sensor `{serial}` in {sensor_file}: expected one of {}",
                    crate::walk::quote_list(&serials)
                ),
            );
            continue;
        };
        if let Some(other) = used.insert(serial.as_str(), c.name.as_str()) {
            at(
                sensor_pos,
                format!("channel[{i}].sensor"),
                format!(
                    "sensor `{serial}` is already on channel `{other}`: one sensor measures one channel"
                ),
            );
        }
        if s.kind.dimension() != c.dimension {
            at(
                sensor_pos,
                format!("channel[{i}].sensor"),
                format!(
                    "`{serial}` is of kind `{}` ({}), but channel `{}` is {} (`{}`)",
                    s.kind.name(),
                    s.kind.dimension().describe(),
                    c.name,
                    c.dimension.describe(),
                    c.unit
                ),
            );
            continue;
        }
        let scale = Unit::parse(&c.unit).map(|u| u.scale()).unwrap_or(1.0);
        if c.full_scale * scale > s.range_si * (1.0 + 1e-9) {
            at(
                sensor_pos,
                format!("channel[{i}].sensor"),
                format!(
                    "channel `{}` has a full scale of {} {}, beyond the ±{} range of sensor `{serial}`",
                    c.name, c.full_scale, c.unit, s.range
                ),
            );
        }
        if let Some(cal) = &c.calibration {
            // The DAQ's scaling must be the certificate's: a mismatch is a
            // wrong sensor on the input or a mistyped sensitivity.
            let signed = if s.inverted {
                -s.sensitivity_v_per_si
            } else {
                s.sensitivity_v_per_si
            };
            let channel_v_per_si = cal.sensitivity_v_per_unit / scale;
            if (channel_v_per_si - signed).abs() > 1e-6 * signed.abs() {
                let polarity = if s.inverted {
                    " (negative polarity)"
                } else {
                    ""
                };
                at(
                    sens_pos,
                    format!("channel[{i}].sensitivity"),
                    format!(
                        "does not match sensor `{serial}`'s calibrated sensitivity {}{polarity} (certificate {}): correct the channel or the sensor file",
                        s.sensitivity, s.certificate
                    ),
                );
            }
        }
    }
    if !diags.is_empty() {
        return Err(ConfigError::Invalid(diags));
    }
    rig.sensors = sensors.sensors;
    Ok(())
}

/// Reads the sensor file a rig names (if any) through `read` (given the
/// path [`relative_to`] the rig file) and [`resolve`]s the rig against it.
pub fn attach(
    rig: &mut RigConfig,
    rig_name: &str,
    rig_text: &str,
    read: impl FnOnce(&str) -> Result<String, ConfigError>,
) -> Result<(), ConfigError> {
    let Some(file) = rig.sensor_file.clone() else {
        return Ok(());
    };
    let path = relative_to(rig_name, &file);
    let text = read(&path)?;
    let sensors = crate::parse_sensors(&path, &text)?;
    resolve(rig, rig_name, rig_text, &path, sensors)
}

/// The path a rig's sensor file names, relative to the rig file's path (both
/// with `/`; `..` steps are resolved so a shipped file can be found by name).
pub fn relative_to(rig_path: &str, file: &str) -> String {
    if file.starts_with('/') {
        return file.to_string();
    }
    let mut parts: Vec<&str> = rig_path.split('/').collect();
    parts.pop();
    for p in file.split('/') {
        match p {
            "." | "" => {}
            ".." if parts.last().is_some_and(|l| *l != "..") => {
                parts.pop();
            }
            other => parts.push(other),
        }
    }
    parts.join("/")
}

#[cfg(test)]
mod tests {
    use super::*;

    const ONE: &str = r#"
[[sensor]]
serial = "LC-1"
model = "Interface 1210AF"
kind = "load_cell"
sensitivity = "0.25 mV/lbf"
excitation = "10 V"
range = "10000 lbf"
polarity = "positive"
calibrated = 2026-07-01
due = 2027-07-01
certificate = "CAL-1"
"#;

    #[test]
    fn a_sensor_reads_with_its_units_and_dates() {
        let f = crate::parse_sensors("s.toml", ONE).unwrap();
        let s = &f.sensors[0];
        assert_eq!(s.serial, "LC-1");
        assert_eq!(s.kind, SensorKind::LoadCell);
        // 0.25 mV/lbf in V/N.
        assert!((s.sensitivity_v_per_si - 0.25e-3 / 4.448_221_615_260_5).abs() < 1e-12);
        assert_eq!(s.due.to_string(), "2027-07-01");
        assert!(!s.inverted);
    }

    #[test]
    fn every_problem_is_located() {
        let bad = ONE
            .replace("\"0.25 mV/lbf\"", "\"0.25 mV/g\"")
            .replace("due = 2027-07-01", "due = 2026-01-01")
            .replace("\"10 V\"", "\"10\"")
            .replace("certificate = \"CAL-1\"", "certficate = \"CAL-1\"");
        let bad = format!("{bad}{}", ONE.replace("model = \"Interface 1210AF\"\n", ""));
        let e = crate::parse_sensors("s.toml", &bad)
            .unwrap_err()
            .to_string();
        for want in [
            "s.toml:6:15: sensor[0].sensitivity: ",
            "s.toml:7:14: sensor[0].excitation: ",
            "s.toml:11:7: sensor[0].due: the calibration is due 2026-01-01 but was done 2026-07-01",
            "sensor[0].certificate: missing field",
            "s.toml:12:1: sensor[0].certficate: unknown key",
            "sensor[1].model: missing field",
        ] {
            assert!(e.contains(want), "missing {want:?} in:\n{e}");
        }
        let dup = format!("{ONE}{ONE}");
        let e = crate::parse_sensors("s.toml", &dup)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(
                "s.toml:15:10: sensor[1].serial: serial `LC-1` is already used by sensor[0]"
            ),
            "{e}"
        );
        let e = crate::parse_sensors("s.toml", &ONE.replace("2027-07-01", "\"next July\""))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sensor[0].due: expected a calendar date YYYY-MM-DD"),
            "{e}"
        );
    }

    #[test]
    fn paths_are_relative_to_the_rig_file() {
        assert_eq!(
            relative_to("rig-config/rigs/mock.toml", "../sensors/mock.toml"),
            "rig-config/sensors/mock.toml"
        );
        assert_eq!(relative_to("mock.toml", "s.toml"), "s.toml");
        assert_eq!(relative_to("/a/b.toml", "/x/s.toml"), "/x/s.toml");
        assert_eq!(relative_to("a/b.toml", "./c/s.toml"), "a/c/s.toml");
    }
}
