//! Many cases of the model at once: N parameter sets (seat, passenger,
//! scenario), each under its own floor pulse, run together on the caller's
//! rayon pool. The sweep, the Chapter 2 studies and Monte Carlo hand their
//! whole list to [`Batch`] instead of running case by case.
//!
//! What the batch shares: each distinct (parameters, scenario) pair is built
//! into a [`Model`] once — its static initial state and the two
//! eigenvalue problems of its stable steps, about 3.5 % of a standard
//! case's instructions — however many pulses run on it (the 465-case
//! spectrum has 15 distinct models under 31 pulses). The members then run
//! one task each, so work stealing balances members whose costs differ by
//! 10× (seat damping as printed). The members are not stepped in SIMD
//! lock-step: their step sequences differ (adaptive steps, ratchet locks),
//! and that is left for later (docs/performance.md).
//!
//! Deterministic: a member's result does not depend on the batch it ran in,
//! its position, or the number of threads (tested). No clock is read.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::error::ModelError;
use crate::model::{CushionAngle, FrictionSlip, Model};
use crate::params::{Scenario, SeatParams};
use crate::sim::{PulseInput, RunOptions, Trace, run};

/// The readings of the model a parameter set does not carry: which velocity
/// sets the seat friction (Eq. 22) and which angle the cushion moment uses
/// (Eq. 21). The default is the model's default (the equations as printed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Readings {
    /// The velocity of Eq. 22's friction coefficient.
    pub friction_slip: FrictionSlip,
    /// The thigh angle of Eq. 21's cushion moment.
    pub cushion_angle: CushionAngle,
}

/// N parameter sets built into their models, each distinct set once.
#[derive(Debug)]
pub struct Batch {
    /// The distinct models (or why a parameter set was refused).
    models: Vec<Result<Model, ModelError>>,
    /// For each member, its model's index in `models`.
    member_model: Vec<usize>,
}

impl Batch {
    /// Builds the models of `sets` (in parallel on the current pool); equal
    /// sets share one model. A set that [`Model::new`] refuses makes only its
    /// own members fail.
    pub fn new<'a, I>(sets: I) -> Batch
    where
        I: IntoIterator<Item = (&'a SeatParams, &'a Scenario)>,
    {
        Batch::with_readings(sets.into_iter().map(|(p, s)| (p, s, Readings::default())))
    }

    /// Like [`Batch::new`], each set with its own [`Readings`] (Monte Carlo
    /// over the readings of Eqs. 21–22); equal sets with equal readings
    /// share one model.
    pub fn with_readings<'a, I>(sets: I) -> Batch
    where
        I: IntoIterator<Item = (&'a SeatParams, &'a Scenario, Readings)>,
    {
        // Exact identity of a parameter set: `Debug` prints every f64 in its
        // shortest round-trip form, so equal keys mean equal values.
        let mut index: HashMap<String, usize> = HashMap::new();
        let mut distinct: Vec<(&SeatParams, &Scenario, Readings)> = Vec::new();
        let mut member_model = Vec::new();
        for (p, s, r) in sets {
            let key = format!("{p:?}{s:?}{r:?}");
            let next = distinct.len();
            let k = *index.entry(key).or_insert(next);
            if k == next {
                distinct.push((p, s, r));
            }
            member_model.push(k);
        }
        let models = distinct
            .par_iter()
            .with_max_len(1)
            .map(|(p, s, r)| {
                Model::new((*p).clone(), **s).map(|m| {
                    m.with_friction_slip(r.friction_slip)
                        .with_cushion_angle(r.cushion_angle)
                })
            })
            .collect();
        Batch {
            models,
            member_model,
        }
    }

    /// Number of members.
    pub fn len(&self) -> usize {
        self.member_model.len()
    }

    /// True when the batch has no members.
    pub fn is_empty(&self) -> bool {
        self.member_model.is_empty()
    }

    /// Number of distinct models built.
    pub fn distinct_models(&self) -> usize {
        self.models.len()
    }

    /// Member `i`'s model, or why its parameter set was refused.
    pub fn model(&self, i: usize) -> Result<&Model, ModelError> {
        match &self.models[self.member_model[i]] {
            Ok(m) => Ok(m),
            Err(e) => Err(e.clone()),
        }
    }

