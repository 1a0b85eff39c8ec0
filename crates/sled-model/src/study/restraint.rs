//! The restraint groups: belt slack (Figures 99–106 and 107–114) and the
//! shoulder harness (115–123).

use super::build::*;
use super::*;

pub(super) const SLACKS_IN: [f64; 3] = [0.0, 2.0, 5.0];

pub(super) fn slack_label(s: f64) -> String {
    if s == 0.0 {
        "No seat belt slack".into()
    } else {
        format!("{s:.0}-inch seat belt slack")
    }
}

/// The checks of the slack observations at the settings `sets`
/// (`grid[slack][setting]`), shared by Figures 99–106 and 107–114.
pub(super) fn slack_observations(grid: Vec<Vec<usize>>, sets: Vec<f64>) -> Vec<Observation> {
    let above: Vec<usize> = (0..sets.len()).filter(|&s| sets[s] > 4528.0).collect();
    let below: Vec<usize> = (0..sets.len()).filter(|&s| sets[s] < 4528.0).collect();
    let high: Vec<usize> = (0..sets.len()).filter(|&s| sets[s] >= 6792.0).collect();
    let across = |w: &View<'_>, g: &[Vec<usize>], s: usize, v: usize| -> Option<Vec<f64>> {
        all_some(g.iter().map(|row| w.mag(row[s], v)))
    };
    let mut first = vec![];
    {
        let (g, sets2) = (grid.clone(), sets.clone());
        let above2 = above.clone();
        first.push(Check::new(
            "at settings above 4528 lb, the spread of the maximum seat displacement over 0, 2 and 5 in of slack is ≤ 20 % ('little effect')",
            move |w| {
                if above2.is_empty() {
                    return None;
                }
                let mut ok = true;
                let mut parts = Vec::new();
                for &s in &above2 {
                    let sp = spread(&across(w, &g, s, var::SEAT)?);
                    ok &= sp <= LITTLE;
                    parts.push(format!("{} at {:.0} lb", pct(sp), sets2[s]));
                }
                Some(Outcome { pass: ok, ours: format!("spread {}", parts.join(", ")) })
            },
        ));
    }
    if !below.is_empty() {
        let (g, sets2, below2) = (grid.clone(), sets.clone(), below.clone());
        first.push(Check::new(
            "at settings below 4528 lb, the maximum seat displacement rises with slack, 0 → 2 → 5 in",
            move |w| {
                let mut ok = true;
                let mut parts = Vec::new();
                for &s in &below2 {
                    let xs = across(w, &g, s, var::SEAT)?;
                    ok &= xs[0] < xs[1] && xs[1] < xs[2];
                    parts.push(format!("{} at {:.0} lb", join_vals(&xs, var::SEAT), sets2[s]));
                }
                Some(Outcome { pass: ok, ours: parts.join("; ") })
            },
        ));
    }
    let mut second = Vec::new();
    {
        let (g, sets2) = (grid.clone(), sets.clone());
        second.push(Check::new(
            "at every setting, the spread of the maximum belt load over the three slacks is ≤ 10 % ('essentially independent')",
            move |w| {
                let mut ok = true;
                let mut parts = Vec::new();
                for s in 0..sets2.len() {
                    let xs = across(w, &g, s, var::BELT)?;
                    let sp = spread(&xs);
                    ok &= sp <= VIRTUALLY;
                    parts.push(format!("{} ({}) at {:.0} lb", pct(sp), join_vals(&xs, var::BELT), sets2[s]));
                }
                Some(Outcome { pass: ok, ours: format!("spread {}", parts.join("; ")) })
            },
        ));
    }
    if !high.is_empty() {
        let (g, sets2, high2) = (grid.clone(), sets.clone(), high.clone());
        second.push(Check::new(
            "at settings of 30 G (6792 lb) and above, the maximum belt load is lower with 5 in of slack than with none",
            move |w| {
                let mut ok = true;
                let mut parts = Vec::new();
                for &s in &high2 {
                    let xs = across(w, &g, s, var::BELT)?;
                    ok &= xs[2] < xs[0];
                    parts.push(format!("{} at {:.0} lb", join_vals(&xs, var::BELT), sets2[s]));
                }
                Some(Outcome { pass: ok, ours: parts.join("; ") })
            },
        ));
    }
    let (g3, sets3) = (grid.clone(), sets.clone());
    let (g4, sets4) = (grid.clone(), sets.clone());
    let (g5, sets5) = (grid, sets);
    vec![
        Observation {
            number: 1,
            text: "At load-limiter settings greater than about 4528 pounds, the equivalent of a 20G acceleration force on a 187-pound man, the amount of slack in the seat belt has little effect on the required seat displacement. At load-limiter settings below about 4528 pounds, increasing the amount of slack means that an increase is required in the available seat displacement.",
            checks: first,
        },
        Observation {
            number: 2,
            text: "The maximum seat belt load is essentially independent of the amount of seat belt slack in the range of load-limiter settings investigated. At high load-limiter settings, above about 30G equivalent force on the 187-pound occupant, the seat belt load is actually decreased with an increased amount of seat belt slack.",
            checks: second,
        },
        Observation {
            number: 3,
            text: "The amount of slack in the seat belt does not greatly affect any of the maximum vertical or horizontal reaction forces on the seat.",
            checks: vec![Check::new(
                "at every setting, the spread over the three slacks of each of the front-leg, rear-leg and horizontal reactions is ≤ 20 % ('not greatly')",
                move |w| {
                    let mut worst = (0.0_f64, String::new());
                    for v in [var::FRONT, var::REAR, var::HORIZ] {
                        for s in 0..sets3.len() {
                            let sp = spread(&across(w, &g3, s, v)?);
                            if sp >= worst.0 {
                                worst = (sp, format!("{} at {:.0} lb", words(v), sets3[s]));
                            }
                        }
                    }
                    Some(Outcome {
                        pass: worst.0 <= LITTLE,
                        ours: format!("largest spread {} ({})", pct(worst.0), worst.1),
                    })
                },
            )],
        },
        Observation {
            number: 4,
            text: "The maximum pelvic deceleration is greatly affected by the existence of seat belt slack. For 5 inches of seat belt slack, the maximum pelvic acceleration is on the order of three times as great as for the condition of no slack; for 2 inches of seat belt slack, the maximum pelvic acceleration is nearly double that for no slack.",
            checks: vec![
                Check::new(
                    "at every setting, peak pelvic deceleration with 5 in of slack over that with none is on the order of 3 (±25 %: 2.25–3.75)",
                    move |w| {
                        let mut ok = true;
                        let mut parts = Vec::new();
                        for s in 0..sets4.len() {
                            let xs = across(w, &g4, s, var::PELVIS_G)?;
                            let r = xs[2] / xs[0];
                            ok &= within(r, 3.0, ORDER_OF);
                            parts.push(format!("×{r:.2} at {:.0} lb", sets4[s]));
                        }
                        Some(Outcome {
                            pass: ok,
                            ours: parts.join(", "),
                        })
                    },
                ),
                Check::new(
                    "at every setting, peak pelvic deceleration with 2 in of slack over that with none is nearly 2 (±15 %: 1.7–2.3)",
                    move |w| {
                        let mut ok = true;
                        let mut parts = Vec::new();
                        for s in 0..sets5.len() {
                            let xs = across(w, &g5, s, var::PELVIS_G)?;
                            let r = xs[1] / xs[0];
                            ok &= within(r, 2.0, ABOUT);
                            parts.push(format!(
                                "×{r:.2} at {:.0} lb ({} → {} → {})",
                                sets5[s],
                                fmt_v(xs[0], 6),
                                fmt_v(xs[1], 6),
                                fmt_v(xs[2], 6)
                            ));
                        }
                        Some(Outcome {
                            pass: ok,
                            ours: parts.join(", "),
                        })
                    },
                ),
            ],
        },
    ]
}

