//! Runs one case and prints the peaks: the command behind the rows of
//! docs/validation.md until `sledctl sim` exists.
//!
//! cargo run --release -p sled-model --example case -- [--col B] [--ra 5660 | --rag 25]
//!   [--quo 0.2] [--slack 0] [--harness SH] [--tri PEAK,RISE,DUR] [--set CODE=V ...]
//!   [--method pc|dp] [--tol X] [--law ratchet|ep] [--tend 0.3] [--csv FILE]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use sled_model::table2::Column;
use sled_model::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut col = Column::B;
    let mut sc = Scenario::default();
    let mut tri = Triangle::new(20.0, 0.1, 0.2);
    let mut sets: Vec<(String, f64)> = Vec::new();
    let mut method = "pc".to_string();
    let mut tol: Option<f64> = None;
    let mut t_end = 0.3;
    let mut csv: Option<String> = None;
    let mut damp = DamperIntegration::Linearized;
    let mut slip = FrictionSlip::PelvisVelocity;
    let mut mc = CushionAngle::Thigh;
    let mut i = 0;
    while i < args.len() {
        let a = args[i].as_str();
        let v = args.get(i + 1).cloned().unwrap_or_default();
        match a {
            "--col" => col = Column::from_letter(&v).expect("column"),
            "--ra" => sc.load_limiter = LoadLimiter::Lbf(v.parse().unwrap()),
            "--rag" => sc.load_limiter = LoadLimiter::G(v.parse().unwrap()),
            "--quo" => sc.quo = v.parse().unwrap(),
            "--slack" => sc.belt_slack_in = v.parse().unwrap(),
            "--harness" => {
                sc.harness = Some(Harness {
                    slack_in: v.parse().unwrap(),
                })
            }
            "--tri" => {
                let p: Vec<f64> = v.split(',').map(|x| x.parse().unwrap()).collect();
                tri = Triangle::new(p[0], p[1], p[2]);
            }
            "--set" => {
                let (c, x) = v.split_once('=').unwrap();
                sets.push((c.to_string(), x.parse().unwrap()));
            }
            "--method" => method = v.clone(),
            "--tol" => tol = Some(v.parse().unwrap()),
            "--mc-angle" => {
                mc = if v == "pan" {
                    CushionAngle::ThighToPan
                } else {
                    CushionAngle::Thigh
                }
            }
            "--slip" => {
                slip = if v == "contact" {
                    FrictionSlip::ContactPoint
                } else {
                    FrictionSlip::PelvisVelocity
                }
            }
            "--dampers" => {
                damp = if v == "explicit" {
                    DamperIntegration::Explicit
                } else {
                    DamperIntegration::Linearized
                }
            }
            "--law" => {
                sc.seat_law = if v == "ep" {
                    SeatLaw::ElasticPlastic
                } else {
                    SeatLaw::Ratchet
                }
            }
            "--tend" => t_end = v.parse().unwrap(),
            "--csv" => csv = Some(v.clone()),
            other => panic!("unknown argument {other}"),
        }
        i += 2;
    }
    let mut p = SeatParams::report_column(col);
    for (c, v) in &sets {
        p.set_code(c, *v).unwrap();
    }
    let m = match (method.as_str(), tol) {
        ("dp", Some(t)) => Method::DormandPrince {
            rtol: t,
            atol: t / 10.0,
            dt_max_s: 5e-4,
        },
        ("dp", None) => Method::dormand_prince(),
        (_, Some(t)) => Method::PredictorCorrector {
            test1: t,
            test2: t / 16.0,
            dti_s: 1e-8,
            dt_max_s: 5e-4,
        },
        _ => Method::predictor_corrector(),
    };
    let model = Model::new(p, sc)
        .unwrap()
        .with_damper_integration(damp)
        .with_friction_slip(slip)
        .with_cushion_angle(mc);
    let opts = RunOptions {
        method: m,
        t_end_s: t_end,
        output_interval_s: 5e-4,
    };
    let t0 = std::time::Instant::now();
    let tr = run(&model, &tri, &opts).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    println!("preloads {:?}", model.preloads());
    println!(
        "stable step: explicit {:.1} us, linearized dampers {:.1} us",
        1.8e6 / model.spectral_radius(),
        model.stable_step_linearized_s() * 1e6
    );
    for (n, pk) in tr.peaks.named() {
        println!("{n:26} {:10.2} at {:.4} s", pk.value, pk.t_s);
    }
    println!(
        "{:26} {:10.2} at {:.4} s",
        "cushion_lbf", tr.peaks.cushion_lbf.value, tr.peaks.cushion_lbf.t_s
    );
    println!(
        "{:26} {:10.2} at {:.4} s",
        "cushion_moment_lbin", tr.peaks.cushion_moment_lbin.value, tr.peaks.cushion_moment_lbin.t_s
    );
    println!(
        "seat_failed {:?}  steps {} rejected {} event_cuts {} evals {}  wall {:.4} s  t_end {}",
        tr.seat_failed_s,
        tr.stats.steps,
        tr.stats.rejected,
        tr.stats.event_cuts,
        tr.stats.evals,
        wall,
        tr.t_end_s
    );
    if let Some(path) = csv {
        let mut out = String::new();
        out.push_str(&CHANNELS.join(","));
        out.push('\n');
        for s in &tr.samples {
            let v: Vec<String> = s.values().iter().map(|x| format!("{x:.6}")).collect();
            out.push_str(&v.join(","));
            out.push('\n');
        }
        std::fs::write(path, out).unwrap();
    }
}
