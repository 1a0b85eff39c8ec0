//! The userspace virtual CAN bus (`vbus:NAME`): vcan semantics without the
//! kernel, across processes, without privileges.
//!
//! Design (docs/architecture.md, "The virtual bus"):
//! - **One shared file** `/dev/shm/sledctl-vbus-NAME` (or
//!   `$SLEDCTL_VBUS_DIR`) holds the bus: a header, 32 member slots, each
//!   with a 64-frame transmit queue, and a ring of the last 16384 frames
//!   on the wire.
//! - **Arbitration like CAN**: a sent frame waits in its member's queue.
//!   Whenever the bus is idle, the head frames of all queues that were
//!   waiting compete and the lowest identifier wins (FIFO within a member,
//!   like a SocketCAN interface queue). The winner occupies the bus for its
//!   exact bit time (stuff bits computed on its real bits) at the nominal
//!   and data bit rates; so bus load is real, a saturated bus fills the
//!   queues (`TxQueueFull`), and a high-priority frame waits for at most the
//!   frame in progress.
//! - **One total order**: frames enter the ring in bus order; every reader
//!   walks the ring with its own cursor and sees a frame once its last bit
//!   is on the wire (its timestamp). Readers never lock and never block a
//!   sender: a reader that falls 16384 frames behind loses frames and
//!   counts them (`rx_overruns`), like a socket whose buffer overflowed.
//! - **Lazy simulation**: there is no broker. Whoever touches the bus
//!   (a send, or a reader waiting for the next frame) first advances the
//!   arbitration up to now, under a robust process-shared mutex. Decisions
//!   use the recorded enqueue times, so the result does not depend on who
//!   advances or when.
//! - **Dead members cannot wedge it**: the mutex is robust (a process killed
//!   while holding it hands it over, and the state is repaired); each member
//!   holds an open-file-description lock on one byte of the file, which the
//!   kernel drops when the process dies, so dead members are found and their
//!   slots and queued frames released.
//! - **Faults**: per member transmit loss, receive loss, receive delay and
//!   bus-off (its queue dropped, sends refused, reported once to its
//!   reader); per bus frame loss and error frames (the frame is destroyed
//!   and retransmitted, costing bus time).
//!
//! [`Vbus::in_process`] is the same bus in anonymous memory for unit tests,
//! optionally on a [`ManualClock`](crate::clock::ManualClock).

//!
//! The parts: `layout` (the shared file's layout and how a frame is packed into it),
//! `arbitration` (the lazy simulation of the wire), `member` ([`Member`], the
//! [`Transport`](crate::Transport) handle) and `spec` ([`VbusSpec`], the `vbus:NAME?...`
//! syntax); `sys` holds the operating-system pieces.

mod arbitration;
mod layout;
mod member;
mod spec;
mod sys;

pub use member::Member;
pub use spec::VbusSpec;

use std::fs::{File, OpenOptions as FsOpen};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use crate::clock::{Clock, MonotonicClock};
use crate::transport::Error;
use layout::{Header, LAYOUT_SIZE, Shared, ppm, sender_of};

/// Member slots per bus.
pub const MAX_MEMBERS: usize = 32;
/// Frames each member can have waiting to be sent.
pub const TX_QUEUE: usize = 64;
/// Frames kept on the wire for readers.
pub const RING: usize = 16384;

const MAGIC: u64 = u64::from_le_bytes(*b"SLEDVBUS");
const VERSION: u32 = 1;
const FREE: u32 = 0;
const ACTIVE: u32 = 1;
/// Dead members are looked for at most this often.
const GC_PERIOD_NS: u64 = 200_000_000;

/// Bit rates and frame format of a virtual bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusConfig {
    /// Arbitration bit rate, bit/s; 0 disables pacing (frames take no time).
    pub nominal_bps: u32,
    /// CAN FD data-phase bit rate, bit/s.
    pub data_bps: u32,
    /// CAN FD frames allowed (MTU 72) or classic only (MTU 16).
    pub fd: bool,
}

impl Default for BusConfig {
    fn default() -> Self {
        Self {
            nominal_bps: 1_000_000,
            data_bps: 5_000_000,
            fd: true,
        }
    }
}

