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

mod sys;

use std::fs::{File, OpenOptions as FsOpen};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering, fence};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use sled_protocol::bits::exact_bits;
use sled_protocol::{CanId, Frame};

use crate::clock::{Clock, MonotonicClock, Timestamp};
use crate::transport::{
    Counters, Error, Filter, OpenOptions, Received, TimestampSource, Transport, TransportStats,
};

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

#[repr(C)]
struct TxEntry {
    enq_ns: AtomicU64,
    tx_seq: AtomicU64,
    meta: AtomicU64,
    data: [AtomicU64; 8],
}

#[repr(C)]
struct MemberSlot {
    state: AtomicU32,
    pid: AtomicU32,
    generation: AtomicU64,
    tx_head: AtomicU64,
    tx_tail: AtomicU64,
    tx_seq: AtomicU64,
    bus_off_from_ns: AtomicU64,
    bus_off_until_ns: AtomicU64,
    bus_off_events: AtomicU64,
    tx_loss_ppm: AtomicU32,
    rx_loss_ppm: AtomicU32,
    rx_delay_ns: AtomicU64,
    txq: [TxEntry; TX_QUEUE],
}

#[repr(C)]
struct Slot {
    stamp: AtomicU64,
    start_ns: AtomicU64,
    end_ns: AtomicU64,
    meta: AtomicU64,
    tx_seq: AtomicU64,
    data: [AtomicU64; 8],
}

#[repr(C)]
struct MutexCell(std::cell::UnsafeCell<libc::pthread_mutex_t>);

#[repr(C, align(64))]
struct Header {
    magic: AtomicU64,
    version: AtomicU32,
    init_done: AtomicU32,
    layout_size: AtomicU64,
    nominal_bps: AtomicU32,
    data_bps: AtomicU32,
    fd: AtomicU32,
    priority_inheritance: AtomicU32,
    lock: MutexCell,
    doorbell: AtomicU32,
    waiters: AtomicU32,
    commit_seq: AtomicU64,
    bus_free_ns: AtomicU64,
    next_event_ns: AtomicU64,
    last_gc_ns: AtomicU64,
    rng: AtomicU64,
    loss_ppm: AtomicU32,
    error_ppm: AtomicU32,
    st_frames: AtomicU64,
    st_lost: AtomicU64,
    st_errors: AtomicU64,
    st_dropped: AtomicU64,
    st_recoveries: AtomicU64,
    st_busy_ns: AtomicU64,
}

#[repr(C)]
struct Shared {
    header: Header,
    members: [MemberSlot; MAX_MEMBERS],
    ring: [Slot; RING],
}

const LAYOUT_SIZE: usize = std::mem::size_of::<Shared>();

fn ppm(p: f64) -> u32 {
    (p.clamp(0.0, 1.0) * 1e6).round() as u32
}

/// Packs a frame's identifier and format (and the sender) into one word.
fn pack_meta(frame: &Frame, sender: usize) -> u64 {
    use sled_protocol::FrameKind;
    let id = frame.id();
    let mut m = u64::from(id.raw()) & 0x1FFF_FFFF;
    if id.is_extended() {
        m |= 1 << 29;
    }
    let kind = match frame.kind() {
        FrameKind::Classic => 0u64,
        FrameKind::Fd { brs, esi } => 1 | (u64::from(brs) << 10) | (u64::from(esi) << 11),
        FrameKind::Remote { dlc } => 2 | (u64::from(dlc) << 12),
    };
    m |= kind << 30;
    m |= (frame.len() as u64) << 48;
    m |= ((sender & 0xFF) as u64) << 56;
    m
}

fn unpack_frame(meta: u64, words: &[u64; 8]) -> Option<Frame> {
    let raw_id = (meta & 0x1FFF_FFFF) as u32;
    let id = if meta >> 29 & 1 == 1 {
        CanId::extended(raw_id).ok()?
    } else {
        CanId::standard(raw_id as u16).ok()?
    };
    let kind = meta >> 30;
    let len = ((meta >> 48) & 0xFF) as usize;
    let mut bytes = [0u8; 64];
    for (i, w) in words.iter().enumerate() {
        bytes[i * 8..i * 8 + 8].copy_from_slice(&w.to_le_bytes());
    }
    let data = bytes.get(..len)?;
    match kind & 0x3 {
        0 => Frame::classic(id, data).ok(),
        1 => Frame::fd(id, data, kind >> 10 & 1 == 1)
            .ok()
            .map(|f| f.with_esi(kind >> 11 & 1 == 1)),
        _ => Frame::remote(id, ((kind >> 12) & 0xF) as u8).ok(),
    }
}

fn frame_words(frame: &Frame) -> [u64; 8] {
    let mut bytes = [0u8; 64];
    bytes[..frame.len()].copy_from_slice(frame.data());
    let mut w = [0u64; 8];
    for (i, x) in w.iter_mut().enumerate() {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[i * 8..i * 8 + 8]);
        *x = u64::from_le_bytes(b);
    }
    w
}

