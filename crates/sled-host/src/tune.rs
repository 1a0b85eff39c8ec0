//! Shot-to-shot tuning (`sledctl tune`): fly, measure, learn, fly again.
//!
//! Each shot is a whole recorded shot ([`crate::runner::run_shot`]). After
//! it, the measured sled acceleration is put on the profile's time base and
//! compared with the reference, the profiler's command (the feasible pulse
//! the sled is meant to fly); the iterative-learning update
//! ([`crate::ilc::update`], CFC 60 as the zero-phase filter Q) corrects the
//! feedforward from that error, over the pulse only — the hold before it
//! and the brake after it are the sled's own. The brake phase is then scaled
//! so that the new command still ends at rest (a pulse that learned more ΔV
//! needs a little more braking), and the command is checked against the
//! rig's limits before it is saved. Tuning stops when the measured pulse
//! meets its acceptance rule or after the given number of shots; the
//! learned command is saved after every shot (`converged` says whether the
//! last one met the rule), and later `run`s fly it.

use std::path::PathBuf;

use serde::Serialize;
use sled_analysis::cfc::{Cfc, FilterOptions, filter_cfc};
use sled_units::STANDARD_GRAVITY_MPS2 as G;

use crate::cosim::CoSim;
use crate::error::{HostError, Result};
use crate::ilc::{self, ErrorNorms};
use crate::learned::{self, FORMAT, Learned, ShotNorms};
use crate::plan::Plan;
use crate::runner::{Observer, Outcome, RunOptions, ShotResult, run_shot, run_shot_cosim};

/// How tuning runs.
#[derive(Debug, Clone)]
pub struct TuneOptions {
    /// At most this many shots.
    pub shots: u32,
    pub ilc: ilc::Config,
    /// CFC class of the learning filter Q.
    pub filter_cfc: f64,
}

impl Default for TuneOptions {
    fn default() -> Self {
        TuneOptions {
            shots: 5,
            ilc: ilc::Config::default(),
            filter_cfc: 60.0,
        }
    }
}

/// One tuning shot.
#[derive(Debug, Clone, Serialize)]
pub struct TuneShot {
    pub shot: u32,
    pub result: ShotResult,
    /// Target − measured over the pulse, g.
    pub rms_error_g: f64,
    pub peak_error_g: f64,
    pub accepted: bool,
    /// Whether this shot flew a learned command.
    pub flew_learned: bool,
}

/// What tuning did.
#[derive(Debug, Clone, Serialize)]
pub struct TuneResult {
    pub shots: Vec<TuneShot>,
    pub converged: bool,
    /// Where the learned command is.
    pub learned: PathBuf,
    /// Why tuning stopped before converging (an abort, a command the rig
    /// cannot fly), if it did.
    pub stopped: Option<String>,
}

/// What the caller sees between shots.
pub trait TuneObserver: Observer {
    fn shot_done(&mut self, _shot: &TuneShot) {}
}

/// The measured sled acceleration (s from fire, m/s²) on the profile's
/// grid `k · dt_s`, `n` samples, by linear interpolation (0 outside what
/// was received: before the first and after the last sample).
pub fn on_grid(samples: &[(f64, f64)], dt_s: f64, n: usize) -> Vec<f64> {
    let mut s: Vec<(f64, f64)> = samples
        .iter()
        .copied()
        .filter(|(t, a)| t.is_finite() && a.is_finite())
        .collect();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Vec::with_capacity(n);
    let mut j = 0usize;
    for k in 0..n {
        let t = k as f64 * dt_s;
        while j + 1 < s.len() && s[j + 1].0 <= t {
            j += 1;
        }
        let v = match (s.get(j), s.get(j + 1)) {
            (Some(a), Some(b)) if a.0 <= t && t <= b.0 && b.0 > a.0 => {
                a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
            }
            (Some(a), _) if (a.0 - t).abs() < 0.5 * dt_s => a.1,
            _ => 0.0,
        };
        out.push(v);
    }
    out
}

