//! Frames and bus budgets for people: a decoded frame's signals as
//! `Name=value unit` text (`sledctl can dump --decode`, `can decode`), and
//! the worst-case bus load of every phase with the shot phase by message
//! (`sledctl can budget`), and the documents `--json` prints of both.
//! Pure: text and serializable documents; the caller prints.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use crate::busload::{BusTiming, LoadReport, Phase, Rates, bus_load};
use crate::candump::LogLine;
use crate::dynamic::DecodedMessage;
use crate::{Database, Error, Frame};

/// `Name=value unit` pairs of a decoded frame, or why it did not decode.
pub fn signals_text(db: &Database, frame: &Frame) -> (Option<String>, String) {
    match db.decode(frame) {
        Ok(d) => (Some(d.message.name.clone()), decoded_text(&d)),
        Err(e) => (None, e.to_string()),
    }
}

/// `Name=value unit` pairs of a decoded message.
fn decoded_text(d: &DecodedMessage<'_>) -> String {
    let parts: Vec<String> = d
        .signals
        .iter()
        .map(|s| {
            let v = match s.label {
                Some(l) => format!("{l}({})", s.raw),
                None if s.signal.is_integer() => s.raw.to_string(),
                None => format!("{}", s.value),
            };
            if s.signal.unit.is_empty() {
                format!("{}={v}", s.signal.name)
            } else {
                format!("{}={v} {}", s.signal.name, s.signal.unit)
            }
        })
        .collect();
    parts.join(", ")
}

/// The worst-case bus load of every phase ([`Phase::ALL`], the shot last).
#[derive(Debug, Clone)]
pub struct Budget {
    /// The bit rates used.
    pub timing: BusTiming,
    /// One report per phase, in [`Phase::ALL`]'s order.
    pub reports: Vec<LoadReport>,
}

/// The shot phase's share of the bus above which `can budget` warns.
pub const SHOT_BUDGET: f64 = 0.6;

impl Budget {
    /// The load of `db`'s messages at `rates` on a bus of `timing`.
    pub fn of(db: &Database, timing: BusTiming, rates: &Rates) -> Budget {
        Budget {
            timing,
            reports: Phase::ALL
                .iter()
                .map(|p| bus_load(db, timing, rates, *p))
                .collect(),
        }
    }

    /// Each phase's load, the shot phase by message, and a warning above
    /// [`SHOT_BUDGET`].
    pub fn text(&self) -> String {
        let mut out = String::new();
        _ = writeln!(
            out,
            "bus load, worst-case bit stuffing, {} kbit/s nominal / {} kbit/s data phase",
            self.timing.nominal_bps / 1e3,
            self.timing.data_bps / 1e3
        );
        for r in &self.reports {
            _ = writeln!(out, "  {:<22} {:5.1} %", r.phase.name(), r.total * 100.0);
        }
        if let Some(shot) = self.reports.last() {
            _ = writeln!(out, "\nshot phase by message:");
            _ = writeln!(
                out,
                "  {:<22} {:>10} {:>10} {:>8}",
                "message", "frames/s", "us/frame", "load"
            );
            for m in &shot.rows {
                _ = writeln!(
                    out,
                    "  {:<22} {:>10.1} {:>10.1} {:>7.2} %",
                    m.message,
                    m.frames_per_s,
                    m.frame_time_us,
                    m.load * 100.0
                );
            }
            if shot.total >= SHOT_BUDGET {
                _ = writeln!(out, "\nwarning: the shot phase is above the 60 % budget");
            }
        }
        out
    }
}

/// What `can budget --json` prints. Fields in name order: the document is
/// the one the command wrote when it built a `serde_json` map, whose keys
/// are sorted.
#[derive(Debug, Serialize)]
pub struct BudgetDoc<'a> {
    pub data_bps: f64,
    pub nominal_bps: f64,
    pub phases: Vec<PhaseDoc<'a>>,
    pub stuffing: &'static str,
}

/// One phase of a [`BudgetDoc`].
#[derive(Debug, Serialize)]
pub struct PhaseDoc<'a> {
    pub load_pct: f64,
    pub messages: Vec<MessageLoadDoc<'a>>,
    pub phase: &'static str,
}

/// One message's load in a [`PhaseDoc`].
#[derive(Debug, Serialize)]
pub struct MessageLoadDoc<'a> {
    pub frame_time_us: f64,
    pub frames_per_s: f64,
    pub load_pct: f64,
    pub message: &'a str,
}

impl Budget {
    /// The document of `--json`: every phase with its messages, loads in %.
    pub fn doc(&self) -> BudgetDoc<'_> {
        BudgetDoc {
            data_bps: self.timing.data_bps,
            nominal_bps: self.timing.nominal_bps,
            phases: self
                .reports
                .iter()
                .map(|r| PhaseDoc {
                    load_pct: r.total * 100.0,
                    messages: r
                        .rows
                        .iter()
                        .map(|m| MessageLoadDoc {
                            frame_time_us: m.frame_time_us,
                            frames_per_s: m.frames_per_s,
                            load_pct: m.load * 100.0,
                            message: &m.message,
                        })
                        .collect(),
                    phase: r.phase.name(),
                })
                .collect(),
            stuffing: "worst case",
        }
    }
}

/// One candump log line decoded through the DBC, as `can decode --json`
/// prints it (fields in name order, as [`BudgetDoc`]'s).
#[derive(Debug, Serialize)]
#[serde(untagged)]
pub enum DecodedLineDoc {
    /// The frame decoded: its message and signals by name.
    Decoded {
        bus: String,
        id: u32,
        message: String,
        signals: BTreeMap<String, SignalDoc>,
        t: String,
    },
    /// The frame did not decode: the frame and why.
    Failed {
        bus: String,
        error: String,
        frame: String,
        id: u32,
        t: String,
    },
}

