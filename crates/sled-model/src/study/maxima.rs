//! The maxima groups: against the load-limiter setting (Figures 43–50),
//! against rise time (51–58) and the peak values (59–66).

use super::build::*;
use super::*;

/// Pulses 1–5 × the five settings on column A: `grid[pulse][setting]`.
pub(super) fn pulses_by_settings(b: &mut Builder) -> Vec<Vec<usize>> {
    PULSES_1_TO_5
        .iter()
        .map(|p| {
            SETTINGS_LBF
                .iter()
                .map(|&ll| {
                    b.run(
                        format!("Pulse {}, {ll:.0} lb", pulse_no(p)),
                        spec(p, Column::A, ll),
                        false,
                    )
                })
                .collect()
        })
        .collect()
}

pub(super) const MAXIMA_VARS: [usize; 8] = [
    var::SEAT,
    var::BELT,
    var::STRETCH,
    var::FRONT,
    var::REAR,
    var::HORIZ,
    var::PELVIS_G,
    var::HEAD,
];

/// For each row of `grid`, the change from the last to the first column: x(first)/x(last).
pub(super) fn low_over_high(w: &View<'_>, grid: &[Vec<usize>], v: usize) -> Option<Vec<f64>> {
    grid.iter()
        .map(|runs| Some(w.mag(runs[0], v)? / w.mag(*runs.last()?, v)?))
        .collect()
}