/// One learning step: the next command from the one flown (`command`), the
/// reference and the measured acceleration on the same grid, learning over
/// `pulse` (sample range) only, and the brake phase `brake` rescaled so the
/// command ends at rest.
pub fn next_command(
    command: &[f64],
    reference: &[f64],
    measured: &[f64],
    pulse: std::ops::Range<usize>,
    brake: std::ops::Range<usize>,
    rate_hz: f64,
    opts: &TuneOptions,
) -> Result<Vec<f64>> {
    let n = command.len();
    // Outside the pulse the "error" is zero: nothing is learned there.
    let masked: Vec<f64> = (0..n)
        .map(|i| {
            if pulse.contains(&i) {
                measured.get(i).copied().unwrap_or(0.0)
            } else {
                reference.get(i).copied().unwrap_or(0.0)
            }
        })
        .collect();
    let cfc = Cfc::new(opts.filter_cfc).map_err(HostError::from)?;
    let q = |e: &[f64]| -> Vec<f64> {
        filter_cfc(e, rate_hz, cfc, &FilterOptions::default())
            .map(|f| f.values)
            .unwrap_or_else(|_| e.to_vec())
    };
    let mut next = ilc::update(command, reference, &masked, rate_hz, &opts.ilc, q)?;
    // Only the pulse changes (the filter spreads the error a little past
    // its ends; the lead shifts it earlier).
    for (i, v) in next.iter_mut().enumerate() {
        if !pulse.contains(&i) {
            *v = command[i];
        }
    }
    // End at rest: scale the braking to take out the ΔV the pulse has.
    let dv_other: f64 = next
        .iter()
        .enumerate()
        .filter(|(i, _)| !brake.contains(i))
        .map(|(_, a)| a)
        .sum();
    let dv_brake: f64 = brake.clone().filter_map(|i| next.get(i)).sum();
    if dv_brake.abs() > 1e-9 && dv_other.abs() > 1e-9 {
        let scale = -dv_other / dv_brake;
        if (0.5..2.0).contains(&scale) {
            for i in brake {
                if let Some(v) = next.get_mut(i) {
                    *v *= scale;
                }
            }
        }
    }
    Ok(next)
}

/// Tunes: `plan_for(learned)` builds the plan for a shot (flying the
/// learned command when given one; `None` for the profiler's own), and
/// `learned_path` is where the learned command is kept (its current content,
/// if any, is where tuning starts).
pub fn tune(
    plan_for: impl FnMut(Option<(Learned, PathBuf)>) -> Result<Plan>,
    learned_path: PathBuf,
    run: &RunOptions,
    opts: &TuneOptions,
    obs: &mut dyn TuneObserver,
) -> Result<TuneResult> {
    tune_with(plan_for, learned_path, opts, obs, |plan, obs| {
        run_shot(plan, run, obs)
    })
}

/// [`tune`] with every shot on the deterministic co-simulation `world`
/// ([`crate::cosim`]): the same learning, shot after shot on the same rig,
/// in virtual time.
pub fn tune_cosim(
    plan_for: impl FnMut(Option<(Learned, PathBuf)>) -> Result<Plan>,
    learned_path: PathBuf,
    run: &RunOptions,
    opts: &TuneOptions,
    world: &mut CoSim,
    obs: &mut dyn TuneObserver,
) -> Result<TuneResult> {
    tune_with(plan_for, learned_path, opts, obs, |plan, obs| {
        run_shot_cosim(plan, run, world, obs)
    })
}