    /// Runs every member `i` under `pulse(i)` with `opts(i)` on the current
    /// rayon pool and returns `finish(i, trace)` in member order. `done` is
    /// called once per member as it finishes (from the worker that ran it,
    /// in completion order) with the number finished so far and whether it
    /// ran to a result. A failed member does not stop the others.
    pub fn run<'p, P, Q, O, T, F, D>(
        &self,
        pulse: Q,
        opts: O,
        finish: F,
        done: D,
    ) -> Vec<Result<T, ModelError>>
    where
        P: PulseInput + 'p,
        Q: Fn(usize) -> &'p P + Sync,
        D: Fn(usize, usize, bool) + Sync,
        O: Fn(usize) -> Result<RunOptions, ModelError> + Sync,
        F: Fn(usize, Trace) -> T + Sync,
        T: Send,
    {
        let finished = AtomicUsize::new(0);
        (0..self.len())
            .into_par_iter()
            // One member per task: costs differ by 10x, let work stealing
            // balance them rather than fixed chunks.
            .with_max_len(1)
            .map(|i| {
                let r = self
                    .model(i)
                    .and_then(|m| run(m, pulse(i), &opts(i)?))
                    .map(|tr| finish(i, tr));
                let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
                done(i, n, r.is_ok());
                r
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::params::LoadLimiter;
    use crate::sim::Triangle;
    use crate::table2::Column;

    fn sets() -> Vec<(SeatParams, Scenario)> {
        let b = SeatParams::report_column(Column::B)
            .with_code("CAY2F", 0.0)
            .unwrap()
            .with_code("CAY2R", 0.0)
            .unwrap();
        let mut out = Vec::new();
        for ra in [4528.0, 5660.0, 4528.0] {
            let sc = Scenario {
                load_limiter: LoadLimiter::Lbf(ra),
                ..Scenario::default()
            };
            out.push((b.clone(), sc));
        }
        out
    }

    #[test]
    fn equal_sets_share_a_model_and_members_equal_single_runs() {
        let sets = sets();
        let batch = Batch::new(sets.iter().map(|(p, s)| (p, s)));
        assert_eq!((batch.len(), batch.distinct_models()), (3, 2));
        let pulses = [
            Triangle::new(20.0, 0.1, 0.2),
            Triangle::new(20.0, 0.1, 0.2),
            Triangle::new(15.0, 0.05, 0.1),
        ];
        let opts = RunOptions {
            t_end_s: 0.2,
            output_interval_s: 0.0,
            ..RunOptions::default()
        };
        let calls = AtomicUsize::new(0);
        let out = batch.run(
            |i| &pulses[i],
            |_| Ok(opts),
            |_, tr| tr,
            |_, _, ok| {
                assert!(ok);
                calls.fetch_add(1, Ordering::Relaxed);
            },
        );
        assert_eq!(calls.into_inner(), 3);
        for (i, r) in out.iter().enumerate() {
            let alone = run(
                &Model::new(sets[i].0.clone(), sets[i].1).unwrap(),
                &pulses[i],
                &opts,
            )
            .unwrap();
            let tr = r.as_ref().unwrap();
            assert_eq!(tr.stats, alone.stats, "member {i}");
            assert_eq!(tr.peaks, alone.peaks, "member {i}");
        }
        // Different pulses on the same model give different answers.
        let belt = |i: usize| {
            out[i]
                .as_ref()
                .unwrap()
                .peaks
                .get("belt_load")
                .unwrap()
                .value
        };
        assert!(belt(0) != belt(2));
    }

    #[test]
    fn readings_make_their_own_models_and_equal_single_runs() {
        let sets = sets();
        let (p, s) = &sets[0];
        let slip = Readings {
            friction_slip: FrictionSlip::ContactPoint,
            ..Readings::default()
        };
        let batch = Batch::with_readings([(p, s, Readings::default()), (p, s, slip)]);
        assert_eq!(batch.distinct_models(), 2);
        let pulse = Triangle::new(20.0, 0.1, 0.2);
        let opts = RunOptions {
            t_end_s: 0.2,
            output_interval_s: 0.0,
            ..RunOptions::default()
        };
        let out = batch.run(|_| &pulse, |_| Ok(opts), |_, tr| tr.peaks, |_, _, _| {});
        let alone = |r: Readings| {
            let m = Model::new(p.clone(), *s)
                .unwrap()
                .with_friction_slip(r.friction_slip)
                .with_cushion_angle(r.cushion_angle);
            run(&m, &pulse, &opts).unwrap().peaks
        };
        assert_eq!(out[0].as_ref().unwrap(), &alone(Readings::default()));
        assert_eq!(out[1].as_ref().unwrap(), &alone(slip));
        assert_ne!(out[0].as_ref().unwrap(), out[1].as_ref().unwrap());
    }

    #[test]
    fn a_refused_set_fails_only_its_own_members() {
        let mut sets = sets();
        sets[1].0.w[1] = -5.0;
        let batch = Batch::new(sets.iter().map(|(p, s)| (p, s)));
        let pulse = Triangle::new(20.0, 0.1, 0.2);
        let opts = RunOptions {
            t_end_s: 0.05,
            output_interval_s: 0.0,
            ..RunOptions::default()
        };
        let out = batch.run(|_| &pulse, |_| Ok(opts), |_, tr| tr.stats, |_, _, _| {});
        assert!(out[0].is_ok() && out[2].is_ok());
        assert!(out[1].is_err());
    }
}
