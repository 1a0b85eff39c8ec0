//! The sled profiler: from a target pulse and the rig's limits, the command
//! trajectory (acceleration, velocity, position at the control rate) and
//! whether the rig can fly it.
//!
//! Sled semantics (docs/architecture.md): a Hy-Ge style sled at rest is
//! thrust with acceleration `pulse_g(t)·g`, coasts, and is braked to rest
//! inside its stroke. Units are SI throughout (m, m/s, m/s², N, kg, s).
//!
//! Shaping. The target is sampled at the control rate and smoothed by two
//! centred moving averages: one of width `0.443 / bandwidth` (its −3 dB
//! point at the actuator bandwidth) and one just wide enough that the
//! command's jerk stays within the jerk limit (the jerk of a moving average
//! of width n is `(b[k] − b[k−n]) / (n·dt)`, so the width is found exactly on
//! the samples). Moving averages have unit DC gain, so the command keeps the
//! target's ΔV; they are symmetric, so the command is the target delayed by
//! half the kernel length with no phase distortion: the profile places the
//! target that much after the command starts (`lead_s`). What smoothing
//! costs is reported in [`Distortion`]: mainly a lower, wider peak.
//!
//! Braking. After the pulse and the coast the sled is stopped by a
//! jerk-limited trapezoid (or triangle) of deceleration no larger than the
//! rig's braking deceleration, built on the sample grid so that it ends at
//! exactly zero velocity.
//!
//! Feasibility is checked on the finished command against every limit; each
//! check carries the limit, the need, the margin and a sentence such as
//! "needs 1.84 m of stroke, rig has 1.50 m".

use serde::Serialize;
use sled_units::constants::STANDARD_GRAVITY_MPS2 as G;

use crate::error::PulseError;
use crate::series::Series;
use crate::shape::Shape;

/// The rig's limits as the profiler needs them, SI.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigLimits {
    /// Peak acceleration the actuator can give the sled, m/s².
    pub max_accel_mps2: f64,
    /// Jerk limit, m/s³ (None: not limited).
    pub max_jerk_mps3: Option<f64>,
    /// Actuator bandwidth, Hz (None: not limited).
    pub actuator_bandwidth_hz: Option<f64>,
    /// Top velocity, m/s.
    pub max_velocity_mps: f64,
    /// Usable travel from the start position to the end stop, m.
    pub stroke_m: f64,
    /// Clearance kept from the end stop, m.
    pub stroke_margin_m: f64,
    /// Moving mass: carriage plus payload, kg.
    pub moving_mass_kg: f64,
    /// Thrust limit, N (None: not limited beyond `max_accel_mps2`).
    pub max_thrust_n: Option<f64>,
    /// Braking deceleration the brake can give, m/s².
    pub braking_decel_mps2: f64,
    /// Control rate, Hz: the command's sample rate.
    pub control_rate_hz: f64,
    /// Time at rest before the pulse, s.
    pub pre_shot_hold_s: f64,
    /// Time between the end of the pulse and the start of braking, s.
    pub coast_s: f64,
    /// Time at rest after braking, s.
    pub post_hold_s: f64,
}

/// One limit, what the command needs of it, and the margin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LimitCheck {
    /// `acceleration`, `thrust`, `velocity`, `stroke`, `jerk`, `bandwidth`,
    /// `braking`, `reverse_travel`.
    pub name: String,
    /// SI unit of `value`, `need` and `margin`.
    pub unit: String,
    /// The rig's limit.
    pub value: f64,
    /// What the command needs.
    pub need: f64,
    /// `value − need`; negative when the limit fails.
    pub margin: f64,
    /// Whether the limit holds.
    pub ok: bool,
    /// One sentence for people.
    pub message: String,
}

