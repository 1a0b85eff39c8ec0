//! The report as one self-contained HTML page: every figure inline (SVG),
//! tables of peaks, scores, pulse acceptance, limits, HIC, the head-velocity
//! check, test metadata, how the test ended, losses, the real-time grant and
//! the pre-shot zero offsets. No scripts, no external resources: it opens
//! from a file, a mail attachment or an archive years later. Every number
//! carries its unit.

use std::fmt::Write as _;

use crate::analysis::{ComparisonInfo, PeakInfo, Report};
use crate::shot::MetaTable;

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            other => out.push(other),
        }
    }
    out
}

/// `v` with four significant digits (no exponent for everyday magnitudes).
pub fn sig(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..=8).contains(&mag) {
        return format!("{v:.3e}");
    }
    let digits = (3 - mag).clamp(0, 9) as usize;
    format!("{v:.digits$}")
}

/// A value with its unit: `4027 lbf`.
pub fn q(v: f64, unit: &str) -> String {
    if unit.is_empty() || unit == "1" {
        sig(v)
    } else {
        format!("{} {}", sig(v), unit)
    }
}

fn ms(v: f64) -> String {
    format!("{v:.1} ms")
}

fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_string(), |p| format!("{p:+.1} %"))
}

fn yes_no(ok: bool) -> &'static str {
    if ok {
        "<span class=\"pass\">pass</span>"
    } else {
        "<span class=\"fail\">fail</span>"
    }
}

/// `pass`/`fail`, or `INVALID` when the data are not valid for acceptance.
fn verdict(ok: bool, invalid: Option<&String>) -> String {
    match invalid {
        Some(why) => format!("<span class=\"fail\">INVALID</span> ({})", escape(why)),
        None => yes_no(ok).to_string(),
    }
}

/// The summary-box line of the missing samples (the host's counts).
fn missing_line(h: &mut String, e: &crate::analysis::EndingInfo) {
    match (&e.gaps, &e.invalid) {
        (None, _) => h.push_str(
            "<li>Missing samples: not counted in this record (written before the host counted them); gaps found on the time base are in the notes.</li>\n",
        ),
        (Some(g), Some(why)) => {
            let _ = writeln!(
                h,
                "<li class=\"fail\"><b>Data INVALID for acceptance and scoring</b>: {} ({} samples missing in all; the interpolated spans are shaded in the figures).</li>",
                escape(why),
                g.total_missing()
            );
        }
        (Some(g), None) => {
            let n = g.total_missing();
            let with: Vec<String> = g
                .channels
                .iter()
                .filter(|c| c.missing_samples > 0)
                .map(|c| format!("{} {}", escape(&c.channel), c.missing_samples))
                .collect();
            let _ = writeln!(
                h,
                "<li{}>Missing samples: {n}{} — within the rig's limits{}.</li>",
                if n > 0 { " class=\"warn\"" } else { "" },
                if with.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", with.join(", "))
                },
                if n > 0 {
                    "; filled by linear interpolation, shaded in the figures"
                } else {
                    ""
                }
            );
        }
    }
}

fn peak(p: &Option<PeakInfo>, unit: &str) -> String {
    match p {
        Some(p) => format!("{} at {}", q(p.value, unit), ms(p.time_ms)),
        None => "—".into(),
    }
}

