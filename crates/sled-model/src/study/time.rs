//! The time-history groups: triangular (Figures 18–26), trapezoidal
//! (27–34) and sinusoidal (35–42) pulses.

use super::build::*;
use super::*;

pub(super) fn triangular_time() -> Group {
    const SETS: [f64; 3] = [3396.0, 5660.0, 7924.0];
    let mut b = Builder::new();
    // grid[p][s]
    let grid: Vec<Vec<usize>> = PULSES_1_TO_5
        .iter()
        .map(|p| {
            SETS.iter()
                .map(|&ll| {
                    b.run(
                        format!("Pulse {}, {ll:.0} lb", pulse_no(p)),
                        spec(p, Column::A, ll),
                        true,
                    )
                })
                .collect()
        })
        .collect();
    for p in &grid {
        for &i in p {
            b.runs[i].label = b.runs[i]
                .label
                .split(',')
                .next()
                .unwrap_or_default()
                .to_string();
        }
    }
    let mut figures = Vec::new();
    for (k, &v) in [var::SEAT, var::BELT, var::PELVIS_G].iter().enumerate() {
        for (s, &ll) in SETS.iter().enumerate() {
            figures.push(Figure {
                number: 18 + 3 * k as u32 + s as u32,
                caption: format!(
                    "{} Versus Time ({ll:.0} lb)",
                    DesignVariables::TABLE[v].caption
                ),
                variable: v,
                plot: Plot::Time {
                    runs: grid.iter().map(|p| p[s]).collect(),
                },
            });
        }
    }
    let g = grid.clone();
    let g2 = grid.clone();
    let g3 = grid.clone();
    let g4 = grid.clone();
    let g5 = grid.clone();
    let g6 = grid.clone();
    let g7 = grid.clone();
    let observations = vec![
        Observation {
            number: 1,
            text: "As load-limiter setting is decreased, the required seat displacement is increased. Approximately 10 inches of displacement is required, at worst, for the conditions investigated.",
            checks: vec![
                Check::new(
                    "for every pulse, the maximum seat displacement grows at each step down in setting (7924 → 5660 → 3396 lb)",
                    move |w| {
                        let mut ok = true;
                        let mut parts = Vec::new();
                        for (p, runs) in g.iter().enumerate() {
                            let xs = all_some(runs.iter().map(|&i| w.mag(i, var::SEAT)))?;
                            ok &= xs[0] > xs[1] && xs[1] > xs[2];
                            parts.push(format!("pulse {}: {}", p + 1, join_vals(&xs, var::SEAT)));
                        }
                        Some(Outcome {
                            pass: ok,
                            ours: format!("{} (at {})", parts.join("; "), lbs(&SETS)),
                        })
                    },
                ),
                Check::new(
                    "the largest maximum seat displacement of the group is about 10 in (±15 %: 8.5–11.5 in)",
                    move |w| {
                        let mut best = (f64::NEG_INFINITY, 0);
                        for &i in g2.iter().flatten() {
                            let x = w.mag(i, var::SEAT)?;
                            if x > best.0 {
                                best = (x, i);
                            }
                        }
                        Some(Outcome {
                            pass: within(best.0, 10.0, ABOUT),
                            ours: format!(
                                "{} ({}, {:.0} lb)",
                                fmt_v(best.0, var::SEAT),
                                w.label(best.1),
                                SETS[best.1 % 3]
                            ),
                        })
                    },
                ),
            ],
        },
        Observation {
            number: 2,
            text: "Generally, as the peak of the triangular pulse occurs later in the pulse (longer rise time), the required seat displacement is increased.",
            checks: vec![Check::new(
                "at each setting, Spearman's rank correlation of maximum seat displacement with rise time is ≥ 0.8 ('generally')",
                move |w| {
                    let mut ok = true;
                    let mut parts = Vec::new();
                    for s in 0..3 {
                        let runs: Vec<usize> = g3.iter().map(|p| p[s]).collect();
                        let rise = all_some(runs.iter().map(|&i| w.rise(i)))?;
                        let xs = all_some(runs.iter().map(|&i| w.mag(i, var::SEAT)))?;
                        let rho = spearman(&rise, &xs);
                        ok &= rho >= GENERALLY_RHO;
                        parts.push(format!("ρ = {rho:.2} at {:.0} lb", SETS[s]));
                    }
                    Some(Outcome {
                        pass: ok,
                        ours: parts.join(", "),
                    })
                },
            )],
        },
        Observation {
            number: 3,
            text: "The largest seat displacements are required by the combination of a late peak in the crash pulse together with a low load-limiter setting.",
            checks: vec![Check::new(
                "the largest maximum seat displacement of the group is that of the latest-peak pulse at the lowest setting",
                move |w| {
                    let mut best = (f64::NEG_INFINITY, 0);
                    let mut latest = (f64::NEG_INFINITY, 0);
                    for (p, runs) in g4.iter().enumerate() {
                        let r = w.rise(runs[0])?;
                        if r > latest.0 {
                            latest = (r, p);
                        }
                        for &i in runs {
                            let x = w.mag(i, var::SEAT)?;
                            if x > best.0 {
                                best = (x, i);
                            }
                        }
                    }
                    let want = g4[latest.1][0];
                    Some(Outcome {
                        pass: best.1 == want,
                        ours: format!(
                            "largest: {} at {:.0} lb ({}); latest peak: pulse {} (rise {:.2} s)",
                            w.label(best.1),
                            SETS[best.1 % 3],
                            fmt_v(best.0, var::SEAT),
                            latest.1 + 1,
                            latest.0
                        ),
                    })
                },
            )],
        },
        Observation {
            number: 4,
            text: "The maximum seat belt load is virtually independent of the rise time, although the time at which it occurs is a function of rise time.",
            checks: vec![
                Check::new(
                    "at each setting, the spread of the maximum belt load over the five pulses is ≤ 10 % ('virtually independent')",
                    move |w| {
                        let mut ok = true;
                        let mut parts = Vec::new();
                        for s in 0..3 {
                            let xs = all_some(g5.iter().map(|p| w.mag(p[s], var::BELT)))?;
                            let sp = spread(&xs);
                            ok &= sp <= VIRTUALLY;
                            parts.push(format!("{} at {:.0} lb", pct(sp), SETS[s]));
                        }
                        Some(Outcome {
                            pass: ok,
                            ours: format!("spread {}", parts.join(", ")),
                        })
                    },
                ),
                Check::new(
                    "at each setting, the time of the maximum belt load rises with rise time (Spearman ρ ≥ 0.8)",
                    move |w| {
                        let mut ok = true;
                        let mut parts = Vec::new();
                        for s in 0..3 {
                            let rise = all_some(g6.iter().map(|p| w.rise(p[s])))?;
                            let ts = all_some(g6.iter().map(|p| w.t(p[s], var::BELT)))?;
                            let rho = spearman(&rise, &ts);
                            ok &= rho >= GENERALLY_RHO;
                            let tl: Vec<String> = ts.iter().map(|t| format!("{t:.3}")).collect();
                            parts.push(format!(
                                "{:.0} lb: {} s (ρ = {rho:.2})",
                                SETS[s],
                                tl.join("/")
                            ));
                        }
                        Some(Outcome {
                            pass: ok,
                            ours: parts.join("; "),
                        })
                    },
                ),
            ],
        },
        Observation {
            number: 5,
            text: "Generally, the maximum seat belt load increases as the load limiter is set at higher force levels.",
            checks: vec![Check::new(
                "for each pulse, the maximum belt load rises at each step up in setting (Spearman ρ ≥ 0.8 over three settings)",
                move |w| {
                    let mut ok = true;
                    let mut parts = Vec::new();
                    for (p, runs) in g7.iter().enumerate() {
                        let xs = all_some(runs.iter().map(|&i| w.mag(i, var::BELT)))?;
                        ok &= spearman(&SETS, &xs) >= GENERALLY_RHO;
                        parts.push(format!("pulse {}: {}", p + 1, join_vals(&xs, var::BELT)));
                    }
                    Some(Outcome {
                        pass: ok,
                        ours: parts.join("; "),
                    })
                },
            )],
        },
        {
            let g8 = grid.clone();
            let g9 = grid.clone();
            Observation {
                number: 6,
                text: "Pelvic acceleration levels range from about 40 to 80 percent higher than the input crash-pulse peak acceleration. The condition is worse for the higher load-limiter settings.",
                checks: vec![
                    Check::new(
                        "over the group, the lowest ratio of peak pelvic deceleration to the pulse's peak is about 1.4 and the highest about 1.8 (each ±0.10)",
                        move |w| {
                            let mut ratios = Vec::new();
                            for &i in g8.iter().flatten() {
                                ratios.push(w.mag(i, var::PELVIS_G)? / w.pulse_peak(i)?);
                            }
                            let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
                            let hi = ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                            Some(Outcome {
                                pass: (lo - 1.4).abs() <= ABOUT_POINTS
                                    && (hi - 1.8).abs() <= ABOUT_POINTS,
                                ours: format!(
                                    "ratios {lo:.2}–{hi:.2} ({:.1}–{:.1} G on 20 G pulses)",
                                    20.0 * lo,
                                    20.0 * hi
                                ),
                            })
                        },
                    ),
                    Check::new(
                        "the mean over the five pulses of the peak pelvic deceleration is higher at 7924 lb than at 3396 lb",
                        move |w| {
                            let mean = |s: usize| -> Option<f64> {
                                let xs = all_some(g9.iter().map(|p| w.mag(p[s], var::PELVIS_G)))?;
                                Some(xs.iter().sum::<f64>() / xs.len() as f64)
                            };
                            let (lo, mid, hi) = (mean(0)?, mean(1)?, mean(2)?);
                            Some(Outcome {
                                pass: hi > lo,
                                ours: format!(
                                    "mean {lo:.1} / {mid:.1} / {hi:.1} G at {}",
                                    lbs(&SETS)
                                ),
                            })
                        },
                    ),
                ],
            }
        },
    ];
    Group {
        id: "fig18-26",
        figures_range: (18, 26),
        title: "Design Variables as Functions of Time for Triangular Crash Pulses",
        data_sheet: sheet(
            "1, 2, 3, 4, 5",
            "3396, 5660, and 7924 pounds",
            "0.2",
            "See Table II, column A",
            "187 pounds",
            false,
        ),
        notes: vec![
            "The OCR does not say which setting each of Figures 18–20 (21–23, 24–26) shows; they are taken in increasing order, 3396, 5660, 7924 lb.".into(),
            "Column A as printed, with its seat damping (CAY2F = CAY2R = 1000 lb·s/in): no asterisk on this sheet.".into(),
        ],
        runs: b.runs,
        figures,
        observations,
    }
}