/// How far the command departs from the target pulse.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Distortion {
    /// Target peak, g.
    pub target_peak_g: f64,
    /// Command peak, g.
    pub command_peak_g: f64,
    /// (command − target) / target, %.
    pub peak_change_pct: f64,
    /// Target ΔV, m/s (exact integral of the shape).
    pub target_delta_v_mps: f64,
    /// Command ΔV, m/s (integral of the samples).
    pub command_delta_v_mps: f64,
    /// (command − target) / target, %.
    pub delta_v_change_pct: f64,
    /// Target rise time, s.
    pub target_rise_time_s: f64,
    /// Command peak time after the (aligned) target start, s.
    pub command_rise_time_s: f64,
    /// Largest jerk of the sampled target, g/s.
    pub target_max_jerk_g_per_s: f64,
    /// Largest jerk of the command pulse, g/s.
    pub command_max_jerk_g_per_s: f64,
    /// Largest |command − target| over the pulse, g.
    pub max_abs_error_g: f64,
    /// RMS of command − target over the pulse, g.
    pub rms_error_g: f64,
    /// How long before the aligned target the command starts, s.
    pub lead_s: f64,
    /// Width of the bandwidth smoothing, s (one sample when unlimited).
    pub bandwidth_kernel_s: f64,
    /// Width of the jerk smoothing, s (one sample when unlimited).
    pub jerk_kernel_s: f64,
}

/// When each phase starts and ends on the trajectory's time axis, s.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Phases {
    /// End of the pre-shot hold; the command pulse starts here.
    pub hold_end_s: f64,
    /// Where the target pulse sits (hold end + lead).
    pub target_start_s: f64,
    /// Last sample of the command pulse.
    pub pulse_end_s: f64,
    /// Braking starts.
    pub brake_start_s: f64,
    /// The sled is at rest again.
    pub brake_end_s: f64,
    /// Last sample.
    pub end_s: f64,
}

/// The command, sampled at the control rate from t = 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectory {
    /// Sample interval, s.
    pub dt_s: f64,
    /// Commanded acceleration, m/s² (thrust direction positive).
    pub accel_mps2: Vec<f64>,
    /// Velocity, m/s.
    pub velocity_mps: Vec<f64>,
    /// Position along the track from the start, m.
    pub position_m: Vec<f64>,
    /// The target pulse on the same time axis, m/s² (for comparison).
    pub target_accel_mps2: Vec<f64>,
}

impl Trajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.accel_mps2.len()
    }

    /// `true` with no samples.
    pub fn is_empty(&self) -> bool {
        self.accel_mps2.is_empty()
    }

    /// Time of sample `k`, s.
    pub fn time_s(&self, k: usize) -> f64 {
        k as f64 * self.dt_s
    }

    /// `time_s,accel_mps2,velocity_mps,position_m,target_accel_mps2` CSV.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("time_s,accel_mps2,velocity_mps,position_m,target_accel_mps2\n");
        for k in 0..self.len() {
            out.push_str(&format!(
                "{:.6},{:.6},{:.6},{:.6},{:.6}\n",
                self.time_s(k),
                self.accel_mps2[k],
                self.velocity_mps[k],
                self.position_m[k],
                self.target_accel_mps2[k]
            ));
        }
        out
    }
}

/// The profiler's answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    /// Every limit holds.
    pub feasible: bool,
    /// Stroke the command needs, including the margin, m.
    pub stroke_needed_m: f64,
    /// The rig's stroke, m.
    pub stroke_available_m: f64,
    /// Top velocity, m/s.
    pub peak_velocity_mps: f64,
    /// Largest commanded thrust acceleration, m/s².
    pub peak_accel_mps2: f64,
    /// Braking deceleration used, m/s².
    pub braking_decel_mps2: f64,
    /// Every limit checked, in order.
    pub limits: Vec<LimitCheck>,
    /// What smoothing did to the pulse.
    pub distortion: Distortion,
    /// Phase times.
    pub phases: Phases,
    /// The command.
    #[serde(skip)]
    pub trajectory: Trajectory,
}

