//! Iterative learning control for `sledctl tune`: after each shot, correct
//! the feedforward command from the filtered error between the target pulse
//! and the measured sled acceleration, so that the measured pulse converges
//! onto the target over a few shots. Pure; SI units.
//!
//! The update is the classic P-type law with a phase lead and a zero-phase
//! robustness filter Q:
//!
//! ```text
//!   u_{k+1}(t) = u_k(t) + γ · Q[e_k](t + λ),   e_k = target − measured_k
//! ```
//!
//! The lead λ (about the actuator's delay plus its lag) lines the error up
//! with the command that caused it; Q removes what the plant cannot follow
//! (and the load-cell ringing), which keeps the iteration from amplifying
//! high-frequency noise shot after shot. With `|1 − γ·P(jω)·e^{jωλ}| < 1`
//! inside Q's pass band the error shrinks geometrically. Q must be
//! zero-phase (run forward and backward) or it would itself add lag; the host
//! passes the project's CFC filter.

use thiserror::Error;

/// How the learning update behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// Learning gain γ, 0 < γ ≤ 1.
    pub gain: f64,
    /// Phase lead λ, s.
    pub lead_s: f64,
    /// The learned command is limited to ± this, m/s².
    pub command_limit_mps2: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            gain: 0.8,
            lead_s: 0.004,
            command_limit_mps2: 400.0,
        }
    }
}

/// What can be wrong with an update's inputs.
#[derive(Debug, Error, PartialEq)]
pub enum IlcError {
    #[error("learning gain {0} is outside (0, 1]")]
    Gain(f64),
    #[error("phase lead {0} s is negative or not finite")]
    Lead(f64),
    #[error("sample rate {0} Hz is not positive")]
    Rate(f64),
    #[error(
        "series lengths differ: command {command}, target {target}, measured {measured} samples"
    )]
    Lengths {
        command: usize,
        target: usize,
        measured: usize,
    },
    #[error("the measured series holds a non-finite value at sample {0}")]
    NotFinite(usize),
    #[error("the filter returned {got} samples for {expected}")]
    FilterLength { got: usize, expected: usize },
}

/// How far a measured pulse is from its target: RMS and peak error, m/s².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorNorms {
    pub rms_mps2: f64,
    pub peak_abs_mps2: f64,
}

/// The error norms of `measured` against `target` (same time base).
pub fn error_norms(target: &[f64], measured: &[f64]) -> ErrorNorms {
    let n = target.len().min(measured.len());
    if n == 0 {
        return ErrorNorms {
            rms_mps2: 0.0,
            peak_abs_mps2: 0.0,
        };
    }
    let (mut sq, mut peak) = (0.0f64, 0.0f64);
    for i in 0..n {
        let e = target[i] - measured[i];
        sq += e * e;
        peak = peak.max(e.abs());
    }
    ErrorNorms {
        rms_mps2: (sq / n as f64).sqrt(),
        peak_abs_mps2: peak,
    }
}

