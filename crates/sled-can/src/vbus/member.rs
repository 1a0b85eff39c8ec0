//! One member of a virtual bus ([`Member`], the [`Transport`] handle): joining, sending into
//! its transmit queue, reading the ring with its own cursor (filters, receive loss and
//! delay, overruns), bus-off, flush, and leaving.

use std::fs::{File, OpenOptions as FsOpen};
use std::sync::atomic::{Ordering, fence};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use sled_protocol::Frame;

use super::layout::{MemberSlot, frame_words, pack_meta, ppm, sender_of, unpack_frame};
use super::sys;
use super::{ACTIVE, FREE, MAX_MEMBERS, MemberFaults, RING, TX_QUEUE, Vbus};
use crate::clock::Timestamp;
use crate::transport::{
    Counters, Error, Filter, OpenOptions, Received, TimestampSource, Transport, TransportStats,
};

impl Vbus {
    /// Joins the bus as a new member.
    pub fn join(self: &Arc<Self>, opts: OpenOptions) -> Result<Member, Error> {
        let g = self.lock()?;
        let now = self.now();
        self.collect_dead(now, true);
        let sh = self.shared();
        for (i, m) in sh.members.iter().enumerate() {
            if m.state.load(Ordering::Acquire) != FREE {
                continue;
            }
            let lock_file = match (&self.path, &self.file) {
                (Some(path), Some(_)) => {
                    let f = FsOpen::new()
                        .read(true)
                        .write(true)
                        .open(path)
                        .map_err(|e| self.io_err("open the bus file", e))?;
                    if !sys::ofd_try_lock(&f, i as u64)
                        .map_err(|e| self.io_err("lock a member slot", e))?
                    {
                        continue; // its owner is alive but not registered yet
                    }
                    Some(f)
                }
                _ => None,
            };
            let tail = m.tx_tail.load(Ordering::Relaxed);
            m.tx_head.store(tail, Ordering::Relaxed);
            m.bus_off_from_ns.store(0, Ordering::Relaxed);
            m.bus_off_until_ns.store(0, Ordering::Relaxed);
            m.tx_loss_ppm.store(0, Ordering::Relaxed);
            m.rx_loss_ppm.store(0, Ordering::Relaxed);
            m.rx_delay_ns.store(0, Ordering::Relaxed);
            m.pid.store(sys::pid(), Ordering::Relaxed);
            let generation = m.generation.fetch_add(1, Ordering::Relaxed) + 1;
            let seen_bus_off = m.bus_off_events.load(Ordering::Relaxed);
            m.state.store(ACTIVE, Ordering::Release);
            let cursor = sh.header.commit_seq.load(Ordering::Acquire);
            drop(g);
            return Ok(Member {
                bus: Arc::clone(self),
                index: i,
                generation,
                _lock_file: lock_file,
                opts,
                rx: Mutex::new(RxState {
                    cursor,
                    filters: Vec::new(),
                    rng: 0x9E37_79B9_7F4A_7C15 ^ ((i as u64 + 1) << 32) ^ now,
                    seen_bus_off,
                }),
                counters: Counters::default(),
            });
        }
        Err(self.vb_err(format!("all {MAX_MEMBERS} member slots are taken")))
    }
}

#[derive(Debug)]
struct RxState {
    cursor: u64,
    filters: Vec<Filter>,
    rng: u64,
    seen_bus_off: u64,
}

enum Poll {
    Frame(Received),
    /// Nothing to deliver before this time (ns; `u64::MAX`: nothing known).
    Wait(u64),
}

/// One member of a virtual bus: the [`Transport`] handle.
pub struct Member {
    bus: Arc<Vbus>,
    index: usize,
    generation: u64,
    _lock_file: Option<File>,
    opts: OpenOptions,
    rx: Mutex<RxState>,
    counters: Counters,
}

impl std::fmt::Debug for Member {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Member")
            .field("bus", &self.bus.name)
            .field("index", &self.index)
            .finish()
    }
}

impl Member {
    fn slot(&self) -> &MemberSlot {
        &self.bus.shared().members[self.index]
    }

    /// The member's slot number on the bus.
    pub fn index(&self) -> usize {
        self.index
    }

    pub fn bus(&self) -> &Arc<Vbus> {
        &self.bus
    }

    /// Sets this member's faults.
    pub fn set_faults(&self, f: MemberFaults) {
        let s = self.slot();
        s.tx_loss_ppm.store(ppm(f.tx_loss), Ordering::Relaxed);
        s.rx_loss_ppm.store(ppm(f.rx_loss), Ordering::Relaxed);
        s.rx_delay_ns.store(
            f.rx_delay.as_nanos().min(u128::from(u64::MAX)) as u64,
            Ordering::Relaxed,
        );
    }

    /// Puts this member bus-off for `duration` (`None`: until `recover`).
    pub fn bus_off(&self, duration: Option<Duration>) -> Result<(), Error> {
        self.bus.set_bus_off(self.index, duration)
    }

