//! The setpoint law of the control loop: feedforward from the profile plus
//! feedback on the measured sled acceleration. Pure; SI units (m/s², s).
//!
//! The feedforward does nearly all the work: a crash pulse lasts 0.1–0.2 s
//! and the servo-valve's delay is a few milliseconds, so feedback can only
//! trim slow errors (friction, thrust offset). Systematic shape errors are
//! removed between shots by iterative learning ([`crate::ilc`]), which
//! rewrites the feedforward itself.
//!
//! The integrator is clamped and frozen while the output saturates
//! (conditional integration), so a long saturation cannot wind it up and
//! overshoot the pulse when the command comes back inside the limits.

/// Gains and limits of the feedback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Proportional gain on the acceleration error (dimensionless).
    pub kp: f64,
    /// Integral gain, 1/s.
    pub ki: f64,
    /// The integral's own limit, m/s².
    pub integral_limit_mps2: f64,
    /// The feedback's share of the command is limited to this, m/s² — it may
    /// trim the feedforward, never replace it.
    pub feedback_limit_mps2: f64,
    /// The whole command is limited to the rig's acceleration limit, m/s².
    pub command_limit_mps2: f64,
    /// A measurement older than this is not fed back (the loop runs open
    /// until fresh data arrives), s.
    pub max_measurement_age_s: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            kp: 0.3,
            ki: 20.0,
            integral_limit_mps2: 20.0,
            feedback_limit_mps2: 30.0,
            command_limit_mps2: 400.0,
            max_measurement_age_s: 0.005,
        }
    }
}

/// The controller's memory between ticks.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    integral_mps2: f64,
    last_t_s: Option<f64>,
}

/// One tick's inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Input {
    /// Time of this tick, s since fire.
    pub t_s: f64,
    /// The profile's acceleration at `t_s`, m/s² (a learned command may
    /// ask for more than the sled should do, to make up for a weak sled).
    pub feedforward_mps2: f64,
    /// What the sled should do at `t_s`, m/s²: the feedback's reference
    /// (the profiler's command; the feedforward itself without learning).
    pub reference_mps2: f64,
    /// The newest measured sled acceleration and its age, if any.
    pub measured: Option<Measured>,
}

/// A measurement fed back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Sled acceleration, m/s², along the thrust direction.
    pub accel_mps2: f64,
    /// How old the sample is at `t_s`, s.
    pub age_s: f64,
}

/// One tick's outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// The acceleration setpoint to send, m/s².
    pub command_mps2: f64,
    /// Reference minus measurement (0 when nothing was fed back), m/s².
    pub error_mps2: f64,
    /// True when a limit cut the command.
    pub saturated: bool,
    /// True when a fresh measurement was fed back.
    pub closed_loop: bool,
}

/// Computes one setpoint.
pub fn step(state: &mut State, gains: &Gains, input: Input) -> Output {
    let dt = match state.last_t_s {
        Some(t) if input.t_s > t => input.t_s - t,
        _ => 0.0,
    };
    state.last_t_s = Some(input.t_s);
    let fresh = input.measured.filter(|m| {
        m.age_s.is_finite() && m.age_s <= gains.max_measurement_age_s && m.accel_mps2.is_finite()
    });
    let error = fresh.map_or(0.0, |m| input.reference_mps2 - m.accel_mps2);

    let unclamped_fb = gains.kp * error + state.integral_mps2;
    let fb = unclamped_fb.clamp(-gains.feedback_limit_mps2, gains.feedback_limit_mps2);
    let raw = input.feedforward_mps2 + fb;
    let command = raw.clamp(-gains.command_limit_mps2, gains.command_limit_mps2);
    // Which way a limit is cutting: +1 from above, -1 from below, 0 none.
    let cut = (raw - command) + (unclamped_fb - fb);
    let saturated = cut != 0.0;

    // Conditional integration: integrate unless the error would push further
    // into the limit that is already cutting the command.
    let pushes_further = saturated && error != 0.0 && error.signum() == cut.signum();
    if fresh.is_some() && !pushes_further {
        state.integral_mps2 = (state.integral_mps2 + gains.ki * error * dt)
            .clamp(-gains.integral_limit_mps2, gains.integral_limit_mps2);
    }
    Output {
        command_mps2: command,
        error_mps2: error,
        saturated,
        closed_loop: fresh.is_some(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tick(s: &mut State, g: &Gains, t: f64, ff: f64, meas: Option<f64>) -> Output {
        step(
            s,
            g,
            Input {
                t_s: t,
                feedforward_mps2: ff,
                reference_mps2: ff,
                measured: meas.map(|a| Measured {
                    accel_mps2: a,
                    age_s: 0.001,
                }),
            },
        )
    }

    #[test]
    fn open_loop_without_measurements_is_pure_feedforward() {
        let g = Gains::default();
        let mut s = State::default();
        for i in 0..100 {
            let ff = (i as f64) * 1.5;
            let out = tick(&mut s, &g, i as f64 * 1e-3, ff, None);
            assert_eq!(out.command_mps2, ff);
            assert!(!out.closed_loop && !out.saturated);
        }
    }

    #[test]
    fn stale_measurements_are_not_fed_back() {
        let g = Gains::default();
        let mut s = State::default();
        let out = step(
            &mut s,
            &g,
            Input {
                t_s: 0.0,
                feedforward_mps2: 100.0,
                reference_mps2: 100.0,
                measured: Some(Measured {
                    accel_mps2: 0.0,
                    age_s: 0.05,
                }),
            },
        );
        assert_eq!(out.command_mps2, 100.0);
        assert!(!out.closed_loop);
    }

    #[test]
    fn integral_removes_a_constant_plant_offset() {
        // Plant: measured = command - 8 m/s² (friction), no dynamics.
        let g = Gains::default();
        let mut s = State::default();
        let mut measured = None;
        let mut last = None;
        for i in 0..2000 {
            let out = tick(&mut s, &g, i as f64 * 1e-3, 100.0, measured);
            measured = Some(out.command_mps2 - 8.0);
            last = Some(out);
        }
        let last = last.unwrap();
        assert!(
            (last.error_mps2).abs() < 0.05,
            "residual error {}",
            last.error_mps2
        );
        assert!((last.command_mps2 - 108.0).abs() < 0.1);
    }

    #[test]
    fn limits_hold_and_the_integrator_does_not_wind_up() {
        let g = Gains {
            command_limit_mps2: 150.0,
            ..Gains::default()
        };
        let mut s = State::default();
        // The plant cannot reach the feedforward: the command saturates.
        for i in 0..3000 {
            let out = tick(&mut s, &g, i as f64 * 1e-3, 149.0, Some(100.0));
            assert!(out.command_mps2 <= 150.0);
        }
        assert!(s.integral_mps2 <= g.integral_limit_mps2 + 1e-12);
        // When the feedforward drops, the command follows at once (no
        // wound-up integral holding it high beyond the clamp).
        let out = tick(&mut s, &g, 3.001, 0.0, Some(0.0));
        assert!(
            out.command_mps2 <= g.feedback_limit_mps2 + 1e-12,
            "{}",
            out.command_mps2
        );
    }

    #[test]
    fn feedback_never_exceeds_its_share() {
        let g = Gains::default();
        let mut s = State::default();
        let out = tick(&mut s, &g, 0.0, 50.0, Some(-1.0e6));
        assert!((out.command_mps2 - 50.0).abs() <= g.feedback_limit_mps2 + 1e-9);
        assert!(out.saturated);
    }
}