/// One learning update. All series share one time base starting at fire,
/// sampled at `rate_hz`. `zero_phase_filter` is Q.
pub fn update(
    command: &[f64],
    target: &[f64],
    measured: &[f64],
    rate_hz: f64,
    cfg: &Config,
    zero_phase_filter: impl Fn(&[f64]) -> Vec<f64>,
) -> Result<Vec<f64>, IlcError> {
    if !(cfg.gain > 0.0 && cfg.gain <= 1.0) {
        return Err(IlcError::Gain(cfg.gain));
    }
    if !(cfg.lead_s.is_finite() && cfg.lead_s >= 0.0) {
        return Err(IlcError::Lead(cfg.lead_s));
    }
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(IlcError::Rate(rate_hz));
    }
    if command.len() != target.len() || target.len() != measured.len() {
        return Err(IlcError::Lengths {
            command: command.len(),
            target: target.len(),
            measured: measured.len(),
        });
    }
    if let Some(i) = measured.iter().position(|v| !v.is_finite()) {
        return Err(IlcError::NotFinite(i));
    }
    let error: Vec<f64> = target.iter().zip(measured).map(|(t, m)| t - m).collect();
    let filtered = zero_phase_filter(&error);
    if filtered.len() != error.len() {
        return Err(IlcError::FilterLength {
            got: filtered.len(),
            expected: error.len(),
        });
    }
    let lead = (cfg.lead_s * rate_hz).round() as usize;
    Ok(command
        .iter()
        .enumerate()
        .map(|(i, u)| {
            let e = filtered.get(i + lead).copied().unwrap_or(0.0);
            (u + cfg.gain * e).clamp(-cfg.command_limit_mps2, cfg.command_limit_mps2)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    const RATE: f64 = 2000.0;

    /// Forward–backward first-order low-pass: zero phase, for the tests only
    /// (the host passes the CFC filter).
    fn zero_phase_lowpass(x: &[f64], cutoff_hz: f64) -> Vec<f64> {
        let a = (-2.0 * std::f64::consts::PI * cutoff_hz / RATE).exp();
        let pass = |v: &mut Vec<f64>| {
            let mut y = v[0];
            for s in v.iter_mut() {
                y = a * y + (1.0 - a) * *s;
                *s = y;
            }
        };
        let mut v = x.to_vec();
        pass(&mut v);
        v.reverse();
        pass(&mut v);
        v.reverse();
        v
    }

    /// A sled that follows its command through a 3 ms delay and a 6 ms lag,
    /// with 90 % thrust efficiency and 4 m/s² of friction while moving.
    fn plant(command: &[f64]) -> Vec<f64> {
        let delay = (0.003 * RATE) as usize;
        let tau = 0.006;
        let dt = 1.0 / RATE;
        let mut y = 0.0;
        command
            .iter()
            .enumerate()
            .map(|(i, _)| {
                let u = if i >= delay { command[i - delay] } else { 0.0 };
                y += (0.9 * u - y) * dt / tau;
                if y > 4.0 { y - 4.0 } else { y.max(0.0) }
            })
            .collect()
    }

    fn triangle(n: usize) -> Vec<f64> {
        // Pulse 3: 20 g symmetric triangle over 0.2 s, then zero.
        (0..n)
            .map(|i| {
                let t = i as f64 / RATE;
                let g = if t < 0.1 {
                    200.0 * t
                } else if t < 0.2 {
                    200.0 * (0.2 - t)
                } else {
                    0.0
                };
                g * sled_units::STANDARD_GRAVITY_MPS2
            })
            .collect()
    }

    #[test]
    fn learning_brings_the_pulse_onto_the_target_in_a_few_shots() {
        let n = (0.3 * RATE) as usize;
        let target = triangle(n);
        let mut command = target.clone();
        let cfg = Config::default();
        let mut norms = Vec::new();
        for _shot in 0..5 {
            let measured = plant(&command);
            norms.push(error_norms(&target, &measured));
            command = update(&command, &target, &measured, RATE, &cfg, |e| {
                zero_phase_lowpass(e, 60.0)
            })
            .unwrap();
        }
        let first = norms[0].peak_abs_mps2;
        let last = norms[4].peak_abs_mps2;
        // Peak error falls from ~39 m/s² (of a 196 m/s² peak) to ~7.5 m/s²,
        // what is left being the triangle's corners, which Q rounds off.
        assert!(first > 15.0, "the plant should start visibly off: {first}");
        assert!(last < 0.2 * first, "did not converge: {norms:?}");
        for w in norms.windows(2) {
            assert!(
                w[1].rms_mps2 < w[0].rms_mps2,
                "error grew between shots: {norms:?}"
            );
        }
    }

    #[test]
    fn without_lead_a_delayed_plant_learns_worse() {
        let n = (0.3 * RATE) as usize;
        let target = triangle(n);
        let run = |lead_s| {
            let cfg = Config {
                lead_s,
                ..Config::default()
            };
            let mut command = target.clone();
            for _ in 0..4 {
                let m = plant(&command);
                command = update(&command, &target, &m, RATE, &cfg, |e| {
                    zero_phase_lowpass(e, 60.0)
                })
                .unwrap();
            }
            error_norms(&target, &plant(&command)).rms_mps2
        };
        assert!(run(0.004) < run(0.0));
    }

    #[test]
    fn bad_inputs_are_refused() {
        let id = |e: &[f64]| e.to_vec();
        let ok = Config::default();
        assert_eq!(
            update(
                &[0.0],
                &[0.0],
                &[0.0],
                RATE,
                &Config { gain: 1.5, ..ok },
                id
            ),
            Err(IlcError::Gain(1.5))
        );
        assert_eq!(
            update(&[0.0], &[0.0], &[0.0], 0.0, &ok, id),
            Err(IlcError::Rate(0.0))
        );
        assert!(matches!(
            update(&[0.0; 2], &[0.0], &[0.0], RATE, &ok, id),
            Err(IlcError::Lengths { .. })
        ));
        assert_eq!(
            update(&[0.0], &[0.0], &[f64::NAN], RATE, &ok, id),
            Err(IlcError::NotFinite(0))
        );
        assert!(matches!(
            update(&[0.0], &[0.0], &[0.0], RATE, &ok, |_: &[f64]| vec![]),
            Err(IlcError::FilterLength { .. })
        ));
    }
}