pub(super) fn slack_spec(slack: f64, ll: f64) -> RunSpec {
    let mut s = spec("fig17:1", Column::A, ll);
    s.belt_slack_in = slack;
    s
}

pub(super) fn slack_maxima() -> Group {
    let mut b = Builder::new();
    let grid: Vec<Vec<usize>> = SLACKS_IN
        .iter()
        .map(|&sl| {
            SETTINGS_LBF
                .iter()
                .map(|&ll| {
                    b.run(
                        format!("{}, {ll:.0} lb", slack_label(sl)),
                        slack_spec(sl, ll),
                        false,
                    )
                })
                .collect()
        })
        .collect();
    let families: Vec<(String, Vec<usize>)> = SLACKS_IN
        .iter()
        .zip(&grid)
        .map(|(&sl, runs)| (slack_label(sl), runs.clone()))
        .collect();
    let figures = maxima_figures(99, &MAXIMA_VARS, XQuantity::LoadLimiter, &families);
    Group {
        id: "fig99-106",
        figures_range: (99, 106),
        title: "Effects of Slack in the Seat Belt (maxima versus load-limiter setting)",
        data_sheet: vec![
            ("Pulse", "No. 1 (see Figure 17)".to_string()),
            ("Seat belt", "Typical (see Figure 4)".to_string()),
            ("Passenger weight", "187 pounds".to_string()),
            ("Load-limiter setting", "(the x axis) 3396, 4528, 5660, 6792, 7924 pounds".to_string()),
            ("Ratio of vertical to horizontal acceleration", "0.2".to_string()),
            ("Additional input conditions", "See Table II, column A".to_string()),
            ("Slack", "No seat belt slack, 2-inch, 5-inch seat belt slack".to_string()),
        ],
        notes: vec![
            "One discussion in the report covers Figures 99–114; here it is checked over all five settings.".into(),
        ],
        runs: b.runs,
        figures,
        observations: slack_observations(grid, SETTINGS_LBF.to_vec()),
    }
}

