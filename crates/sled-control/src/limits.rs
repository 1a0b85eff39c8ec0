//! The in-shot limit monitor: over-travel, over-speed, channels at
//! saturation, stuck channels, and sled acceleration far off the command.
//! Pure: one call per control tick with that tick's newest values; the first
//! violation is returned as the abort reason.
//!
//! Kinematics are SI (m, m/s, m/s²) along the thrust direction; channel
//! values are in each channel's engineering unit.

use sled_units::STANDARD_GRAVITY_MPS2 as G;

use crate::abort::{AbortReason, LimitKind};

/// The limits in force during a shot.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Track position beyond which the sled is over-travelling, m.
    pub max_position_m: f64,
    /// Speed beyond which the sled is over-speeding, m/s.
    pub max_velocity_mps: f64,
    /// Allowed |measured − command| acceleration, m/s² …
    pub accel_error_mps2: f64,
    /// … for at most this long, s (the actuator lags the command by a few ms,
    /// so short excursions at the pulse's corners are normal).
    pub accel_error_duration_s: f64,
    /// A channel that changes by less than `stuck_band` of its full scale for
    /// this long while the sled accelerates harder than `stuck_min_accel_mps2`
    /// is stuck, s.
    pub stuck_duration_s: f64,
    pub stuck_band_fraction: f64,
    pub stuck_min_accel_mps2: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_position_m: f64::INFINITY,
            max_velocity_mps: f64::INFINITY,
            accel_error_mps2: 5.0 * G,
            accel_error_duration_s: 0.020,
            stuck_duration_s: 0.030,
            stuck_band_fraction: 0.001,
            stuck_min_accel_mps2: 3.0 * G,
        }
    }
}

/// A measurement channel as the monitor sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub name: String,
    /// ± full scale, in the channel's unit.
    pub full_scale: f64,
    /// Whether a stuck reading aborts (accelerometers and load cells on the
    /// load path do; a spare input need not).
    pub check_stuck: bool,
}

/// One tick's newest values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<'a> {
    pub t_s: f64,
    pub position_m: f64,
    pub velocity_mps: f64,
    pub accel_mps2: f64,
    pub command_mps2: f64,
    /// Newest value of each channel, in the order of [`Monitor::new`]'s
    /// channels; `None` where nothing new arrived this tick.
    pub channels: &'a [Option<f64>],
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct StuckTrack {
    since_s: f64,
    lo: f64,
    hi: f64,
}

/// The monitor's memory between ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct Monitor {
    limits: Limits,
    channels: Vec<Channel>,
    off_since_s: Option<f64>,
    stuck: Vec<Option<StuckTrack>>,
}

impl Monitor {
    pub fn new(limits: Limits, channels: Vec<Channel>) -> Self {
        let n = channels.len();
        Monitor {
            limits,
            channels,
            off_since_s: None,
            stuck: vec![None; n],
        }
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The monitored channels, in the order of [`Sample::channels`].
    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }

    /// Checks one tick; returns the first violation found as an
    /// [`AbortReason`] (allocates its text: for callers off the control
    /// thread; the control thread calls [`Monitor::check_violation`]).
    pub fn check(&mut self, s: &Sample<'_>) -> Option<AbortReason> {
        let v = self.check_violation(s)?;
        let channels = &self.channels;
        Some(v.reason(&|i| {
            channels
                .get(i)
                .map_or_else(|| format!("channel #{i}"), |c| c.name.clone())
        }))
    }

    /// Checks one tick without allocating; returns the first violation found.
    pub fn check_violation(&mut self, s: &Sample<'_>) -> Option<Violation> {
        let l = &self.limits;
        if s.position_m.abs() > l.max_position_m {
            return Some(Violation::OverTravel {
                position_m: s.position_m.abs(),
                limit_m: l.max_position_m,
            });
        }
        if s.velocity_mps.abs() > l.max_velocity_mps {
            return Some(Violation::OverSpeed {
                velocity_mps: s.velocity_mps.abs(),
                limit_mps: l.max_velocity_mps,
            });
        }
        let err = (s.accel_mps2 - s.command_mps2).abs();
        if err > l.accel_error_mps2 {
            let since = *self.off_since_s.get_or_insert(s.t_s);
            if s.t_s - since > l.accel_error_duration_s {
                return Some(Violation::AccelOffCommand {
                    error_g: err / G,
                    allowed_g: l.accel_error_mps2 / G,
                    duration_ms: (s.t_s - since) * 1e3,
                });
            }
        } else {
            self.off_since_s = None;
        }
        let accelerating = s.accel_mps2.abs() > l.stuck_min_accel_mps2;
        for (i, (ch, value)) in self.channels.iter().zip(s.channels).enumerate() {
            let Some(v) = *value else { continue };
            if v.abs() >= 0.999 * ch.full_scale {
                return Some(Violation::ChannelSaturated { channel: i });
            }
            if !ch.check_stuck {
                continue;
            }
            let band = l.stuck_band_fraction * ch.full_scale;
            let track = &mut self.stuck[i];
            match track {
                Some(t) if accelerating => {
                    t.lo = t.lo.min(v);
                    t.hi = t.hi.max(v);
                    if t.hi - t.lo > band {
                        *track = Some(StuckTrack {
                            since_s: s.t_s,
                            lo: v,
                            hi: v,
                        });
                    } else if s.t_s - t.since_s > l.stuck_duration_s {
                        return Some(Violation::ChannelStuck {
                            channel: i,
                            duration_ms: (s.t_s - t.since_s) * 1e3,
                        });
                    }
                }
                _ if accelerating => {
                    *track = Some(StuckTrack {
                        since_s: s.t_s,
                        lo: v,
                        hi: v,
                    })
                }
                _ => *track = None,
            }
        }
        None
    }
}