/// Faults injected on one member.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MemberFaults {
    /// Probability that a frame this member sends is silently lost before
    /// the bus.
    pub tx_loss: f64,
    /// Probability that a frame is not delivered to this member.
    pub rx_loss: f64,
    /// Extra delay before this member sees each frame (order kept).
    pub rx_delay: Duration,
}

/// Faults injected on the whole bus.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BusFaults {
    /// Probability that a frame is destroyed for every receiver and not
    /// retried (one-shot mode).
    pub loss: f64,
    /// Probability that a transmission ends in an error frame and is
    /// retried (costs bus time, the frame still arrives once).
    pub error_rate: f64,
}

/// Counters of the whole bus.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BusStats {
    pub frames: u64,
    pub lost_injected: u64,
    pub error_frames: u64,
    /// Frames dropped from the queues of dead, departed or bus-off members.
    pub dropped_from_queues: u64,
    /// Times a member died holding the bus lock and the bus recovered.
    pub lock_recoveries: u64,
    /// Total time the wire was busy, ns.
    pub busy_ns: u64,
    pub members: usize,
}

/// A bus mapped into this process.
pub struct Vbus {
    name: String,
    map: sys::Mapping,
    /// The bus file (shared buses), for liveness checks of members.
    file: Option<File>,
    path: Option<PathBuf>,
    clock: Arc<dyn Clock>,
}

impl std::fmt::Debug for Vbus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Vbus")
            .field("name", &self.name)
            .field("path", &self.path)
            .field("config", &self.config())
            .finish()
    }
}

/// The bus lock; released on drop.
struct Guard<'a> {
    bus: &'a Vbus,
}

impl Drop for Guard<'_> {
    fn drop(&mut self) {
        // SAFETY: this guard exists only while this thread holds the lock.
        unsafe { sys::mutex_unlock(self.bus.mutex()) };
    }
}

/// The directory bus files live in.
pub fn bus_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SLEDCTL_VBUS_DIR") {
        return PathBuf::from(d);
    }
    let shm = Path::new("/dev/shm");
    if shm.is_dir() {
        shm.to_path_buf()
    } else {
        std::env::temp_dir()
    }
}

fn check_name(name: &str) -> Result<(), Error> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
        && !name.starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(Error::BadSpec {
            spec: format!("vbus:{name}"),
            reason: "a virtual bus name is 1..64 letters, digits, '_', '-' or '.'".into(),
        })
    }
}

impl Vbus {
    fn shared(&self) -> &Shared {
        // SAFETY: the mapping is LAYOUT_SIZE bytes, page-aligned, and lives as
        // long as `self`; every field is an atomic or the mutex cell, which is
        // only used through the pthread functions.
        unsafe { &*(self.map.ptr() as *const Shared) }
    }

    fn header(&self) -> &Header {
        &self.shared().header
    }

    fn mutex(&self) -> *mut libc::pthread_mutex_t {
        self.header().lock.0.get()
    }

    fn vb_err(&self, reason: impl Into<String>) -> Error {
        Error::Vbus {
            bus: self.name.clone(),
            reason: reason.into(),
        }
    }

    fn io_err(&self, op: &'static str, e: io::Error) -> Error {
        Error::Io {
            bus: self.name.clone(),
            op,
            cause: e,
        }
    }

    /// The file of bus `name`.
    pub fn path_of(name: &str) -> PathBuf {
        bus_dir().join(format!("sledctl-vbus-{name}"))
    }

