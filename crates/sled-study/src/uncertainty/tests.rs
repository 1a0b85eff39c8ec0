#![allow(clippy::unwrap_used)]
use super::*;
use crate::sim::{SimRequest, setup};
use sled_config::Reading;

fn standard() -> Setup {
    let catalog = sled_config::builtin::catalog().unwrap();
    setup(&SimRequest::default(), &catalog).unwrap()
}

fn on_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}

fn quiet(_: usize, _: usize) {}

#[test]
fn the_same_seed_gives_the_same_result_on_any_number_of_threads() {
    let s = standard();
    let spec = default_spec(&s.params, &s.scenario);
    let opts = Options::new(12, 7);
    let one = on_threads(1, || run(&s, &spec, &opts, &quiet).unwrap());
    let two = on_threads(2, || run(&s, &spec, &opts, &quiet).unwrap());
    let again = on_threads(2, || run(&s, &spec, &opts, &quiet).unwrap());
    assert_eq!(one, two);
    assert_eq!(two, again);
    // Bit for bit, not only to PartialEq's tolerance of -0.0 == 0.0.
    let bits = |u: &Uncertainty| -> Vec<u64> {
        u.peaks
            .iter()
            .flat_map(|p| [p.band.p05, p.band.p50, p.band.p95])
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(bits(&one), bits(&two));
    // Another seed is another design, and so other bands.
    let other = on_threads(2, || run(&s, &spec, &Options::new(12, 8), &quiet).unwrap());
    assert_ne!(one.values, other.values);
    assert_ne!(bits(&one), bits(&other));
    // The JSON object of the issue.
    let j = serde_json::to_value(one.json()).unwrap();
    assert_eq!(j["samples"], 12);
    assert_eq!(j["seed"], 7);
    let keys: Vec<&str> = j["peaks"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(keys.len(), 13);
    assert!(keys.contains(&"belt_load_lbf") && keys.contains(&"head_accel_g"));
    let belt = &j["peaks"]["belt_load_lbf"];
    assert!(belt["p05"].as_f64().unwrap() <= belt["p95"].as_f64().unwrap());
    let sens = j["sensitivity"]["belt_load_lbf"].as_array().unwrap();
    assert_eq!(sens.len(), spec.inputs.len());
    assert!(sens[0]["code"].is_string() && sens[0]["index"].is_number());
}

#[test]
fn the_deterministic_run_lies_inside_its_own_bands() {
    let s = standard();
    let spec = default_spec(&s.params, &s.scenario);
    let opts = Options::new(64, DEFAULT_SEED);
    let u = on_threads(2, || run(&s, &spec, &opts, &quiet).unwrap());
    assert_eq!(u.failed, 0);
    // The nominal is the plain run of the set-up with the same options.
    let model = sled_model::Model::new(s.params.clone(), s.scenario).unwrap();
    let alone = sled_model::run(&model, &ShapePulse::new(&s.pulse.shape), &opts.run).unwrap();
    for (c, (key, p)) in u.peaks.iter().zip(named_peaks(&alone.peaks)) {
        assert_eq!((c.key, c.nominal), (key, p.value));
    }
    for c in &u.peaks {
        assert!(
            c.band.contains(c.nominal),
            "{}: nominal {} outside [{}, {}]",
            c.key,
            c.nominal,
            c.band.p05,
            c.band.p95
        );
        assert!(c.band.p05 <= c.band.p50 && c.band.p50 <= c.band.p95);
        let tb = &c.time_band;
        assert_eq!(tb.p05.len(), u.t_s.len(), "{}", c.key);
        assert!((0..tb.p05.len()).all(|j| tb.p05[j] <= tb.p50[j] && tb.p50[j] <= tb.p95[j]));
    }
    // The uncertain readings do widen the loads: the belt load's band is not
    // a point, and its sensitivities are sorted by size.
    let belt = u.peak("belt_load_lbf").unwrap();
    assert!(belt.band.p95 > belt.band.p05);
    let idx: Vec<f64> = belt.sensitivity.iter().map(|s| s.index.abs()).collect();
    assert!(idx.windows(2).all(|w| w[0] >= w[1]), "{idx:?}");
    assert!(idx[0] > 0.3, "{:?}", belt.sensitivity);
}

#[test]
fn zero_width_distributions_give_zero_width_bands() {
    let s = standard();
    let mut spec = default_spec(&s.params, &s.scenario);
    for i in &mut spec.inputs {
        i.distribution = match i.reading {
            Reading::Code(c) => {
                let v = s.params.code(c).unwrap();
                Distribution::Uniform { low: v, high: v }
            }
            _ => Distribution::Discrete { values: vec![0.0] },
        };
    }
    let u = run(&s, &spec, &Options::new(4, 3), &quiet).unwrap();
    for c in &u.peaks {
        assert_eq!(
            (c.band.p05, c.band.p95),
            (c.nominal, c.nominal),
            "{}",
            c.key
        );
        assert_eq!(c.time_band.p05, c.time_band.p95, "{}", c.key);
        assert!(c.sensitivity.iter().all(|x| x.index == 0.0));
    }
}

#[test]
fn bad_specs_are_refused_before_anything_runs() {
    let s = standard();
    let opts = Options::new(8, 1);
    let err = |spec: &UncertaintySpec, opts: &Options| {
        run(&s, spec, opts, &|_, _| panic!("nothing may run")).unwrap_err()
    };
    let input = |reading, distribution| UncertainInput {
        reading,
        distribution,
        reason: String::new(),
        written: None,
    };
    let elb = input(
        Reading::Code("ELB"),
        Distribution::Uniform {
            low: 8.0,
            high: 3.0,
        },
    );
    let e = err(
        &UncertaintySpec {
            inputs: vec![elb.clone()],
        },
        &opts,
    );
    assert_eq!(
        e.to_string(),
        "uncertainty input `ELB`: `low` (8) is above `high` (3)"
    );
    let ok_elb = input(
        Reading::Code("ELB"),
        Distribution::Uniform {
            low: 3.0,
            high: 8.0,
        },
    );
    let e = err(
        &UncertaintySpec {
            inputs: vec![ok_elb.clone(), ok_elb.clone()],
        },
        &opts,
    );
    assert!(e.to_string().contains("`ELB` is given twice"), "{e}");
    let w1 = input(
        Reading::Code("W1"),
        Distribution::Uniform {
            low: -5.0,
            high: 50.0,
        },
    );
    let e = err(&UncertaintySpec { inputs: vec![w1] }, &opts);
    assert!(
        e.to_string()
            .contains("uncertainty input `W1` at -5 lb: the seat is invalid there"),
        "{e}"
    );
    let slip = input(
        Reading::FrictionSlip,
        Distribution::Uniform {
            low: 0.0,
            high: 1.0,
        },
    );
    let e = err(&UncertaintySpec { inputs: vec![slip] }, &opts);
    assert!(e.to_string().contains("must be `discrete`"), "{e}");
    let e = err(
        &UncertaintySpec {
            inputs: vec![ok_elb],
        },
        &Options::new(1, 1),
    );
    assert!(e.to_string().contains("at least 2 samples"), "{e}");
}

#[test]
fn shipped_defaults_follow_the_seat_and_the_harness() {
    let b = SeatParams::report_column(sled_model::table2::Column::B);
    let names = |p: &SeatParams, sc: &Scenario| -> Vec<&'static str> {
        default_spec(p, sc)
            .inputs
            .iter()
            .map(|i| i.reading.name())
            .collect()
    };
    let belt_only = Scenario::default();
    assert_eq!(
        names(&b, &belt_only),
        [
            "ELB",
            "EL6",
            "EL7",
            "RE",
            "XSE",
            "KBACK",
            "FOOTK",
            "FOOTC",
            "friction_slip",
            "cushion_angle"
        ]
    );
    let harness = Scenario {
        harness: Some(sled_model::Harness { slack_in: 0.0 }),
        ..Scenario::default()
    };
    assert!(names(&b, &harness).ends_with(&["CAH3", "DEE"]));
    // Column A carries the C1 reading, not B's RE; a lab's own ELB is its own.
    let a = SeatParams::report_column(sled_model::table2::Column::A);
    let na = names(&a, &belt_only);
    assert!(na.contains(&"C1") && !na.contains(&"RE"));
    let measured = b.clone().with_code("ELB", 6.0).unwrap();
    assert!(!names(&measured, &belt_only).contains(&"ELB"));
    // Every default has its reason and is valid on every column.
    for col in sled_model::table2::Column::ALL {
        let p = SeatParams::report_column(col);
        let spec = default_spec(&p, &harness);
        assert!(spec.inputs.iter().all(|i| !i.reason.is_empty()));
        check_spec(&spec, &p).unwrap();
    }
}
