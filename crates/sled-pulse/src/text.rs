//! The catalog and the profiler for people: the pulse list and one pulse
//! (`sledctl pulse list|show`), and a profile with its limits, distortion,
//! phases and the command's acceptance (`sledctl profile`). Pure text; the
//! caller prints.

use std::fmt::Write as _;

use serde::Serialize;

use crate::{AcceptanceReport, Profile, PulseSummary};

/// What `sledctl profile --json` prints: the pulse, the rig, the moving
/// mass, the profile and the command judged by the pulse's acceptance rule.
#[derive(Debug, Serialize)]
pub struct ProfileDoc<'a> {
    pub pulse: &'a str,
    pub rig: &'a str,
    pub moving_mass_kg: f64,
    #[serde(flatten)]
    pub profile: &'a Profile,
    /// The command judged by the pulse's acceptance rule, if it has one.
    pub command_acceptance: Option<AcceptanceReport>,
}

/// Every pulse of a list, one line each, with its numbers.
pub fn list_text(s: &[PulseSummary]) -> String {
    let mut out = String::new();
    let w = s.iter().map(|p| p.id.len()).max().unwrap_or(6).clamp(6, 34);
    _ = writeln!(
        out,
        "{:w$}  {:10}  {:>7}  {:>9}  {:>7}  {:>8}  title",
        "id", "family", "peak g", "duration", "rise s", "ΔV ft/s"
    );
    for p in s {
        let id = if p.id.len() > w {
            format!("{}…", &p.id[..w - 1])
        } else {
            p.id.clone()
        };
        _ = writeln!(
            out,
            "{id:w$}  {:10}  {:>7.2}  {:>8.4}s  {:>7.4}  {:>8.2}  {}",
            p.family, p.peak_g, p.duration_s, p.rise_time_s, p.delta_v_fps, p.title
        );
    }
    out
}

/// One pulse: its numbers, provenance and acceptance rule.
pub fn show_text(p: &PulseSummary) -> String {
    let mut out = String::new();
    _ = writeln!(out, "{}  {}", p.id, p.title);
    _ = writeln!(out, "  family      {}", p.family);
    _ = writeln!(out, "  peak        {:.3} g", p.peak_g);
    _ = writeln!(out, "  duration    {:.4} s", p.duration_s);
    _ = writeln!(out, "  rise time   {:.4} s (start to peak)", p.rise_time_s);
    _ = writeln!(
        out,
        "  ΔV          {:.3} m/s = {:.2} ft/s = {:.4} G·s",
        p.delta_v_mps, p.delta_v_fps, p.delta_v_gs
    );
    let prov = &p.provenance;
    if !prov.source.is_empty() {
        _ = writeln!(out, "  source      {}", prov.source);
    }
    if !prov.stated.is_empty() {
        _ = writeln!(out, "  stated by the source:");
        for s in &prov.stated {
            _ = writeln!(out, "    - {s}");
        }
    }
    if !prov.reconstructed.is_empty() {
        _ = writeln!(out, "  reconstructed here:");
        for r in &prov.reconstructed {
            _ = writeln!(out, "    - {}: {}", r.value, r.why);
        }
    }
    if let Some(r) = &p.acceptance {
        _ = writeln!(out, "  acceptance  {}", r.source);
        _ = writeln!(
            out,
            "    peak ≥ {:.2} g, onset to peak ≤ {:.4} s, ΔV ≥ {:.2} m/s ({:.1} ft/s); onset at {:.2} g",
            r.peak_g_min,
            r.rise_time_s_max,
            r.delta_v_mps_min,
            r.delta_v_mps_min / sled_units::constants::FOOT_M,
            r.onset_g
        );
        _ = writeln!(
            out,
            "    orientation: pitch {:.0}°, yaw {:.0}° — {}",
            r.orientation.pitch_deg, r.orientation.yaw_deg, r.orientation.description
        );
        if r.corridor.is_none() {
            _ = writeln!(out, "    corridor: none");
        }
    }
    out
}