    /// Ends a bus-off now.
    pub fn recover(&self) {
        self.slot()
            .bus_off_until_ns
            .store(self.bus.now(), Ordering::Relaxed);
    }

    fn is_bus_off(&self, now: u64) -> bool {
        let s = self.slot();
        now >= s.bus_off_from_ns.load(Ordering::Relaxed)
            && now < s.bus_off_until_ns.load(Ordering::Relaxed)
    }

    fn still_member(&self) -> Result<(), Error> {
        let s = self.slot();
        if s.state.load(Ordering::Acquire) != ACTIVE
            || s.generation.load(Ordering::Relaxed) != self.generation
        {
            return Err(self
                .bus
                .vb_err("this member was removed from the bus (its process was taken for dead)"));
        }
        Ok(())
    }

    fn poll(&self, rx: &mut RxState) -> Result<Poll, Error> {
        let sh = self.bus.shared();
        let h = &sh.header;
        let me = self.slot();
        loop {
            let now = self.bus.now();
            let committed = h.commit_seq.load(Ordering::Acquire);
            if rx.cursor >= committed {
                let next = h.next_event_ns.load(Ordering::Acquire);
                if next <= now {
                    let g = self.bus.lock()?;
                    self.bus.advance(&g, self.bus.now());
                    continue;
                }
                return Ok(Poll::Wait(next));
            }
            if committed - rx.cursor > RING as u64 {
                let skip = committed - RING as u64 - rx.cursor;
                self.counters.rx_overruns.fetch_add(skip, Ordering::Relaxed);
                rx.cursor += skip;
            }
            let slot = &sh.ring[(rx.cursor % RING as u64) as usize];
            let stamp = slot.stamp.load(Ordering::Acquire);
            let start = slot.start_ns.load(Ordering::Relaxed);
            let end = slot.end_ns.load(Ordering::Relaxed);
            let meta = slot.meta.load(Ordering::Relaxed);
            let mut words = [0u64; 8];
            for (w, a) in words.iter_mut().zip(&slot.data) {
                *w = a.load(Ordering::Relaxed);
            }
            fence(Ordering::Acquire);
            if stamp != rx.cursor + 1 || slot.stamp.load(Ordering::Relaxed) != stamp {
                // Overwritten under us: we are a full ring behind.
                self.counters.rx_overruns.fetch_add(1, Ordering::Relaxed);
                rx.cursor += 1;
                continue;
            }
            let visible = end.saturating_add(me.rx_delay_ns.load(Ordering::Relaxed));
            if visible > now {
                return Ok(Poll::Wait(visible));
            }
            let seq = rx.cursor;
            rx.cursor += 1;
            let own = sender_of(meta) == self.index;
            if own && !self.opts.receive_own {
                continue;
            }
            let off_from = me.bus_off_from_ns.load(Ordering::Relaxed);
            let off_until = me.bus_off_until_ns.load(Ordering::Relaxed);
            if start < off_until && end >= off_from {
                continue; // this controller was off the bus
            }
            let Some(frame) = unpack_frame(meta, &words) else {
                continue;
            };
            if !Filter::any_matches(&rx.filters, frame.id()) {
                continue;
            }
            let loss = me.rx_loss_ppm.load(Ordering::Relaxed);
            if loss > 0 {
                rx.rng ^= rx.rng << 13;
                rx.rng ^= rx.rng >> 7;
                rx.rng ^= rx.rng << 17;
                if rx.rng % 1_000_000 < u64::from(loss) {
                    Counters::inc(&self.counters.rx_dropped_injected);
                    continue;
                }
            }
            Counters::inc(&self.counters.rx_frames);
            return Ok(Poll::Frame(Received {
                frame,
                timestamp: Timestamp::from_nanos(visible),
                source: TimestampSource::Bus,
                own,
                bus_seq: Some(seq),
            }));
        }
    }

    /// Waits for the doorbell to change, at most `wait`.
    fn wait(&self, bell: u32, wait: Duration) {
        let h = self.bus.header();
        if wait.is_zero() {
            return;
        }
        sys::tight_timer_slack();
        sys::futex_wait(&h.doorbell, bell, wait);
    }
}

impl Transport for Member {
    fn name(&self) -> &str {
        &self.bus.name
    }

