//! The transport trait every bus implements, and what it hands back.
//!
//! One small trait: send a frame (never blocks: a full queue is an error the
//! caller sees), receive with a timestamp (blocking up to a timeout; a zero
//! timeout polls, which is what a real-time control thread does), optional
//! identifier filters. Methods take `&self`, so one handle can be shared
//! (`Arc`) between a receiving thread and a sending one; two threads
//! receiving on one handle split the frames between them, like two readers
//! of one socket — open a second handle to see every frame twice.

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use sled_protocol::{CanId, Frame};

use crate::clock::Timestamp;

/// A received frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Received {
    pub frame: Frame,
    /// When the frame was complete on the bus, on the monotonic clock
    /// (`sled_can::clock`).
    pub timestamp: Timestamp,
    /// Where the timestamp came from.
    pub source: TimestampSource,
    /// The frame was sent through this same handle (only delivered with
    /// [`OpenOptions::receive_own`]).
    pub own: bool,
    /// Position in the bus's total order (virtual bus only).
    pub bus_seq: Option<u64>,
}

/// Where a receive timestamp came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimestampSource {
    /// The virtual bus: the end of the frame on the simulated wire.
    Bus,
    /// The kernel's socket receive timestamp (`SO_TIMESTAMPNS`), converted
    /// from wall-clock to monotonic time.
    Kernel,
    /// Read from the clock when the frame was picked up (no kernel stamp).
    Userspace,
}

/// An identifier filter with SocketCAN semantics: a frame passes when
/// `frame_id & mask == id & mask` and the identifier kinds match (inverted:
/// when it does not).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Filter {
    pub id: u32,
    pub mask: u32,
    pub extended: bool,
    pub inverted: bool,
}

impl Filter {
    /// Standard-identifier filter.
    pub fn standard(id: u16, mask: u16) -> Self {
        Self {
            id: u32::from(id),
            mask: u32::from(mask),
            extended: false,
            inverted: false,
        }
    }

    /// Extended-identifier filter.
    pub fn extended(id: u32, mask: u32) -> Self {
        Self {
            id,
            mask,
            extended: true,
            inverted: false,
        }
    }

    /// Exactly one identifier.
    pub fn exact(id: CanId) -> Self {
        match id {
            CanId::Standard(i) => Self::standard(i, 0x7FF),
            CanId::Extended(i) => Self::extended(i, 0x1FFF_FFFF),
        }
    }

    pub fn inverted(self) -> Self {
        Self {
            inverted: !self.inverted,
            ..self
        }
    }

    pub fn matches(&self, id: CanId) -> bool {
        let hit =
            id.is_extended() == self.extended && (id.raw() & self.mask) == (self.id & self.mask);
        hit != self.inverted
    }

    /// Whether any of `filters` passes `id` (no filters: everything).
    pub fn any_matches(filters: &[Filter], id: CanId) -> bool {
        filters.is_empty() || filters.iter().any(|f| f.matches(id))
    }

    /// Parses candump filter syntax: `123:7FF` (id:mask), `123~7FF`
    /// (inverted); 8 hex digits make it an extended-identifier filter.
    pub fn parse(text: &str) -> Result<Self, Error> {
        let bad = |why: &str| Error::BadSpec {
            spec: text.to_string(),
            reason: format!("{why}; expected ID:MASK or ID~MASK in hex, e.g. 180:7F0"),
        };
        let (id, mask, inverted) = if let Some((a, b)) = text.split_once(':') {
            (a, b, false)
        } else if let Some((a, b)) = text.split_once('~') {
            (a, b, true)
        } else {
            (text, if text.len() > 3 { "1FFFFFFF" } else { "7FF" }, false)
        };
        let idv = u32::from_str_radix(id, 16).map_err(|_| bad("identifier is not hexadecimal"))?;
        let maskv = u32::from_str_radix(mask, 16).map_err(|_| bad("mask is not hexadecimal"))?;
        let extended = id.len() > 3;
        if (!extended && idv > 0x7FF) || idv > 0x1FFF_FFFF {
            return Err(bad("identifier out of range"));
        }
        Ok(Self {
            id: idv,
            mask: maskv,
            extended,
            inverted,
        })
    }
}

