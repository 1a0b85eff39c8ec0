//! The lazy simulation of the wire: whoever touches the bus first runs the arbitration up
//! to now ([`Vbus::advance`], under the bus lock): the lowest identifier among the waiting
//! head frames wins, occupies the bus for its exact bit time and enters the ring; injected
//! loss and error frames; dead members released.

use std::sync::atomic::{Ordering, fence};

use sled_protocol::CanId;
use sled_protocol::bits::exact_bits;

use super::layout::{MemberSlot, unpack_frame};
use super::sys;
use super::{ACTIVE, FREE, GC_PERIOD_NS, Guard, RING, TX_QUEUE, Vbus};

impl Vbus {
    pub(super) fn rand_below_ppm(&self, p: u32) -> bool {
        if p == 0 {
            return false;
        }
        if p >= 1_000_000 {
            return true;
        }
        // xorshift64 under the bus lock (or per reader for rx loss).
        let h = self.header();
        let mut x = h.rng.load(Ordering::Relaxed);
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        h.rng.store(x, Ordering::Relaxed);
        (x % 1_000_000) < u64::from(p)
    }

    /// Releases members whose process died (shared buses only).
    pub(super) fn collect_dead(&self, now: u64, force: bool) {
        let Some(file) = &self.file else { return };
        let h = self.header();
        if !force && now.saturating_sub(h.last_gc_ns.load(Ordering::Relaxed)) < GC_PERIOD_NS {
            return;
        }
        h.last_gc_ns.store(now, Ordering::Relaxed);
        for (i, m) in self.shared().members.iter().enumerate() {
            if m.state.load(Ordering::Acquire) != ACTIVE {
                continue;
            }
            if let Ok(false) = sys::ofd_is_locked(file, i as u64) {
                self.release_slot(m);
            }
        }
    }

    pub(super) fn release_slot(&self, m: &MemberSlot) {
        let head = m.tx_head.load(Ordering::Relaxed);
        let tail = m.tx_tail.load(Ordering::Relaxed);
        self.header()
            .st_dropped
            .fetch_add(tail - head, Ordering::Relaxed);
        m.tx_head.store(tail, Ordering::Relaxed);
        m.state.store(FREE, Ordering::Release);
    }

