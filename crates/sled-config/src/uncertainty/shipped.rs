//! The shipped uncertain readings: one distribution for every OCR-damaged
//! Table II reading and free model choice of docs/model.md ("Uncertain
//! readings"), each with its reason, and how one sample of them becomes
//! the model's inputs. The prediction corridor (`sled_study::uncertainty`)
//! varies them; the mock rig can draw its seat from them, so its shots
//! test the corridor's coverage.

use sled_model::{CushionAngle, FrictionSlip, Readings, Scenario, SeatParams};

use super::{Distribution, Reading, UncertainInput, UncertaintySpec};

/// One shipped default: the code, the value Table II is read as (the
/// default applies only to a preset that still carries it), the
/// distribution and why.
struct Shipped {
    reading: Reading,
    read_as: Option<f64>,
    harness_only: bool,
    distribution: Distribution,
    reason: &'static str,
}

fn shipped() -> Vec<Shipped> {
    use Distribution::{Discrete, Triangular, Uniform};
    let code = |c: &'static str, read_as: f64, d: Distribution, reason: &'static str| Shipped {
        reading: Reading::Code(c),
        read_as: Some(read_as),
        harness_only: false,
        distribution: d,
        reason,
    };
    let mut v = vec![
        code(
            "ELB",
            5.0,
            Uniform {
                low: 3.0,
                high: 8.0,
            },
            "digits garbled in all three columns; 5 in is this project's choice; 3-8 in keeps the hip above and ahead of the anchor with THBI and 'less than half' the real belt",
        ),
        code(
            "EL6",
            8.0,
            Triangular {
                low: 7.0,
                mode: 8.0,
                high: 9.0,
            },
            "one value of the EL5/EL6 pair is lost; 8 in from seated anthropometry (neck base to head C.G.), +-1 in for the spread of that estimate",
        ),
        code(
            "EL7",
            10.0,
            Triangular {
                low: 9.0,
                mode: 10.0,
                high: 11.0,
            },
            "printed 0.0 with the leading digit lost; 10 in is the only value of that form an upper arm can have, +-1 in for the digits after it",
        ),
        code(
            "C1",
            0.80,
            Discrete {
                values: vec![0.80, 8.0],
            },
            "column A prints \"80\": the decimal point is lost, 0.80 in or 8.0 in (80 in is outside the seat)",
        ),
        code(
            "RE",
            7000.0,
            Discrete {
                values: vec![2000.0, 7000.0],
            },
            "column B prints 7000 where A and C print 2000: kept as printed, but a misread 2 is as likely",
        ),
        code(
            "XSE",
            0.25,
            Uniform {
                low: 0.1,
                high: 0.5,
            },
            "listed in Table I without a value; Fig. 16's limiter is nearly rigid below its setting, so the seat's own elasticity in series: the order of YPPSE and YPSE (0.25 in), from 0.1 to 0.5 in",
        ),
        code(
            "KBACK",
            20000.0,
            Uniform {
                low: 0.0,
                high: 40000.0,
            },
            "this project's seat-back support, not in the report; 0 (the hip muscle carries the torso) to twice the chosen stiffness",
        ),
        code(
            "FOOTK",
            10000.0,
            Uniform {
                low: 3000.0,
                high: 30000.0,
            },
            "the text of Eqs. 24-25 calls the 10,000 lb/in 'wholly arbitrary'; the range over which docs/validation.md found loads within 0.3 %",
        ),
        code(
            "FOOTC",
            1000.0,
            Uniform {
                low: 100.0,
                high: 1000.0,
            },
            "the text of Eqs. 24-25 calls the 1,000 lb*s/in 'wholly arbitrary, chosen large enough'; down to a tenth of it",
        ),
        Shipped {
            reading: Reading::FrictionSlip,
            read_as: None,
            harness_only: false,
            distribution: Discrete {
                values: vec![0.0, 1.0],
            },
            reason: "Eq. 22's velocity: as printed (pelvis velocity) or the contact point's slip, which guarantees dissipation",
        },
        Shipped {
            reading: Reading::CushionAngle,
            read_as: None,
            harness_only: false,
            distribution: Discrete {
                values: vec![0.0, 1.0],
            },
            reason: "Eq. 21's angle: as printed (the thigh's angle to the floor) or to the pitched seat pan",
        },
    ];
    v.extend([
        Shipped {
            harness_only: true,
            ..code(
                "CAH3",
                50.0,
                Discrete { values: vec![5.0, 50.0] },
                "Table II prints 50, the text of Eq. 19 says 5",
            )
        },
        Shipped {
            harness_only: true,
            ..code(
                "DEE",
                25.5,
                Uniform { low: 24.0, high: 27.0 },
                "not in Table II; 25.5 in is the shoulder height of the seated posture, a real attachment within 1.5 in of it",
            )
        },
    ]);
    v
}

/// The shipped distributions that apply to `params` and `scenario`: every
/// damaged reading or free choice of docs/model.md that the preset still
/// carries (a code whose value differs from the reading is the lab's own
/// and is not varied), the harness's only with a harness.
pub fn default_spec(params: &SeatParams, scenario: &Scenario) -> UncertaintySpec {
    let inputs = shipped()
        .into_iter()
        .filter(|d| !d.harness_only || scenario.harness.is_some())
        .filter(|d| match (d.reading, d.read_as) {
            (Reading::Code(c), Some(v)) => params.code(c) == Some(v),
            _ => true,
        })
        .map(|d| UncertainInput {
            reading: d.reading,
            distribution: d.distribution,
            reason: d.reason.to_string(),
            written: None,
        })
        .collect();
    UncertaintySpec { inputs }
}

/// One sample's model inputs: `base` with each of `inputs` at its value in
/// `values` (a choice as its index), checked.
pub fn apply(
    base: &SeatParams,
    inputs: &[UncertainInput],
    values: &[f64],
) -> std::result::Result<(SeatParams, Readings), sled_model::ModelError> {
    let mut p = base.clone();
    let mut r = Readings::default();
    for (i, x) in inputs.iter().zip(values) {
        match i.reading {
            Reading::Code(c) => p.set_code(c, *x)?,
            Reading::FrictionSlip => {
                r.friction_slip = if *x == 0.0 {
                    FrictionSlip::PelvisVelocity
                } else {
                    FrictionSlip::ContactPoint
                };
            }
            Reading::CushionAngle => {
                r.cushion_angle = if *x == 0.0 {
                    CushionAngle::Thigh
                } else {
                    CushionAngle::ThighToPan
                };
            }
        }
    }
    p.validate()?;
    Ok((p, r))
}