/// How a handle is opened (the same meaning on every transport).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OpenOptions {
    /// Deliver the frames this handle sends back to it, marked `own`
    /// (SocketCAN's `CAN_RAW_RECV_OWN_MSGS`). Off by default, as in
    /// SocketCAN; other handles always see them.
    pub receive_own: bool,
}

/// Counters of one handle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TransportStats {
    pub tx_frames: u64,
    pub rx_frames: u64,
    /// Frames this reader missed because it fell too far behind.
    pub rx_overruns: u64,
    /// Frames dropped by fault injection (virtual bus).
    pub rx_dropped_injected: u64,
    pub tx_dropped_injected: u64,
    /// Times this controller went bus-off.
    pub bus_off_events: u64,
    /// Error frames seen (SocketCAN) or error frames injected (virtual bus).
    pub error_frames: u64,
}

/// Atomic counters behind [`TransportStats`].
#[derive(Debug, Default)]
pub(crate) struct Counters {
    pub tx_frames: AtomicU64,
    pub rx_frames: AtomicU64,
    pub rx_overruns: AtomicU64,
    pub rx_dropped_injected: AtomicU64,
    pub tx_dropped_injected: AtomicU64,
    pub bus_off_events: AtomicU64,
    pub error_frames: AtomicU64,
}

impl Counters {
    pub fn inc(c: &AtomicU64) {
        c.fetch_add(1, Ordering::Relaxed);
    }

    pub fn snapshot(&self) -> TransportStats {
        let g = |c: &AtomicU64| c.load(Ordering::Relaxed);
        TransportStats {
            tx_frames: g(&self.tx_frames),
            rx_frames: g(&self.rx_frames),
            rx_overruns: g(&self.rx_overruns),
            rx_dropped_injected: g(&self.rx_dropped_injected),
            tx_dropped_injected: g(&self.tx_dropped_injected),
            bus_off_events: g(&self.bus_off_events),
            error_frames: g(&self.error_frames),
        }
    }
}

/// A CAN bus handle.
pub trait Transport: Send + Sync + fmt::Debug {
    /// The bus name as the user wrote it (`can0`, `vbus:rig`).
    fn name(&self) -> &str;

    /// Queues a frame for sending. Never blocks; a full transmit queue is
    /// [`Error::TxQueueFull`], a frame the bus cannot carry is
    /// [`Error::FrameTooLarge`], a bus-off controller [`Error::BusOff`].
    fn send(&self, frame: &Frame) -> Result<(), Error>;

    /// The next frame, waiting up to `timeout` (zero: just poll). `Ok(None)`
    /// when nothing arrived in time. A bus-off of this controller is
    /// reported once as [`Error::BusOff`]; receiving continues afterwards.
    fn recv_timeout(&self, timeout: Duration) -> Result<Option<Received>, Error>;

    /// The next frame if one is there now.
    fn try_recv(&self) -> Result<Option<Received>, Error> {
        self.recv_timeout(Duration::ZERO)
    }

    /// Only frames passing one of these filters are received (empty: all).
    fn set_filters(&self, filters: &[Filter]) -> Result<(), Error>;

    /// Whether CAN FD frames can be sent.
    fn fd_capable(&self) -> bool;

    /// Waits until every frame sent through this handle is on the bus.
    fn flush(&self, _timeout: Duration) -> Result<(), Error> {
        Ok(())
    }

    fn stats(&self) -> TransportStats;
}

impl<T: Transport + ?Sized> Transport for std::sync::Arc<T> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn send(&self, frame: &Frame) -> Result<(), Error> {
        (**self).send(frame)
    }
    fn recv_timeout(&self, timeout: Duration) -> Result<Option<Received>, Error> {
        (**self).recv_timeout(timeout)
    }
    fn try_recv(&self) -> Result<Option<Received>, Error> {
        (**self).try_recv()
    }
    fn set_filters(&self, filters: &[Filter]) -> Result<(), Error> {
        (**self).set_filters(filters)
    }
    fn fd_capable(&self) -> bool {
        (**self).fd_capable()
    }
    fn flush(&self, timeout: Duration) -> Result<(), Error> {
        (**self).flush(timeout)
    }
    fn stats(&self) -> TransportStats {
        (**self).stats()
    }
}

