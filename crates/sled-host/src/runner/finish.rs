//! After the shot: the engines stopped, the pulse judged, the peaks, the
//! summary and the metadata written, the record closed.

use super::*;

impl Shot<'_> {
    /// Stops the threads, does the post-shot work and closes the record.
    pub(super) fn finish(mut self, end: SeqEnd, obs: &mut dyn Observer) -> Result<ShotResult> {
        // Record a little more (the sled at rest), then stop the streams.
        let post = (self.opts.post_shot_s * 1e9) as u64;
        self.run_for(post, obs);
        for d in &self.plan.channels.daq {
            let m = HostStateRequest {
                target: d.kind.target(),
                request: StateRequestKind::Idle,
            };
            self.send_or_say("a DAQ node's stop request", &m, obs);
        }
        self.pump(obs);
        obs.post_start(5);
        obs.post_step(0, "stopping the threads");
        let Stopped {
            ctl: ctl_report,
            rx: rx_sum,
            sim: sim_sum,
            failures,
        } = self.engines.stop();
        self.notes.extend(failures);
        // The corridor is waited for only now, after the shot: it never
        // held up arming.
        self.take_corridor(true, obs);
        let corridor = match &self.corridor {
            CorridorSlot::Done(c) => c.as_ref(),
            _ => None,
        };

        let (outcome, safe_confirmation) = match (&end, self.sup.machine().state()) {
            (_, State::Aborted {
                reason, confirmation, ..
            }) => (
                Outcome::Aborted {
                    reason: reason.to_string(),
                },
                Some(match confirmation {
                    SafeConfirmation::Confirmed => "the sled confirmed Safe".to_string(),
                    SafeConfirmation::Unconfirmed => "NO confirmation from the sled, even after its watchdog time: check the rig by hand before touching it".to_string(),
                    _ => "the sled's confirmation was still pending".to_string(),
                }),
            ),
            (SeqEnd::Stopped(why), _) => (Outcome::Aborted { reason: why.clone() }, None),
            (SeqEnd::Final, State::Safe) => (Outcome::Completed, None),
            (SeqEnd::Final, s) => (
                Outcome::Aborted {
                    reason: format!("the shot ended in state {}", s.kind()),
                },
                None,
            ),
        };

        obs.post_step(1, "judging the measured pulse");
        let fired = self.sup.fired_at().is_some();
        let gaps = crate::gaps::gaps_meta(
            &self.plan.channels,
            &rx_sum.gaps,
            &self.plan.req.rig.acceptance,
        );
        let mut acceptance = if fired {
            match acceptance::judge(
                &self.plan.acceptance,
                &rx_sum.sled_accel,
                self.plan.period_ns as f64 * 1e-9,
            ) {
                Ok(v) => Some(v),
                Err(e) => {
                    self.notes
                        .push(format!("the pulse could not be judged: {e}"));
                    None
                }
            }
        } else {
            None
        };

        if let (Some(v), Some(why)) = (acceptance.as_mut(), gaps.invalid()) {
            v.mark_invalid(why);
        }
        obs.post_step(2, "peaks: measured, lockstep, predicted");
        let peaks = channel_peaks(self.plan, &rx_sum, &sim_sum, fired, corridor);
        let simulated: Vec<SimPeaks> = self
            .plan
            .prediction
            .peaks
            .iter()
            .map(|p| {
                let lock = sim_sum
                    .peaks
                    .iter()
                    .find(|(n, ..)| *n == p.name)
                    .map(|(_, _, v, t)| (*v, *t))
                    .filter(|_| fired);
                SimPeaks {
                    name: p.name.clone(),
                    unit: p.unit.clone(),
                    lockstep: lock.map(|l| l.0),
                    lockstep_time_s: lock.map(|l| l.1),
                    prediction: p.value,
                    prediction_time_s: p.time_s,
                }
            })
            .collect();
        if let Some(e) = &sim_sum.error {
            self.notes.push(e.clone());
        }

        obs.post_step(3, "writing the summary and metadata");
        let grant_text = ctl_report
            .as_ref()
            .map_or_else(String::new, |r| r.grant.to_string());
        let mut result = ShotResult {
            outcome,
            record: None,
            safe_confirmation,
            peaks,
            sled_peak_accel_g: rx_sum
                .sled_accel_peak
                .seen
                .then_some(rx_sum.sled_accel_peak.value),
            sled_peak_velocity_mps: rx_sum
                .sled_velocity_peak
                .seen
                .then_some(rx_sum.sled_velocity_peak.value),
            sled_peak_position_m: rx_sum
                .sled_position_peak
                .seen
                .then_some(rx_sum.sled_position_peak.value),
            simulated,
            corridor: corridor.map(Corridor::meta),
            acceptance,
            realtime: grant_text,
            loop_timing: ctl_report.as_ref().map(|r| r.timing),
            setpoint_latency: ctl_report.as_ref().map(|r| r.latency),
            allocations_on_control_thread: ctl_report
                .as_ref()
                .and_then(|r| r.allocations_after_start),
            preshot: self.sup.take_preshot(),
            missing_samples: Some(gaps),
            warnings: self
                .plan
                .warnings
                .iter()
                .cloned()
                .chain(self.notes.iter().cloned())
                .collect(),
            measured_sled: rx_sum.sled_accel.clone(),
            command_mps2: self.plan.command_mps2.clone(),
        };
        if let Some(rec) = self.rec.take() {
            write_end_metadata(&rec, &result, ctl_report.as_ref(), &rx_sum, &sim_sum)?;
            if let Some(g) = &result.missing_samples {
                rec.add_metadata_from(shot::META_GAPS, g)?;
            }
            rec.set_summary(&summary(&result, rx_sum.sled_accel_peak))?;
            obs.post_step(4, "closing the record");
            let outcome = match &result.outcome {
                Outcome::Completed => RecordOutcome::Completed,
                Outcome::Aborted { reason } => RecordOutcome::aborted(reason.clone()),
                Outcome::Declined => RecordOutcome::aborted("declined"),
            };
            let finished = rec.finish(outcome)?;
            if let Some(why) = &finished.fallback {
                result.warnings.push(format!(
                    "writing the record to its directory failed ({why}); the whole record was written to {} instead",
                    finished.path.display()
                ));
            }
            result.record = Some(finished.path);
        }
        obs.post_step(5, "done");
        obs.post_end();
        Ok(result)
    }
}
