//! Spikes on the pulse (Figures 67–74), repeated peaks (75–82), QUO
//! (83–90) and passenger weight (91–98).

use super::build::*;
use super::*;

pub(super) fn spikes() -> Group {
    let mut b = Builder::new();
    let p1 = b.run("Pulse 1", spec("fig17:1", Column::B, 5660.0), true);
    let p2 = b.run("Pulse 2", spec("fig17:2", Column::B, 5660.0), true);
    let p3 = b.run("Pulse 3", spec("fig17:3", Column::B, 5660.0), true);
    let p23 = b.run("Pulse 23*", star(spec("fig17:23", Column::B, 5660.0)), true);
    let p26 = b.run("Pulse 26*", star(spec("fig17:26", Column::B, 5660.0)), true);
    let figures = time_figures(67, &EIGHT_TIME, &[p1, p2, p3, p23, p26]);
    let observations = vec![Observation {
        number: 1,
        text: "The required seat displacement, maximum values of seat belt load, pelvic displacement with respect to the seat, all vertical and horizontal seat reactions, pelvic acceleration, and head velocity are essentially unaffected by the presence of secondary spikes in the crash pulse.",
        checks: vec![Check::new(
            "each of the eight maxima of pulse 23* within ±10 % of its base pulse 1, and of pulse 26* within ±10 % of its base pulse 2 ('essentially unaffected')",
            move |w| {
                let mut bad = Vec::new();
                let mut worst = (0.0_f64, String::new());
                for (spiked, base) in [(p23, p1), (p26, p2)] {
                    for v in var::EIGHT {
                        let d = w.mag(spiked, v)? / w.mag(base, v)? - 1.0;
                        if d.abs() > worst.0.abs() {
                            worst = (d, format!("{} {}", w.label(spiked), words(v)));
                        }
                        if d.abs() > VIRTUALLY {
                            bad.push(format!(
                                "{} {} {:+.0} %",
                                w.label(spiked),
                                words(v),
                                100.0 * d
                            ));
                        }
                    }
                }
                Some(Outcome {
                    pass: bad.is_empty(),
                    ours: if bad.is_empty() {
                        format!("largest difference {:+.0} % ({})", 100.0 * worst.0, worst.1)
                    } else {
                        format!("{} of 16 beyond ±10 %: {}", bad.len(), bad.join("; "))
                    },
                })
            },
        )],
    }];
    Group {
        id: "fig67-74",
        figures_range: (67, 74),
        title: "Effects of Secondary Spikes in the Crash Pulse",
        data_sheet: sheet("1, 2, 3, 23*, 26*", "5660 pounds", "0.2", "See Table II, column B", "187 pounds", true),
        notes: vec![
            "As the sheet prints it, the base pulses 1, 2 and 3 use column B's seat damping and the spiked pulses 23* and 26* none, so the comparison mixes the spike with the damping.".into(),
            "Pulses 23 and 26 are pulse 1 with an early and pulse 2 with a late spike (Table III rows 9 and 10; Figure 17 reconstructed, see docs/pulses.md).".into(),
        ],
        runs: b.runs,
        figures,
        observations,
    }
}

