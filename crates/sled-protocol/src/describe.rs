//! Frames and bus budgets for people: a decoded frame's signals as
//! `Name=value unit` text (`sledctl can dump --decode`, `can decode`), and
//! the worst-case bus load of every phase with the shot phase by message
//! (`sledctl can budget`). Pure text; the caller prints.

use std::fmt::Write as _;

use crate::busload::{BusTiming, LoadReport, Phase, Rates, bus_load};
use crate::{Database, Frame};

/// `Name=value unit` pairs of a decoded frame, or why it did not decode.
pub fn signals_text(db: &Database, frame: &Frame) -> (Option<String>, String) {
    match db.decode(frame) {
        Ok(d) => {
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
            (Some(d.message.name.clone()), parts.join(", "))
        }
        Err(e) => (None, e.to_string()),
    }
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
    fn undecodable_frames_say_why() {
        let db = crate::builtin().unwrap();
        let unknown = Frame::classic(crate::CanId::standard(0x7ff).unwrap(), &[1]).unwrap();
        let (message, text) = signals_text(db, &unknown);
        assert_eq!(message, None);
        assert!(text.starts_with("no message with identifier"), "{text}");
    }
}