/// Trapezoid and sinusoid groups share their shape: pulse 3 and a 20 G and
/// a 40 G pulse, column B, 5660 lb.
pub(super) struct ShortLong {
    pub(super) b: Builder,
    pub(super) std: usize,
    pub(super) twenty: usize,
    pub(super) forty: usize,
}

pub(super) fn short_long(twenty: (&'static str, bool), forty: (&'static str, bool)) -> ShortLong {
    let mut b = Builder::new();
    let mk = |p: &'static str, z: bool| {
        let s = spec(p, Column::B, 5660.0);
        if z { star(s) } else { s }
    };
    let label = |p: &str, z: bool| format!("Pulse {}{}", pulse_no(p), if z { "*" } else { "" });
    let std = b.run("Pulse 3", spec("fig17:3", Column::B, 5660.0), true);
    let t = b.run(label(twenty.0, twenty.1), mk(twenty.0, twenty.1), true);
    let f = b.run(label(forty.0, forty.1), mk(forty.0, forty.1), true);
    ShortLong {
        b,
        std,
        twenty: t,
        forty: f,
    }
}

pub(super) const EIGHT_TIME: [usize; 8] = var::EIGHT;

pub(super) fn trapezoid_time() -> Group {
    let ShortLong {
        mut b,
        std,
        twenty,
        forty,
    } = short_long(("fig17:16", false), ("fig17:18", true));
    let early_tri = b.reference(
        "Pulse 1 (early-peak triangle, for observation 3)",
        spec("fig17:1", Column::B, 5660.0),
    );
    let figures = time_figures(27, &EIGHT_TIME, &[std, twenty, forty]);
    let observations = vec![
        Observation {
            number: 1,
            text: "No outstanding or unusual trends are apparent.",
            checks: vec![Check::new(
                "no seat fails, and every one of the eight maxima of pulses 16 and 18 is within ±50 % of pulse 3's (our reading of 'no outstanding trend')",
                move |w| {
                    let mut worst = (0.0_f64, String::new());
                    for &i in &[twenty, forty, std] {
                        if w.output(i)?.seat_failed_s.is_some() {
                            return Some(Outcome {
                                pass: false,
                                ours: format!("{}: seat failed", w.label(i)),
                            });
                        }
                    }
                    for &i in &[twenty, forty] {
                        for v in var::EIGHT {
                            let d = (w.mag(i, v)? / w.mag(std, v)? - 1.0).abs();
                            if d > worst.0 {
                                worst = (d, format!("{} {}", w.label(i), words(v)));
                            }
                        }
                    }
                    Some(Outcome {
                        pass: worst.0 <= 0.5,
                        ours: format!("largest difference {:+.0} % ({})", 100.0 * worst.0, worst.1),
                    })
                },
            )],
        },
        Observation {
            number: 2,
            text: "The 40G peak short-duration trapezoid results in early peak values in all design variables.",
            checks: vec![early_peaks_check(forty, vec![std, twenty])],
        },
        Observation {
            number: 3,
            text: "The 20G peak trapezoid behaves somewhat like a 20G triangle with an early peak.",
            checks: vec![
                Check::new(
                    "the eight peak times of pulse 16 are closer to those of the early-peak triangle (pulse 1, run for this check) than to those of the symmetric pulse 3 (mean absolute difference)",
                    move |w| {
                        let (mut d1, mut d3) = (0.0, 0.0);
                        for v in var::EIGHT {
                            let t = w.t(twenty, v)?;
                            d1 += (t - w.t(early_tri, v)?).abs() / 8.0;
                            d3 += (t - w.t(std, v)?).abs() / 8.0;
                        }
                        Some(Outcome {
                            pass: d1 < d3,
                            ours: format!(
                                "mean |Δt| to pulse 1: {:.1} ms, to pulse 3: {:.1} ms",
                                1e3 * d1,
                                1e3 * d3
                            ),
                        })
                    },
                ),
                Check::new(
                    "the eight maxima of pulse 16 differ from pulse 1's by ≤ 20 % on average ('somewhat like')",
                    move |w| {
                        let mut d = 0.0;
                        for v in var::EIGHT {
                            d += (w.mag(twenty, v)? / w.mag(early_tri, v)? - 1.0).abs() / 8.0;
                        }
                        Some(Outcome {
                            pass: d <= SIGNIFICANT,
                            ours: format!("mean |difference| {}", pct(d)),
                        })
                    },
                ),
            ],
        },
        Observation {
            number: 4,
            text: "The maximum pelvic acceleration associated with the 40G pulse is only about 42G, while the pelvic acceleration associated with the 20G pulse is about 31G. The maximum pelvic acceleration value for the 40G trapezoid occurs on a primary peak, while for the 20G trapezoid the maximum value occurs on a secondary peak.",
            checks: vec![
                about_check(forty, "pulse 18*", var::PELVIS_G, 42.0),
                about_check(twenty, "pulse 16", var::PELVIS_G, 31.0),
                primary_secondary_check(forty, twenty),
            ],
        },
    ];
    Group {
        id: "fig27-34",
        figures_range: (27, 34),
        title: "Design Variables as Functions of Time for Trapezoidal Crash Pulses",
        data_sheet: sheet("3, 16, 18*", "5660 pounds", "0.2", "See Table II, column B", "187 pounds", true),
        notes: vec![
            "Pulses 3 and 16 carry no asterisk: column B as printed, with its seat damping; pulse 18* with CAY2F = CAY2R = 0.".into(),
            "Observation 3 compares pulse 16 with pulse 1, the early-peak triangle, which this group does not plot: it is run for the check (column B, 5660 lb).".into(),
        ],
        runs: b.runs,
        figures,
        observations,
    }
}