/// One signal of a [`DecodedLineDoc::Decoded`].
#[derive(Debug, Serialize)]
pub struct SignalDoc {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    pub value: f64,
}

/// A candump log line through the DBC: the text line `can decode` prints
/// and the document `--json` prints (both with the time as the log wrote
/// it, `1700000000.123456`), and why the frame did not decode, if it did not.
#[derive(Debug)]
pub struct DecodedLine {
    pub text: String,
    pub doc: DecodedLineDoc,
    pub error: Option<Error>,
}

impl DecodedLine {
    /// Decodes `entry`'s frame through `db`.
    pub fn of(db: &Database, entry: &LogLine) -> DecodedLine {
        let t = format!("{}.{:06}", entry.secs, entry.micros);
        let bus = entry.iface.clone();
        let id = entry.frame.id().raw();
        match db.decode(&entry.frame) {
            Ok(d) => {
                let signals = d
                    .signals
                    .iter()
                    .map(|s| {
                        let doc = SignalDoc {
                            label: s.label.map(str::to_string),
                            unit: (!s.signal.unit.is_empty()).then(|| s.signal.unit.clone()),
                            value: s.value,
                        };
                        (s.signal.name.clone(), doc)
                    })
                    .collect();
                DecodedLine {
                    error: None,
                    text: format!("({t}) {bus} {}: {}", d.message.name, decoded_text(&d)),
                    doc: DecodedLineDoc::Decoded {
                        bus,
                        id,
                        message: d.message.name.clone(),
                        signals,
                        t,
                    },
                }
            }
            Err(e) => DecodedLine {
                text: format!("({t}) {bus} {}: {e}", entry.frame),
                doc: DecodedLineDoc::Failed {
                    bus,
                    error: e.to_string(),
                    frame: entry.frame.to_string(),
                    id,
                    t,
                },
                error: Some(e),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_lists_every_phase_and_the_shot_by_message() {
        let db = crate::builtin().unwrap();
        let b = Budget::of(db, BusTiming::of(db), &Rates::default());
        let text = b.text();
        assert_eq!(b.reports.len(), Phase::ALL.len());
        for p in Phase::ALL {
            assert!(text.contains(&format!("  {:<22} ", p.name())), "{text}");
        }
        assert!(text.contains("\nshot phase by message:\n"), "{text}");
        let slow = BusTiming {
            nominal_bps: 10e3,
            data_bps: 10e3,
        };
        let over = Budget::of(db, slow, &Rates::default()).text();
        assert!(
            over.ends_with("\nwarning: the shot phase is above the 60 % budget\n"),
            "{over}"
        );
    }

    #[test]
    fn the_budget_document_has_every_phase_in_percent() {
        let db = crate::builtin().unwrap();
        let b = Budget::of(db, BusTiming::of(db), &Rates::default());
        let doc = b.doc();
        assert_eq!(doc.nominal_bps, b.timing.nominal_bps);
        assert_eq!(doc.phases.len(), Phase::ALL.len());
        let shot = b.reports.last().unwrap();
        let last = doc.phases.last().unwrap();
        assert_eq!(last.phase, shot.phase.name());
        assert_eq!(last.load_pct, shot.total * 100.0);
        assert_eq!(last.messages.len(), shot.rows.len());
        assert_eq!(last.messages[0].message, shot.rows[0].message);
        assert_eq!(last.messages[0].load_pct, shot.rows[0].load * 100.0);
    }

    #[test]
    fn a_log_line_decodes_to_text_and_a_document() {
        let db = crate::builtin().unwrap();
        let frame = Frame::classic(crate::CanId::standard(0x7ff).unwrap(), &[1]).unwrap();
        let line = crate::candump::LogLine {
            secs: 1_700_000_000,
            micros: 42,
            iface: "vcan0".into(),
            frame,
        };
        let d = DecodedLine::of(db, &line);
        assert!(matches!(d.error, Some(Error::UnknownId { .. })), "{d:?}");
        assert!(
            d.text
                .starts_with("(1700000000.000042) vcan0 7FF#01: no message"),
            "{}",
            d.text
        );
        assert!(
            matches!(&d.doc, DecodedLineDoc::Failed { t, id: 0x7ff, .. } if t == "1700000000.000042")
        );
        // A frame of the DBC, encoded by the codec, decodes.
        let m = db.message_by_name("HOST_Abort").unwrap();
        let id = u16::try_from(m.id).unwrap();
        let good = Frame::classic(crate::CanId::standard(id).unwrap(), &vec![0; m.len]).unwrap();
        let d = DecodedLine::of(
            db,
            &crate::candump::LogLine {
                frame: good,
                ..line
            },
        );
        if let Some(e) = &d.error {
            // Zero bytes may be outside a value table: then it says so.
            assert!(d.text.ends_with(&e.to_string()), "{}", d.text);
        } else {
            assert!(
                d.text.starts_with("(1700000000.000042) vcan0 HOST_Abort: "),
                "{}",
                d.text
            );
            assert!(
                matches!(&d.doc, DecodedLineDoc::Decoded { message, .. } if message == "HOST_Abort")
            );
        }
    }

    #[test]
    fn undecodable_frames_say_why() {
        let db = crate::builtin().unwrap();
        let unknown = Frame::classic(crate::CanId::standard(0x7ff).unwrap(), &[1]).unwrap();
        let (message, text) = signals_text(db, &unknown);
        assert_eq!(message, None);
        assert!(text.starts_with("no message with identifier"), "{text}");
    }
}