/// Whether `pulse` can be flown on `rig`: every limit, the command against
/// the target, the phases, and the command against the acceptance rule.
pub fn profile_text(
    pulse: &str,
    rig: &str,
    p: &Profile,
    acceptance: Option<&AcceptanceReport>,
) -> String {
    let mut out = String::new();
    let verdict = if p.feasible {
        "can be flown"
    } else {
        "CANNOT be flown"
    };
    _ = writeln!(out, "{pulse} on rig `{rig}`: {verdict}");
    for l in &p.limits {
        let mark = if l.ok { "ok  " } else { "FAIL" };
        _ = writeln!(out, "  {mark} {:15} {}", l.name, l.message);
    }
    let d = &p.distortion;
    _ = writeln!(out, "command versus target:");
    _ = writeln!(
        out,
        "  peak {:.2} g vs {:.2} g ({:+.2} %), ΔV {:.3} m/s vs {:.3} m/s ({:+.3} %)",
        d.command_peak_g,
        d.target_peak_g,
        d.peak_change_pct,
        d.command_delta_v_mps,
        d.target_delta_v_mps,
        d.delta_v_change_pct
    );
    _ = writeln!(
        out,
        "  rise {:.4} s vs {:.4} s, largest error {:.2} g (rms {:.3} g), command leads by {:.4} s",
        d.command_rise_time_s, d.target_rise_time_s, d.max_abs_error_g, d.rms_error_g, d.lead_s
    );
    _ = writeln!(
        out,
        "  smoothing: {:.4} s for the actuator bandwidth, {:.4} s for the jerk limit",
        d.bandwidth_kernel_s, d.jerk_kernel_s
    );
    let ph = &p.phases;
    _ = writeln!(
        out,
        "phases: hold to {:.3} s, pulse to {:.3} s, brake {:.3}-{:.3} s, at rest to {:.3} s",
        ph.hold_end_s, ph.pulse_end_s, ph.brake_start_s, ph.brake_end_s, ph.end_s
    );
    if let Some(a) = acceptance {
        let verdict = if a.passed { "meets" } else { "does NOT meet" };
        _ = writeln!(out, "the command {verdict} {}:", a.rule_id);
        for c in &a.checks {
            let mark = if c.ok { "ok  " } else { "FAIL" };
            _ = writeln!(
                out,
                "  {mark} {:10} {} (required {})",
                c.name, c.measured, c.required
            );
        }
        if !a.passed {
            _ = writeln!(
                out,
                "  (a target at the rule's minimums loses a little peak to the actuator's smoothing: fly a target above them)"
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Pulse, RigLimits, Shape, profile};
    use sled_units::STANDARD_GRAVITY_MPS2 as G;

    fn rig(max_accel_g: f64) -> RigLimits {
        RigLimits {
            max_accel_mps2: max_accel_g * G,
            ..crate::profile::tests::rig()
        }
    }

    #[test]
    fn the_list_has_a_header_and_a_line_per_pulse() {
        let a = Pulse::from_shape("fig17:3", "standard", Shape::triangle(20.0, 0.2)).summary();
        let long = Pulse::from_shape("x".repeat(40), "long", Shape::triangle(10.0, 0.1)).summary();
        let text = list_text(&[a, long]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3, "{text}");
        assert!(lines[0].starts_with("id "), "{text}");
        assert!(lines[1].starts_with("fig17:3 "), "{text}");
        assert!(lines[1].contains("  20.00  "), "{text}");
        // Ids longer than 34 characters are cut with an ellipsis.
        assert!(
            lines[2].starts_with(&format!("{}…", "x".repeat(33))),
            "{text}"
        );
    }

    #[test]
    fn one_pulse_shows_its_numbers() {
        let s = Pulse::from_shape("p", "a pulse", Shape::triangle(20.0, 0.2)).summary();
        let text = show_text(&s);
        assert!(text.starts_with("p  a pulse\n"), "{text}");
        assert!(text.contains("  peak        20.000 g\n"), "{text}");
        assert!(text.contains("  duration    0.2000 s\n"), "{text}");
        assert!(!text.contains("acceptance"), "{text}");
    }

    #[test]
    fn a_profile_says_whether_it_can_be_flown() {
        let shape = Shape::triangle(20.0, 0.2);
        let ok = profile(&shape, &rig(40.0)).unwrap();
        let text = profile_text("fig17:3", "mock", &ok, None);
        assert!(
            text.starts_with("fig17:3 on rig `mock`: can be flown\n"),
            "{text}"
        );
        assert!(text.contains("\nphases: hold to "), "{text}");
        let weak = profile(&shape, &rig(10.0)).unwrap();
        let text = profile_text("fig17:3", "weak", &weak, None);
        assert!(
            text.starts_with("fig17:3 on rig `weak`: CANNOT be flown\n"),
            "{text}"
        );
        assert!(text.contains("  FAIL "), "{text}");
    }
}