pub(super) fn load_limiter_maxima() -> Group {
    let mut b = Builder::new();
    let grid = pulses_by_settings(&mut b);
    let families: Vec<(String, Vec<usize>)> = grid
        .iter()
        .enumerate()
        .map(|(p, runs)| (format!("Pulse {}", p + 1), runs.clone()))
        .collect();
    let figures = maxima_figures(43, &MAXIMA_VARS, XQuantity::LoadLimiter, &families);
    let g = grid.clone();
    let g1 = grid.clone();
    let g2 = grid.clone();
    let g3 = grid.clone();
    let g4 = grid.clone();
    let g5 = grid.clone();
    let g6 = grid.clone();
    let g7 = grid.clone();
    let g8 = grid.clone();
    let observations = vec![
        Observation {
            number: 1,
            text: "As the load limiter is set to lower values, the required seat displacement increases. Approximately 10 inches of seat displacement is required for the worst case investigated.",
            checks: vec![
                Check::new(
                    "for every pulse, the maximum seat displacement grows at each step down in setting",
                    move |w| {
                        let mut bad = Vec::new();
                        for (p, runs) in g.iter().enumerate() {
                            let xs = all_some(runs.iter().map(|&i| w.mag(i, var::SEAT)))?;
                            if !xs.windows(2).all(|a| a[0] > a[1]) {
                                bad.push(format!("pulse {}: {}", p + 1, join_vals(&xs, var::SEAT)));
                            }
                        }
                        Some(Outcome {
                            pass: bad.is_empty(),
                            ours: if bad.is_empty() {
                                "yes, for all five pulses".into()
                            } else {
                                format!("not for {}", bad.join("; "))
                            },
                        })
                    },
                ),
                Check::new(
                    "the largest maximum seat displacement is about 10 in (±15 %: 8.5–11.5 in)",
                    move |w| {
                        let mut best = (f64::NEG_INFINITY, 0);
                        for &i in g1.iter().flatten() {
                            let x = w.mag(i, var::SEAT)?;
                            if x > best.0 {
                                best = (x, i);
                            }
                        }
                        Some(Outcome {
                            pass: within(best.0, 10.0, ABOUT),
                            ours: format!("{} ({})", fmt_v(best.0, var::SEAT), w.label(best.1)),
                        })
                    },
                ),
            ],
        },
        Observation {
            number: 2,
            text: "The time in the triangular crash pulse at which the peak value of acceleration occurs has a marked effect on the required seat displacement. A late peak represents the most severe condition.",
            checks: vec![
                Check::new(
                    "at each setting, the maximum seat displacement differs between the five pulses by ≥ 20 % ('marked': spread ≥ 20 %)",
                    move |w| {
                        let mut ok = true;
                        let mut parts = Vec::new();
                        for s in 0..SETTINGS_LBF.len() {
                            let sp = spread(&all_some(g2.iter().map(|p| w.mag(p[s], var::SEAT)))?);
                            ok &= sp >= SIGNIFICANT;
                            parts.push(pct(sp));
                        }
                        Some(Outcome {
                            pass: ok,
                            ours: format!("spread {} at {}", parts.join(" / "), lbs(&SETTINGS_LBF)),
                        })
                    },
                ),
                Check::new(
                    "at each setting, the latest-peak pulse needs the most seat displacement",
                    move |w| {
                        let rises = all_some(g3.iter().map(|p| w.rise(p[0])))?;
                        let latest = rises
                            .iter()
                            .enumerate()
                            .max_by(|a, b| a.1.total_cmp(b.1))
                            .map(|x| x.0)?;
                        let mut bad = Vec::new();
                        for s in 0..SETTINGS_LBF.len() {
                            let xs = all_some(g3.iter().map(|p| w.mag(p[s], var::SEAT)))?;
                            let most = xs
                                .iter()
                                .enumerate()
                                .max_by(|a, b| a.1.total_cmp(b.1))
                                .map(|x| x.0)?;
                            if most != latest {
                                bad.push(format!("{:.0} lb: pulse {}", SETTINGS_LBF[s], most + 1));
                            }
                        }
                        Some(Outcome {
                            pass: bad.is_empty(),
                            ours: if bad.is_empty() {
                                format!(
                                    "pulse {} (rise {:.2} s) at every setting",
                                    latest + 1,
                                    rises[latest]
                                )
                            } else {
                                format!(
                                    "latest peak pulse {}; most displacement: {}",
                                    latest + 1,
                                    bad.join(", ")
                                )
                            },
                        })
                    },
                ),
            ],
        },
        Observation {
            number: 3,
            text: "Maximum seat belt load is a strong function of load-limiter setting. The seat belt load, and hence the force on both seat and passenger, can be significantly lowered by lowering the load-limiter setting.",
            checks: vec![Check::new(
                "for every pulse, the maximum belt load at 3396 lb is ≥ 30 % below that at 7924 lb ('strong', hence 'significantly'), and it rises with the setting (Spearman ρ ≥ 0.8)",
                move |w| {
                    let r = low_over_high(w, &g4, var::BELT)?;
                    let mut ok = r.iter().all(|x| *x <= 1.0 - STRONG);
                    for runs in &g4 {
                        let xs = all_some(runs.iter().map(|&i| w.mag(i, var::BELT)))?;
                        ok &= spearman(&SETTINGS_LBF, &xs) >= GENERALLY_RHO;
                    }
                    let rs: Vec<String> = r.iter().map(|x| format!("{x:.2}")).collect();
                    Some(Outcome {
                        pass: ok,
                        ours: format!("3396 lb / 7924 lb: {} (pulses 1–5)", rs.join(", ")),
                    })
                },
            )],
        },
        Observation {
            number: 4,
            text: "All vertical and horizontal reactions are strong functions of load-limiter setting. Hence, all forces, and therefore stresses, and therefore structural weights, are significantly reduced by lowering the load-limiter setting.",
            checks: vec![Check::new(
                "for every pulse, each of the front-leg, rear-leg and horizontal reactions at 3396 lb is ≥ 30 % below its value at 7924 lb",
                move |w| {
                    let mut ok = true;
                    let mut parts = Vec::new();
                    for v in [var::FRONT, var::REAR, var::HORIZ] {
                        let r = low_over_high(w, &g5, v)?;
                        ok &= r.iter().all(|x| *x <= 1.0 - STRONG);
                        let hi = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                        let lo = r.iter().copied().fold(f64::INFINITY, f64::min);
                        parts.push(format!("{} {lo:.2}–{hi:.2}", words(v)));
                    }
                    Some(Outcome {
                        pass: ok,
                        ours: format!("3396 lb / 7924 lb: {}", parts.join("; ")),
                    })
                },
            )],
        },
        Observation {
            number: 5,
            text: "Maximum pelvic displacement with respect to the seat is not much affected by load-limiter setting.",
            checks: vec![Check::new(
                "for every pulse, the spread of the maximum pelvic displacement over the settings is ≤ 20 % ('not much')",
                move |w| {
                    let mut worst = 0.0_f64;
                    for runs in &g6 {
                        worst = worst.max(spread(&all_some(
                            runs.iter().map(|&i| w.mag(i, var::PELVIS_X)),
                        )?));
                    }
                    Some(Outcome {
                        pass: worst <= LITTLE,
                        ours: format!("largest spread {}", pct(worst)),
                    })
                },
            )],
        },
        Observation {
            number: 6,
            text: "The maximum pelvic acceleration can be significantly reduced by lower load-limiter setting for most crash pulses studied.",
            checks: vec![Check::new(
                "for at least three of the five pulses ('most'), the peak pelvic deceleration at 3396 lb is ≥ 20 % below that at 7924 lb",
                move |w| {
                    let r = low_over_high(w, &g7, var::PELVIS_G)?;
                    let n = r.iter().filter(|x| **x <= 1.0 - SIGNIFICANT).count();
                    let rs: Vec<String> = r.iter().map(|x| format!("{x:.2}")).collect();
                    Some(Outcome {
                        pass: n >= 3,
                        ours: format!("{n} of 5; 3396 lb / 7924 lb: {}", rs.join(", ")),
                    })
                },
            )],
        },
        Observation {
            number: 7,
            text: "The maximum head velocity is little affected by the load-limiter setting.",
            checks: vec![Check::new(
                "for every pulse, the spread of the maximum head velocity over the settings is ≤ 20 % ('little')",
                move |w| {
                    let mut worst = 0.0_f64;
                    for runs in &g8 {
                        worst = worst.max(spread(&all_some(
                            runs.iter().map(|&i| w.mag(i, var::HEAD)),
                        )?));
                    }
                    Some(Outcome {
                        pass: worst <= LITTLE,
                        ours: format!("largest spread {}", pct(worst)),
                    })
                },
            )],
        },
    ];
    Group {
        id: "fig43-50",
        figures_range: (43, 50),
        title: "Effects of Changing the Load-Limiter Setting",
        data_sheet: sheet(
            "1, 2, 3, 4, 5",
            "(the x axis) 3396, 4528, 5660, 6792, 7924 pounds",
            "0.2",
            "See Table II, column A",
            "187 pounds",
            false,
        ),
        notes: vec![
            "The settings are the x axis and not printed on the sheet; the five of Chapter 2 are used: 15, 20, 25, 30, 35 G of 226.4 lb.".into(),
            "Figure 45 is the maximum belt stretch, as the report's caption says; observation 5 (pelvic displacement, not plotted) is checked from the same runs.".into(),
        ],
        runs: b.runs,
        figures,
        observations,
    }
}

