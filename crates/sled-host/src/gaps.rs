//! Missing samples of one node's stream, counted as the blocks arrive: from
//! the node's sequence counter and from its own sample times (pure: no I/O,
//! no clock; the receive thread feeds it).
//!
//! A stream is a sequence of blocks: one `SLED_Motion` frame (one sample,
//! 16-bit counter, 32-bit µs node time) or one DAQ sample block (N sets,
//! 8-bit counter, node time of the first set in 24 bits). For each block:
//!
//! - the **counter** says how many blocks were skipped (× the block's sets);
//! - the **node time** says how many sample periods passed since the last
//!   block's first sample; more than the last block's sets (by half a period)
//!   means samples the node never sent or never took, even when the counter
//!   did not move (a node that skips a sampling tick without counting it —
//!   the mock rig's sled does exactly that when its loop wakes too late);
//! - the missing count of the block is the larger of the two (the counter's
//!   part under `missing_by_sequence`, the excess under `missing_by_time`);
//! - a block with the counter of the previous one is a **duplicate**: not
//!   counted, and the receive thread does not record it again;
//! - a block from the past whose counter was skipped earlier arrived
//!   **reordered**: it was not lost, its samples leave the missing count;
//!   any other block from the past is a stale duplicate;
//! - a node time that goes back by more than a block (and is not a reordered
//!   block) is a node **restart**: counter and clock start again; the
//!   samples lost across it are estimated from the host's receive times;
//! - a node time that jumps ahead by far more than the receive times show is
//!   a **clock jump**, not lost data (counted apart; the counter still
//!   counts).
//!
//! Node times are unwrapped near the receive-time step, so a 24-bit stamp
//! (16.7 s) survives a silence of several seconds.

use std::collections::VecDeque;

use sled_config::DataAcceptance;
use sled_protocol::seq::{SeqEvent, SeqTracker};
use sled_record::shot::{self as layout, ChannelGaps, GapsMeta, StreamGaps};

use crate::channels::ChannelMap;

/// How the counts were made, for the record.
pub const METHOD: &str = "counted by the host's receive thread per node stream: blocks skipped by the sequence counter (SLED_Motion 16 bit, DAQ blocks 8 bit) times their sets, or the node-time step beyond one block (whichever is larger); reordered blocks are not missing, duplicates are not recorded twice; a restart (node time going back) is estimated from receive times; recorder-queue drops are added; a channel has its node's count";

/// Skipped counter values remembered for reordered blocks (more than any
/// plausible reordering depth on one bus).
const SKIPPED_KEPT: usize = 64;
/// A node-time step this much beyond what the receive times allow is a clock
/// jump, µs (the receive thread may run late by up to this much).
const CLOCK_JUMP_SLACK_US: f64 = 50_000.0;
/// The largest step back in node time taken for a clock jump with the
/// counter going on, µs; beyond it the node restarted (its clock starts near
/// zero at boot), even if its first counter value happens to follow the last.
const MAX_BACK_JUMP_US: f64 = 1_000_000.0;
/// Blocks the latency floor must cover before a step below it is taken for
/// a clock jump; until then a doubtful step counts as missing samples (the
/// safe side: data called missing can fail a verdict, never pass one).
const FLOOR_MIN_BLOCKS: u64 = 32;

/// What a block was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block {
    /// New samples (record them).
    New,
    /// A block that was missing and came late (record it).
    Late,
    /// Already received (do not record it again).
    Duplicate,
}

#[derive(Debug, Clone, Copy)]
struct Last {
    seq: u64,
    stamp_us: u64,
    sets: u64,
    rx_ns: u64,
    /// The node time unwrapped since the stream (re)started, µs.
    node_us: f64,
}