    /// Runs the arbitration up to `now` (under the lock).
    pub(super) fn advance(&self, _g: &Guard<'_>, now: u64) {
        let sh = self.shared();
        let h = &sh.header;
        self.collect_dead(now, false);
        let cfg = self.config();
        let mut committed = false;
        loop {
            let bus_free = h.bus_free_ns.load(Ordering::Relaxed);
            let mut earliest = u64::MAX;
            for m in &sh.members {
                if m.state.load(Ordering::Acquire) != ACTIVE {
                    continue;
                }
                let head = m.tx_head.load(Ordering::Relaxed);
                if head == m.tx_tail.load(Ordering::Acquire) {
                    continue;
                }
                let e = &m.txq[(head % TX_QUEUE as u64) as usize];
                earliest = earliest.min(e.enq_ns.load(Ordering::Relaxed));
            }
            if earliest == u64::MAX {
                h.next_event_ns.store(u64::MAX, Ordering::Release);
                break;
            }
            let t0 = bus_free.max(earliest);
            if t0 > now {
                h.next_event_ns.store(t0, Ordering::Release);
                break;
            }
            // Arbitration among the frames waiting at t0.
            let mut best: Option<(u64, u64, usize)> = None;
            for (i, m) in sh.members.iter().enumerate() {
                if m.state.load(Ordering::Acquire) != ACTIVE {
                    continue;
                }
                let head = m.tx_head.load(Ordering::Relaxed);
                if head == m.tx_tail.load(Ordering::Acquire) {
                    continue;
                }
                let e = &m.txq[(head % TX_QUEUE as u64) as usize];
                let enq = e.enq_ns.load(Ordering::Relaxed);
                if enq > t0 {
                    continue;
                }
                let meta = e.meta.load(Ordering::Relaxed);
                let raw = (meta & 0x1FFF_FFFF) as u32;
                let id = if meta >> 29 & 1 == 1 {
                    CanId::Extended(raw)
                } else {
                    CanId::Standard(raw as u16)
                };
                let key = (id.arbitration_key(), enq, i);
                if best.is_none_or(|b| (key.0, key.1, key.2) < (b.0, b.1, b.2)) {
                    best = Some(key);
                }
            }
            let Some((_, _, winner)) = best else {
                // Unreachable: the earliest frame waits at t0.
                h.next_event_ns.store(u64::MAX, Ordering::Release);
                break;
            };
            let m = &sh.members[winner];
            let head = m.tx_head.load(Ordering::Relaxed);
            let e = &m.txq[(head % TX_QUEUE as u64) as usize];
            let meta = e.meta.load(Ordering::Relaxed);
            let mut words = [0u64; 8];
            for (w, a) in words.iter_mut().zip(&e.data) {
                *w = a.load(Ordering::Relaxed);
            }
            let tx_seq = e.tx_seq.load(Ordering::Relaxed);
            let Some(frame) = unpack_frame(meta, &words) else {
                // A corrupt entry cannot be sent; drop it.
                m.tx_head.store(head + 1, Ordering::Release);
                continue;
            };
            let dur = if cfg.nominal_bps == 0 {
                0
            } else {
                exact_bits(&frame).nanos(cfg.nominal_bps, cfg.data_bps.max(cfg.nominal_bps))
            };
            // Error frames need bit times: none on an unpaced bus.
            if cfg.nominal_bps > 0 && self.rand_below_ppm(h.error_ppm.load(Ordering::Relaxed)) {
                // Destroyed part-way by an error frame (6 + 8 delimiter bits
                // + intermission), then retried from the queue.
                let bit = if cfg.nominal_bps == 0 {
                    0
                } else {
                    1_000_000_000 / u64::from(cfg.nominal_bps)
                };
                let busy = dur / 2 + 17 * bit;
                h.bus_free_ns.store(t0 + busy, Ordering::Relaxed);
                h.st_errors.fetch_add(1, Ordering::Relaxed);
                h.st_busy_ns.fetch_add(busy, Ordering::Relaxed);
                continue;
            }
            let end = t0 + dur;
            if self.rand_below_ppm(h.loss_ppm.load(Ordering::Relaxed)) {
                m.tx_head.store(head + 1, Ordering::Release);
                h.bus_free_ns.store(end, Ordering::Relaxed);
                h.st_lost.fetch_add(1, Ordering::Relaxed);
                h.st_busy_ns.fetch_add(dur, Ordering::Relaxed);
                continue;
            }
            let seq = h.commit_seq.load(Ordering::Relaxed);
            let slot = &sh.ring[(seq % RING as u64) as usize];
            slot.stamp.store(0, Ordering::Relaxed);
            fence(Ordering::Release);
            slot.start_ns.store(t0, Ordering::Relaxed);
            slot.end_ns.store(end, Ordering::Relaxed);
            slot.meta.store(
                (meta & !(0xFF << 56)) | ((winner as u64) << 56),
                Ordering::Relaxed,
            );
            slot.tx_seq.store(tx_seq, Ordering::Relaxed);
            for (a, w) in slot.data.iter().zip(words) {
                a.store(w, Ordering::Relaxed);
            }
            slot.stamp.store(seq + 1, Ordering::Release);
            h.commit_seq.store(seq + 1, Ordering::Release);
            m.tx_head.store(head + 1, Ordering::Release);
            h.bus_free_ns.store(end, Ordering::Relaxed);
            h.st_frames.fetch_add(1, Ordering::Relaxed);
            h.st_busy_ns.fetch_add(dur, Ordering::Relaxed);
            committed = true;
        }
        if committed {
            self.ring_bell();
        }
    }
}