pub(super) fn repeated_peaks() -> Group {
    let mut b = Builder::new();
    let p3 = b.run("Pulse 3", spec("fig17:3", Column::B, 5660.0), true);
    let p29 = b.run("Pulse 29", spec("fig17:29", Column::B, 5660.0), true);
    let p30 = b.run("Pulse 30", spec("fig17:30", Column::B, 5660.0), true);
    let figures = time_figures(75, &EIGHT_TIME, &[p3, p29, p30]);
    let seven = [
        var::BELT,
        var::PELVIS_X,
        var::FRONT,
        var::REAR,
        var::HORIZ,
        var::PELVIS_G,
        var::HEAD,
    ];
    let observations = vec![
        Observation {
            number: 1,
            text: "The required seat displacement is somewhat increased by the occurrence of multiple or repeated peaks in the crash pulse.",
            checks: vec![Check::new(
                "maximum seat displacement of pulses 29 and 30 each greater than pulse 3's",
                move |w| {
                    let r = w.mag(p3, var::SEAT)?;
                    let (a, c) = (w.mag(p29, var::SEAT)?, w.mag(p30, var::SEAT)?);
                    Some(Outcome {
                        pass: a > r && c > r,
                        ours: format!(
                            "pulse 3 {}, 29 {}, 30 {}",
                            fmt_v(r, 0),
                            fmt_v(a, 0),
                            fmt_v(c, 0)
                        ),
                    })
                },
            )],
        },
        Observation {
            number: 2,
            text: "The maximum values of seat belt load, pelvic displacement with respect to the seat, all vertical and horizontal seat reactions, pelvic acceleration, and head velocity are essentially unaffected by multiple peaks in the crash pulse. The time of occurrence is, however, somewhat later for the pulses studied.",
            checks: vec![
                Check::new(
                    "each of those seven maxima of pulses 29 and 30 within ±10 % of pulse 3's ('essentially unaffected')",
                    move |w| {
                        let mut bad = Vec::new();
                        let mut worst = (0.0_f64, String::new());
                        for i in [p29, p30] {
                            for v in seven {
                                let d = w.mag(i, v)? / w.mag(p3, v)? - 1.0;
                                if d.abs() > worst.0.abs() {
                                    worst = (d, format!("{} {}", w.label(i), words(v)));
                                }
                                if d.abs() > VIRTUALLY {
                                    bad.push(format!(
                                        "{} {} {:+.0} %",
                                        w.label(i),
                                        words(v),
                                        100.0 * d
                                    ));
                                }
                            }
                        }
                        Some(Outcome {
                            pass: bad.is_empty(),
                            ours: if bad.is_empty() {
                                format!(
                                    "largest difference {:+.0} % ({})",
                                    100.0 * worst.0,
                                    worst.1
                                )
                            } else {
                                format!("{} of 14 beyond ±10 %: {}", bad.len(), bad.join("; "))
                            },
                        })
                    },
                ),
                Check::new(
                    "the times of those seven maxima later with pulses 29 and 30 than with pulse 3",
                    move |w| {
                        let mut n = 0;
                        let mut early = Vec::new();
                        for i in [p29, p30] {
                            for v in seven {
                                if w.t(i, v)? > w.t(p3, v)? {
                                    n += 1;
                                } else {
                                    early.push(format!("{} {}", w.label(i), words(v)));
                                }
                            }
                        }
                        Some(Outcome {
                            pass: early.is_empty(),
                            ours: if early.is_empty() {
                                "later in all 14".into()
                            } else {
                                format!("later in {n} of 14; not: {}", early.join(", "))
                            },
                        })
                    },
                ),
            ],
        },
    ];
    Group {
        id: "fig75-82",
        figures_range: (75, 82),
        title: "Effects of Repeated Peaks in the Crash Pulse",
        data_sheet: sheet(
            "3, 29, 30",
            "5660 pounds",
            "0.2",
            "See Table II, column B",
            "187 pounds",
            false,
        ),
        notes: vec![
            "No asterisk on this sheet: column B as printed, with its seat damping.".into(),
        ],
        runs: b.runs,
        figures,
        observations,
    }
}

pub(super) fn quo() -> Group {
    let mut b = Builder::new();
    let runs: Vec<usize> = [0.0, 0.2, 0.4]
        .iter()
        .map(|&q| {
            let mut s = star(spec("fig17:3", Column::B, 5660.0));
            s.quo = q;
            b.run(format!("GV/GH = {q:.1}"), s, true)
        })
        .collect();
    let figures = time_figures(83, &EIGHT_TIME, &runs);
    let r = runs.clone();
    let r2 = runs.clone();
    let (q0, q2, q4) = (runs[0], runs[1], runs[2]);
    let observations = vec![
        Observation {
            number: 1,
            text: "As the ratio of the \"vertical\" acceleration pulse to the \"horizontal\" acceleration pulse is increased, i.e., as tangent θ is increased, the required seat displacement increases.",
            checks: vec![Check::new(
                "maximum seat displacement rises at each step of the ratio, 0 → 0.2 → 0.4",
                move |w| {
                    let xs = all_some(r.iter().map(|&i| w.mag(i, var::SEAT)))?;
                    Some(Outcome {
                        pass: xs[0] < xs[1] && xs[1] < xs[2],
                        ours: join_vals(&xs, var::SEAT),
                    })
                },
            )],
        },
        Observation {
            number: 2,
            text: "The seat belt loads, pelvic displacement with respect to the seat, and occupant head velocity are virtually independent of the ratio of vertical to horizontal acceleration components for the range investigated.",
            checks: vec![Check::new(
                "spread over the three ratios ≤ 10 % for each of belt load, pelvic displacement and head velocity ('virtually independent')",
                move |w| {
                    let mut ok = true;
                    let mut parts = Vec::new();
                    for v in [var::BELT, var::PELVIS_X, var::HEAD] {
                        let sp = spread(&all_some(r2.iter().map(|&i| w.mag(i, v)))?);
                        ok &= sp <= VIRTUALLY;
                        parts.push(format!("{} {}", words(v), pct(sp)));
                    }
                    Some(Outcome {
                        pass: ok,
                        ours: format!("spread: {}", parts.join(", ")),
                    })
                },
            )],
        },
        Observation {
            number: 3,
            text: "Pelvic acceleration, especially the secondary peaks, seems to be rather sensitive to the angle θ. The angle whose tangent is 0.2 yields a pelvic acceleration of 31G, while the bracketing values of tangent θ equal to 0 and 0.4 yield maximum acceleration peaks of only about 17G. This conclusion is based on very meager data, however, and needs further study before definite conclusions can be drawn.",
            checks: vec![
                about_check(q2, "GV/GH = 0.2", var::PELVIS_G, 31.0),
                about_check(q0, "GV/GH = 0", var::PELVIS_G, 17.0),
                about_check(q4, "GV/GH = 0.4", var::PELVIS_G, 17.0),
            ],
        },
    ];
    Group {
        id: "fig83-90",
        figures_range: (83, 90),
        title: "Effects of Ratio of Vertical to Horizontal Acceleration Components on Seat",
        data_sheet: sheet(
            "No. 3*",
            "5660 pounds",
            "GV/GH = 0.0, 0.2, 0.4",
            "See Table II, column B",
            "187 pounds",
            true,
        ),
        notes: vec![],
        runs: b.runs,
        figures,
        observations,
    }
}