pub(super) fn rise_time_maxima() -> Group {
    let mut b = Builder::new();
    let grid = pulses_by_settings(&mut b);
    let families: Vec<(String, Vec<usize>)> = SETTINGS_LBF
        .iter()
        .enumerate()
        .map(|(s, ll)| (format!("{ll:.0} lb"), grid.iter().map(|p| p[s]).collect()))
        .collect();
    let figures = maxima_figures(51, &MAXIMA_VARS, XQuantity::RiseTime, &families);
    let g = grid.clone();
    let g2 = grid.clone();
    let observations = vec![
        Observation {
            number: 1,
            text: "For any given load-limiter setting, the required seat displacement is not a very strong function of crash pulse rise time.",
            checks: vec![Check::new(
                "at each setting, the spread of the maximum seat displacement over the five rise times is < 30 % ('not a very strong function')",
                move |w| {
                    let mut ok = true;
                    let mut parts = Vec::new();
                    for s in 0..SETTINGS_LBF.len() {
                        let sp = spread(&all_some(g.iter().map(|p| w.mag(p[s], var::SEAT)))?);
                        ok &= sp < STRONG;
                        parts.push(pct(sp));
                    }
                    Some(Outcome {
                        pass: ok,
                        ours: format!("spread {} at {}", parts.join(" / "), lbs(&SETTINGS_LBF)),
                    })
                },
            )],
        },
        Observation {
            number: 2,
            text: "Seat belt load, pelvic displacement with respect to the seat, all vertical and horizontal force reactions on the seat, pelvic acceleration, and head velocity are all essentially independent of the rise time of the crash pulse.",
            checks: vec![Check::new(
                "at each setting, the spread of each of those seven maxima over the five rise times is ≤ 10 % ('essentially independent')",
                move |w| {
                    let vars = [
                        var::BELT,
                        var::PELVIS_X,
                        var::FRONT,
                        var::REAR,
                        var::HORIZ,
                        var::PELVIS_G,
                        var::HEAD,
                    ];
                    let mut bad = Vec::new();
                    let mut worst = (0.0_f64, String::new());
                    for v in vars {
                        for s in 0..SETTINGS_LBF.len() {
                            let sp = spread(&all_some(g2.iter().map(|p| w.mag(p[s], v)))?);
                            if sp > worst.0 {
                                worst = (sp, format!("{} at {:.0} lb", words(v), SETTINGS_LBF[s]));
                            }
                            if sp > VIRTUALLY {
                                bad.push(v);
                            }
                        }
                    }
                    bad.dedup();
                    let names: BTreeSet<String> = bad.iter().map(|v| words(*v)).collect();
                    Some(Outcome {
                        pass: bad.is_empty(),
                        ours: if bad.is_empty() {
                            format!("largest spread {} ({})", pct(worst.0), worst.1)
                        } else {
                            format!(
                                "above 10 % for {}; largest {} ({})",
                                names.into_iter().collect::<Vec<_>>().join(", "),
                                pct(worst.0),
                                worst.1
                            )
                        },
                    })
                },
            )],
        },
    ];
    Group {
        id: "fig51-58",
        figures_range: (51, 58),
        title: "Effects of Rise Time in Triangular Crash Pulses",
        data_sheet: vec![
            ("Pulse", "1, 2, 3, 4, 5: the rise time is the x axis (for pulse shapes see Figure 17)".to_string()),
            ("Load-limiter setting", "five settings, one curve each".to_string()),
            ("Ratio of vertical to horizontal acceleration", "0.2".to_string()),
            ("Additional input conditions", "See Table II, column A".to_string()),
        ],
        notes: vec![
            "The same 25 runs as Figures 43–50, plotted against the rise time of pulses 1–5 (Figure 17 reconstructed: 0.02, 0.18, 0.10, 0.06, 0.14 s).".into(),
        ],
        runs: b.runs,
        figures,
        observations,
    }
}

