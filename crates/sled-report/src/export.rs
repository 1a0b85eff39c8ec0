//! Export of a shot: one CSV per channel, and ISO/TS 13499 (ISO-MME)
//! data-exchange folders for the labs whose tools expect them.
//!
//! **CSV**: every signal channel (measured, command, control, both
//! simulations) as recorded, `<dir>/<kind>/<name>.csv` with the header
//! `time_s,value [unit]` (what `sledctl log export` writes and `sledctl
//! filter` reads), time in s from the fire command, values written in the
//! shortest form that reads back to the same number (`NaN` where the record
//! holds no finite value), and `<dir>/channels.csv` listing them.
//!
//! **ISO-MME**: `<dir>/<test number>/<test number>.mme`, `Channel/<test
//! number>.chn` and one `Channel/<test number>.NNN` file per measured channel
//! that has an ISO-MME code in its signal metadata (others are listed as
//! skipped). Values are in the ISO-MME units of their dimension (forces in
//! N, accelerations in g, lengths in m, velocities in m/s), on a uniform
//! time base (`Reference channel: implicit`; a sample lost in recording is
//! `NOVALUE`), filtered as the code's filter-class letter says (A = CFC
//! 1000, B = 600, C = 180, D = 60, 0 = unfiltered as recorded). Time zero is
//! the fire command, or the pulse onset with [`TimeZero::Onset`].

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use sled_analysis::cfc::{Cfc, FilterOptions, filter_cfc};
use sled_analysis::curve::{Curve, Polarity, TimeZeroRule, time_zero};
use sled_record::SignalKind;
use sled_record::shot as layout;
use sled_units::{Dimension, Unit};

use crate::error::{ReportError, Result};
use crate::shot::{Channel, Shot};
use crate::signal::{fill_gaps, uniform};

/// One file written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportedChannel {
    pub kind: String,
    pub channel: String,
    /// The unit of the values in the file.
    pub unit: String,
    /// The unit in the record.
    pub recorded_unit: String,
    pub samples: usize,
    pub path: PathBuf,
    /// The ISO-MME channel code, for that format.
    pub code: Option<String>,
    /// The class the values were filtered with (ISO-MME), `None`: as recorded.
    pub cfc: Option<f64>,
    pub notes: Vec<String>,
}

/// A channel left out, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    pub channel: String,
    pub why: String,
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportSummary {
    /// `csv` or `iso-mme`.
    pub format: String,
    pub dir: PathBuf,
    /// The `.mme` file (ISO-MME).
    pub mme: Option<PathBuf>,
    pub channels: Vec<ExportedChannel>,
    pub skipped: Vec<Skipped>,
    pub notes: Vec<String>,
}

impl ExportSummary {
    /// What was written, for people: the channels of `test_id` with their
    /// samples, units, codes and files, what was skipped, and the notes.
    pub fn text(&self, test_id: &str) -> String {
        let mut out = String::new();
        _ = writeln!(
            out,
            "wrote {} channels of {} as {} into {}",
            self.channels.len(),
            test_id,
            self.format,
            self.dir.display()
        );
        if let Some(mme) = &self.mme {
            _ = writeln!(out, "  {}", mme.display());
        }
        for c in &self.channels {
            _ = writeln!(
                out,
                "  {:<20} {:>7} samples [{}]{}  {}",
                c.channel,
                c.samples,
                c.unit,
                c.code.as_ref().map(|k| format!(" {k}")).unwrap_or_default(),
                c.path.display()
            );
            for n in &c.notes {
                _ = writeln!(out, "    note: {n}");
            }
        }
        for s in &self.skipped {
            _ = writeln!(out, "  skipped {}: {}", s.channel, s.why);
        }
        for n in &self.notes {
            _ = writeln!(out, "note: {n}");
        }
        out
    }
}

fn kind_dir(kind: SignalKind) -> &'static str {
    match kind {
        SignalKind::Measured => "measured",
        SignalKind::Command => "command",
        SignalKind::Control => "control",
        SignalKind::SimPrediction => "sim-prediction",
        SignalKind::SimLockstep => "sim-lockstep",
    }
}

fn write(path: &Path, text: &str) -> Result<()> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| ReportError::io(parent, "creating the export directory", e))?;
    }
    std::fs::write(path, text).map_err(|e| ReportError::io(path, "writing an export file", e))
}

fn shortest(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "NaN".to_string()
    }
}