const STYLE: &str = r#"
body { font-family: "DejaVu Sans", Arial, Helvetica, sans-serif; margin: 1.5em auto; max-width: 1150px; color: #222; line-height: 1.35; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #bbb; margin-top: 1.8em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.n { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.pass { color: #106010; font-weight: bold; }
.fail { color: #b00000; font-weight: bold; }
.warn { color: #8a5a00; }
.summary { background: #f7f7f7; border: 1px solid #ccc; padding: 0.6em 1em; }
figure { margin: 1.2em 0; page-break-inside: avoid; }
figure svg { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; }
.note { font-size: 0.9em; color: #444; }
"#;

/// The page. `figures` are (id, title, caption, SVG text, PNG file name) in order.
pub fn page(report: &Report, figures: &[(String, String, String, String, String)]) -> String {
    let mut h = String::with_capacity(1 << 20);
    let t = &report.test;
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>Sled test {} — {}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        escape(&t.test_id),
        escape(&t.pulse)
    );
    let _ = writeln!(
        h,
        "<h1>Sled test report: {}</h1>\n<p>Pulse <b>{}</b>, seat {}, rig {}{}.</p>",
        escape(&t.test_id),
        escape(&t.pulse),
        escape(&t.seat),
        escape(&t.rig),
        t.started_utc
            .as_ref()
            .map(|d| format!(", started {}", escape(d)))
            .unwrap_or_default()
    );
    summary(&mut h, report);
    test_table(&mut h, report);
    ending(&mut h, report);
    acceptance(&mut h, report);
    comparisons(&mut h, report);
    corridor(&mut h, report);
    limits(&mut h, report);
    hic(&mut h, report);
    head_impact(&mut h, report);
    design(&mut h, report);
    figures_section(&mut h, figures);
    preshot(&mut h, report);
    notes(&mut h, report);
    h.push_str("</body>\n</html>\n");
    h
}

fn summary(h: &mut String, r: &Report) {
    h.push_str("<div class=\"summary\" id=\"summary\"><ul>\n");
    let e = &r.ending;
    let _ = writeln!(
        h,
        "<li>Test ended: <b>{}</b>{}. {}</li>",
        escape(&e.outcome),
        e.reason
            .as_ref()
            .map(|x| format!(" ({})", escape(x)))
            .unwrap_or_default(),
        escape(&e.summary)
    );
    if e.lost_messages > 0 {
        let _ = writeln!(
            h,
            "<li class=\"fail\">{} messages were lost to full queues (see “How the test ended”).</li>",
            e.lost_messages
        );
    }
    missing_line(h, e);
    match &r.pulse_acceptance {
        Some(a) => {
            let _ = writeln!(
                h,
                "<li>Pulse acceptance ({}): {}</li>",
                escape(&a.rule),
                verdict(a.passed, a.invalid.as_ref())
            );
        }
        None => h.push_str("<li>Pulse acceptance: not judged (see notes).</li>\n"),
    }
    if let Some(x) = &r.hic {
        let _ = writeln!(
            h,
            "<li>HIC15 {}, HIC36 {} (head resultant peak {}).</li>",
            sig(x.hic15.value),
            sig(x.hic36.value),
            q(x.peak_resultant_g, "g")
        );
    }
    if !r.limits.is_empty() {
        let failed = r.limits.iter().filter(|l| !l.passed).count();
        let _ = writeln!(
            h,
            "<li>Configured limits: {} checked, {} exceeded.</li>",
            r.limits.len(),
            failed
        );
    }
    if let Some(hi) = &r.head_impact {
        let worst = hi
            .checks
            .iter()
            .map(|c| c.head_velocity_in_s)
            .fold(0.0, f64::max);
        let _ = writeln!(
            h,
            "<li>Head velocity {} against the {} in foam-{} seat-back cushion's limiting velocity {}: {}.</li>",
            q(worst, "in/s"),
            sig(hi.thickness_in),
            hi.foam,
            q(hi.limiting_velocity_in_s, "in/s"),
            if hi.checks.iter().any(|c| c.exceeds) {
                "<span class=\"fail\">exceeded</span>"
            } else {
                "<span class=\"pass\">within</span>"
            }
        );
    }
    h.push_str("</ul></div>\n");
}

fn test_table(h: &mut String, r: &Report) {
    let t = &r.test;
    h.push_str("<h2 id=\"test\">Test</h2>\n<table>\n");
    let mut row = |k: &str, v: String| {
        let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", escape(k), v);
    };
    row("test id", escape(&t.test_id));
    if let Some(d) = &t.description {
        row("description", escape(d));
    }
    row("pulse", escape(&t.pulse));
    row("seat", escape(&t.seat));
    row("rig", escape(&t.rig));
    row("software", escape(&t.software));
    row(
        "started (UTC)",
        escape(t.started_utc.as_deref().unwrap_or("—")),
    );
    row("record", escape(&t.record));
    row(
        "acceptance rule",
        escape(t.acceptance_rule.as_deref().unwrap_or("none")),
    );
    if let Some(s) = &t.simulator {
        row(
            "simulator",
            escape(&format!(
                "seat {}, load limiter {}, belt slack {}, {}, QUO {}, {} ({})",
                s.seat,
                q(s.load_limiter_lbf, "lbf"),
                q(s.belt_slack_in, "in"),
                match s.harness_slack_in {
                    Some(x) => format!("harness with {} slack", q(x, "in")),
                    None => "no harness".into(),
                },
                sig(s.quo),
                s.method,
                s.source
            )),
        );
        for c in &s.changes {
            row(
                &format!("changed {}", c.code),
                escape(&format!(
                    "{} → {}",
                    q(c.recorded, &c.unit),
                    q(c.new, &c.unit)
                )),
            );
        }
    }
    let tz = &r.time_zero;
    row(
        "time zero",
        escape(&format!(
            "first crossing of {} on the filtered sled acceleration: measured {}, prediction (command pulse) {}; evaluation to {} after time zero",
            q(tz.onset_g, "g"),
            tz.measured_s.map_or("not found".into(), |v| q(v, "s")),
            tz.prediction_s.map_or("not found".into(), |v| q(v, "s")),
            ms(tz.evaluation_end_ms)
        )),
    );
    for (bus, n) in &t.can_frames {
        row(&format!("CAN frames on {bus}"), format!("{n}"));
    }
    h.push_str("</table>\n");
}

fn ending(h: &mut String, r: &Report) {
    let e = &r.ending;
    h.push_str("<h2 id=\"ending\">How the test ended</h2>\n<table>\n");
    let _ = writeln!(
        h,
        "<tr><th>outcome</th><td>{}</td></tr>",
        escape(&e.outcome)
    );
    if let Some(reason) = &e.reason {
        let _ = writeln!(h, "<tr><th>reason</th><td>{}</td></tr>", escape(reason));
    }
    let _ = writeln!(h, "<tr><th>record</th><td>{}</td></tr>", escape(&e.summary));
    let i = &e.integrity;
    let _ = writeln!(
        h,
        "<tr><th>file</th><td>{}: {} of {} bytes readable, {} of {} chunks intact, {} damaged, {} messages, about {} lost to damage</td></tr>",
        i.state.word(),
        i.readable_bytes,
        i.file_bytes,
        i.chunks,
        i.total_chunks,
        i.damaged_chunks,
        i.messages,
        i.lost_messages_estimate
    );
    let _ = writeln!(
        h,
        "<tr><th>lost messages</th><td class=\"n\">{}</td></tr>",
        e.lost_messages
    );
    let _ = writeln!(
        h,
        "<tr><th>missing samples</th><td class=\"n\">{}</td></tr>",
        e.missing_samples
            .map_or_else(|| "not counted".to_string(), |n| n.to_string())
    );
    h.push_str("</table>\n");
    if !e.losses.is_empty() {
        h.push_str("<table><tr><th>topic</th><th>producer</th><th>lost</th><th>from</th><th>to</th></tr>\n");
        for l in &e.losses {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
                escape(&l.topic),
                escape(&l.producer),
                l.lost,
                q(l.first_s, "s"),
                q(l.last_s, "s")
            );
        }
        h.push_str("</table>\n");
    }
}

fn acceptance(h: &mut String, r: &Report) {
    h.push_str("<h2 id=\"acceptance\">Pulse acceptance</h2>\n");
    let Some(a) = &r.pulse_acceptance else {
        h.push_str("<p>Not judged: the record lacks the test or the sled acceleration, or its pulse is not in the shipped catalog (see notes).</p>\n");
        return;
    };
    let _ = writeln!(
        h,
        "<p>Rule <b>{}</b> ({}), on the sled acceleration filtered CFC {}: {}.</p>",
        escape(&a.rule),
        escape(&a.source),
        a.cfc,
        verdict(a.passed, a.invalid.as_ref())
    );
    // A tracking rule: its checks as the host judged them.
    let Some(x) = &a.result else {
        h.push_str(
            "<table><tr><th>criterion</th><th>required</th><th>measured</th><th>result</th></tr>\n",
        );
        for c in &a.verdict.checks {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
                escape(&c.name),
                escape(&c.required),
                escape(&c.measured),
                yes_no(c.ok)
            );
        }
        h.push_str("</table>\n");
        return;
    };
    h.push_str("<table><tr><th>criterion</th><th>required</th><th>measured</th><th>margin</th><th>result</th></tr>\n");
    let mut crit = |name: &str,
                    c: &sled_analysis::acceptance::Criterion,
                    unit: &str,
                    bound: &str| {
        let _ = writeln!(
            h,
            "<tr><td>{name}</td><td class=\"n\">{bound} {}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
            q(c.required, unit),
            q(c.measured, unit),
            q(c.margin, unit),
            yes_no(c.passed)
        );
    };
    crit("peak", &x.peak_g, "g", "≥");
    crit("rise time (onset to peak)", &x.rise_time_s, "s", "≤");
    crit("ΔV (whole pulse)", &x.delta_v_mps, "m/s", "≥");
    if let Some(c) = &x.corridor {
        let _ = writeln!(
            h,
            "<tr><td>corridor</td><td class=\"n\">within ± {}</td><td class=\"n\">worst {} below the lower bound at {}, {} above the upper bound</td><td class=\"n\">{}</td><td>{}</td></tr>",
            q(c.tolerance_g, "g"),
            q(c.worst_shortfall_g.max(0.0), "g"),
            q(c.shortfall_at_s, "s"),
            q(c.worst_excess_g.max(0.0), "g"),
            if c.covered {
                "covered"
            } else {
                "not covered by the record"
            },
            yes_no(c.passed)
        );
    }
    h.push_str("</table>\n");
    let _ = writeln!(
        h,
        "<p class=\"note\">Onset (impact) {} ; peak at {}; ΔV integrated from {} to {}{}{} (times on the record's clock).</p>",
        q(x.time_zero_s, "s"),
        q(x.peak_time_s, "s"),
        q(x.pulse_start_s, "s"),
        q(x.pulse_end_s, "s"),
        if x.pulse_start_cut || x.pulse_end_cut {
            ", a tail cut at a quarter of the pulse width"
        } else {
            ""
        },
        if x.pulse_end_is_record_end {
            ", the pulse runs to the end of the record"
        } else {
            ""
        }
    );
}

fn comparison_cells(c: &Option<ComparisonInfo>, unit: &str) -> String {
    match c {
        Some(c) => format!(
            "<td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{:+.1} ms</td><td class=\"n\">{:.3}</td><td class=\"n\">{:.3}</td><td class=\"n\">{:.3}</td><td class=\"n\">{:.3}</td><td class=\"n\"><b>{:.3}</b> ({})</td>",
            peak(&Some(c.simulated_peak), unit),
            pct(c.peak_difference_pct),
            c.peak_time_difference_ms,
            c.rating.corridor,
            c.rating.phase,
            c.rating.magnitude,
            c.rating.slope,
            c.rating.total,
            format!("{:?}", c.rating.grade).to_lowercase()
        ),
        None => "<td colspan=\"8\">—</td>".into(),
    }
}

fn comparisons(h: &mut String, r: &Report) {
    h.push_str("<h2 id=\"peaks\">Peaks and scores</h2>\n");
    h.push_str("<p class=\"note\">Peaks are the largest magnitude in the evaluation interval, times after time zero. Difference = (|simulated| − |measured|)/|measured|. Ratings are ISO/TS 18571 (corridor, phase, magnitude, slope, total; 1 is identical), measured as the reference, on a 10 kHz time base over the evaluation interval.</p>\n");
    h.push_str("<table><tr><th>channel</th><th>CFC</th><th>rate</th><th>measured peak</th><th>of full scale</th><th>zero offset</th><th>simulator output</th></tr>\n");
    for c in &r.channels {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
            escape(&c.name),
            c.cfc.map_or("none".into(), |x| format!("{x}")),
            q(c.sample_rate_hz, "Hz"),
            peak(&c.peak, &c.unit),
            c.peak_of_full_scale_pct
                .map_or("—".into(), |p| format!("{p:.1} %")),
            c.zero_offset.map_or("—".into(), |z| q(z, &c.unit)),
            c.sim
                .as_ref()
                .map(|s| format!(
                    "{}{}",
                    escape(s),
                    if c.sim_sign < 0.0 {
                        " (sign reversed)"
                    } else {
                        ""
                    }
                ))
                .unwrap_or_else(|| "—".into())
        );
    }
    h.push_str("</table>\n");
    type Pick = fn(&crate::analysis::ChannelReport) -> &Option<ComparisonInfo>;
    let runs: Vec<(&str, Pick)> = vec![
        ("prediction (on the command pulse)", |c| &c.prediction),
        (
            "simulation on the measured pulse (lockstep or replay)",
            |c| &c.lockstep,
        ),
    ];
    for (title, get) in runs {
        let _ = writeln!(h, "<h3>Measured against the {}</h3>", escape(title));
        h.push_str("<table><tr><th>channel</th><th>measured peak</th><th>simulated peak</th><th>difference</th><th>Δt of peak</th><th>corridor</th><th>phase</th><th>magnitude</th><th>slope</th><th>total</th></tr>\n");
        for c in r.channels.iter().filter(|c| get(c).is_some()) {
            let measured = get(c).as_ref().map(|x| x.measured_peak);
            let _ = writeln!(
                h,
                "<tr><td>{} ({})</td><td class=\"n\">{}</td>{}</tr>",
                escape(&c.name),
                escape(&c.unit),
                peak(&measured, &c.unit),
                comparison_cells(get(c), &c.unit)
            );
        }
        h.push_str("</table>\n");
    }
}

/// The prediction corridor: each banded channel's measured peak against its
/// 90 % band, and the readings that were varied.
fn corridor(h: &mut String, r: &Report) {
    let Some(c) = &r.corridor else {
        return;
    };
    // A replay's corridor runs on the measured sled acceleration and is
    // read against the replay; a shot's on the command pulse, against the
    // prediction.
    let measured = c.pulse.starts_with("measured");
    h.push_str("<h2 id=\"prediction-corridor\">Prediction corridor (90 % bands)</h2>\n");
    let failed = if c.failed > 0 {
        format!(", {} failed and left out", c.failed)
    } else {
        String::new()
    };
    let who = if measured {
        format!(
            "The replay ran the simulator {} times (Latin hypercube, seed {}{failed}) on the shot's {} sled acceleration",
            c.samples,
            c.seed,
            escape(&c.pulse)
        )
    } else {
        format!(
            "Before the shot the host ran the simulator {} times (Latin hypercube, seed {}{failed}) on the {} pulse",
            c.samples,
            c.seed,
            escape(&c.pulse)
        )
    };
    let _ = writeln!(
        h,
        "<p class=\"note\">{who}, each run with its own draw of the model's uncertain readings (below). A band is the 5th to 95th percentile of the {} peak, read as the channel reads the simulation (the value at rest removed for a zeroed channel); the figures shade the same band over time. A measured peak outside its band is worth a look: the seat, the dummy or the rig did something the model's uncertainty does not cover.</p>",
        if measured {
            "re-simulated"
        } else {
            "predicted"
        }
    );
    let _ = writeln!(
        h,
        "<table><tr><th>channel</th><th>measured peak</th><th>{} peak</th><th>p05</th><th>p50</th><th>p95</th><th>verdict</th></tr>",
        if measured { "replayed" } else { "predicted" }
    );
    for ch in &r.channels {
        let Some(b) = ch.band else { continue };
        let simulated = if measured {
            &ch.lockstep
        } else {
            &ch.prediction
        };
        let predicted = simulated.as_ref().map(|p| p.simulated_peak.value);
        let verdict = match b.inside {
            Some(true) => "<span class=\"pass\">inside</span>".to_string(),
            Some(false) if b.p05 == b.p95 => "<span class=\"fail\">outside</span> (the band has no width: no uncertain reading moves this peak)".to_string(),
            Some(false) => "<span class=\"fail\">outside</span>".to_string(),
            None => "— (no measured peak)".to_string(),
        };
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{verdict}</td></tr>",
            escape(&ch.name),
            peak(&ch.peak, &ch.unit),
            predicted.map_or("—".into(), |v| q(v, &ch.unit)),
            q(b.p05, &ch.unit),
            q(b.p50, &ch.unit),
            q(b.p95, &ch.unit),
        );
    }
    h.push_str("</table>\n<h3>The uncertain readings varied</h3>\n<table><tr><th>reading</th><th>distribution</th><th>why it is uncertain</th></tr>\n");
    for i in &c.inputs {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&i.code),
            escape(&i.distribution),
            escape(&i.reason)
        );
    }
    h.push_str("</table>\n");
}