/// The missing-sample counter of one node's stream.
#[derive(Debug, Clone)]
pub struct GapCounter {
    seq: SeqTracker,
    counter_modulus: u64,
    stamp_bits: u32,
    period_us: f64,
    last: Option<Last>,
    /// Counter values skipped and not seen since, with their sets.
    skipped: VecDeque<(u64, u64)>,
    /// The smallest receive time minus node time seen since the node's
    /// clock last started or jumped, µs: the stream's latency floor. A late
    /// receive only raises the difference; a node clock that jumps ahead
    /// drops it below the floor by the jump, and a node that skipped
    /// sampling ticks leaves it where it was (both times moved on).
    floor_offset_us: Option<f64>,
    /// Blocks the floor has been taken over: it is trusted only from
    /// [`FLOOR_MIN_BLOCKS`] on (one late block is not a floor).
    floor_blocks: u64,
    counts: StreamGaps,
}

impl GapCounter {
    /// A stream with a `counter_bits` counter, `stamp_bits` µs node times,
    /// sampled at `sample_rate_hz`.
    pub fn new(
        node: &str,
        class: &str,
        counter_bits: u32,
        stamp_bits: u32,
        sample_rate_hz: f64,
    ) -> Self {
        GapCounter {
            seq: SeqTracker::new(counter_bits),
            counter_modulus: 1u64 << counter_bits.clamp(1, 32),
            stamp_bits: stamp_bits.clamp(1, 63),
            period_us: 1e6 / sample_rate_hz,
            last: None,
            skipped: VecDeque::new(),
            floor_offset_us: None,
            floor_blocks: 0,
            counts: StreamGaps {
                node: node.to_string(),
                class: class.to_string(),
                sample_rate_hz,
                ..StreamGaps::default()
            },
        }
    }

    /// Takes a new sample rate (the node's heartbeat says it); ignored when
    /// not a positive finite number.
    pub fn set_rate(&mut self, sample_rate_hz: f64) {
        if sample_rate_hz.is_finite() && sample_rate_hz > 0.0 {
            self.period_us = 1e6 / sample_rate_hz;
            self.counts.sample_rate_hz = sample_rate_hz;
        }
    }

    /// Starts counting afresh (the recorded span begins).
    pub fn restart_count(&mut self) {
        *self = GapCounter::new(
            &self.counts.node,
            &self.counts.class,
            self.counter_modulus.trailing_zeros(),
            self.stamp_bits,
            self.counts.sample_rate_hz,
        );
    }

    /// `sets` samples recorded were lost to a full recorder queue.
    pub fn recorder_dropped(&mut self, sets: u64) {
        self.counts.dropped_by_recorder += sets;
    }

    pub fn counts(&self) -> &StreamGaps {
        &self.counts
    }