/// A limit violation as the control thread sees it: `Copy`, no text, the
/// channel by its index in the monitor's list. [`Violation::reason`] turns
/// it into the [`AbortReason`] the record and the operator see.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Violation {
    OverTravel {
        position_m: f64,
        limit_m: f64,
    },
    OverSpeed {
        velocity_mps: f64,
        limit_mps: f64,
    },
    AccelOffCommand {
        error_g: f64,
        allowed_g: f64,
        duration_ms: f64,
    },
    ChannelSaturated {
        channel: usize,
    },
    ChannelStuck {
        channel: usize,
        duration_ms: f64,
    },
}

impl Violation {
    /// The abort reason, naming the monitor's channels by `name`.
    pub fn reason(&self, name: &dyn Fn(usize) -> String) -> AbortReason {
        match *self {
            Violation::OverTravel {
                position_m,
                limit_m,
            } => AbortReason::LimitExceeded {
                kind: LimitKind::OverTravel,
                value: position_m,
                limit: limit_m,
                unit: "m".into(),
            },
            Violation::OverSpeed {
                velocity_mps,
                limit_mps,
            } => AbortReason::LimitExceeded {
                kind: LimitKind::OverSpeed,
                value: velocity_mps,
                limit: limit_mps,
                unit: "m/s".into(),
            },
            Violation::AccelOffCommand {
                error_g,
                allowed_g,
                duration_ms,
            } => AbortReason::AccelOffCommand {
                error_g,
                allowed_g,
                duration_ms,
            },
            Violation::ChannelSaturated { channel } => AbortReason::ChannelSaturated {
                channel: name(channel),
            },
            Violation::ChannelStuck {
                channel,
                duration_ms,
            } => AbortReason::ChannelStuck {
                channel: name(channel),
                duration_ms,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monitor() -> Monitor {
        Monitor::new(
            Limits {
                max_position_m: 4.0,
                max_velocity_mps: 25.0,
                ..Limits::default()
            },
            vec![
                Channel {
                    name: "belt_load".into(),
                    full_scale: 20_000.0,
                    check_stuck: true,
                },
                Channel {
                    name: "spare".into(),
                    full_scale: 10.0,
                    check_stuck: false,
                },
            ],
        )
    }

    fn sample(t: f64, pos: f64, vel: f64, acc: f64, cmd: f64, ch: &[Option<f64>]) -> Sample<'_> {
        Sample {
            t_s: t,
            position_m: pos,
            velocity_mps: vel,
            accel_mps2: acc,
            command_mps2: cmd,
            channels: ch,
        }
    }

    #[test]
    fn over_travel_and_over_speed() {
        let mut m = monitor();
        let ch = [None, None];
        assert_eq!(m.check(&sample(0.0, 3.9, 24.0, 0.0, 0.0, &ch)), None);
        let r = m.check(&sample(0.0, 4.01, 0.0, 0.0, 0.0, &ch)).unwrap();
        assert!(r.to_string().contains("over-travel"), "{r}");
        let r = m.check(&sample(0.0, 0.0, -25.5, 0.0, 0.0, &ch)).unwrap();
        assert!(r.to_string().contains("over-speed"), "{r}");
    }

    #[test]
    fn accel_off_command_needs_duration() {
        let mut m = monitor();
        let ch = [None, None];
        let off = 6.0 * G;
        // 15 ms off: tolerated (corners of the pulse, actuator lag).
        for i in 0..=15 {
            assert_eq!(
                m.check(&sample(i as f64 * 1e-3, 0.0, 0.0, off, 0.0, &ch)),
                None
            );
        }
        // Back on command resets the clock.
        assert_eq!(m.check(&sample(0.016, 0.0, 0.0, 0.0, 0.0, &ch)), None);
        let mut hit = None;
        for i in 17..60 {
            hit = hit.or(m.check(&sample(i as f64 * 1e-3, 0.0, 0.0, off, 0.0, &ch)));
        }
        match hit {
            Some(AbortReason::AccelOffCommand { duration_ms, .. }) => assert!(duration_ms > 20.0),
            other => panic!("expected accel-off-command, got {other:?}"),
        }
    }

    #[test]
    fn saturation_and_stuck_channels() {
        let mut m = monitor();
        let r = m.check(&sample(0.0, 0.0, 0.0, 0.0, 0.0, &[Some(19_990.0), None]));
        assert_eq!(
            r,
            Some(AbortReason::ChannelSaturated {
                channel: "belt_load".into()
            })
        );

        // Stuck: a constant belt load while the sled pulls 10 g.
        let mut m = monitor();
        let mut hit = None;
        for i in 0..50 {
            let t = i as f64 * 1e-3;
            hit = hit.or(m.check(&sample(
                t,
                0.0,
                0.0,
                10.0 * G,
                10.0 * G,
                &[Some(1234.0), Some(1.0)],
            )));
        }
        assert!(
            matches!(hit, Some(AbortReason::ChannelStuck { ref channel, .. }) if channel == "belt_load"),
            "{hit:?}"
        );

        // A live channel, or a stuck one while the sled is at rest, is fine.
        let mut m = monitor();
        for i in 0..100 {
            let t = i as f64 * 1e-3;
            let live = 1000.0 + 100.0 * (i as f64 * 0.3).sin();
            assert_eq!(
                m.check(&sample(
                    t,
                    0.0,
                    0.0,
                    10.0 * G,
                    10.0 * G,
                    &[Some(live), Some(1.0)]
                )),
                None
            );
        }
        let mut m = monitor();
        for i in 0..100 {
            assert_eq!(
                m.check(&sample(
                    i as f64 * 1e-3,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    &[Some(5.0), Some(1.0)]
                )),
                None
            );
        }
    }
}