pub(super) fn slack_time() -> Group {
    let mut b = Builder::new();
    let runs: Vec<usize> = SLACKS_IN
        .iter()
        .map(|&sl| b.run(slack_label(sl), slack_spec(sl, 5660.0), true))
        .collect();
    let figures = time_figures(
        107,
        &[
            var::SEAT,
            var::BELT,
            var::STRETCH,
            var::FRONT,
            var::REAR,
            var::HORIZ,
            var::PELVIS_G,
            var::HEAD,
        ],
        &runs,
    );
    let grid: Vec<Vec<usize>> = runs.iter().map(|&i| vec![i]).collect();
    Group {
        id: "fig107-114",
        figures_range: (107, 114),
        title: "Effects of Slack in the Seat Belt (time histories at 25 G)",
        data_sheet: vec![
            ("Pulse", "No. 1 (see Figure 17)".to_string()),
            ("Seat belt", "Typical (see Figure 4)".to_string()),
            ("Passenger weight", "187 pounds".to_string()),
            ("Load-limiter setting", "5660 pounds".to_string()),
            ("Ratio of vertical to horizontal acceleration", "0.2".to_string()),
            ("Additional input conditions", "See Table II, column A".to_string()),
            ("Slack", "No seat belt slack, 2-inch, 5-inch seat belt slack".to_string()),
        ],
        notes: vec![
            "The report's one discussion of Figures 99–114; here checked at this group's 5660-lb (25 G) setting, from its own runs.".into(),
        ],
        runs: b.runs,
        figures,
        observations: slack_observations(grid, vec![5660.0]),
    }
}