pub(super) fn passenger_weight() -> Group {
    let mut b = Builder::new();
    let heavy = b.run(
        "187-lb passenger (column B)",
        star(spec("fig17:3", Column::B, 5660.0)),
        true,
    );
    let light = b.run(
        "100-lb passenger (column C)",
        star(spec("fig17:3", Column::C, 5660.0)),
        true,
    );
    let figures = time_figures(91, &EIGHT_TIME, &[heavy, light]);
    let ratio_check = move |vars: Vec<usize>, what: &'static str| {
        Check::new(
            format!(
                "{what}: the heavy passenger's maximum ≥ 1.2 × the light one's ('significantly greater')"
            ),
            move |w| {
                let mut ok = true;
                let mut parts = Vec::new();
                for &v in &vars {
                    let r = w.mag(heavy, v)? / w.mag(light, v)?;
                    ok &= r >= 1.0 + SIGNIFICANT;
                    parts.push(format!("{} ×{r:.2}", words(v)));
                }
                Some(Outcome {
                    pass: ok,
                    ours: parts.join(", "),
                })
            },
        )
    };
    let observations = vec![
        Observation {
            number: 1,
            text: "The required seat displacement is significantly larger for the heavy passenger.",
            checks: vec![ratio_check(vec![var::SEAT], "seat displacement")],
        },
        Observation {
            number: 2,
            text: "The seat belt load, pelvic displacement with respect to the seat, and all vertical and horizontal reaction forces on the seat are significantly greater for the heavy passenger.",
            checks: vec![ratio_check(
                vec![var::BELT, var::PELVIS_X, var::FRONT, var::REAR, var::HORIZ],
                "each of belt load, pelvic displacement, front, rear and horizontal reactions",
            )],
        },
        Observation {
            number: 3,
            text: "The pelvic acceleration is greater for the lightweight passenger.",
            checks: vec![Check::new(
                "peak pelvic deceleration of the 100-lb passenger greater than the 187-lb passenger's",
                move |w| {
                    let (h, l) = (w.mag(heavy, var::PELVIS_G)?, w.mag(light, var::PELVIS_G)?);
                    Some(Outcome {
                        pass: l > h,
                        ours: format!("187 lb {}, 100 lb {}", fmt_v(h, 6), fmt_v(l, 6)),
                    })
                },
            )],
        },
        Observation {
            number: 4,
            text: "The head velocity is slightly greater for the heavy passenger.",
            checks: vec![Check::new(
                "maximum head velocity of the heavy passenger greater than the light one's, by less than 10 % ('slightly')",
                move |w| {
                    let (h, l) = (w.mag(heavy, var::HEAD)?, w.mag(light, var::HEAD)?);
                    let d = h / l - 1.0;
                    Some(Outcome {
                        pass: d > 0.0 && d < SLIGHTLY,
                        ours: format!(
                            "187 lb {}, 100 lb {} ({:+.1} %)",
                            fmt_v(h, 7),
                            fmt_v(l, 7),
                            100.0 * d
                        ),
                    })
                },
            )],
        },
    ];
    Group {
        id: "fig91-98",
        figures_range: (91, 98),
        title: "Effects of Passenger Weight",
        data_sheet: vec![
            ("Pulse", "No. 3* (see Figure 17)".to_string()),
            ("Seat belt", "Typical (see Figure 4)".to_string()),
            ("Passenger weight", "187 pounds, 100 pounds".to_string()),
            ("Load-limiter setting", "5660 pounds".to_string()),
            ("Ratio of vertical to horizontal acceleration", "0.2".to_string()),
            (
                "Additional input conditions",
                "See Table II: 187-pound passenger column B, 100-pound passenger column C".to_string(),
            ),
            (
                "*",
                "Seat damping coefficients are zero in computer program (here CAY2F = CAY2R = 0)".to_string(),
            ),
        ],
        notes: vec!["Both at 5660 lb, as the sheet says (not the same G's: 5660 lb is 40 G of the 140.1-lb light passenger plus seat).".into()],
        runs: b.runs,
        figures,
        observations,
    }
}