impl Profile {
    /// Messages of the failing limits.
    pub fn failures(&self) -> Vec<String> {
        self.limits
            .iter()
            .filter(|l| !l.ok)
            .map(|l| l.message.clone())
            .collect()
    }

    /// The command pulse alone (hold end to pulse end), in g, as a series
    /// from t = 0: what an acceptance rule judges before anything is flown.
    pub fn command_series(&self) -> Series {
        let t = &self.trajectory;
        let from = (self.phases.hold_end_s / t.dt_s).round() as usize;
        let to = ((self.phases.pulse_end_s / t.dt_s).round() as usize + 1).min(t.len());
        let values = t.accel_mps2[from.min(to)..to]
            .iter()
            .map(|a| a / G)
            .collect();
        Series::new(t.dt_s, values)
    }

    /// The profile if feasible, else [`PulseError::Infeasible`] naming each
    /// failing limit.
    pub fn require_feasible(self) -> Result<Profile, PulseError> {
        if self.feasible {
            Ok(self)
        } else {
            Err(PulseError::Infeasible {
                failures: self.failures(),
            })
        }
    }
}

fn bad_limit(reason: impl Into<String>) -> PulseError {
    PulseError::InvalidLimits {
        reason: reason.into(),
    }
}

fn positive(name: &str, v: f64) -> Result<(), PulseError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad_limit(format!("{name} must be finite and > 0, got {v}")))
    }
}

fn nonneg(name: &str, v: f64) -> Result<(), PulseError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(bad_limit(format!("{name} must be finite and ≥ 0, got {v}")))
    }
}

impl RigLimits {
    /// Checks that every limit is usable.
    pub fn validate(&self) -> Result<(), PulseError> {
        positive("max acceleration", self.max_accel_mps2)?;
        positive("max velocity", self.max_velocity_mps)?;
        positive("stroke", self.stroke_m)?;
        nonneg("stroke margin", self.stroke_margin_m)?;
        positive("moving mass", self.moving_mass_kg)?;
        positive("braking deceleration", self.braking_decel_mps2)?;
        positive("control rate", self.control_rate_hz)?;
        nonneg("pre-shot hold", self.pre_shot_hold_s)?;
        nonneg("coast", self.coast_s)?;
        nonneg("post hold", self.post_hold_s)?;
        if let Some(j) = self.max_jerk_mps3 {
            positive("max jerk", j)?;
        }
        if let Some(t) = self.max_thrust_n {
            positive("max thrust", t)?;
        }
        if let Some(f) = self.actuator_bandwidth_hz {
            positive("actuator bandwidth", f)?;
            if f >= self.control_rate_hz / 2.0 {
                return Err(bad_limit(format!(
                    "actuator bandwidth {f} Hz must be below half the control rate ({} Hz)",
                    self.control_rate_hz / 2.0
                )));
            }
        }
        Ok(())
    }
}

/// Causal moving average of width `n` over `x` padded with zeros: output
/// length `x.len() + n − 1`, unit DC gain.
fn moving_average(x: &[f64], n: usize) -> Vec<f64> {
    if n <= 1 {
        return x.to_vec();
    }
    let len = x.len() + n - 1;
    let mut out = Vec::with_capacity(len);
    let mut acc = 0.0;
    let at = |k: isize| -> f64 {
        if k >= 0 && (k as usize) < x.len() {
            x[k as usize]
        } else {
            0.0
        }
    };
    for k in 0..len as isize {
        acc += at(k) - at(k - n as isize);
        out.push(acc / n as f64);
    }
    out
}

/// Largest |x[k] − x[k−n]| / (n·dt) over the zero-padded sequence: the jerk
/// of `moving_average(x, n)`.
fn jerk_after_average(x: &[f64], n: usize, dt: f64) -> f64 {
    let at = |k: isize| -> f64 {
        if k >= 0 && (k as usize) < x.len() {
            x[k as usize]
        } else {
            0.0
        }
    };
    let mut worst: f64 = 0.0;
    for k in 0..(x.len() + n) as isize {
        worst = worst.max((at(k) - at(k - n as isize)).abs());
    }
    worst / (n as f64 * dt)
}