fn limits(h: &mut String, r: &Report) {
    h.push_str("<h2 id=\"limits\">Loads against the test's limits</h2>\n");
    if r.limits.is_empty() {
        h.push_str("<p>The test configures no limits.</p>\n");
    } else {
        h.push_str("<table><tr><th>output</th><th>source</th><th>peak</th><th>limit</th><th>margin</th><th>result</th></tr>\n");
        for l in &r.limits {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">|x| ≤ {}</td><td class=\"n\">{} ({})</td><td>{}</td></tr>",
                escape(&l.output),
                escape(&l.source),
                peak(&Some(l.peak), &l.unit),
                q(l.limit, &l.unit),
                q(l.margin, &l.unit),
                l.margin_pct.map_or("—".into(), |p| format!("{p:.1} %")),
                yes_no(l.passed)
            );
        }
        h.push_str("</table>\n");
    }
    if !r.unlimited_loads.is_empty() {
        h.push_str("<p>Belt and seat loads with no configured limit:</p>\n<table><tr><th>output</th><th>source</th><th>peak</th></tr>\n");
        for l in &r.unlimited_loads {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td></tr>",
                escape(&l.output),
                escape(&l.source),
                peak(&Some(l.peak), &l.unit)
            );
        }
        h.push_str("</table>\n");
    }
}