pub(super) fn peak_values() -> Group {
    let mut b = Builder::new();
    let std = b.run("Pulse 3", spec("fig17:3", Column::B, 5660.0), true);
    let forty = b.run("Pulse 11*", star(spec("fig17:11", Column::B, 5660.0)), true);
    let figures = time_figures(59, &EIGHT_TIME, &[std, forty]);
    let observations = vec![
        Observation {
            number: 1,
            text: "Seat displacement required is about the same for both the 40G peak and the 20G peak triangular crash pulses.",
            checks: vec![same_check(
                "pulse 11* against pulse 3's",
                std,
                vec![forty],
                var::SEAT,
                SAME,
                "'about the same'",
            )],
        },
        Observation {
            number: 2,
            text: "The seat belt load for the 40G triangular pulse is less than 20 percent greater than for the 20G peak triangular pulse.",
            checks: vec![Check::new(
                "maximum belt load of pulse 11* over pulse 3's is below 1.20",
                move |w| {
                    let r = w.mag(forty, var::BELT)? / w.mag(std, var::BELT)?;
                    Some(Outcome {
                        pass: r < 1.2,
                        ours: format!("ratio {r:.2}"),
                    })
                },
            )],
        },
        Observation {
            number: 3,
            text: "The 40G peak short-duration triangle results in early peak values in all design variables.",
            checks: vec![early_peaks_check(forty, vec![std])],
        },
        Observation {
            number: 4,
            text: "The maximum pelvic acceleration with the 40G pulse is only about 40G, while the pelvic acceleration associated with the 20G pulse is about 30G. The maximum pelvic acceleration value for the 40G triangle occurs on a primary peak, while for the 20G triangle the maximum value occurs on a secondary peak.",
            checks: vec![
                about_check(forty, "pulse 11*", var::PELVIS_G, 40.0),
                about_check(std, "pulse 3", var::PELVIS_G, 30.0),
                primary_secondary_check(forty, std),
            ],
        },
        Observation {
            number: 5,
            text: "Maximum values of occupant head velocity are about the same for both triangular pulses.",
            checks: vec![same_check(
                "pulse 11* against pulse 3's",
                std,
                vec![forty],
                var::HEAD,
                SAME,
                "'about the same'",
            )],
        },
    ];
    Group {
        id: "fig59-66",
        figures_range: (59, 66),
        title: "Effects of Changing the Peak Values of Triangular Crash Pulses",
        data_sheet: sheet(
            "3, 11*",
            "5660 pounds",
            "0.2",
            "See Table II, column B",
            "187 pounds",
            true,
        ),
        notes: vec![
            "Pulse 3 carries no asterisk: column B as printed, with its seat damping.".into(),
        ],
        runs: b.runs,
        figures,
        observations,
    }
}