/// Largest |Δa| / dt, including the steps from and to zero at the ends.
fn max_jerk(a: &[f64], dt: f64) -> f64 {
    let mut worst: f64 = 0.0;
    let mut prev = 0.0;
    for v in a.iter().chain(std::iter::once(&0.0)) {
        worst = worst.max((v - prev).abs());
        prev = *v;
    }
    worst / dt
}

/// The braking samples (negative accelerations) that stop a sled moving at
/// `v_mps` on a grid of `dt`, no harder than `b_max` and no faster in jerk
/// than `j_max`, ramping over at least `min_ramp` samples.
fn braking(
    v_mps: f64,
    b_max: f64,
    j_max: Option<f64>,
    min_ramp: usize,
    dt: f64,
) -> (Vec<f64>, f64) {
    if v_mps <= 0.0 {
        return (Vec::new(), 0.0);
    }
    let min_ramp = min_ramp.max(1);
    let samples_at_full = v_mps / (b_max * dt);
    let (n_r, n_h) = match j_max {
        Some(j) => {
            let n_full = ((b_max / (j * dt)).ceil() as usize).max(min_ramp);
            if samples_at_full >= n_full as f64 {
                (
                    n_full,
                    (samples_at_full - n_full as f64).ceil().max(0.0) as usize,
                )
            } else {
                let n_tri = (v_mps / (j * dt * dt)).sqrt().ceil() as usize;
                (n_tri.max(samples_at_full.ceil() as usize).max(min_ramp), 0)
            }
        }
        None => {
            let n_r = min_ramp;
            (n_r, (samples_at_full - n_r as f64).ceil().max(0.0) as usize)
        }
    };
    let amplitude = v_mps / (dt * (n_r + n_h) as f64);
    let mut out = Vec::with_capacity(2 * n_r + n_h);
    for k in 1..=n_r {
        out.push(-amplitude * k as f64 / n_r as f64);
    }
    out.extend(std::iter::repeat_n(-amplitude, n_h));
    for k in 1..n_r {
        out.push(-amplitude * (n_r - k) as f64 / n_r as f64);
    }
    (out, amplitude)
}

fn integrate(a: &[f64], dt: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len());
    let mut acc = 0.0;
    let mut prev = 0.0;
    for (k, v) in a.iter().enumerate() {
        if k > 0 {
            acc += 0.5 * (prev + v) * dt;
        }
        out.push(acc);
        prev = *v;
    }
    out
}

fn check(name: &str, unit: &str, limit: f64, need: f64, message: String) -> LimitCheck {
    // A relative tolerance for round-off in quantities built to equal a limit.
    let ok = need <= limit * (1.0 + 1e-9);
    LimitCheck {
        name: name.into(),
        unit: unit.into(),
        value: limit,
        need,
        margin: limit - need,
        ok,
        message,
    }
}

