//! The report of a recorded shot: every figure written as SVG and PNG, the
//! HTML page rendered by headless Chromium with every figure present, and
//! the numbers checked against what the fixture was built from.
#![allow(clippy::unwrap_used)]

mod common;

use sled_record::SignalKind;
use sled_report::fixture::truncated_copy;
use sled_report::{CushionChoice, ReportOptions, Shot, analyze, write_report};

/// The figures every report of a fully instrumented shot has.
fn expected_figures(shot: &Shot) -> Vec<String> {
    let mut ids: Vec<String> = [
        "fig09_sled_accel",
        "fig10_front_leg_vertical",
        "fig11_horizontal_seat",
        "fig12_rear_leg_vertical",
        "fig13_belt_load",
        "head_resultant",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let in_report_figures = [
        "sled_accel",
        "front_leg_vertical",
        "horizontal_seat",
        "rear_leg_vertical",
        "belt_load",
    ];
    for c in shot.of_kind(SignalKind::Measured) {
        if !in_report_figures.contains(&c.name.as_str()) {
            ids.push(format!("ch_{}", c.name));
        }
    }
    for (name, _) in sled_report::shot::design_signals() {
        ids.push(format!("dv_{name}"));
    }
    ids
}

#[test]
fn every_figure_is_written_and_renders_in_chromium() {
    let fixture = common::standard();
    let shot = Shot::open(&fixture.path).unwrap();
    let report = analyze(&shot, &ReportOptions::default()).unwrap();
    let dir = common::scratch("report-figures");
    let written = write_report(&report, &dir).unwrap();

    let expected = expected_figures(&shot);
    let ids: Vec<&str> = written.figures.iter().map(|f| f.id.as_str()).collect();
    for id in &expected {
        assert!(
            ids.contains(&id.as_str()),
            "figure {id} missing from {ids:?}"
        );
    }
    assert_eq!(ids.len(), expected.len(), "{ids:?}");
    for f in &written.figures {
        let png = std::fs::read(&f.png).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{}", f.png.display());
        assert!(
            png.len() > 10_000,
            "{} is {} bytes",
            f.png.display(),
            png.len()
        );
        let svg = std::fs::read_to_string(&f.svg).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        // Title with test id and pulse, axes with units.
        assert!(
            svg.contains("fixture-standard") && svg.contains("fig17:3"),
            "{}",
            f.id
        );
        assert!(svg.contains("time after time zero (ms)"), "{}", f.id);
    }
    // Measured dashed, simulated solid, in the report's figures.
    let fig13 = std::fs::read_to_string(
        &written.figures[ids.iter().position(|i| *i == "fig13_belt_load").unwrap()].svg,
    )
    .unwrap();
    for legend in [
        "measured (CFC 60)",
        "prediction (command pulse)",
        "lockstep (measured pulse)",
        "belt_load (lbf)",
    ] {
        assert!(fig13.contains(legend), "fig13 lacks {legend}");
    }

    // The page in a real browser: every figure is there with a size.
    let html = std::fs::read_to_string(&written.html).unwrap();
    // Self-contained: no scripts, no style sheets or images fetched from anywhere.
    for external in ["<script", "<link", "src=\"http", "href=\"http", "url("] {
        assert!(!html.contains(external), "the page contains {external}");
    }
    let rendered = sled_testkit::chromium_rendered(&written.html);
    let svgs: Vec<_> = rendered.iter().filter(|r| r.tag == "svg").collect();
    assert_eq!(svgs.len(), expected.len(), "{rendered:?}");
    for id in &expected {
        let r = svgs
            .iter()
            .find(|r| r.id == *id)
            .unwrap_or_else(|| panic!("figure {id} not rendered: {rendered:?}"));
        assert!(r.width > 300.0 && r.height > 150.0 && r.loaded, "{r:?}");
    }
    let shot_png = dir.join("page.png");
    sled_testkit::chromium_screenshot(&written.html, &shot_png, 1200, 2400);
    assert!(std::fs::metadata(&shot_png).unwrap().len() > 50_000);
}

#[test]
fn the_numbers_follow_the_shot() {
    let fixture = common::standard();
    let shot = Shot::open(&fixture.path).unwrap();
    let report = analyze(&shot, &ReportOptions::default()).unwrap();
    // Time zero: the measured sled (3 ms lag) crosses 0.5 g after the command does.
    let t0 = report.time_zero.measured_s.unwrap();
    let tp = report.time_zero.prediction_s.unwrap();
    assert!(
        t0 > fixture.hold_end_s && t0 < fixture.hold_end_s + 0.02,
        "{t0}"
    );
    assert!(t0 - tp > 0.001 && t0 - tp < 0.006, "{t0} {tp}");
    // The loads were made by a stiffer belt, a 3 % higher load limiter: the
    // simulations come out lower, within a few per cent, and rate well.
    for name in [
        "belt_load",
        "front_leg_vertical",
        "rear_leg_vertical",
        "horizontal_seat",
    ] {
        let c = report.channels.iter().find(|c| c.name == name).unwrap();
        assert_eq!(c.cfc, Some(60.0));
        for cmp in [c.prediction.as_ref().unwrap(), c.lockstep.as_ref().unwrap()] {
            let d = cmp.peak_difference_pct.unwrap();
            assert!(d < 0.0 && d > -8.0, "{name} {}: {d} %", cmp.simulation);
            assert!(
                cmp.rating.total > 0.9 && cmp.rating.total <= 1.0,
                "{name}: {:?}",
                cmp.rating
            );
            for r in [
                cmp.rating.corridor,
                cmp.rating.phase,
                cmp.rating.magnitude,
                cmp.rating.slope,
            ] {
                assert!((0.0..=1.0).contains(&r));
            }
        }
    }
    // The horizontal seat load is the load limiter: 5660 lbf simulated, 3 % more measured.
    let h = report
        .channels
        .iter()
        .find(|c| c.name == "horizontal_seat")
        .unwrap();
    let sim = h.lockstep.as_ref().unwrap().simulated_peak.value;
    // (Filtered CFC 60 like the measured curve, the plateau's edge overshoots a little.)
    assert!((sim - 5660.0).abs() < 0.04 * 5660.0, "{sim}");
    // Zeroed leg channels are compared with the simulated change from rest (the weight on the legs).
    let front = report
        .channels
        .iter()
        .find(|c| c.name == "front_leg_vertical")
        .unwrap();
    assert!(front.lockstep.as_ref().unwrap().rest_value_removed > 10.0);
    // The pelvis accelerometer reads the other way: compared negated, and it matches.
    let pelvis = report
        .channels
        .iter()
        .find(|c| c.name == "pelvis_accel_x")
        .unwrap();
    assert_eq!(pelvis.sim_sign, -1.0);
    assert!(pelvis.lockstep.as_ref().unwrap().rating.total > 0.85);
    // No harness in this test: its load is not rated against a zero simulation.
    let harness = report
        .channels
        .iter()
        .find(|c| c.name == "harness_load")
        .unwrap();
    assert!(
        harness.lockstep.is_none() && harness.notes.iter().any(|n| n.contains("zero throughout"))
    );
    // HIC from the three head axes, the 36 ms window never below the 15 ms one.
    let hic = report.hic.as_ref().unwrap();
    assert_eq!(hic.channels.len(), 3);
    assert!(hic.hic36.value >= hic.hic15.value && hic.hic15.value > 0.0);
    assert!(hic.hic15.t2_ms - hic.hic15.t1_ms <= 15.0 + 1e-6);
    // Chapter 4: the head speed of the 64 ft/s pulse exceeds the 6-in foam-3 cushion's ~347 in/s.
    let head = report.head_impact.as_ref().unwrap();
    assert!(
        (head.limiting_velocity_in_s - 347.0).abs() < 15.0,
        "{}",
        head.limiting_velocity_in_s
    );
    assert!(
        head.checks
            .iter()
            .all(|c| c.exceeds && c.head_velocity_in_s > 700.0)
    );
    // No regulatory rule in the standard test: the pulse is judged as the
    // host judges it, by tracking of its target (fig17:3).
    let a = report.pulse_acceptance.as_ref().unwrap();
    assert!(a.rule.starts_with("tracking of fig17:3"), "{}", a.rule);
    assert!(a.result.is_none());
    assert_eq!(a.verdict.checks.len(), 3);
    assert_eq!(report.zero_offsets.len(), 10);
    assert_eq!(report.ending.outcome, "completed");
    assert!(
        report.metadata.contains_key("sledctl.realtime")
            && report.metadata.contains_key("sledctl.preshot")
    );
}

#[test]
fn pulse_acceptance_limits_and_the_cushion_choice() {
    let fixture = common::far25();
    let shot = Shot::open(&fixture.path).unwrap();
    let report = analyze(&shot, &ReportOptions::default()).unwrap();
    let a = report.pulse_acceptance.as_ref().unwrap();
    assert_eq!(a.rule, "far25.562:test2");
    let r = a.result.as_ref().unwrap();
    assert_eq!(r.peak_g.required, 16.0);
    // ΔV of the pulse against the sled's own velocity channel, an independent measurement.
    let v = shot.measured("sled_velocity").unwrap();
    let at = |t: f64| {
        let i = v.time_s.partition_point(|&x| x < t);
        v.values[i.min(v.values.len() - 1)]
    };
    let dv_channel = at(r.pulse_end_s) - at(r.pulse_start_s);
    assert!(
        (r.delta_v_mps.measured - dv_channel).abs() < 0.01 * dv_channel,
        "ΔV {} against the velocity channel {dv_channel}",
        r.delta_v_mps.measured
    );
    assert!(r.corridor.is_some());
    assert_eq!(
        a.passed,
        r.peak_g.passed
            && r.rise_time_s.passed
            && r.delta_v_mps.passed
            && r.corridor.unwrap().passed
    );
    // The test limits the harness load (1750 lbf): measured and both simulations checked.
    let harness: Vec<_> = report
        .limits
        .iter()
        .filter(|l| l.output == "harness_load")
        .collect();
    assert_eq!(harness.len(), 3, "{:?}", report.limits);
    assert!(
        harness
            .iter()
            .all(|l| l.passed && (l.limit - 1750.0).abs() < 1e-6 && l.unit == "lbf")
    );
    // Loads without a limit are still listed.
    assert!(
        report
            .unlimited_loads
            .iter()
            .any(|l| l.output == "belt_load" && l.source == "measured belt_load")
    );

    // A thicker cushion allows a higher head velocity.
    let thick = ReportOptions {
        cushion: CushionChoice {
            thickness_in: 10.0,
            ..CushionChoice::default()
        },
        ..ReportOptions::default()
    };
    let with_thick = analyze(&shot, &thick).unwrap();
    let (a, b) = (report.head_impact.unwrap(), with_thick.head_impact.unwrap());
    assert!(
        b.limiting_velocity_in_s > a.limiting_velocity_in_s,
        "{} {}",
        a.limiting_velocity_in_s,
        b.limiting_velocity_in_s
    );
    assert!(
        b.checks
            .iter()
            .all(|c| c.margin_in_s > a.checks[0].margin_in_s - 1e-9
                || c.source != a.checks[0].source)
    );
}

#[test]
fn a_truncated_record_reports_what_was_recovered() {
    let fixture = common::standard();
    let cut = truncated_copy(&fixture.path, 0.55, &common::scratch("report-cut")).unwrap();
    let shot = Shot::open(&cut).unwrap();
    assert_eq!(shot.ending, sled_record::Ending::Truncated);
    let report = analyze(&shot, &ReportOptions::default()).unwrap();
    assert_eq!(report.ending.outcome, "truncated");
    assert!(
        report.ending.summary.starts_with("truncated: recovered"),
        "{}",
        report.ending.summary
    );
    let written = write_report(&report, &common::scratch("report-truncated")).unwrap();
    let html = std::fs::read_to_string(&written.html).unwrap();
    assert!(html.contains("truncated: recovered"));
    assert!(written.figures.iter().any(|f| f.id == "fig09_sled_accel"));
}

#[test]
fn a_gap_in_a_channel_is_filled_and_said() {
    let dir = common::scratch("gap");
    let f = sled_report::fixture::write_shot(
        &dir,
        &sled_report::fixture::FixtureOptions {
            test_id: "fixture-gap".into(),
            seat_gap_s: Some((0.62, 0.625)),
            can: false,
            ..Default::default()
        },
    )
    .unwrap();
    let shot = Shot::open(&f.path).unwrap();
    let report = analyze(&shot, &ReportOptions::default()).unwrap();
    let belt = report
        .channels
        .iter()
        .find(|c| c.name == "belt_load")
        .unwrap();
    assert!(
        belt.notes
            .iter()
            .any(|n| n.contains("50 missing samples filled")),
        "{:?}",
        belt.notes
    );
    assert!(belt.lockstep.as_ref().unwrap().rating.total > 0.9);
}

/// The host's counts as a record of 2026-12 would hold them: the seat node lost 50 of
/// `expected` samples (its channels all have them), everything else complete.
fn counts(expected: u64, limit_pct: f64) -> sled_record::shot::GapsMeta {
    use sled_record::shot::{ChannelGaps, GapsMeta, StreamGaps};
    let seat = StreamGaps {
        node: "seat_daq".into(),
        class: "seat".into(),
        sample_rate_hz: 10_000.0,
        received: expected - 50,
        missing_by_sequence: 50,
        ..StreamGaps::default()
    };
    let ch = |name: &str, node: &str, class: &str, missing: u64| ChannelGaps {
        channel: name.into(),
        node: node.into(),
        class: class.into(),
        missing_samples: missing,
        expected_samples: expected,
        limit_pct,
    };
    GapsMeta {
        method: "test".into(),
        streams: vec![seat],
        channels: vec![
            ch("sled_accel", "sled", "sled", 0),
            ch("belt_load", "seat_daq", "seat", 50),
            ch("front_leg_vertical", "seat_daq", "seat", 50),
        ],
    }
}

#[test]
fn a_shot_with_too_many_missing_samples_is_invalid_never_a_pass_and_shows_the_count() {
    let dir = common::scratch("gap-invalid");
    let write = |id: &str, limit_pct: f64| {
        sled_report::fixture::write_shot(
            &dir,
            &sled_report::fixture::FixtureOptions {
                test_id: id.into(),
                test: "rig-config/tests/far25-562-test2.toml".into(),
                seed: 7,
                seat_gap_s: Some((0.62, 0.625)),
                gaps: Some(counts(10_000, limit_pct)),
                can: false,
                ..Default::default()
            },
        )
        .unwrap()
    };
    // 50 of 10 000 is 0.5 %: within a 1 % limit, over a 0.1 % one.
    let ok = write("fixture-gap-ok", 1.0);
    let bad = write("fixture-gap-bad", 0.1);
    let ok = analyze(&Shot::open(&ok.path).unwrap(), &ReportOptions::default()).unwrap();
    let bad = analyze(&Shot::open(&bad.path).unwrap(), &ReportOptions::default()).unwrap();

    // The same data: the complete-enough shot keeps its rule's verdict, the other is
    // invalid whatever the rule says.
    let a_ok = ok.pulse_acceptance.as_ref().unwrap();
    assert!(
        a_ok.invalid.is_none() && a_ok.passed == a_ok.result.as_ref().unwrap().passed,
        "{a_ok:?}"
    );
    let a_bad = bad.pulse_acceptance.as_ref().unwrap();
    assert!(!a_bad.passed, "a shot over its missing-sample limit passed");
    let why = a_bad.invalid.as_deref().unwrap();
    assert!(
        why.starts_with("invalid: 50 samples missing on belt_load"),
        "{why}"
    );
    assert_eq!(bad.ending.invalid.as_deref(), Some(why));
    assert_eq!(bad.ending.missing_samples, Some(100));
    assert_eq!(ok.ending.missing_samples, Some(100));
    let belt = bad.channels.iter().find(|c| c.name == "belt_load").unwrap();
    assert_eq!(belt.missing_samples, Some(50));
    assert!(
        belt.notes.iter().any(
            |n| n.contains("50 of 10000 samples missing (counted by the host")
                && n.contains("not valid for acceptance or scoring")
        ),
        "{:?}",
        belt.notes
    );

    // The summary box says it, with the count; the valid one shows its count too.
    let html = |r: &sled_report::Report| {
        let page = sled_report::html::page(r, &[]);
        let start = page.find("id=\"summary\"").unwrap();
        let end = start + page[start..].find("</div>").unwrap();
        (page[start..end].to_string(), page)
    };
    let (summary, page) = html(&bad);
    assert!(
        summary.contains("Data INVALID for acceptance and scoring"),
        "{summary}"
    );
    assert!(
        summary.contains("50 samples missing on belt_load"),
        "{summary}"
    );
    assert!(summary.contains("INVALID</span>"), "{summary}");
    assert!(!summary.contains("class=\"pass\""), "{summary}");
    assert!(page.contains("<tr><th>missing samples</th><td class=\"n\">100</td></tr>"));
    let (summary, _) = html(&ok);
    assert!(
        summary.contains("Missing samples: 100 (belt_load 50, front_leg_vertical 50)"),
        "{summary}"
    );

    // The filled span is drawn as such in the belt-load figure.
    let fig = bad
        .figures
        .iter()
        .find(|f| f.id == "fig13_belt_load")
        .unwrap();
    let band = fig
        .chart
        .series
        .iter()
        .find(|s| s.style == sled_report::plot::LineStyle::Band)
        .expect("no shaded span in the belt-load figure");
    assert!(
        band.name.contains("interpolated across 50 missing samples"),
        "{}",
        band.name
    );
}

#[test]
fn a_record_without_counts_says_they_were_not_counted() {
    let f = common::standard();
    let report = analyze(&Shot::open(&f.path).unwrap(), &ReportOptions::default()).unwrap();
    assert_eq!(report.ending.missing_samples, None);
    assert!(
        report
            .notes
            .iter()
            .any(|n| n.contains("no sledctl.gaps in the record"))
    );
    let page = sled_report::html::page(&report, &[]);
    assert!(page.contains("Missing samples: not counted in this record"));
}