pub(super) fn harness() -> Group {
    let mut b = Builder::new();
    let belt = b.run(
        "Without shoulder harness",
        star(spec("fig17:3", Column::B, 5660.0)),
        true,
    );
    let mut h = star(spec("fig17:3", Column::B, 5660.0));
    h.harness = true;
    let with = b.run("With shoulder harness", h, true);
    let figures = time_figures(
        115,
        &[
            var::SEAT,
            var::BELT,
            var::HARNESS,
            var::FRONT,
            var::REAR,
            var::HORIZ,
            var::PELVIS_X,
            var::PELVIS_G,
            var::HEAD,
        ],
        &[belt, with],
    );
    let ratio =
        move |w: &View<'_>, v: usize| -> Option<f64> { Some(w.mag(with, v)? / w.mag(belt, v)?) };
    let observations = vec![
        Observation {
            number: 1,
            text: "The seat displacement required with shoulder harness is significantly less than with seat belt only.",
            checks: vec![Check::new(
                "maximum seat displacement with harness ≤ 0.8 × belt only ('significantly less')",
                move |w| {
                    let r = ratio(w, var::SEAT)?;
                    Some(Outcome {
                        pass: r <= 1.0 - SIGNIFICANT,
                        ours: format!(
                            "{} → {} (×{r:.2})",
                            fmt_v(w.mag(belt, 0)?, 0),
                            fmt_v(w.mag(with, 0)?, 0)
                        ),
                    })
                },
            )],
        },
        Observation {
            number: 2,
            text: "The maximum seat belt load with shoulder harness is only about 20 percent as much as for seat belt only. Of course, the shoulder harness takes some of the load, but the total seat belt plus shoulder harness load is, at a maximum, only about 60 percent as much as the seat belt load for seat belt only.",
            checks: vec![
                Check::new(
                    "maximum belt load with harness over belt only is about 20 % (±10 points: 10–30 %)",
                    move |w| {
                        let r = ratio(w, var::BELT)?;
                        Some(Outcome {
                            pass: (r - 0.2).abs() <= ABOUT_POINTS,
                            ours: format!(
                                "{} → {} ({})",
                                fmt_v(w.mag(belt, 1)?, 1),
                                fmt_v(w.mag(with, 1)?, 1),
                                pct(r)
                            ),
                        })
                    },
                ),
                Check::new(
                    "the largest (belt + harness) load over time, over the belt-only maximum belt load, is about 60 % (±10 points: 50–70 %)",
                    move |w| {
                        let s = w.series(with)?;
                        let total = s
                            .iter()
                            .map(|d| d.values[var::BELT] + d.values[var::HARNESS])
                            .fold(f64::NEG_INFINITY, f64::max);
                        let r = total / w.mag(belt, var::BELT)?;
                        Some(Outcome {
                            pass: (r - 0.6).abs() <= ABOUT_POINTS,
                            ours: format!("{} ({})", fmt_v(total, 1), pct(r)),
                        })
                    },
                ),
            ],
        },
        Observation {
            number: 3,
            text: "The maximum pelvic displacement with respect to the seat is only about half as much with shoulder harness as without shoulder harness.",
            checks: vec![Check::new(
                "maximum pelvic displacement with harness over belt only is about 50 % (±10 points: 40–60 %)",
                move |w| {
                    let r = ratio(w, var::PELVIS_X)?;
                    Some(Outcome {
                        pass: (r - 0.5).abs() <= ABOUT_POINTS,
                        ours: format!(
                            "{} → {} ({})",
                            fmt_v(w.mag(belt, 5)?, 5),
                            fmt_v(w.mag(with, 5)?, 5),
                            pct(r)
                        ),
                    })
                },
            )],
        },
        Observation {
            number: 4,
            text: "The vertical force reactions on the seat are virtually the same with and without shoulder harness.",
            checks: vec![
                same_check(
                    "the harness run against belt only",
                    belt,
                    vec![with],
                    var::FRONT,
                    VIRTUALLY,
                    "'virtually the same'",
                ),
                same_check(
                    "the harness run against belt only",
                    belt,
                    vec![with],
                    var::REAR,
                    VIRTUALLY,
                    "'virtually the same'",
                ),
            ],
        },
        Observation {
            number: 5,
            text: "The total horizontal force reaction on the seat with shoulder harness is reduced to about 80 percent of the horizontal force reaction on the seat without shoulder harness.",
            checks: vec![Check::new(
                "maximum horizontal reaction with harness over belt only is about 80 % (±10 points: 70–90 %)",
                move |w| {
                    let r = ratio(w, var::HORIZ)?;
                    Some(Outcome {
                        pass: (r - 0.8).abs() <= ABOUT_POINTS,
                        ours: format!(
                            "{} → {} ({})",
                            fmt_v(w.mag(belt, 4)?, 4),
                            fmt_v(w.mag(with, 4)?, 4),
                            pct(r)
                        ),
                    })
                },
            )],
        },
        Observation {
            number: 6,
            text: "The maximum pelvic acceleration is reduced from about 31G to about 21G by the use of shoulder harness.",
            checks: vec![Check::new(
                "peak pelvic deceleration belt only about 31 G and with harness about 21 G (each ±15 %: 26.4–35.7 G, 17.9–24.2 G)",
                move |w| {
                    let (a, c) = (w.mag(belt, var::PELVIS_G)?, w.mag(with, var::PELVIS_G)?);
                    Some(Outcome {
                        pass: within(a, 31.0, ABOUT) && within(c, 21.0, ABOUT),
                        ours: format!("{:.1} → {:.1} G", a, c),
                    })
                },
            )],
        },
        Observation {
            number: 7,
            text: "The maximum head velocity is reduced by a factor of 3 through the use of shoulder harness.",
            checks: vec![Check::new(
                "maximum head velocity belt only over with harness is about 3 (±15 %: 2.55–3.45)",
                move |w| {
                    let r = 1.0 / ratio(w, var::HEAD)?;
                    Some(Outcome {
                        pass: within(r, 3.0, ABOUT),
                        ours: format!(
                            "{} → {} (÷{r:.2})",
                            fmt_v(w.mag(belt, 7)?, 7),
                            fmt_v(w.mag(with, 7)?, 7)
                        ),
                    })
                },
            )],
        },
        Observation {
            number: 8,
            text: "The shoulder harness loads are relatively low. Due to the similarity of the force field on a seat with shoulder harness and an aft-facing seat, one might infer that investigations of aft-facing seats should be reopened.",
            checks: vec![Check::new(
                "maximum harness load at most half the belt-only maximum belt load ('relatively low'; the aft-facing inference is not checkable)",
                move |w| {
                    let (hl, bl) = (w.mag(with, var::HARNESS)?, w.mag(belt, var::BELT)?);
                    Some(Outcome {
                        pass: hl <= RELATIVELY_LOW * bl,
                        ours: format!("{} ({} of {})", fmt_v(hl, 8), pct(hl / bl), fmt_v(bl, 1)),
                    })
                },
            )],
        },
    ];
    Group {
        id: "fig115-123",
        figures_range: (115, 123),
        title: "Effects of Shoulder Harness",
        data_sheet: vec![
            ("Pulse", "No. 3* (see Figure 17)".to_string()),
            (
                "Seat belt",
                "Typical (see Figure 4); without and with shoulder harness".to_string(),
            ),
            ("Passenger weight", "187 pounds".to_string()),
            ("Load-limiter setting", "5660 pounds".to_string()),
            (
                "Ratio of vertical to horizontal acceleration",
                "0.2".to_string(),
            ),
            (
                "Additional input conditions",
                "See Table II, column B".to_string(),
            ),
            (
                "*",
                "Seat damping coefficients are zero in computer program (here CAY2F = CAY2R = 0)"
                    .to_string(),
            ),
        ],
        notes: vec!["Harness slack is not on the sheet: 0 in.".into()],
        runs: b.runs,
        figures,
        observations,
    }
}