    /// Takes one block: counter `seq`, node time `stamp_us` of its first
    /// sample (low `stamp_bits` bits), `sets` samples, received at host time
    /// `rx_ns`.
    pub fn observe(&mut self, seq: u64, stamp_us: u64, sets: u64, rx_ns: u64) -> Block {
        let seq = seq % self.counter_modulus;
        let stamp_us = stamp_us & ((1u64 << self.stamp_bits) - 1);
        let Some(last) = self.last else {
            self.seq.observe(seq);
            return self.accept(seq, stamp_us, sets, rx_ns, stamp_us as f64);
        };
        let rx_step_us = rx_ns.saturating_sub(last.rx_ns) as f64 / 1e3;
        let dt_us = self.unwrap_step(stamp_us, last.stamp_us, rx_step_us);
        let behind = (last.seq + self.counter_modulus - seq) % self.counter_modulus;
        let reorder_fits = behind > 0
            && behind < self.counter_modulus / 2
            && (dt_us + (behind * sets) as f64 * self.period_us).abs()
                <= sets as f64 * self.period_us;
        let contiguous = seq == (last.seq + 1) % self.counter_modulus;
        if dt_us < -(sets as f64 + 0.5) * self.period_us
            && !reorder_fits
            && contiguous
            && rx_step_us < CLOCK_JUMP_SLACK_US
            && dt_us > -MAX_BACK_JUMP_US
        {
            // The counter goes on and the frames keep their pace: the
            // node's clock went back, the node did not restart.
            self.counts.clock_jumps += 1;
            self.seq.observe(seq);
            // The floor moves with the clock (by the jump, here negative).
            let jump_us = dt_us - last.sets as f64 * self.period_us;
            self.floor_offset_us = self.floor_offset_us.map(|f| f - jump_us);
            return self.accept(seq, stamp_us, sets, rx_ns, last.node_us + dt_us);
        }
        if dt_us < -(sets as f64 + 0.5) * self.period_us && !reorder_fits {
            // The node started again: its counter and clock reset.
            self.counts.restarts += 1;
            let periods = (rx_step_us / self.period_us).round() as i64;
            self.counts.missing_at_restart += (periods - last.sets as i64).max(0) as u64;
            self.seq.reset();
            self.skipped.clear();
            self.seq.observe(seq);
            self.floor_offset_us = None;
            self.floor_blocks = 0;
            return self.accept(seq, stamp_us, sets, rx_ns, stamp_us as f64);
        }
        // The counter looks back (or repeats) but node time went on by more
        // than a block: a gap of half the counter's range or more (129 to
        // 256 DAQ blocks, about 90-180 ms of a 10 kHz node) wrapped the
        // counter. New data, and the gap is counted by node time; taken for
        // a duplicate, it would be dropped and its hole not counted.
        let wrapped = dt_us > (last.sets as f64 + 0.5) * self.period_us
            && dt_us <= rx_step_us + CLOCK_JUMP_SLACK_US
            && !self.skipped.iter().any(|(s, _)| *s == seq);
        let looks_back = (seq + self.counter_modulus - last.seq) % self.counter_modulus
            > self.counter_modulus / 2;
        if wrapped && (looks_back || seq == last.seq) {
            let periods = (dt_us / self.period_us).round() as u64;
            self.counts.missing_by_time += periods.saturating_sub(last.sets);
            self.seq.reset();
            self.seq.observe(seq);
            self.skipped.clear();
            return self.accept(seq, stamp_us, sets, rx_ns, last.node_us + dt_us);
        }
        match self.seq.observe(seq) {
            SeqEvent::Repeat => {
                self.counts.duplicates += 1;
                Block::Duplicate
            }
            SeqEvent::Old => {
                if let Some(i) = self.skipped.iter().position(|(s, _)| *s == seq) {
                    let (_, n) = self.skipped.remove(i).unwrap_or((seq, sets));
                    self.counts.missing_by_sequence =
                        self.counts.missing_by_sequence.saturating_sub(n);
                    self.counts.received += sets;
                    self.counts.reordered += 1;
                    Block::Late
                } else {
                    self.counts.duplicates += 1;
                    Block::Duplicate
                }
            }
            event => {
                let lost_blocks = match event {
                    SeqEvent::Gap { lost } => lost,
                    _ => 0,
                };
                for k in 1..=lost_blocks.min(SKIPPED_KEPT as u64) {
                    let skipped = (seq + self.counter_modulus - k) % self.counter_modulus;
                    if self.skipped.len() == SKIPPED_KEPT {
                        self.skipped.pop_front();
                    }
                    self.skipped.push_back((skipped, sets));
                }
                let by_seq = lost_blocks * sets;
                let mut by_time = 0u64;
                let block_us = last.sets as f64 * self.period_us;
                if dt_us > block_us + 0.5 * self.period_us {
                    let beyond_us = dt_us - block_us;
                    let offset_us = rx_ns as f64 / 1e3 - (last.node_us + dt_us);
                    let below_floor = lost_blocks == 0
                        && self.floor_blocks >= FLOOR_MIN_BLOCKS
                        && self
                            .floor_offset_us
                            .is_some_and(|floor| offset_us < floor - 0.5 * beyond_us);
                    if below_floor || dt_us > rx_step_us + CLOCK_JUMP_SLACK_US {
                        self.counts.clock_jumps += 1;
                        // The floor moves with the clock, by the jump.
                        self.floor_offset_us = self.floor_offset_us.map(|f| f - beyond_us);
                    } else {
                        let periods = (dt_us / self.period_us).round() as u64;
                        by_time = periods.saturating_sub(last.sets);
                    }
                }
                self.counts.missing_by_sequence += by_seq;
                self.counts.missing_by_time += by_time.saturating_sub(by_seq);
                self.accept(seq, stamp_us, sets, rx_ns, last.node_us + dt_us)
            }
        }
    }