fn hic(h: &mut String, r: &Report) {
    h.push_str("<h2 id=\"hic\">Head injury criterion</h2>\n");
    let Some(x) = &r.hic else {
        h.push_str("<p>No head accelerometer in the record.</p>\n");
        return;
    };
    let _ = writeln!(
        h,
        "<p>Resultant of {} ({}), peak {} at {}.</p>\n<table><tr><th></th><th>value</th><th>t1</th><th>t2</th></tr>\n<tr><td>HIC15</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>\n<tr><td>HIC36</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>\n</table>",
        escape(&x.channels.join(", ")),
        x.cfc.map_or("unfiltered".into(), |c| format!("CFC {c}")),
        q(x.peak_resultant_g, "g"),
        ms(x.peak_time_ms),
        sig(x.hic15.value),
        ms(x.hic15.t1_ms),
        ms(x.hic15.t2_ms),
        sig(x.hic36.value),
        ms(x.hic36.t1_ms),
        ms(x.hic36.t2_ms)
    );
}

fn head_impact(h: &mut String, r: &Report) {
    h.push_str(
        "<h2 id=\"head-impact\">Head velocity against the seat-back cushion (Chapter 4)</h2>\n",
    );
    let Some(x) = &r.head_impact else {
        h.push_str("<p>No head velocity in the record.</p>\n");
        return;
    };
    let _ = writeln!(
        h,
        "<p>Cushion: Table VII foam {} ({}), {} thick; head {}, k = {}. Strain-limit velocity {}, tolerance-limit velocity {}: limiting velocity <b>{}</b> (governed by the {}).</p>",
        x.foam,
        escape(&x.foam_description),
        q(x.thickness_in, "in"),
        q(x.head_weight_lb, "lb"),
        sig(x.head_k),
        q(x.strain_limit_velocity_in_s, "in/s"),
        x.tolerance_limit_velocity_in_s
            .map_or("not reached".into(), |v| q(v, "in/s")),
        q(x.limiting_velocity_in_s, "in/s"),
        match x.governed_by {
            sled_design::head_impact::Governing::StrainLimit => "strain limit",
            sled_design::head_impact::Governing::Tolerance => "tolerance line",
        }
    );
    h.push_str("<table><tr><th>source</th><th>peak head velocity</th><th>margin</th><th>result</th></tr>\n");
    for c in &x.checks {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"n\">{} at {}</td><td class=\"n\">{}</td><td>{}</td></tr>",
            escape(&c.source),
            q(c.head_velocity_in_s, "in/s"),
            ms(c.time_ms),
            q(c.margin_in_s, "in/s"),
            if c.exceeds {
                "<span class=\"fail\">exceeds</span>"
            } else {
                "<span class=\"pass\">within</span>"
            }
        );
    }
    h.push_str("</table>\n");
}