/// Writes one CSV per channel and `channels.csv` into `dir`.
pub fn export_csv(shot: &Shot, dir: &Path) -> Result<ExportSummary> {
    let mut channels = Vec::new();
    let mut index = String::from("kind,channel,unit,samples,file,cfc,iso_mme,sim,zero_offset\n");
    for c in &shot.channels {
        let rel = PathBuf::from(kind_dir(c.kind)).join(format!("{}.csv", c.name));
        let path = dir.join(&rel);
        let mut text = String::with_capacity(c.values.len() * 24 + 32);
        let _ = writeln!(text, "time_s,value [{}]", c.unit);
        for (t, v) in c.time_s.iter().zip(&c.values) {
            let _ = writeln!(text, "{t},{}", shortest(*v));
        }
        write(&path, &text)?;
        let _ = writeln!(
            index,
            "{},{},{},{},{},{},{},{},{}",
            c.kind.name(),
            c.name,
            c.unit,
            c.values.len(),
            rel.display(),
            c.cfc().map(|x| x.to_string()).unwrap_or_default(),
            c.iso_mme().unwrap_or(""),
            c.sim().unwrap_or(""),
            c.zero_offset().map(shortest).unwrap_or_default()
        );
        channels.push(ExportedChannel {
            kind: c.kind.name().to_string(),
            channel: c.name.clone(),
            unit: c.unit.clone(),
            recorded_unit: c.unit.clone(),
            samples: c.values.len(),
            path,
            code: c.iso_mme().map(str::to_string),
            cfc: None,
            notes: Vec::new(),
        });
    }
    write(&dir.join("channels.csv"), &index)?;
    Ok(ExportSummary {
        format: "csv".into(),
        dir: dir.to_path_buf(),
        mme: None,
        channels,
        skipped: Vec::new(),
        notes: truncation_notes(shot),
    })
}

fn truncation_notes(shot: &Shot) -> Vec<String> {
    let mut notes = Vec::new();
    if !shot.integrity.is_whole() {
        notes.push(format!(
            "the record is {}: {}; exported what was recovered",
            shot.integrity.state.word(),
            shot.integrity.describe()
        ));
    }
    let lost: u64 = shot.losses.iter().map(|l| l.lost).sum();
    if lost > 0 {
        notes.push(format!("{lost} messages were lost in recording"));
    }
    notes
}

/// Where ISO-MME times start from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TimeZero {
    /// The fire command: the record's own time axis.
    #[default]
    Fire,
    /// The pulse onset: the first crossing of 0.5 g on the CFC 60 sled acceleration.
    Onset,
}

impl TimeZero {
    /// The names, as `sledctl export --time-zero` spells them.
    pub const NAMES: [(&'static str, TimeZero); 2] =
        [("fire", TimeZero::Fire), ("onset", TimeZero::Onset)];

    /// One line saying where time zero is, for a command's help.
    pub fn help(self) -> &'static str {
        match self {
            TimeZero::Fire => "The fire command (the record's own time axis)",
            TimeZero::Onset => {
                "The pulse onset (first crossing of 0.5 g on the CFC 60 sled acceleration)"
            }
        }
    }
}

/// The class an ISO-MME filter-class letter stands for: `Some(None)` for
/// unfiltered, `None` for a letter this export does not apply.
pub fn filter_class(letter: char) -> Option<Option<f64>> {
    match letter.to_ascii_uppercase() {
        '0' => Some(None),
        'A' | 'E' => Some(Some(1000.0)),
        'B' | 'F' => Some(Some(600.0)),
        'C' | 'G' => Some(Some(180.0)),
        'D' | 'H' => Some(Some(60.0)),
        _ => None,
    }
}

/// A 16-character ISO-MME channel code of letters, digits (and `?`).
pub fn valid_code(code: &str) -> bool {
    code.len() == 16 && code.chars().all(|c| c.is_ascii_alphanumeric() || c == '?')
}

/// The ISO-MME unit for values of `unit`'s dimension, if converted.
fn iso_unit(unit: &str) -> Option<&'static str> {
    let d = Unit::parse(unit).ok()?.dimension();
    if d == Dimension::FORCE {
        Some("N")
    } else if d == Dimension::ACCELERATION {
        Some("g")
    } else if d == Dimension::LENGTH {
        Some("m")
    } else if d == Dimension::VELOCITY {
        Some("m/s")
    } else {
        None
    }
}

fn header(out: &mut String, key: &str, value: &str) {
    let _ = writeln!(out, "{key:<28}:{value}");
}

fn novalue(v: Option<String>) -> String {
    v.filter(|s| !s.trim().is_empty())
        .unwrap_or_else(|| "NOVALUE".to_string())
}