    fn accept(&mut self, seq: u64, stamp_us: u64, sets: u64, rx_ns: u64, node_us: f64) -> Block {
        self.counts.received += sets;
        let offset_us = rx_ns as f64 / 1e3 - node_us;
        self.floor_offset_us = Some(self.floor_offset_us.map_or(offset_us, |f| f.min(offset_us)));
        self.floor_blocks += 1;
        self.last = Some(Last {
            seq,
            stamp_us,
            sets,
            rx_ns,
            node_us,
        });
        Block::New
    }

    /// The node-time step from `from` to `to` (both wrapped to the stamp's
    /// bits), µs, taken as the candidate nearest the receive-time step.
    fn unwrap_step(&self, to: u64, from: u64, rx_step_us: f64) -> f64 {
        let m = 1u64 << self.stamp_bits;
        let raw = ((to + m - from) % m) as f64;
        let m = m as f64;
        let k = ((rx_step_us - raw) / m).round();
        raw + k * m
    }
}

/// The record's [`GapsMeta`]: every stream's counts (`streams` as the
/// receive thread keeps them: the sled, then `map.daq`) and every recorded
/// channel's against its class's limit.
pub fn gaps_meta(map: &ChannelMap, streams: &[StreamGaps], limits: &DataAcceptance) -> GapsMeta {
    let channel = |name: &str, s: &StreamGaps| ChannelGaps {
        channel: name.to_string(),
        node: s.node.clone(),
        class: s.class.clone(),
        missing_samples: s.missing(),
        expected_samples: s.expected(),
        limit_pct: limits.max_missing_pct(&s.class),
    };
    let mut channels = Vec::new();
    if let Some(sled) = streams.first() {
        // The sled group always records these three (sled_record::shot).
        for name in [
            layout::SLED_ACCEL,
            layout::SLED_VELOCITY,
            layout::SLED_POSITION,
        ] {
            channels.push(channel(name, sled));
        }
    }
    for c in &map.channels {
        if let Some(s) = streams.get(1 + c.node) {
            channels.push(channel(c.name(), s));
        }
    }
    GapsMeta {
        method: METHOD.to_string(),
        streams: streams.to_vec(),
        channels,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A DAQ stream like the dummy node: 8-bit counter, 24-bit stamps, 7 sets
    /// per block at 10 kHz (700 µs per block).
    fn dummy() -> GapCounter {
        GapCounter::new("dummy_daq", "dummy", 8, 24, 10_000.0)
    }

    /// Block `i` of a stream that started at node time `t0_us`, received
    /// `lag_us` after it was complete.
    fn block(i: u64, t0_us: u64, lag_us: u64) -> (u64, u64, u64, u64) {
        let stamp = t0_us + i * 700;
        (i % 256, stamp, 7, (stamp + 700 + lag_us) * 1000)
    }

    fn feed(c: &mut GapCounter, blocks: &[(u64, u64, u64, u64)]) -> Vec<Block> {
        blocks
            .iter()
            .map(|&(s, t, n, rx)| c.observe(s, t, n, rx))
            .collect()
    }

    #[test]
    fn a_complete_stream_misses_nothing_across_counter_and_stamp_wraps() {
        let mut c = dummy();
        // 30 000 blocks: the 8-bit counter wraps 117 times, the 24-bit stamp once (21 s).
        let blocks: Vec<_> = (0..30_000).map(|i| block(i, 16_000_000, 150)).collect();
        assert!(feed(&mut c, &blocks).iter().all(|b| *b == Block::New));
        let g = c.counts();
        assert_eq!(
            (g.received, g.missing(), g.expected()),
            (210_000, 0, 210_000)
        );
        assert_eq!(
            (g.duplicates, g.reordered, g.restarts, g.clock_jumps),
            (0, 0, 0, 0)
        );
    }

    #[test]
    fn dropped_blocks_are_counted_by_the_counter() {
        let mut c = dummy();
        let blocks: Vec<_> = (0..100)
            .filter(|i| ![10, 11, 50].contains(i))
            .map(|i| block(i, 0, 100))
            .collect();
        feed(&mut c, &blocks);
        let g = c.counts();
        assert_eq!(g.missing_by_sequence, 3 * 7);
        assert_eq!(g.missing_by_time, 0, "the time gap agrees with the counter");
        assert_eq!(g.received, 97 * 7);
        assert_eq!(g.expected(), 700);
    }

    #[test]
    fn a_lost_run_longer_than_the_counter_is_counted_by_node_time() {
        // 300 blocks lost: the 8-bit counter says 300 − 256 = 44.
        let mut c = dummy();
        let mut blocks: Vec<_> = (0..10).map(|i| block(i, 0, 100)).collect();
        blocks.extend((310..320).map(|i| block(i, 0, 100)));
        feed(&mut c, &blocks);
        let g = c.counts();
        assert_eq!(g.missing_by_sequence, 44 * 7);
        assert_eq!(g.missing(), 300 * 7);
    }

    #[test]
    fn duplicated_blocks_are_not_counted_twice_and_are_not_recorded_again() {
        let mut c = dummy();
        let mut blocks: Vec<_> = (0..20).map(|i| block(i, 0, 100)).collect();
        let dup = blocks[5];
        blocks.insert(6, dup);
        let stale = blocks[2];
        blocks.insert(15, stale);
        let got = feed(&mut c, &blocks);
        assert_eq!(got[6], Block::Duplicate);
        assert_eq!(got[15], Block::Duplicate);
        let g = c.counts();
        assert_eq!((g.received, g.missing(), g.duplicates), (140, 0, 2));
    }

    #[test]
    fn reordered_blocks_are_late_not_lost() {
        let mut c = dummy();
        let mut blocks: Vec<_> = (0..20).map(|i| block(i, 0, 100)).collect();
        blocks.swap(7, 8);
        blocks.swap(12, 14);
        let got = feed(&mut c, &blocks);
        assert_eq!(got[8], Block::Late);
        assert_eq!(got[14], Block::Late);
        let g = c.counts();
        assert_eq!(
            (g.received, g.missing(), g.reordered, g.restarts),
            (140, 0, 3, 0)
        );
        // Block 13 (skipped at 14, then received) counts as reordered too.
    }

    #[test]
    fn a_node_reboot_resets_counter_and_clock_and_the_silence_is_missing() {
        let mut c = dummy();
        // 50 blocks from node time 5 s; the node reboots, silent for 0.35 s (500 blocks
        // of time), and starts again at counter 0, node time 1000 µs.
        let mut blocks: Vec<_> = (0..50).map(|i| block(i, 5_000_000, 100)).collect();
        let last_rx = blocks[49].3;
        for i in 0..50u64 {
            let stamp = 1000 + i * 700;
            blocks.push((i, stamp, 7, last_rx + (500 + i) * 700_000));
        }
        let got = feed(&mut c, &blocks);
        assert!(got.iter().all(|b| *b == Block::New));
        let g = c.counts();
        assert_eq!(g.restarts, 1);
        // 500 block periods passed between the last block before and the first after.
        assert_eq!(g.missing_at_restart, 499 * 7);
        assert_eq!((g.missing_by_sequence, g.missing_by_time), (0, 0));
        assert_eq!(g.received, 700);
    }

    #[test]
    fn a_sled_that_skips_ticks_without_counting_them_misses_samples_by_time() {
        // SLED_Motion: 16-bit counter, 32-bit µs, one sample per frame at 1 kHz; the node
        // skips ticks 100..=139 (a late loop) but its counter runs on.
        let mut c = GapCounter::new("sled", "sled", 16, 32, 1000.0);
        let mut k = 0u64;
        for tick in 0..1000u64 {
            if (100..140).contains(&tick) {
                continue;
            }
            let stamp = 2_000_000 + tick * 1000;
            c.observe(k, stamp, 1, stamp * 1000 + 300_000);
            k += 1;
        }
        let g = c.counts();
        assert_eq!((g.missing_by_sequence, g.missing_by_time), (0, 40));
        assert_eq!(g.expected(), 1000);
    }

    #[test]
    fn a_small_clock_jump_is_told_from_skipped_ticks_by_the_receive_times() {
        // 7 sets per block at 10 kHz; receive times jitter by up to 3 ms
        // (late, never early) around a 2 ms latency floor.
        let jitter_us = |k: u64| [0, 3000, 200, 0, 1500, 0, 2900][k as usize % 7];
        let block_us = 700u64;
        // The node's clock jumps 5 ms ahead at block 100: no loss.
        let mut c = GapCounter::new("dummy_daq", "dummy", 8, 24, 10_000.0);
        for k in 0..300u64 {
            let real_us = 1_000_000 + k * block_us;
            let stamp = real_us + if k >= 100 { 5_000 } else { 0 };
            c.observe(k, stamp, 7, (real_us + 2_000 + jitter_us(k)) * 1000);
        }
        let g = c.counts();
        assert_eq!((g.missing(), g.clock_jumps), (0, 1), "{g:?}");
        // The node skips 50 sampling ticks at block 100 without counting
        // them: both its clock and the frames move on, 50 samples missing.
        let mut c = GapCounter::new("dummy_daq", "dummy", 8, 24, 10_000.0);
        for k in 0..300u64 {
            let real_us = 1_000_000 + k * block_us + if k >= 100 { 5_000 } else { 0 };
            c.observe(k, real_us, 7, (real_us + 2_000 + jitter_us(k)) * 1000);
        }
        let g = c.counts();
        assert_eq!((g.missing(), g.clock_jumps), (50, 0), "{g:?}");
        // The clock goes 5 ms back, the counter goes on: a jump, not a restart.
        let mut c = GapCounter::new("dummy_daq", "dummy", 8, 24, 10_000.0);
        for k in 0..300u64 {
            let real_us = 1_000_000 + k * block_us;
            let stamp = real_us - if k >= 100 { 5_000 } else { 0 };
            c.observe(k, stamp, 7, (real_us + 2_000 + jitter_us(k)) * 1000);
        }
        let g = c.counts();
        assert_eq!((g.missing(), g.clock_jumps, g.restarts), (0, 1, 0), "{g:?}");
    }

    /// A gap of 200 DAQ blocks wraps the 8-bit counter past half its range:
    /// the next block looks older than the last by the counter, but it is
    /// new data, and the 1400 samples between are missing (found in review:
    /// it was dropped as a duplicate and the hole not counted).
    #[test]
    fn a_gap_past_half_the_counter_is_new_data_and_counted_by_node_time() {
        let mut c = GapCounter::new("dummy_daq", "dummy", 8, 24, 10_000.0);
        let mut recorded = 0;
        for k in (0..100u64).chain(300..400) {
            let real_us = 1_000_000 + k * 700;
            if c.observe(k % 256, real_us, 7, (real_us + 1_000) * 1000) == Block::New {
                recorded += 1;
            }
        }
        let g = c.counts();
        assert_eq!(recorded, 200, "{g:?}");
        assert_eq!(
            (g.missing(), g.duplicates, g.clock_jumps),
            (1400, 0, 0),
            "{g:?}"
        );
        // Exactly 256 blocks lost: the counter repeats, node time does not.
        let mut c = GapCounter::new("dummy_daq", "dummy", 8, 24, 10_000.0);
        for k in (0..50u64).chain(306..350) {
            let real_us = 1_000_000 + k * 700;
            c.observe(k % 256, real_us, 7, (real_us + 1_000) * 1000);
        }
        let g = c.counts();
        assert_eq!((g.missing(), g.duplicates), (256 * 7, 0), "{g:?}");
    }

    /// A floor taken over too few blocks (one of them late) is not trusted:
    /// skipped ticks right after the count starts are missing samples, not
    /// a clock jump (found in review: the floor hid real loss).
    #[test]
    fn skipped_ticks_soon_after_the_count_starts_are_missing_not_a_jump() {
        let mut c = GapCounter::new("dummy_daq", "dummy", 8, 24, 10_000.0);
        for k in 0..40u64 {
            // Block 0 arrives 2 ms late; the node skips 20 ticks before block 1.
            let real_us = 1_000_000 + k * 700 + if k >= 1 { 2_000 } else { 0 };
            let late_us = if k == 0 { 2_000 } else { 0 };
            c.observe(k, real_us, 7, (real_us + 1_000 + late_us) * 1000);
        }
        let g = c.counts();
        assert_eq!((g.missing(), g.clock_jumps), (20, 0), "{g:?}");
    }

    #[test]
    fn a_node_clock_jump_is_not_lost_data() {
        let mut c = GapCounter::new("sled", "sled", 16, 32, 1000.0);
        for k in 0..200u64 {
            // Node time jumps by 2 s at frame 100; the frames keep coming every ms.
            let stamp = 1_000_000 + k * 1000 + if k >= 100 { 2_000_000 } else { 0 };
            c.observe(k, stamp, 1, (1_000_000 + k * 1000) * 1000);
        }
        let g = c.counts();
        assert_eq!((g.missing(), g.clock_jumps, g.restarts), (0, 1, 0));
    }

    #[test]
    fn jittered_node_stamps_within_half_a_period_are_not_gaps() {
        let mut c = GapCounter::new("sled", "sled", 16, 32, 1000.0);
        for k in 0..500u64 {
            let jitter = [0, 300, 0, 400, 100][k as usize % 5];
            let stamp = k * 1000 + jitter;
            c.observe(k, stamp, 1, stamp * 1000 + 5_000_000);
        }
        assert_eq!(c.counts().missing(), 0);
    }

    #[test]
    fn recorder_drops_and_a_fresh_count() {
        let mut c = dummy();
        feed(&mut c, &[block(0, 0, 0), block(5, 0, 0)]);
        c.recorder_dropped(7);
        assert_eq!(c.counts().missing(), 4 * 7 + 7);
        c.restart_count();
        assert_eq!(c.counts().missing(), 0);
        assert_eq!(c.counts().node, "dummy_daq");
        assert_eq!(c.observe(6, 6 * 700, 7, 0), Block::New);
    }

    #[test]
    fn the_record_meta_names_every_channel_and_judges_it_by_its_class() {
        let rig = sled_config::builtin::mock_rig().unwrap();
        let map = ChannelMap::new(&rig, "mock.toml").unwrap();
        let mut sled = GapCounter::new("sled", "sled", 16, 32, 1000.0);
        for k in 0..1000u64 {
            if k != 500 {
                sled.observe(k, k * 1000, 1, k * 1_000_000);
            }
        }
        let mut streams = vec![sled.counts().clone()];
        for d in &map.daq {
            let mut g = GapCounter::new(&d.name, d.kind.class(), 8, 24, d.config_rate_hz);
            let sets = d.kind.sets() as u64;
            let span_us = sets * 1_000_000 / d.config_rate_hz as u64;
            // The dummy node loses one block of 100 (1 %), the seat node none.
            let lose = if d.kind == crate::channels::DaqKind::Dummy {
                50
            } else {
                1000
            };
            for k in (0..100u64).filter(|k| *k != lose) {
                g.observe(k, k * span_us, sets, (k + 1) * span_us * 1000);
            }
            streams.push(g.counts().clone());
        }
        let limits = DataAcceptance {
            max_missing_sled_pct: 0.1,
            max_missing_seat_pct: 0.1,
            max_missing_dummy_pct: 5.0,
        };
        let meta = gaps_meta(&map, &streams, &limits);
        assert_eq!(meta.channels.len(), 3 + map.channels.len());
        let accel = meta.channel(layout::SLED_ACCEL).unwrap();
        // 1 of 1000: exactly the limit, not over it.
        assert_eq!((accel.missing_samples, accel.expected_samples), (1, 1000));
        assert!(!accel.over_limit());
        assert!(meta.invalid().is_none());
        let dummy = meta.channels.iter().find(|c| c.class == "dummy").unwrap();
        assert!(dummy.missing_samples > 0 && dummy.limit_pct == 5.0);
        let strict = DataAcceptance {
            max_missing_dummy_pct: 0.1,
            ..limits
        };
        let meta = gaps_meta(&map, &streams, &strict);
        let why = meta.invalid().unwrap();
        assert!(why.starts_with("invalid: "), "{why}");
        assert!(
            why.contains(&format!("samples missing on {}", dummy.channel)),
            "{why}"
        );
        assert!(!why.contains("sled_accel"), "{why}");
    }
}