    fn send(&self, frame: &Frame) -> Result<(), Error> {
        self.still_member()?;
        let cfg = self.bus.config();
        if frame.is_fd() && !cfg.fd {
            return Err(Error::FrameTooLarge {
                bus: self.bus.name.clone(),
                len: frame.len(),
                mtu: 16,
            });
        }
        let s = self.slot();
        let g = self.bus.lock()?;
        let now = self.bus.now();
        if self.is_bus_off(now) {
            return Err(Error::BusOff {
                bus: self.bus.name.clone(),
            });
        }
        if self
            .bus
            .rand_below_ppm(s.tx_loss_ppm.load(Ordering::Relaxed))
        {
            Counters::inc(&self.counters.tx_dropped_injected);
            Counters::inc(&self.counters.tx_frames);
            return Ok(());
        }
        self.bus.advance(&g, now);
        let head = s.tx_head.load(Ordering::Acquire);
        let tail = s.tx_tail.load(Ordering::Relaxed);
        if tail - head >= TX_QUEUE as u64 {
            return Err(Error::TxQueueFull {
                bus: self.bus.name.clone(),
            });
        }
        let e = &s.txq[(tail % TX_QUEUE as u64) as usize];
        e.enq_ns.store(now, Ordering::Relaxed);
        e.tx_seq
            .store(s.tx_seq.fetch_add(1, Ordering::Relaxed), Ordering::Relaxed);
        e.meta
            .store(pack_meta(frame, self.index), Ordering::Relaxed);
        for (a, w) in e.data.iter().zip(frame_words(frame)) {
            a.store(w, Ordering::Relaxed);
        }
        s.tx_tail.store(tail + 1, Ordering::Release);
        let before = self.bus.header().next_event_ns.load(Ordering::Relaxed);
        self.bus.advance(&g, now);
        drop(g);
        if self.bus.header().next_event_ns.load(Ordering::Relaxed) < before {
            self.bus.ring_bell();
        }
        Counters::inc(&self.counters.tx_frames);
        Ok(())
    }

    fn recv_timeout(&self, timeout: Duration) -> Result<Option<Received>, Error> {
        let start = Instant::now();
        let mut rx = self.rx.lock().unwrap_or_else(|p| p.into_inner());
        let s = self.slot();
        loop {
            let events = s.bus_off_events.load(Ordering::Relaxed);
            if events != rx.seen_bus_off {
                rx.seen_bus_off = events;
                Counters::inc(&self.counters.bus_off_events);
                return Err(Error::BusOff {
                    bus: self.bus.name.clone(),
                });
            }
            let h = self.bus.header();
            h.waiters.fetch_add(1, Ordering::SeqCst);
            let bell = h.doorbell.load(Ordering::SeqCst);
            let polled = self.poll(&mut rx);
            let wake_at = match polled {
                Ok(Poll::Frame(r)) => {
                    h.waiters.fetch_sub(1, Ordering::SeqCst);
                    return Ok(Some(r));
                }
                Ok(Poll::Wait(t)) => t,
                Err(e) => {
                    h.waiters.fetch_sub(1, Ordering::SeqCst);
                    return Err(e);
                }
            };
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                h.waiters.fetch_sub(1, Ordering::SeqCst);
                return Ok(None);
            }
            let mut wait = timeout - elapsed;
            if self.bus.clock.is_real_time() {
                let now = self.bus.now();
                if wake_at != u64::MAX {
                    wait = wait.min(Duration::from_nanos(wake_at.saturating_sub(now)));
                }
            } else {
                // Simulated time moves on its own: look again soon.
                wait = wait.min(Duration::from_millis(1));
            }
            self.wait(bell, wait);
            h.waiters.fetch_sub(1, Ordering::SeqCst);
        }
    }

    fn set_filters(&self, filters: &[Filter]) -> Result<(), Error> {
        self.rx.lock().unwrap_or_else(|p| p.into_inner()).filters = filters.to_vec();
        Ok(())
    }

    fn fd_capable(&self) -> bool {
        self.bus.config().fd
    }

    fn flush(&self, timeout: Duration) -> Result<(), Error> {
        let start = Instant::now();
        let s = self.slot();
        loop {
            let h = self.bus.header();
            h.waiters.fetch_add(1, Ordering::SeqCst);
            let bell = h.doorbell.load(Ordering::SeqCst);
            let pending = {
                let g = self.bus.lock()?;
                self.bus.advance(&g, self.bus.now());
                s.tx_tail.load(Ordering::Relaxed) - s.tx_head.load(Ordering::Relaxed)
            };
            if pending == 0 || start.elapsed() >= timeout {
                h.waiters.fetch_sub(1, Ordering::SeqCst);
                return if pending == 0 {
                    Ok(())
                } else {
                    Err(self
                        .bus
                        .vb_err(format!("{pending} frames still queued after {timeout:?}")))
                };
            }
            let next = h.next_event_ns.load(Ordering::Relaxed);
            let mut wait = timeout.saturating_sub(start.elapsed());
            if next != u64::MAX && self.bus.clock.is_real_time() {
                wait = wait.min(Duration::from_nanos(next.saturating_sub(self.bus.now())));
            } else {
                wait = wait.min(Duration::from_millis(1));
            }
            self.wait(bell, wait.max(Duration::from_micros(1)));
            h.waiters.fetch_sub(1, Ordering::SeqCst);
        }
    }

    fn stats(&self) -> TransportStats {
        self.counters.snapshot()
    }
}

impl Drop for Member {
    fn drop(&mut self) {
        if self.still_member().is_err() {
            return;
        }
        // Let queued frames go out (briefly), then leave.
        let _ = self.flush(Duration::from_millis(100));
        if let Ok(_g) = self.bus.lock() {
            self.bus.release_slot(self.slot());
        }
    }
}
