//! A report's numbers for people: the lines `sledctl report` prints under
//! the files it wrote — how the test ended, what the record holds, pulse
//! acceptance, each channel's peak and scores, HIC, exceeded limits and the
//! head-velocity check.

use std::fmt::Write as _;

use crate::analysis::{ComparisonInfo, Report};

impl Report {
    /// The summary, one line per item, each ending in a newline.
    pub fn summary_text(&self) -> String {
        let mut out = String::new();
        let e = &self.ending;
        _ = writeln!(
            out,
            "test {} ({}, seat {}): {}{}",
            self.test.test_id,
            self.test.pulse,
            self.test.seat,
            e.outcome,
            e.reason
                .as_ref()
                .map(|r| format!(" ({r})"))
                .unwrap_or_default()
        );
        _ = writeln!(out, "  record: {}", e.summary);
        if e.lost_messages > 0 {
            _ = writeln!(out, "  lost messages: {}", e.lost_messages);
        }
        match &self.pulse_acceptance {
            Some(a) => {
                let v = &a.verdict;
                _ = writeln!(
                    out,
                    "  pulse acceptance ({}): {} (peak {:.2} g, rise {:.4} s, ΔV {:.2} m/s)",
                    a.rule,
                    v.word(),
                    v.peak_g,
                    v.rise_time_s,
                    v.delta_v_mps
                );
            }
            None => _ = writeln!(out, "  pulse acceptance: not judged"),
        }
        for c in &self.channels {
            let Some(p) = c.peak else { continue };
            let score = |x: &Option<ComparisonInfo>| {
                x.as_ref()
                    .map(|x| {
                        format!(
                            "{:+.1} %, R {:.3}",
                            x.peak_difference_pct.unwrap_or(f64::NAN),
                            x.rating.total
                        )
                    })
                    .unwrap_or_else(|| "-".into())
            };
            _ = writeln!(
                out,
                "  {:<20} peak {:>10.4} {:<4} at {:>6.1} ms   prediction {:<18} lockstep {}",
                c.name,
                p.value,
                c.unit,
                p.time_ms,
                score(&c.prediction),
                score(&c.lockstep)
            );
        }
        if let Some(h) = &self.hic {
            _ = writeln!(
                out,
                "  HIC15 {:.0}, HIC36 {:.0}",
                h.hic15.value, h.hic36.value
            );
        }
        for l in self.limits.iter().filter(|l| !l.passed) {
            _ = writeln!(
                out,
                "  limit exceeded: {} ({}) {:.1} {} against {:.1} {}",
                l.output, l.source, l.peak.value, l.unit, l.limit, l.unit
            );
        }
        if let Some(h) = &self.head_impact {
            for c in &h.checks {
                _ = writeln!(
                    out,
                    "  head velocity ({}) {:.0} in/s against {:.0} in/s (foam {}, {} in): {}",
                    c.source,
                    c.head_velocity_in_s,
                    h.limiting_velocity_in_s,
                    h.foam,
                    h.thickness_in,
                    if c.exceeds { "exceeds" } else { "within" }
                );
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::fixture::{FixtureOptions, write_shot};
    use crate::{ReportOptions, Shot, analyze};

    #[test]
    fn the_summary_says_how_the_test_ended_and_scores_each_channel() {
        let dir = tempfile::tempdir().unwrap();
        let f = write_shot(
            dir.path(),
            &FixtureOptions {
                test_id: "fixture-summary".into(),
                can: false,
                ..Default::default()
            },
        )
        .unwrap();
        let shot = Shot::open(&f.path).unwrap();
        let report = analyze(&shot, &ReportOptions::default()).unwrap();
        let text = report.summary_text();
        assert!(text.starts_with("test fixture-summary ("), "{text}");
        assert!(
            text.lines().nth(1).unwrap().starts_with("  record: "),
            "{text}"
        );
        assert!(text.contains("  pulse acceptance"), "{text}");
        assert!(
            text.lines()
                .any(|l| l.trim_start().starts_with("belt_load ")
                    && l.contains(" peak ")
                    && l.contains("lockstep")),
            "{text}"
        );
        assert!(text.ends_with('\n'));
    }
}