impl<T: Transport + ?Sized> Transport for Box<T> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn send(&self, frame: &Frame) -> Result<(), Error> {
        (**self).send(frame)
    }
    fn recv_timeout(&self, timeout: Duration) -> Result<Option<Received>, Error> {
        (**self).recv_timeout(timeout)
    }
    fn try_recv(&self) -> Result<Option<Received>, Error> {
        (**self).try_recv()
    }
    fn set_filters(&self, filters: &[Filter]) -> Result<(), Error> {
        (**self).set_filters(filters)
    }
    fn fd_capable(&self) -> bool {
        (**self).fd_capable()
    }
    fn flush(&self, timeout: Duration) -> Result<(), Error> {
        (**self).flush(timeout)
    }
    fn stats(&self) -> TransportStats {
        (**self).stats()
    }
}

/// Everything that can go wrong on a bus.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(
        "{iface}: this kernel has no SocketCAN (socket(AF_CAN) fails with EAFNOSUPPORT); \
         load the can and can-raw modules, or use the userspace bus vbus:NAME"
    )]
    NoKernelCan { iface: String },
    #[error(
        "{iface}: no such network interface (ENODEV); for a virtual one: \
         `ip link add dev {iface} type vcan && ip link set {iface} up`, or use vbus:NAME"
    )]
    NoSuchInterface { iface: String },
    #[error("{iface}: {what} is not a CAN interface")]
    NotCan { iface: String, what: String },
    #[error("{iface}: the interface is down (ENETDOWN)")]
    InterfaceDown { iface: String },
    #[error(
        "{bus}: a {len}-byte CAN FD frame does not fit the bus MTU of {mtu} bytes \
         (classic CAN only); enable CAN FD on the interface (`ip link set {bus} mtu 72`)"
    )]
    FrameTooLarge { bus: String, len: usize, mtu: usize },
    #[error("{bus}: transmit queue full; the bus is saturated or nobody acknowledges")]
    TxQueueFull { bus: String },
    #[error("{bus}: the CAN controller is bus-off")]
    BusOff { bus: String },
    #[error("bad bus {spec:?}: {reason}")]
    BadSpec { spec: String, reason: String },
    #[error("{bus}: {reason}")]
    Vbus { bus: String, reason: String },
    /// The OS error is in the text and not also a `source`: a chain printer
    /// (anyhow's `{:#}`) would print it twice.
    #[error("{bus}: {op}: {cause}")]
    Io {
        bus: String,
        op: &'static str,
        cause: std::io::Error,
    },
    #[error(transparent)]
    Protocol(#[from] sled_protocol::Error),
}

impl Error {
    /// The machine has no kernel CAN (or no such interface): what a test
    /// that needs kernel vcan skips on.
    pub fn is_no_kernel_can(&self) -> bool {
        matches!(
            self,
            Error::NoKernelCan { .. } | Error::NoSuchInterface { .. }
        )
    }

    /// Worth retrying later (queue full, bus-off until recovery).
    pub fn is_transient(&self) -> bool {
        matches!(self, Error::TxQueueFull { .. } | Error::BusOff { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filters_have_socketcan_semantics() {
        let f = Filter::parse("180:7F0").unwrap();
        assert!(f.matches(CanId::standard(0x181).unwrap()));
        assert!(!f.matches(CanId::standard(0x191).unwrap()));
        assert!(!f.matches(CanId::extended(0x181).unwrap()));
        let inv = Filter::parse("180~7F0").unwrap();
        assert!(!inv.matches(CanId::standard(0x181).unwrap()));
        assert!(inv.matches(CanId::standard(0x051).unwrap()));
        let e = Filter::parse("12345678").unwrap();
        assert!(e.extended && e.matches(CanId::extended(0x1234_5678).unwrap()));
        assert!(Filter::parse("XYZ:7FF").is_err());
        assert!(Filter::parse("800:7FF").is_err());
        assert!(Filter::any_matches(&[], CanId::standard(1).unwrap()));
        let exact = Filter::exact(CanId::standard(0x51).unwrap());
        assert!(exact.matches(CanId::standard(0x51).unwrap()));
        assert!(!exact.matches(CanId::standard(0x50).unwrap()));
    }
}