/// The ISO-MME test number of a test id: letters, digits, `-` and `_`.
pub fn test_number(test_id: &str) -> String {
    test_id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Writes an ISO-MME folder of the measured channels that have ISO-MME codes.
pub fn export_iso_mme(
    shot: &Shot,
    dir: &Path,
    filter: &FilterOptions,
    zero: TimeZero,
) -> Result<ExportSummary> {
    let number = test_number(&shot.spec.test_id);
    let root = dir.join(&number);
    let mut notes = truncation_notes(shot);
    let shift_s = match zero {
        TimeZero::Fire => 0.0,
        TimeZero::Onset => onset_s(shot, filter).ok_or_else(|| ReportError::Missing {
            path: shot.path.clone(),
            what: "no pulse onset on the measured sled acceleration: export with time zero at the fire command".into(),
        })?,
    };
    let mut skipped = Vec::new();
    let mut chosen: Vec<(&Channel, String)> = Vec::new();
    for c in shot.of_kind(SignalKind::Measured) {
        match c.iso_mme() {
            Some(code) if valid_code(code) => {
                if chosen.iter().any(|(_, k)| k == code) {
                    skipped.push(Skipped {
                        channel: c.name.clone(),
                        why: format!("code {code} is already used by another channel"),
                    });
                } else {
                    chosen.push((c, code.to_string()));
                }
            }
            Some(code) => skipped.push(Skipped {
                channel: c.name.clone(),
                why: format!("`{code}` is not a 16-character ISO-MME code"),
            }),
            None => skipped.push(Skipped {
                channel: c.name.clone(),
                why: "no ISO-MME code in its signal metadata (rig config `iso_mme`)".into(),
            }),
        }
    }
    let mut channels = Vec::new();
    let mut chn_names = Vec::new();
    let mut k = 0usize;
    for (c, code) in &chosen {
        let Some(u) = uniform(&c.time_s, &c.values) else {
            skipped.push(Skipped {
                channel: c.name.clone(),
                why: "fewer than 3 finite samples".into(),
            });
            continue;
        };
        let mut ch_notes = Vec::new();
        let letter = code.chars().nth(15).unwrap_or('0');
        let class = match filter_class(letter) {
            Some(class) => class,
            None => {
                ch_notes.push(format!(
                    "filter class `{letter}` is not applied by this export: values as recorded"
                ));
                None
            }
        };
        if let (Some(a), Some(b)) = (class, c.cfc())
            && a != b
        {
            ch_notes.push(format!(
                "the code's filter class says CFC {a}, the channel's metadata CFC {b}: filtered CFC {a}"
            ));
        }
        if u.resampled {
            ch_notes.push("timestamps off the grid: linearly resampled".into());
        }
        let values = match class {
            Some(cfc) => {
                let class = Cfc::new(cfc).map_err(|e| ReportError::analysis(c.name.clone(), e))?;
                let f =
                    filter_cfc(&fill_gaps(&u.values), u.rate_hz(), class, filter).map_err(|e| {
                        ReportError::analysis(format!("filtering {} for ISO-MME", c.name), e)
                    })?;
                ch_notes.extend(f.warnings.iter().map(|w| w.to_string()));
                // A lost sample stays lost in the file.
                f.values
                    .iter()
                    .zip(&u.values)
                    .map(|(f, raw)| if raw.is_nan() { f64::NAN } else { *f })
                    .collect::<Vec<f64>>()
            }
            None => u.values.clone(),
        };
        let (unit, factor) = match iso_unit(&c.unit) {
            Some(to) => match sled_units::convert_value(1.0, &c.unit, to) {
                Ok(f) => (to.to_string(), f),
                Err(_) => (c.unit.clone(), 1.0),
            },
            None => {
                ch_notes.push(format!("unit {} kept as recorded", c.unit));
                (c.unit.clone(), 1.0)
            }
        };
        let values: Vec<f64> = values.iter().map(|v| v * factor).collect();
        k += 1;
        let file = root.join("Channel").join(format!("{number}.{k:03}"));
        let (mut max_i, mut min_i) = (None::<usize>, None::<usize>);
        for (i, v) in values.iter().enumerate().filter(|(_, v)| v.is_finite()) {
            if max_i.is_none_or(|j| *v > values[j]) {
                max_i = Some(i);
            }
            if min_i.is_none_or(|j| *v < values[j]) {
                min_i = Some(i);
            }
        }
        let t0 = u.t0_s - shift_s;
        let time_of = |i: usize| t0 + i as f64 * u.dt_s;
        let mut text = String::with_capacity(values.len() * 16 + 2048);
        header(&mut text, "Instrumentation standard", "SAE J211/ISO 6487");
        header(&mut text, "Name of the channel", &c.name);
        header(&mut text, "Laboratory channel code", &c.name);
        header(&mut text, "Customer channel code", "NOVALUE");
        header(&mut text, "Channel code", code);
        header(&mut text, "Location", "NOVALUE");
        header(&mut text, "Direction", &code[14..15]);
        header(&mut text, "Transducer type", "NOVALUE");
        // The channel's sensor, from the rig's sensor file as recorded (signal metadata).
        let sensor = |key: &str| novalue(c.metadata.get(key).filter(|v| !v.is_empty()).cloned());
        header(
            &mut text,
            "Transducer serial number",
            &sensor(layout::SIGNAL_META_SENSOR_SERIAL),
        );
        header(
            &mut text,
            "Transducer sensitivity",
            &sensor(layout::SIGNAL_META_SENSOR_SENSITIVITY),
        );
        header(
            &mut text,
            "Transducer calibration date",
            &sensor(layout::SIGNAL_META_CALIBRATION_DATE),
        );
        header(&mut text, "Unit", &unit);
        header(&mut text, "Reference system", "NOVALUE");
        header(&mut text, "Pre-filter type", "NOVALUE");
        header(&mut text, "Cut off frequency", "NOVALUE");
        header(
            &mut text,
            "Channel frequency class",
            &class.map_or("NOVALUE".into(), |x| x.to_string()),
        );
        header(
            &mut text,
            "Channel amplitude class",
            &novalue(c.full_scale().map(|fs| shortest(fs * factor))),
        );
        header(&mut text, "Sampling interval", &shortest(u.dt_s));
        header(&mut text, "Bit resolution", "NOVALUE");
        header(&mut text, "Time of first sample", &shortest(t0));
        header(&mut text, "Number of samples", &values.len().to_string());
        header(&mut text, "Reference channel", "implicit");
        if let (Some(a), Some(b)) = (max_i, min_i) {
            header(
                &mut text,
                "First global maximum value",
                &shortest(values[a]),
            );
            header(&mut text, "Time of maximum value", &shortest(time_of(a)));
            header(
                &mut text,
                "First global minimum value",
                &shortest(values[b]),
            );
            header(&mut text, "Time of minimum value", &shortest(time_of(b)));
        }
        header(&mut text, "Data source", "test");
        let mut comment = format!("{} [{}] from the sledctl record", c.name, c.unit);
        if let Some(z) = c.zero_offset() {
            let _ = write!(
                comment,
                "; zero offset removed before the shot {} {}",
                shortest(z),
                c.unit
            );
        }
        if u.gaps > 0 {
            let _ = write!(comment, "; {} samples lost in recording (NOVALUE)", u.gaps);
        }
        header(&mut text, "Comments", &comment);
        for v in &values {
            if v.is_finite() {
                let _ = writeln!(text, "{v}");
            } else {
                text.push_str("NOVALUE\n");
            }
        }
        write(&file, &text)?;
        chn_names.push(format!("{code} / {}", c.name));
        channels.push(ExportedChannel {
            kind: c.kind.name().to_string(),
            channel: c.name.clone(),
            unit,
            recorded_unit: c.unit.clone(),
            samples: values.len(),
            path: file,
            code: Some(code.clone()),
            cfc: class,
            notes: ch_notes,
        });
    }
    let mut chn = String::new();
    header(&mut chn, "Instrumentation standard", "SAE J211/ISO 6487");
    header(&mut chn, "Number of channels", &chn_names.len().to_string());
    for (i, name) in chn_names.iter().enumerate() {
        header(&mut chn, &format!("Name of channel {:03}", i + 1), name);
    }
    write(&root.join("Channel").join(format!("{number}.chn")), &chn)?;
    let mut mme = String::new();
    header(&mut mme, "Data format edition number", "1.6");
    header(
        &mut mme,
        "Laboratory name",
        &novalue(Some(format!("sledctl rig {}", shot.spec.rig))),
    );
    header(&mut mme, "Laboratory contact name", "NOVALUE");
    header(&mut mme, "Laboratory test ref. number", &shot.spec.test_id);
    header(&mut mme, "Customer name", "NOVALUE");
    header(&mut mme, "Customer test ref. number", "NOVALUE");
    header(
        &mut mme,
        "Title",
        &format!(
            "Sled test {}: pulse {}, seat {}",
            shot.spec.test_id, shot.spec.pulse, shot.spec.seat
        ),
    );
    header(&mut mme, "Medium No./number of media", "1/1");
    header(&mut mme, "Timestamp", &novalue(shot.started_utc.clone()));
    header(&mut mme, "Type of the test", "Sled test");
    header(
        &mut mme,
        "Subtype of the test",
        &novalue(Some(shot.spec.pulse.clone())),
    );
    header(
        &mut mme,
        "Regulation",
        &novalue(shot.test.as_ref().and_then(|t| t.acceptance.clone())),
    );
    header(&mut mme, "Reference temperature", "NOVALUE");
    header(&mut mme, "Relative air humidity", "NOVALUE");
    header(
        &mut mme,
        "Date of the test",
        &novalue(
            shot.started_utc
                .as_ref()
                .map(|d| d.chars().take(10).collect()),
        ),
    );
    header(&mut mme, "Number of test objects", "1");
    header(
        &mut mme,
        "Name of test object 1",
        &novalue(Some(shot.spec.seat.clone())),
    );
    header(&mut mme, "Type of test object 1", "Seat");
    header(
        &mut mme,
        "Comments",
        &format!(
            "Exported by {} from {} (ending: {}); time zero: {}",
            shot.spec.software,
            shot.path.display(),
            shot.ending,
            match zero {
                TimeZero::Fire => "the fire command".to_string(),
                TimeZero::Onset => format!(
                    "the pulse onset (0.5 g), {} s after the fire command",
                    shortest(shift_s)
                ),
            }
        ),
    );
    let mme_path = root.join(format!("{number}.mme"));
    write(&mme_path, &mme)?;
    if channels.is_empty() {
        notes.push(
            "no measured channel has an ISO-MME code: the folder has no channel files".into(),
        );
    }
    Ok(ExportSummary {
        format: "iso-mme".into(),
        dir: root,
        mme: Some(mme_path),
        channels,
        skipped,
        notes,
    })
}

/// The pulse onset on the CFC 60 sled acceleration, s.
fn onset_s(shot: &Shot, filter: &FilterOptions) -> Option<f64> {
    let c = shot.measured(layout::SLED_ACCEL)?;
    let p = crate::signal::prepare(&c.name, &c.time_s, &c.values, Some(60.0), filter)?;
    let curve = Curve::new(&p.time_s, &p.values).ok()?;
    time_zero(
        curve,
        &TimeZeroRule {
            threshold_g: 0.5,
            polarity: Polarity::Positive,
        },
    )
    .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_and_classes() {
        assert!(valid_code("11SEBE0000B3FO0D"));
        assert!(!valid_code("11SEBE0000B3FO0"));
        assert!(!valid_code("11SEBE0000B3FO-D"));
        assert_eq!(filter_class('D'), Some(Some(60.0)));
        assert_eq!(filter_class('a'), Some(Some(1000.0)));
        assert_eq!(filter_class('0'), Some(None));
        assert_eq!(filter_class('P'), None);
        assert_eq!(test_number("2026-12-14_fig17.3"), "2026-12-14_fig17_3");
        assert_eq!(iso_unit("lbf"), Some("N"));
        assert_eq!(iso_unit("g"), Some("g"));
        assert_eq!(iso_unit("in/s"), Some("m/s"));
        assert_eq!(iso_unit("1"), None);
        assert_eq!(TimeZero::NAMES[1], ("onset", TimeZero::Onset));
        assert!(TimeZero::Fire.help().starts_with("The fire command"));
    }

    #[test]
    fn the_summary_text_lists_channels_skips_and_notes() {
        let summary = ExportSummary {
            format: "iso-mme".into(),
            dir: PathBuf::from("out"),
            mme: Some(PathBuf::from("out/T/T.mme")),
            channels: vec![ExportedChannel {
                kind: "measured".into(),
                channel: "sled_accel".into(),
                unit: "g".into(),
                recorded_unit: "g".into(),
                samples: 3,
                path: PathBuf::from("out/T/Channel/T.001"),
                code: Some("11SLEDCG0000ACXP".into()),
                cfc: Some(60.0),
                notes: vec!["filtered".into()],
            }],
            skipped: vec![Skipped {
                channel: "belt".into(),
                why: "no ISO-MME code".into(),
            }],
            notes: vec!["time zero at fire".into()],
        };
        assert_eq!(
            summary.text("T"),
            "wrote 1 channels of T as iso-mme into out\n  out/T/T.mme\n  \
             sled_accel                 3 samples [g] 11SLEDCG0000ACXP  out/T/Channel/T.001\n    \
             note: filtered\n  skipped belt: no ISO-MME code\nnote: time zero at fire\n"
        );
    }
}