fn design(h: &mut String, r: &Report) {
    h.push_str("<h2 id=\"design-variables\">Design variables of the simulation</h2>\n");
    if r.design_variables.is_empty() {
        h.push_str("<p>No simulation in the record.</p>\n");
        return;
    }
    h.push_str("<table><tr><th>design variable</th><th>prediction peak</th><th>simulation on the measured pulse, peak</th></tr>\n");
    for d in &r.design_variables {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
            escape(&d.name),
            peak(&d.prediction_peak, &d.unit),
            peak(&d.lockstep_peak, &d.unit)
        );
    }
    h.push_str("</table>\n");
}

fn figures_section(h: &mut String, figures: &[(String, String, String, String, String)]) {
    h.push_str("<h2 id=\"figures\">Figures</h2>\n");
    for (id, title, caption, svg, png) in figures {
        let _ = writeln!(
            h,
            "<figure id=\"{}\">\n{}\n<figcaption><b>{}</b>. {} <a href=\"{}\">PNG</a></figcaption>\n</figure>",
            escape(id),
            svg.trim_start_matches("<?xml version=\"1.0\" encoding=\"UTF-8\"?>")
                .trim(),
            escape(title),
            escape(caption),
            escape(png)
        );
    }
}

fn meta_table(h: &mut String, t: &MetaTable) {
    match t {
        MetaTable::Rows { rows } => {
            h.push_str("<table>\n");
            for (k, v) in rows {
                let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", escape(k), escape(v));
            }
            h.push_str("</table>\n");
        }
        MetaTable::Table { columns, rows } => {
            h.push_str("<table><tr>");
            for c in columns {
                let _ = write!(h, "<th>{}</th>", escape(c));
            }
            h.push_str("</tr>\n");
            for r in rows {
                h.push_str("<tr>");
                for v in r {
                    let _ = write!(h, "<td>{}</td>", escape(v));
                }
                h.push_str("</tr>\n");
            }
            h.push_str("</table>\n");
        }
    }
}