fn tune_with(
    mut plan_for: impl FnMut(Option<(Learned, PathBuf)>) -> Result<Plan>,
    learned_path: PathBuf,
    opts: &TuneOptions,
    obs: &mut dyn TuneObserver,
    mut shoot: impl FnMut(&Plan, &mut dyn Observer) -> Result<ShotResult>,
) -> Result<TuneResult> {
    let mut current = Learned::load(&learned_path)?;
    let mut shots: Vec<TuneShot> = Vec::new();
    let mut stopped = None;
    let mut converged = false;
    for shot in 1..=opts.shots.max(1) {
        let plan = plan_for(current.clone().map(|l| (l, learned_path.clone())))?;
        let flew_learned = plan.learned.is_some();
        let result = shoot(&plan, &mut *obs)?;
        let dt = plan.period_ns as f64 * 1e-9;
        let n = plan.command_mps2.len();
        let reference = &plan.profile.trajectory.accel_mps2;
        let measured = on_grid(&result.measured_sled, dt, n);
        let pulse = plan.hold_end..plan.brake_start;
        let norms: ErrorNorms =
            ilc::error_norms(&reference[pulse.clone()], &measured[pulse.clone()]);
        let accepted = result.acceptance.as_ref().is_some_and(|v| v.passed);
        let aborted = matches!(result.outcome, Outcome::Aborted { .. } | Outcome::Declined);
        let t = TuneShot {
            shot,
            rms_error_g: norms.rms_mps2 / G,
            peak_error_g: norms.peak_abs_mps2 / G,
            accepted: accepted && !aborted,
            flew_learned,
            result,
        };
        obs.shot_done(&t);
        if aborted {
            stopped = Some(format!(
                "shot {shot} did not complete: {}",
                t.result.abort_reason().unwrap_or("declined")
            ));
            shots.push(t);
            break;
        }
        let base = current.as_ref();
        let mut history = base.map(|l| l.history.clone()).unwrap_or_default();
        history.push(ShotNorms {
            shot: base.map_or(0, |l| l.shots) + 1,
            rms_error_g: t.rms_error_g,
            peak_error_g: t.peak_error_g,
            accepted: t.accepted,
            record: t
                .result
                .record
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
        });
        let total = base.map_or(0, |l| l.shots) + 1;
        let command = if t.accepted {
            // Keep what met the rule.
            plan.command_mps2.clone()
        } else {
            next_command(
                &plan.command_mps2,
                reference,
                &measured,
                pulse,
                plan.brake_start..plan.brake_end,
                1.0 / dt,
                opts,
            )?
        };
        let limits = plan.req.rig.rig_limits();
        if let Err(why) = learned::check_command(&command, &limits) {
            stopped = Some(format!(
                "the learned command after shot {shot} cannot be flown on this rig: {why}"
            ));
            shots.push(t);
            break;
        }
        let l = Learned {
            format: FORMAT.into(),
            rig: plan.req.rig.name.clone(),
            test: plan.req.test.id.clone(),
            pulse: plan.req.pulse.id.clone(),
            profile_crc: format!("{:08x}", plan.base_crc),
            sample_period_us: plan.sample_period_us,
            command_mps2: command,
            shots: total,
            history,
            converged: t.accepted,
        };
        l.save(&learned_path)?;
        current = Some(l);
        converged = t.accepted;
        shots.push(t);
        if converged {
            break;
        }
    }
    Ok(TuneResult {
        shots,
        converged,
        learned: learned_path,
        stopped,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn samples_land_on_the_grid() {
        let s = [(0.0, 0.0), (0.002, 2.0), (0.004, 4.0)];
        let g = on_grid(&s, 0.001, 6);
        assert_eq!(g.len(), 6);
        for (k, want) in [0.0, 1.0, 2.0, 3.0, 4.0, 0.0].iter().enumerate() {
            assert!((g[k] - want).abs() < 1e-12, "{k}: {g:?}");
        }
    }

    /// A sled that follows its command through a 2 ms delay and a 5 ms lag
    /// with 92 % thrust efficiency: the learning brings it onto the target
    /// in a few iterations, only inside the pulse, and the command still
    /// ends at rest.
    #[test]
    fn learning_converges_on_a_lagging_sled_and_ends_at_rest() {
        let rate = 1000.0;
        let n = 400;
        let (hold, brake0, brake1) = (20usize, 220usize, 320usize);
        let reference: Vec<f64> = (0..n)
            .map(|i| {
                if (hold..brake0).contains(&i) {
                    let t = (i - hold) as f64 / 200.0;
                    200.0 * (1.0 - (2.0 * t - 1.0).abs())
                } else if (brake0..brake1).contains(&i) {
                    -200.0
                } else {
                    0.0
                }
            })
            .collect();
        let plant = |u: &[f64]| -> Vec<f64> {
            let mut y = 0.0;
            (0..u.len())
                .map(|i| {
                    let x = if i >= 2 { u[i - 2] } else { 0.0 };
                    y += (0.92 * x - y) * (1.0 / rate) / 0.005;
                    y
                })
                .collect()
        };
        let rms = |m: &[f64]| ilc::error_norms(&reference[hold..brake0], &m[hold..brake0]).rms_mps2;
        let mut u = reference.clone();
        let first = rms(&plant(&u));
        let mut last = first;
        for _ in 0..4 {
            let y = plant(&u);
            u = next_command(
                &u,
                &reference,
                &y,
                hold..brake0,
                brake0..brake1,
                rate,
                &TuneOptions::default(),
            )
            .unwrap();
            last = rms(&plant(&u));
        }
        assert!(last < 0.25 * first, "RMS error {first} -> {last}");
        // Untouched outside the pulse and the brake; at rest at the end.
        assert_eq!(&u[..hold], &reference[..hold]);
        assert_eq!(&u[brake1..], &reference[brake1..]);
        let dv: f64 = u.iter().sum::<f64>() / rate;
        assert!(dv.abs() < 1e-6, "ends at {dv} m/s");
    }
}
