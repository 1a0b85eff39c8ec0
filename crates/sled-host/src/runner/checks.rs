//! The supervisor's steps before the arm: the sled to Idle, the profile
//! upload, the DAQ streams and the pre-shot window, the timer check and the
//! arm blockers.

use super::*;

impl Shot<'_> {
    pub(super) fn silent_nodes(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.status.is_none() {
            out.push("sled".to_string());
        }
        for (i, b) in self.daq_beats.iter().enumerate() {
            if b.is_none() {
                out.push(self.node_name(i + 1));
            }
        }
        if out.is_empty() {
            out.push("a node (heard once, then silent)".into());
        }
        out
    }

    pub(super) fn sled_to_idle(&mut self, obs: &mut dyn Observer) -> Result<()> {
        let Some((_, st)) = self.status else {
            return Ok(());
        };
        let latched = crate::msg::SledStatusLite::from_status(&st).faults;
        match st.state {
            SledState::Idle => return Ok(()),
            SledState::Armed | SledState::Firing | SledState::Braking => {
                return Err(HostError::Rig(format!(
                    "the sled is {} already: another host is driving it",
                    st.state
                )));
            }
            SledState::Fault | SledState::Safe if latched != 0 && !self.opts.reset_faults => {
                return Err(HostError::Rig(format!(
                    "the sled has latched faults ({}): check the rig, then run with --reset-faults",
                    sled_fault_text(latched)
                )));
            }
            SledState::Init => {
                obs.step("waiting for the sled to finish starting");
            }
            SledState::Safe | SledState::Fault => {
                obs.step("resetting the sled (Safe after an earlier shot) to Idle");
                self.send(&HostReset {
                    scope: ResetScope::ClearFaults,
                    counter: 1,
                })?;
            }
        }
        let ok = self.wait_for(2_000 * MS, obs, |s| {
            s.status
                .as_ref()
                .is_some_and(|(_, st)| st.state == SledState::Idle)
        });
        if !ok {
            let state = self
                .status
                .as_ref()
                .map_or("unknown".into(), |(_, s)| s.state.to_string());
            return Err(HostError::Rig(format!(
                "the sled did not become Idle (it is {state}; last refusal: {})",
                self.last_reject.map_or("none".into(), |r| r.to_string())
            )));
        }
        Ok(())
    }

    pub(super) fn upload(&mut self, obs: &mut dyn Observer) -> Result<()> {
        let up = &self.plan.upload;
        let crc = up.crc();
        obs.step(&format!(
            "uploading the profile: {} samples in {} segments, CRC {crc:08x}",
            self.plan.command_mps2.len(),
            up.segments().len()
        ));
        let begin: HostProfileBegin = up.begin();
        let segments = up.segments().to_vec();
        for attempt in 0..3 {
            self.profile_status = None;
            self.send(&begin)?;
            let mut next = 0usize;
            while next < segments.len() {
                self.send(&segments[next])?;
                next += 1;
                // At most one segment per millisecond (docs/protocol.md).
                self.pause(Duration::from_millis(1));
                self.pump(obs);
                if let Some(ps) = self.profile_status
                    && ps.status == ProfileState::SequenceError
                {
                    next = usize::from(ps.next_segment).min(segments.len());
                    self.profile_status = None;
                }
            }
            let ok = self.wait_for(1_500 * MS, obs, |s| {
                s.profile_status.is_some_and(|p| {
                    matches!(
                        p.status,
                        ProfileState::Complete
                            | ProfileState::CrcMismatch
                            | ProfileState::TooLong
                            | ProfileState::Timeout
                            | ProfileState::Busy
                    )
                })
            });
            match self.profile_status {
                Some(p) if ok && p.status == ProfileState::Complete && p.profile_crc == crc => {
                    let text = format!("profile uploaded and confirmed: CRC {crc:08x}");
                    self.event(Level::Info, &text, obs);
                    return Ok(());
                }
                Some(p) => {
                    let text = format!(
                        "profile upload attempt {}: the sled reports {} (CRC {:08x}, expected {crc:08x})",
                        attempt + 1,
                        p.status,
                        p.profile_crc
                    );
                    self.event(Level::Warning, &text, obs);
                }
                None => {
                    let text = format!(
                        "profile upload attempt {}: no status from the sled",
                        attempt + 1
                    );
                    self.event(Level::Warning, &text, obs);
                }
            }
        }
        Err(HostError::Rig(
            "the profile upload failed three times: the sled does not hold the profile".into(),
        ))
    }

    pub(super) fn preshot(&mut self, obs: &mut dyn Observer) -> Result<Vec<ArmBlocker>> {
        let plan = self.plan;
        let map = &plan.channels;
        if map.daq.is_empty() {
            return Ok(Vec::new());
        }
        obs.step("starting the DAQ streams");
        let settle = (self.opts.preshot_settle_s * 1e9) as u64;
        let n_daq = map.daq.len();
        // The request is repeated, every 100 ms, to each node not yet
        // streaming: a request frame lost on the bus (CAN has no delivery
        // guarantee to one receiver) would otherwise block the arm.
        let until = self.now_ns() + settle.max(500 * MS);
        loop {
            let idle: Vec<NodeTarget> = map
                .daq
                .iter()
                .enumerate()
                .filter(|(i, _)| {
                    self.daq_beats[*i].is_none_or(|(_, b)| b.state != DaqState::Streaming)
                })
                .map(|(_, d)| d.kind.target())
                .collect();
            if idle.is_empty() || self.now_ns() >= until {
                break;
            }
            for target in idle {
                self.send(&HostStateRequest {
                    target,
                    request: StateRequestKind::Stream,
                })?;
            }
            let next = (self.now_ns() + 100 * MS).min(until);
            self.wait_for(next.saturating_sub(self.now_ns()), obs, |s| {
                s.daq_beats
                    .iter()
                    .all(|b| b.is_some_and(|(_, b)| b.state == DaqState::Streaming))
            });
        }
        self.wait_for(settle, obs, |_| false);
        obs.step(&format!(
            "pre-shot checks: zeroing on a quiet window of {:.0} ms",
            self.opts.preshot_window_s * 1e3
        ));
        self.collected.clear();
        let _ = self.rx_cmd.send(RxCommand::Collect(true));
        let win_start = self.now_ns();
        let window = (self.opts.preshot_window_s * 1e9) as u64;
        self.wait_for(window, obs, |_| false);
        let win_end = self.now_ns();

        // Judge each channel on the sets inside the window.
        let mut windows: Vec<Vec<f64>> = vec![Vec::new(); map.channels.len()];
        for (node, t, values) in &self.collected {
            if *t < win_start || *t > win_end {
                continue;
            }
            for (input, ch) in map.daq[*node].input_channel.iter().enumerate() {
                if let Some(ch) = ch {
                    windows[*ch].push(values[input]);
                }
            }
        }
        let specs: Vec<ChannelSpec> = map
            .channels
            .iter()
            .map(|c| {
                let rate = self.daq_beats[c.node]
                    .map(|(_, b)| f64::from(b.sample_rate_hz))
                    .filter(|r| *r > 0.0)
                    .unwrap_or(map.daq[c.node].config_rate_hz);
                let mut s =
                    ChannelSpec::with_defaults(&c.config.name, &c.config.unit, c.config.full_scale);
                s.min_samples = ((rate * self.opts.preshot_window_s * 0.5) as usize).max(10);
                s
            })
            .collect();
        let (results, blockers) =
            preshot::check_all(specs.iter().zip(windows.iter().map(|w| w.as_slice())));
        obs.preshot(&results);
        let zeros: Vec<f64> = results
            .iter()
            .map(|r| if r.failure.is_none() { r.offset } else { 0.0 })
            .collect();

        // The DAQ groups, with each channel's zero offset in its metadata.
        let mut groups = Vec::with_capacity(n_daq);
        if let Some(rec) = self.rec.as_mut() {
            for (node, d) in map.daq.iter().enumerate() {
                let chans = node_channels(map, node);
                if chans.is_empty() {
                    groups.push(None);
                    continue;
                }
                let signals: Vec<Signal> = chans
                    .iter()
                    .map(|i| daq_signal(&map.channels[*i].config, zeros[*i], &d.name))
                    .collect();
                groups.push(Some(rec.add_group(
                    SignalKind::Measured,
                    &d.name,
                    &signals,
                )?));
            }
            #[derive(Serialize)]
            struct PreshotMeta<'a> {
                window_start_s: f64,
                window_end_s: f64,
                rule: &'static str,
                channels: &'a [ChannelZero],
            }
            rec.add_metadata_from(
                shot::META_PRESHOT,
                &PreshotMeta {
                    window_start_s: (win_start as f64 - self.t0_ns as f64) * 1e-9,
                    window_end_s: (win_end as f64 - self.t0_ns as f64) * 1e-9,
                    rule: "offset ≤ 5 % of full scale, noise ≤ 0.5 % of full scale RMS, no sample at the range, not constant",
                    channels: &results,
                },
            )?;
        }
        let _ = self.rx_cmd.send(RxCommand::SetZeros(zeros.clone()));
        let _ = self.rx_cmd.send(RxCommand::RecordDaq(groups.clone()));
        self.wait_for(500 * MS, obs, |s| s.daq_recording);
        // Every set collected so far goes into the record, zeroed.
        let collected = std::mem::take(&mut self.collected);
        for (node, t, values) in collected {
            let Some(Some(g)) = groups.get(node) else {
                continue;
            };
            let row: Vec<f64> = node_channels(map, node)
                .iter()
                .map(|ch| {
                    let input = map.channels[*ch].input;
                    values[input] - zeros[*ch]
                })
                .collect();
            let _ = self.plan_prod.push_row(*g, t, &row);
        }
        for r in &results {
            if let Some(f) = &r.failure {
                let text = format!("pre-shot check failed on {}: {f}", r.channel);
                self.event(Level::Error, &text, obs);
            }
        }
        self.preshot = results;
        Ok(blockers)
    }

    /// Judges the control timer on the ticks it has run so far (connect,
    /// upload and the pre-shot window): a blocker on a real interface, a
    /// warning on the virtual bus. The figures go to the record either way.
    pub(super) fn timer_check(&mut self, obs: &mut dyn Observer) -> Option<ArmBlocker> {
        if self.virtual_time() {
            let text = "control timer: not judged (the shot runs in virtual time on the co-simulation, where every tick is on time)";
            self.event(Level::Info, text, obs);
            return None;
        }
        let live = &self.live;
        let sample = timer_check::TimerSample {
            ticks: live.ticks.load(Ordering::Relaxed),
            late_ticks: live.late_ticks.load(Ordering::Relaxed),
            max_lateness_ns: live.max_lateness_ns.load(Ordering::Relaxed),
        };
        let control = &self.plan.req.rig.control;
        let tolerance = timer_check::Tolerance {
            late_tick_s: control.late_tick_s,
            max_late_fraction: control.max_late_fraction,
        };
        let iface = self
            .opts
            .bus
            .as_deref()
            .unwrap_or(&self.plan.req.rig.can.interface);
        let enforce = !sled_can::is_virtual(iface);
        match timer_check::judge(&sample, &tolerance, enforce) {
            timer_check::Verdict::Ok(text) => {
                self.event(Level::Info, &text, obs);
                None
            }
            timer_check::Verdict::Warn(text) => {
                self.event(Level::Warning, &text, obs);
                None
            }
            timer_check::Verdict::Refuse(why) => Some(ArmBlocker::TimerUnreliable { why }),
        }
    }

    pub(super) fn arm_blockers(&self) -> Vec<ArmBlocker> {
        let mut b = Vec::new();
        if self.machine.state().kind() != StateKind::Idle {
            b.push(ArmBlocker::NodeUnhealthy {
                node: "rig".into(),
                why: format!("the host is {}, not Idle", self.machine.state().kind()),
            });
        }
        match &self.status {
            None => b.push(ArmBlocker::NodeUnhealthy {
                node: "sled".into(),
                why: "no status received".into(),
            }),
            Some((_, st)) => {
                let open = [
                    ("estop", st.ilk_estop),
                    ("door", st.ilk_door),
                    ("hydraulic", st.ilk_hydraulic),
                    ("brake", st.ilk_brake),
                    ("home", st.ilk_home),
                    ("track clear", st.ilk_track_clear),
                ];
                for (name, closed) in open {
                    if !closed {
                        b.push(ArmBlocker::InterlockOpen {
                            interlock: name.into(),
                        });
                    }
                }
                if st.state != SledState::Idle {
                    b.push(ArmBlocker::SledNotReady {
                        why: format!("it is {}, not Idle", st.state),
                    });
                }
                let faults = crate::msg::SledStatusLite::from_status(st).faults;
                if faults != 0 {
                    b.push(ArmBlocker::SledNotReady {
                        why: format!("latched faults: {}", sled_fault_text(faults)),
                    });
                }
                if !st.profile_loaded {
                    b.push(ArmBlocker::SledNotReady {
                        why: "it holds no complete profile".into(),
                    });
                }
            }
        }
        if self.profile_status.is_none_or(|p| {
            p.status != ProfileState::Complete || p.profile_crc != self.plan.upload.crc()
        }) {
            b.push(ArmBlocker::SledNotReady {
                why: format!(
                    "its profile is not the planned one (CRC {:08x})",
                    self.plan.upload.crc()
                ),
            });
        }
        for (i, d) in self.plan.channels.daq.iter().enumerate() {
            match self.daq_beats[i] {
                None => b.push(ArmBlocker::NodeUnhealthy {
                    node: d.name.clone(),
                    why: "no heartbeat".into(),
                }),
                Some((_, beat)) => {
                    if beat.state != DaqState::Streaming {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!("it is {}, not streaming", beat.state),
                        });
                    }
                    if beat.faults != 0 {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!("faults: {}", daq_fault_text(beat.faults)),
                        });
                    }
                    let rate = f64::from(beat.sample_rate_hz);
                    if (rate - d.config_rate_hz).abs() > 0.005 * d.config_rate_hz {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!(
                                "it samples at {rate} Hz, the rig file says {} Hz",
                                d.config_rate_hz
                            ),
                        });
                    }
                    if usize::from(beat.inputs) < d.kind.inputs() {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!(
                                "it reports {} inputs, the database's {} has {}",
                                beat.inputs,
                                d.kind.dbc_name(),
                                d.kind.inputs()
                            ),
                        });
                    }
                }
            }
        }
        b
    }
}