    /// Opens (creating if needed) the shared bus `name`. With `config`, an
    /// existing bus must have that configuration; without, a new bus gets
    /// the default (1 Mbit/s, 5 Mbit/s, CAN FD).
    pub fn open(name: &str, config: Option<BusConfig>) -> Result<Arc<Vbus>, Error> {
        check_name(name)?;
        let display = format!("vbus:{name}");
        let path = Self::path_of(name);
        let io_err = |op, e| Error::Io {
            bus: display.clone(),
            op,
            cause: e,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| io_err("create the bus directory", e))?;
        }
        for _attempt in 0..3 {
            match FsOpen::new().read(true).write(true).open(&path) {
                Ok(file) => match Self::attach(&display, &path, file, config) {
                    Ok(bus) => return Ok(bus),
                    Err(AttachError::Stale) => {
                        // An incompatible or half-made bus nobody uses: replace it.
                        let _ = std::fs::remove_file(&path);
                        continue;
                    }
                    Err(AttachError::NotReady) => {
                        std::thread::sleep(Duration::from_millis(5));
                        continue;
                    }
                    Err(AttachError::Fatal(e)) => return Err(e),
                },
                Err(e) if e.kind() == io::ErrorKind::NotFound => {
                    Self::create(&display, &path, config.unwrap_or_default())?;
                }
                Err(e) => return Err(io_err("open the bus file", e)),
            }
        }
        Err(Error::Vbus {
            bus: display,
            reason: format!("could not open or create {}", path.display()),
        })
    }

    fn create(display: &str, path: &Path, config: BusConfig) -> Result<(), Error> {
        let io_err = |op, e| Error::Io {
            bus: display.to_string(),
            op,
            cause: e,
        };
        let tmp = path.with_extension(format!(
            "tmp.{}.{}",
            sys::pid(),
            crate::clock::monotonic_now().as_nanos()
        ));
        let file = FsOpen::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|e| io_err("create the bus file", e))?;
        let result = (|| {
            file.set_len(LAYOUT_SIZE as u64)
                .map_err(|e| io_err("size the bus file", e))?;
            let map = sys::Mapping::of_file(&file, LAYOUT_SIZE)
                .map_err(|e| io_err("map the bus file", e))?;
            Self::init(&map, config).map_err(|e| io_err("initialise the bus lock", e))?;
            drop(map);
            // Publish atomically: link fails if another process won the race.
            match std::fs::hard_link(&tmp, path) {
                Ok(()) => Ok(()),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Ok(()),
                Err(e) => Err(io_err("publish the bus file", e)),
            }
        })();
        let _ = std::fs::remove_file(&tmp);
        result
    }

    fn init(map: &sys::Mapping, config: BusConfig) -> io::Result<()> {
        // SAFETY: a fresh zeroed mapping of LAYOUT_SIZE bytes nobody else sees.
        let sh = unsafe { &*(map.ptr() as *const Shared) };
        let h = &sh.header;
        // SAFETY: the mutex memory is fresh and aligned inside the header.
        let pi = unsafe { sys::mutex_init(h.lock.0.get())? };
        h.nominal_bps.store(config.nominal_bps, Ordering::Relaxed);
        h.data_bps.store(config.data_bps, Ordering::Relaxed);
        h.fd.store(u32::from(config.fd), Ordering::Relaxed);
        h.priority_inheritance
            .store(u32::from(pi), Ordering::Relaxed);
        h.next_event_ns.store(u64::MAX, Ordering::Relaxed);
        h.rng.store(0x853C_49E6_748F_EA9B, Ordering::Relaxed);
        h.layout_size.store(LAYOUT_SIZE as u64, Ordering::Relaxed);
        h.version.store(VERSION, Ordering::Relaxed);
        h.magic.store(MAGIC, Ordering::Relaxed);
        h.init_done.store(1, Ordering::Release);
        Ok(())
    }

    fn attach(
        display: &str,
        path: &Path,
        file: File,
        config: Option<BusConfig>,
    ) -> Result<Arc<Vbus>, AttachError> {
        let fatal = |reason: String| {
            AttachError::Fatal(Error::Vbus {
                bus: display.to_string(),
                reason,
            })
        };
        let len = file
            .metadata()
            .map_err(|e| fatal(format!("cannot stat {}: {e}", path.display())))?
            .len();
        if len != LAYOUT_SIZE as u64 {
            let unused = no_live_members(&file);
            if len == 0 && !unused {
                return Err(AttachError::NotReady);
            }
            if unused {
                return Err(AttachError::Stale);
            }
            return Err(fatal(format!(
                "{} was made by another sledctl version and is in use; stop its users or delete the file",
                path.display()
            )));
        }
        let map = sys::Mapping::of_file(&file, LAYOUT_SIZE)
            .map_err(|e| fatal(format!("cannot map {}: {e}", path.display())))?;
        let bus = Vbus {
            name: display.to_string(),
            map,
            file: Some(file),
            path: Some(path.to_path_buf()),
            clock: Arc::new(MonotonicClock),
        };
        let h = bus.header();
        if h.init_done.load(Ordering::Acquire) != 1 {
            return Err(AttachError::NotReady);
        }
        if h.magic.load(Ordering::Relaxed) != MAGIC
            || h.version.load(Ordering::Relaxed) != VERSION
            || h.layout_size.load(Ordering::Relaxed) != LAYOUT_SIZE as u64
        {
            return if bus.file.as_ref().is_some_and(no_live_members) {
                Err(AttachError::Stale)
            } else {
                Err(fatal(format!(
                    "{} was made by another sledctl version and is in use",
                    path.display()
                )))
            };
        }
        if let Some(want) = config {
            let have = bus.config();
            if have != want {
                return Err(fatal(format!(
                    "exists with {} bit/s nominal, {} bit/s data, FD {}; asked for {} / {} / FD {} \
                     (delete {} when no one uses it, or pick another name)",
                    have.nominal_bps,
                    have.data_bps,
                    have.fd,
                    want.nominal_bps,
                    want.data_bps,
                    want.fd,
                    path.display()
                )));
            }
        }
        Ok(Arc::new(bus))
    }

    /// A bus in this process only (unit tests), on the given clock. With a
    /// manual clock, frames become visible as the test advances it.
    pub fn in_process(config: BusConfig, clock: Arc<dyn Clock>) -> Result<Arc<Vbus>, Error> {
        let map = sys::Mapping::anonymous(LAYOUT_SIZE).map_err(|e| Error::Io {
            bus: "inproc".into(),
            op: "map memory",
            cause: e,
        })?;
        Self::init(&map, config).map_err(|e| Error::Io {
            bus: "inproc".into(),
            op: "initialise the bus lock",
            cause: e,
        })?;
        Ok(Arc::new(Vbus {
            name: "inproc".into(),
            map,
            file: None,
            path: None,
            clock,
        }))
    }

    /// Deletes the file of bus `name` (members still attached keep using
    /// their mapping; new members get a new bus).
    pub fn remove(name: &str) -> Result<(), Error> {
        check_name(name)?;
        match std::fs::remove_file(Self::path_of(name)) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(Error::Io {
                bus: format!("vbus:{name}"),
                op: "remove the bus file",
                cause: e,
            }),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    pub fn config(&self) -> BusConfig {
        let h = self.header();
        BusConfig {
            nominal_bps: h.nominal_bps.load(Ordering::Relaxed),
            data_bps: h.data_bps.load(Ordering::Relaxed),
            fd: h.fd.load(Ordering::Relaxed) == 1,
        }
    }

    /// Whether the bus lock inherits priority (real-time waiters).
    pub fn priority_inheritance(&self) -> bool {
        self.header().priority_inheritance.load(Ordering::Relaxed) == 1
    }

    pub fn clock(&self) -> &Arc<dyn Clock> {
        &self.clock
    }

    fn now(&self) -> u64 {
        self.clock.now().as_nanos()
    }

    fn lock(&self) -> Result<Guard<'_>, Error> {
        // SAFETY: the mutex was initialised by `init` before `init_done`.
        match unsafe { sys::mutex_lock(self.mutex()) } {
            Ok(sys::Locked::Clean) => Ok(Guard { bus: self }),
            Ok(sys::Locked::OwnerDied) => {
                let g = Guard { bus: self };
                self.repair();
                // SAFETY: locked by this thread after EOWNERDEAD.
                unsafe { sys::mutex_consistent(self.mutex()) };
                self.header().st_recoveries.fetch_add(1, Ordering::Relaxed);
                Ok(g)
            }
            Err(e) => Err(self.vb_err(format!(
                "the bus lock is unusable ({e}); delete {} and start again",
                self.path.as_deref().unwrap_or(Path::new("?")).display()
            ))),
        }
    }

    /// After an owner died holding the lock: undo a half-finished commit.
    /// A commit writes the ring slot, then `commit_seq`, then pops the
    /// sender's queue, then sets `bus_free_ns`; a crash between any two
    /// leaves at most the frame committed and still queued (pop it) and the
    /// bus free too early (move it to the frame's end).
    fn repair(&self) {
        let sh = self.shared();
        let h = &sh.header;
        let seq = h.commit_seq.load(Ordering::Acquire);
        if seq == 0 {
            return;
        }
        let slot = &sh.ring[((seq - 1) % RING as u64) as usize];
        if slot.stamp.load(Ordering::Acquire) != seq {
            return;
        }
        let end = slot.end_ns.load(Ordering::Relaxed);
        h.bus_free_ns.fetch_max(end, Ordering::Relaxed);
        let sender = sender_of(slot.meta.load(Ordering::Relaxed));
        let tx_seq = slot.tx_seq.load(Ordering::Relaxed);
        if let Some(m) = sh.members.get(sender) {
            let head = m.tx_head.load(Ordering::Relaxed);
            if head != m.tx_tail.load(Ordering::Relaxed) {
                let e = &m.txq[(head % TX_QUEUE as u64) as usize];
                if e.tx_seq.load(Ordering::Relaxed) == tx_seq {
                    m.tx_head.store(head + 1, Ordering::Release);
                }
            }
        }
    }

    fn ring_bell(&self) {
        let h = self.header();
        h.doorbell.fetch_add(1, Ordering::SeqCst);
        if h.waiters.load(Ordering::SeqCst) > 0 {
            sys::futex_wake_all(&h.doorbell);
        }
    }

    /// Sets the bus-wide faults.
    pub fn set_faults(&self, f: BusFaults) {
        let h = self.header();
        h.loss_ppm.store(ppm(f.loss), Ordering::Relaxed);
        h.error_ppm.store(ppm(f.error_rate), Ordering::Relaxed);
    }

    /// Puts member `index` bus-off for `duration` (`None`: until
    /// [`Member::recover`]).
    pub fn set_bus_off(&self, index: usize, duration: Option<Duration>) -> Result<(), Error> {
        let m = self
            .shared()
            .members
            .get(index)
            .ok_or_else(|| self.vb_err(format!("no member slot {index}")))?;
        let _g = self.lock()?;
        let now = self.now();
        let until = duration.map_or(u64::MAX, |d| now.saturating_add(d.as_nanos() as u64));
        m.bus_off_from_ns.store(now, Ordering::Relaxed);
        m.bus_off_until_ns.store(until, Ordering::Relaxed);
        m.bus_off_events.fetch_add(1, Ordering::Relaxed);
        let head = m.tx_head.load(Ordering::Relaxed);
        let tail = m.tx_tail.load(Ordering::Relaxed);
        self.header()
            .st_dropped
            .fetch_add(tail - head, Ordering::Relaxed);
        m.tx_head.store(tail, Ordering::Release);
        drop(_g);
        self.ring_bell();
        Ok(())
    }

    pub fn stats(&self) -> BusStats {
        let h = self.header();
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        BusStats {
            frames: g(&h.st_frames),
            lost_injected: g(&h.st_lost),
            error_frames: g(&h.st_errors),
            dropped_from_queues: g(&h.st_dropped),
            lock_recoveries: g(&h.st_recoveries),
            busy_ns: g(&h.st_busy_ns),
            members: self
                .shared()
                .members
                .iter()
                .filter(|m| m.state.load(Ordering::Relaxed) == ACTIVE)
                .count(),
        }
    }

    /// Test hook: takes the bus lock and never releases it (the caller is
    /// about to be killed), to prove that a dead lock holder does not wedge
    /// the bus. Only with the `test-hooks` feature, which only this crate's
    /// own tests turn on.
    #[cfg(feature = "test-hooks")]
    pub fn debug_hold_lock_forever(&self) -> Result<(), Error> {
        let g = self.lock()?;
        std::mem::forget(g);
        Ok(())
    }
}

fn no_live_members(file: &File) -> bool {
    (0..MAX_MEMBERS as u64).all(|i| matches!(sys::ofd_is_locked(file, i), Ok(false)))
}

enum AttachError {
    Stale,
    NotReady,
    Fatal(Error),
}