pub(super) fn sinusoid_time() -> Group {
    let ShortLong {
        b,
        std,
        twenty,
        forty,
    } = short_long(("fig17:13", true), ("fig17:15", true));
    let figures = time_figures(35, &EIGHT_TIME, &[std, twenty, forty]);
    let observations = vec![
        Observation {
            number: 1,
            text: "Seat displacement required is about the same for both sinusoidal pulses as for the standard triangular pulse.",
            checks: vec![same_check(
                "pulses 13* and 15* against pulse 3's",
                std,
                vec![twenty, forty],
                var::SEAT,
                SAME,
                "'about the same'",
            )],
        },
        Observation {
            number: 2,
            text: "The seat belt load is about the same for the 20G sinusoidal pulse as for the 20G standard triangular pulse, and even for the 40G sinusoidal pulse the seat belt load is only about 20 percent greater.",
            checks: vec![
                same_check(
                    "pulse 13* against pulse 3's",
                    std,
                    vec![twenty],
                    var::BELT,
                    SAME,
                    "'about the same'",
                ),
                Check::new(
                    "maximum belt load of pulse 15* over pulse 3's is about 1.20 (±0.10: 1.10–1.30)",
                    move |w| {
                        let r = w.mag(forty, var::BELT)? / w.mag(std, var::BELT)?;
                        Some(Outcome {
                            pass: (r - 1.2).abs() <= ABOUT_POINTS,
                            ours: format!("ratio {r:.2}"),
                        })
                    },
                ),
            ],
        },
        Observation {
            number: 3,
            text: "The 40G peak short-duration sinusoid results in early peak values in all design variables.",
            checks: vec![early_peaks_check(forty, vec![std, twenty])],
        },
        Observation {
            number: 4,
            text: "The maximum pelvic acceleration with the 40G pulse is only about 42G, while the pelvic acceleration associated with the 20G pulse is about 31G. The maximum pelvic acceleration value for the 40G sinusoid occurs on a primary peak, while the maximum value for the 20G sinusoid occurs on a secondary peak.",
            checks: vec![
                about_check(forty, "pulse 15*", var::PELVIS_G, 42.0),
                about_check(twenty, "pulse 13*", var::PELVIS_G, 31.0),
                primary_secondary_check(forty, twenty),
            ],
        },
        Observation {
            number: 5,
            text: "Maximum values of occupant head velocity are about the same for both sinusoidal pulses.",
            checks: vec![same_check(
                "pulse 15* against pulse 13*'s",
                twenty,
                vec![forty],
                var::HEAD,
                SAME,
                "'about the same'",
            )],
        },
    ];
    Group {
        id: "fig35-42",
        figures_range: (35, 42),
        title: "Design Variables as Functions of Time for Sinusoidal Crash Pulses",
        data_sheet: sheet(
            "3, 13*, 15*",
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