fn preshot(h: &mut String, r: &Report) {
    h.push_str("<h2 id=\"zero-offsets\">Pre-shot zero offsets</h2>\n");
    if r.zero_offsets.is_empty() {
        h.push_str("<p>The record gives no zero offsets.</p>\n");
    } else {
        h.push_str("<table><tr><th>channel</th><th>offset removed</th></tr>\n");
        for z in &r.zero_offsets {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"n\">{}</td></tr>",
                escape(&z.channel),
                q(z.offset, &z.unit)
            );
        }
        h.push_str("</table>\n");
    }
    let sections = [
        ("sledctl.realtime", "Real-time grant of the control thread"),
        ("sledctl.preshot", "Pre-shot checks"),
        ("sledctl.profile", "Profile"),
        ("sledctl.timesync", "Time synchronisation"),
        ("sledctl.scenario", "Simulator set-up as recorded"),
    ];
    for (name, title) in sections {
        let _ = writeln!(
            h,
            "<h3>{} <span class=\"note\">({})</span></h3>",
            escape(title),
            escape(name)
        );
        match r.metadata.get(name) {
            Some(t) if !t.is_empty() => meta_table(h, t),
            _ => h.push_str("<p>Not in the record.</p>\n"),
        }
    }
}

fn notes(h: &mut String, r: &Report) {
    h.push_str("<h2 id=\"notes\">Notes</h2>\n<ul>\n");
    let mut all: Vec<String> = r.notes.clone();
    for c in &r.channels {
        all.extend(c.notes.iter().cloned());
    }
    if all.is_empty() {
        h.push_str("<li>None.</li>\n");
    }
    for n in all {
        let _ = writeln!(h, "<li>{}</li>", escape(&n));
    }
    h.push_str("<li>Method: channels filtered with their SAE J211-1 CFC (phaseless 4-pole Butterworth); time zero at the first crossing of the onset level on each curve family's filtered sled acceleration; zeroed channels compared with the simulated change from rest; ratings per ISO/TS 18571 as docs/validation.md states.</li>\n</ul>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_carry_units_and_text_is_escaped() {
        assert_eq!(q(4027.4, "lbf"), "4027 lbf");
        assert_eq!(q(0.0123456, "s"), "0.01235 s");
        assert_eq!(q(3.0, "1"), "3.000");
        assert_eq!(sig(-0.0), "0");
        assert_eq!(escape("<a & 'b'>"), "&lt;a &amp; &#39;b&#39;&gt;");
        assert_eq!(pct(Some(-4.04)), "-4.0 %");
    }
}