fn sender_of(meta: u64) -> usize {
    (meta >> 56) as usize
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

    fn rand_below_ppm(&self, p: u32) -> bool {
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
    fn collect_dead(&self, now: u64, force: bool) {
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

    fn release_slot(&self, m: &MemberSlot) {
        let head = m.tx_head.load(Ordering::Relaxed);
        let tail = m.tx_tail.load(Ordering::Relaxed);
        self.header()
            .st_dropped
            .fetch_add(tail - head, Ordering::Relaxed);
        m.tx_head.store(tail, Ordering::Relaxed);
        m.state.store(FREE, Ordering::Release);
    }

    /// Runs the arbitration up to `now` (under the lock).
    fn advance(&self, _g: &Guard<'_>, now: u64) {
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

/// Parsed `vbus:NAME?key=value&...`.
#[derive(Debug, Clone, PartialEq)]
pub struct VbusSpec {
    pub name: String,
    /// Bus settings given in the spec (must match an existing bus).
    pub config: Option<BusConfig>,
    pub receive_own: Option<bool>,
}

fn parse_rate(key: &str, v: &str, spec: &str) -> Result<u32, Error> {
    let bad = || Error::BadSpec {
        spec: spec.to_string(),
        reason: format!("{key}={v}: expected a bit rate like 500k, 1M or 1000000"),
    };
    let (num, mult) = match v.strip_suffix(['k', 'K']) {
        Some(n) => (n, 1e3),
        None => match v.strip_suffix('M') {
            Some(n) => (n, 1e6),
            None => (v, 1.0),
        },
    };
    let x: f64 = num.parse().map_err(|_| bad())?;
    let bps = x * mult;
    if !(0.0..=20e6).contains(&bps) || bps.fract() != 0.0 {
        return Err(bad());
    }
    Ok(bps as u32)
}

impl VbusSpec {
    /// Parses the part after `vbus:`. Keys: `bitrate`, `dbitrate`, `fd`
    /// (0/1), `own` (0/1).
    pub fn parse(spec: &str) -> Result<Self, Error> {
        let rest = spec.strip_prefix("vbus:").ok_or_else(|| Error::BadSpec {
            spec: spec.to_string(),
            reason: "a virtual bus is written vbus:NAME".into(),
        })?;
        let (name, query) = rest.split_once('?').unwrap_or((rest, ""));
        check_name(name)?;
        let mut cfg = BusConfig::default();
        let mut any = false;
        let mut own = None;
        for kv in query.split('&').filter(|s| !s.is_empty()) {
            let (k, v) = kv.split_once('=').ok_or_else(|| Error::BadSpec {
                spec: spec.to_string(),
                reason: format!("{kv:?}: expected key=value"),
            })?;
            let flag = |v: &str| match v {
                "1" | "true" | "on" => Ok(true),
                "0" | "false" | "off" => Ok(false),
                _ => Err(Error::BadSpec {
                    spec: spec.to_string(),
                    reason: format!("{k}={v}: expected 0 or 1"),
                }),
            };
            match k {
                "bitrate" => {
                    cfg.nominal_bps = parse_rate(k, v, spec)?;
                    any = true;
                }
                "dbitrate" => {
                    cfg.data_bps = parse_rate(k, v, spec)?;
                    any = true;
                }
                "fd" => {
                    cfg.fd = flag(v)?;
                    any = true;
                }
                "own" => own = Some(flag(v)?),
                _ => {
                    return Err(Error::BadSpec {
                        spec: spec.to_string(),
                        reason: format!("unknown setting {k:?} (bitrate, dbitrate, fd, own)"),
                    });
                }
            }
        }
        Ok(Self {
            name: name.to_string(),
            config: any.then_some(cfg),
            receive_own: own,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        let s = VbusSpec::parse("vbus:rig").unwrap();
        assert_eq!(
            (s.name.as_str(), s.config, s.receive_own),
            ("rig", None, None)
        );
        let s = VbusSpec::parse("vbus:t1?bitrate=500k&dbitrate=2M&fd=0&own=1").unwrap();
        assert_eq!(
            s.config,
            Some(BusConfig {
                nominal_bps: 500_000,
                data_bps: 2_000_000,
                fd: false
            })
        );
        assert_eq!(s.receive_own, Some(true));
        for bad in [
            "vbus:",
            "vbus:a/b",
            "vbus:x?bitrate=fast",
            "vbus:x?speed=1",
            "can0",
            "vbus:x?fd=2",
        ] {
            assert!(VbusSpec::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn meta_round_trips() {
        let id = CanId::extended(0x1ABC_DEF0).unwrap();
        let f = Frame::fd(id, &[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12], true)
            .unwrap()
            .with_esi(true);
        let back = unpack_frame(pack_meta(&f, 7), &frame_words(&f)).unwrap();
        assert_eq!(back, f);
        assert_eq!(sender_of(pack_meta(&f, 7)), 7);
        let r = Frame::remote(CanId::standard(0x123).unwrap(), 5).unwrap();
        assert_eq!(unpack_frame(pack_meta(&r, 0), &frame_words(&r)).unwrap(), r);
    }
}