/// Builds the command trajectory for `shape` on a rig with `limits`, and
/// checks it against every limit. Errors only for an invalid shape or
/// limits; an unflyable pulse gives a profile with `feasible == false`.
pub fn profile(shape: &Shape, limits: &RigLimits) -> Result<Profile, PulseError> {
    shape.validate()?;
    limits.validate()?;
    let dt = 1.0 / limits.control_rate_hz;

    // Target samples from t = 0 through the end of the pulse.
    let n_target = (shape.duration_s() / dt - 1e-9).ceil().max(0.0) as usize + 1;
    let target: Vec<f64> = (0..n_target)
        .map(|k| shape.accel_g(k as f64 * dt) * G)
        .collect();

    // Bandwidth smoothing: a moving average whose −3 dB point (0.443/width)
    // is at the actuator bandwidth; rounded up so it never exceeds it.
    let n_b = limits
        .actuator_bandwidth_hz
        .map_or(1, |f| ((0.443 / (f * dt)).ceil() as usize).max(1));
    let banded = moving_average(&target, n_b);

    // Jerk smoothing: the narrowest moving average that meets the limit.
    let n_j = match limits.max_jerk_mps3 {
        Some(j) => {
            let peak = banded.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            // Width 2·peak/(j·dt) always suffices: no jump exceeds 2·peak.
            let bound = ((2.0 * peak / (j * dt)).ceil() as usize).max(1) + 1;
            (1..=bound)
                .find(|n| jerk_after_average(&banded, *n, dt) <= j * (1.0 + 1e-12))
                .unwrap_or(bound)
        }
        None => 1,
    };
    let command = moving_average(&banded, n_j);
    let lead_samples = 0.5 * ((n_b - 1) + (n_j - 1)) as f64;
    let lead_s = lead_samples * dt;

    let n_hold = (limits.pre_shot_hold_s / dt).round() as usize;
    let n_coast = (limits.coast_s / dt).round() as usize;
    let n_post = (limits.post_hold_s / dt).round() as usize;

    // Hold, pulse, coast.
    let mut accel = vec![0.0; n_hold];
    accel.extend_from_slice(&command);
    let pulse_end = accel.len().saturating_sub(1);
    accel.extend(std::iter::repeat_n(0.0, n_coast.max(1)));
    let v_before_brake = integrate(&accel, dt).last().copied().unwrap_or(0.0);
    let brake_start = accel.len();

    // Braking, as smooth as the bandwidth smoothing of the pulse.
    let (brake, brake_decel) = braking(
        v_before_brake,
        limits.braking_decel_mps2,
        limits.max_jerk_mps3,
        n_b,
        dt,
    );
    accel.extend_from_slice(&brake);
    let brake_end = accel.len();
    accel.extend(std::iter::repeat_n(0.0, n_post.max(1)));

    let velocity = integrate(&accel, dt);
    let position = integrate(&velocity, dt);

    // The target on the same axis, `lead_s` after the command starts.
    let t_target = n_hold as f64 * dt + lead_s;
    let target_axis: Vec<f64> = (0..accel.len())
        .map(|k| shape.accel_g(k as f64 * dt - t_target) * G)
        .collect();

    // Distortion over the pulse window.
    let window = n_hold..n_hold + command.len();
    let mut max_err: f64 = 0.0;
    let mut sq = 0.0;
    for k in window.clone() {
        let e = (accel[k] - target_axis[k]) / G;
        max_err = max_err.max(e.abs());
        sq += e * e;
    }
    let rms = (sq / command.len().max(1) as f64).sqrt();
    let (cmd_peak_k, cmd_peak) =
        command
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (k, v)| {
                if *v > best.1 { (k, *v) } else { best }
            });
    let (target_rise, target_peak_g) = shape.peak();
    let cmd_dv = command.iter().sum::<f64>() * dt;
    let target_dv = shape.delta_v_mps();
    let pct = |a: f64, b: f64| {
        if b.abs() > 0.0 {
            100.0 * (a - b) / b
        } else {
            0.0
        }
    };
    let distortion = Distortion {
        target_peak_g,
        command_peak_g: cmd_peak / G,
        peak_change_pct: pct(cmd_peak / G, target_peak_g),
        target_delta_v_mps: target_dv,
        command_delta_v_mps: cmd_dv,
        delta_v_change_pct: pct(cmd_dv, target_dv),
        target_rise_time_s: target_rise,
        command_rise_time_s: cmd_peak_k as f64 * dt - lead_s,
        target_max_jerk_g_per_s: max_jerk(&target, dt) / G,
        command_max_jerk_g_per_s: max_jerk(&command, dt) / G,
        max_abs_error_g: max_err,
        rms_error_g: rms,
        lead_s,
        bandwidth_kernel_s: n_b as f64 * dt,
        jerk_kernel_s: n_j as f64 * dt,
    };

    // Needs.
    let thrust_phase = &accel[..brake_start];
    let peak_accel = thrust_phase.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let peak_thrust_accel = thrust_phase.iter().fold(0.0_f64, |m, v| m.max(*v));
    let peak_v = velocity.iter().fold(0.0_f64, |m, v| m.max(*v));
    let min_v = velocity.iter().fold(0.0_f64, |m, v| m.min(*v));
    let x_end = position.iter().fold(0.0_f64, |m, v| m.max(*v));
    let x_pulse = position[pulse_end.min(position.len() - 1)];
    let x_coast = position[brake_start.min(position.len() - 1)] - x_pulse;
    let x_brake = x_end - x_pulse - x_coast;
    let stroke_needed = x_end + limits.stroke_margin_m;

    let mut checks = Vec::new();
    checks.push(check(
        "acceleration",
        "m/s^2",
        limits.max_accel_mps2,
        peak_accel,
        format!(
            "needs {:.1} g peak acceleration, rig allows {:.1} g",
            peak_accel / G,
            limits.max_accel_mps2 / G
        ),
    ));
    if let Some(thrust) = limits.max_thrust_n {
        let need = limits.moving_mass_kg * peak_thrust_accel;
        checks.push(check(
            "thrust",
            "N",
            thrust,
            need,
            format!(
                "needs {:.1} kN of thrust ({:.0} kg moving mass at {:.1} g), rig has {:.1} kN",
                need / 1e3,
                limits.moving_mass_kg,
                peak_thrust_accel / G,
                thrust / 1e3
            ),
        ));
    }
    checks.push(check(
        "velocity",
        "m/s",
        limits.max_velocity_mps,
        peak_v,
        format!(
            "reaches {:.2} m/s ({:.1} ft/s), rig allows {:.2} m/s",
            peak_v,
            peak_v / sled_units::constants::FOOT_M,
            limits.max_velocity_mps
        ),
    ));
    if min_v < -1e-9 {
        checks.push(check(
            "reverse_travel",
            "m/s",
            0.0,
            -min_v,
            format!(
                "the pulse drives the sled backwards at {:.2} m/s; a sled only thrusts forwards",
                -min_v
            ),
        ));
    }
    checks.push(check(
        "stroke",
        "m",
        limits.stroke_m,
        stroke_needed,
        format!(
            "needs {stroke_needed:.2} m of stroke ({x_pulse:.2} m pulse, {x_coast:.2} m coast, {x_brake:.2} m braking, {:.2} m margin), rig has {:.2} m",
            limits.stroke_margin_m, limits.stroke_m
        ),
    ));
    if let Some(j) = limits.max_jerk_mps3 {
        let need = max_jerk(&accel, dt);
        checks.push(check(
            "jerk",
            "m/s^3",
            j,
            need,
            format!(
                "command jerk {:.0} g/s (target {:.0} g/s), rig allows {:.0} g/s",
                need / G,
                distortion.target_max_jerk_g_per_s,
                j / G
            ),
        ));
    }
    if let Some(f) = limits.actuator_bandwidth_hz {
        let need = (0.443 / (n_b as f64 * dt)).min(limits.control_rate_hz / 2.0);
        checks.push(check(
            "bandwidth",
            "Hz",
            f,
            need,
            format!("command band-limited to {need:.1} Hz, actuator bandwidth {f:.1} Hz"),
        ));
    }
    checks.push(check(
        "braking",
        "m/s^2",
        limits.braking_decel_mps2,
        brake_decel,
        format!(
            "brakes at {:.2} g, rig allows {:.2} g",
            brake_decel / G,
            limits.braking_decel_mps2 / G
        ),
    ));

    let phases = Phases {
        hold_end_s: n_hold as f64 * dt,
        target_start_s: t_target,
        pulse_end_s: pulse_end as f64 * dt,
        brake_start_s: brake_start as f64 * dt,
        brake_end_s: brake_end as f64 * dt,
        end_s: (accel.len() - 1) as f64 * dt,
    };
    let feasible = checks.iter().all(|c| c.ok);
    Ok(Profile {
        feasible,
        stroke_needed_m: stroke_needed,
        stroke_available_m: limits.stroke_m,
        peak_velocity_mps: peak_v,
        peak_accel_mps2: peak_accel,
        braking_decel_mps2: brake_decel,
        limits: checks,
        distortion,
        phases,
        trajectory: Trajectory {
            dt_s: dt,
            accel_mps2: accel,
            velocity_mps: velocity,
            position_m: position,
            target_accel_mps2: target_axis,
        },
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A rig that flies the standard pulse (also `text`'s tests).
    pub(crate) fn rig() -> RigLimits {
        RigLimits {
            max_accel_mps2: 40.0 * G,
            max_jerk_mps3: Some(5000.0 * G),
            actuator_bandwidth_hz: Some(100.0),
            max_velocity_mps: 25.0,
            stroke_m: 10.0,
            stroke_margin_m: 0.2,
            moving_mass_kg: 650.0,
            max_thrust_n: Some(300e3),
            braking_decel_mps2: 8.0 * G,
            control_rate_hz: 1000.0,
            pre_shot_hold_s: 0.5,
            coast_s: 0.1,
            post_hold_s: 0.2,
        }
    }

    #[test]
    fn standard_pulse_is_flown() {
        let p = profile(&Shape::triangle(20.0, 0.2), &rig()).unwrap();
        assert!(p.feasible, "{:?}", p.failures());
        let d = &p.distortion;
        assert!(d.delta_v_change_pct.abs() < 0.01, "{d:?}");
        assert!(d.peak_change_pct < 0.0 && d.peak_change_pct > -5.0, "{d:?}");
        let v_end = *p.trajectory.velocity_mps.last().unwrap();
        assert!(v_end.abs() < 1e-9, "{v_end}");
        assert!((p.peak_velocity_mps - 19.6133).abs() < 0.01);
        let c = p.command_series();
        assert!(
            (c.delta_v_mps() - 19.6133).abs() < 1e-6,
            "{}",
            c.delta_v_mps()
        );
        assert!((c.peak().1 - p.distortion.command_peak_g).abs() < 1e-12);
    }

    #[test]
    fn impossible_pulse_names_the_limit() {
        let p = profile(&Shape::triangle(40.0, 0.4), &rig()).unwrap();
        assert!(!p.feasible);
        let f = p.failures().join("\n");
        assert!(f.contains("m of stroke"), "{f}");
        assert!(f.contains("reaches 78.45 m/s"), "{f}");
        assert!(p.require_feasible().is_err());
    }

    #[test]
    fn braking_lands_at_rest_within_limits() {
        for v in [0.01, 0.5, 3.0, 19.6, 40.0] {
            for j in [None, Some(500.0 * G), Some(50.0 * G)] {
                let (b, amp) = braking(v, 8.0 * G, j, 3, 1e-3);
                let dv: f64 = b.iter().sum::<f64>() * 1e-3;
                assert!((dv + v).abs() < 1e-9 * v.max(1.0), "{v} {j:?}");
                assert!(amp <= 8.0 * G * (1.0 + 1e-12));
                if let Some(j) = j {
                    assert!(max_jerk(&b, 1e-3) <= j * (1.0 + 1e-9), "{v} {j}");
                }
            }
        }
    }

    #[test]
    fn rejects_bad_limits() {
        let mut r = rig();
        r.actuator_bandwidth_hz = Some(600.0);
        assert!(matches!(
            profile(&Shape::triangle(20.0, 0.2), &r),
            Err(PulseError::InvalidLimits { .. })
        ));
    }
}
