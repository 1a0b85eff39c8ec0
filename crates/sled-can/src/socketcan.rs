//! SocketCAN: real interfaces (`can0` on a PCAN or Kvaser adapter) and the
//! kernel's `vcan`, classic CAN and CAN FD, through the `socketcan` crate.
//!
//! - Opening tells apart a kernel without AF_CAN (`EAFNOSUPPORT`), a missing
//!   interface (`ENODEV`) and an interface that is not CAN.
//! - The interface MTU (16: classic only, 72: CAN FD) is read at open; an FD
//!   frame on a classic interface is refused with a clear error instead of
//!   the kernel's bare `EINVAL`.
//! - Receiving uses `recvmsg` directly (the crate's reader drops the message
//!   flags): `MSG_CONFIRM` marks our own frames, `SO_TIMESTAMPNS` gives the
//!   kernel's receive time (wall clock), converted to the monotonic clock.
//! - Waiting is `ppoll` with the caller's timeout; an interface going down
//!   wakes it with `ENETDOWN`, reported as [`Error::InterfaceDown`].
//! - Bus-off arrives as an error frame (error mask set at open) and is
//!   reported as [`Error::BusOff`].

use std::io;
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};

use socketcan::id::FdFlags;
use socketcan::{
    CanAnyFrame, CanDataFrame, CanFdFrame, CanFdSocket, CanFilter, CanRemoteFrame, EmbeddedFrame,
    ExtendedId, Id, Socket, SocketOptions, StandardId,
};

use sled_protocol::{CanId, Frame};

use crate::clock::{monotonic_now, realtime_to_monotonic};
use crate::transport::{
    Counters, Error, Filter, OpenOptions, Received, TimestampSource, Transport, TransportStats,
};

const CAN_EFF_FLAG: u32 = 0x8000_0000;
const CAN_RTR_FLAG: u32 = 0x4000_0000;
const CAN_ERR_FLAG: u32 = 0x2000_0000;
const CAN_INV_FILTER: u32 = 0x2000_0000;
const CAN_ERR_CRTL: u32 = 0x0000_0004;
const CAN_ERR_BUSOFF: u32 = 0x0000_0040;
const CAN_ERR_RESTARTED: u32 = 0x0000_0100;
const CANFD_BRS: u8 = 0x01;
const CANFD_ESI: u8 = 0x02;
const CAN_MTU: usize = 16;
const CANFD_MTU: usize = 72;

/// A SocketCAN interface handle.
#[derive(Debug)]
pub struct SocketCan {
    iface: String,
    sock: CanFdSocket,
    mtu: usize,
    counters: Counters,
}

fn io_kind(e: &io::Error) -> Option<i32> {
    e.raw_os_error()
}

/// Interface MTU through `SIOCGIFMTU` (any socket works for the ioctl).
fn interface_mtu(fd: i32, iface: &str) -> io::Result<usize> {
    // SAFETY: `ifreq` is plain data; zero is a valid initial value.
    let mut ifr: libc::ifreq = unsafe { std::mem::zeroed() };
    for (dst, src) in ifr.ifr_name.iter_mut().zip(iface.as_bytes()) {
        *dst = *src as libc::c_char;
    }
    // SAFETY: a valid fd and an `ifreq` with a NUL-terminated name.
    let r = unsafe { libc::ioctl(fd, libc::SIOCGIFMTU as _, &mut ifr) };
    if r != 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: SIOCGIFMTU filled the `ifru_mtu` member.
    Ok(unsafe { ifr.ifr_ifru.ifru_mtu } as usize)
}

/// Whether the kernel has AF_CAN at all.
fn kernel_has_can() -> Result<(), i32> {
    // SAFETY: plain socket creation, closed right away.
    let fd = unsafe { libc::socket(libc::AF_CAN, libc::SOCK_RAW, libc::CAN_RAW) };
    if fd < 0 {
        return Err(io::Error::last_os_error().raw_os_error().unwrap_or(0));
    }
    // SAFETY: closing the descriptor we just made.
    unsafe { libc::close(fd) };
    Ok(())
}

fn interface_exists(iface: &str) -> bool {
    let Ok(c) = std::ffi::CString::new(iface) else {
        return false;
    };
    // SAFETY: a valid NUL-terminated string.
    unsafe { libc::if_nametoindex(c.as_ptr()) != 0 }
}

impl SocketCan {
    /// Opens interface `iface` (`can0`, `vcan0`).
    pub fn open(iface: &str, opts: &OpenOptions) -> Result<Self, Error> {
        if iface.is_empty() || iface.len() > 15 || iface.contains(['/', ':', ' ']) {
            return Err(Error::BadSpec {
                spec: iface.to_string(),
                reason:
                    "a network interface name is 1..15 characters (can0, vcan0), or use vbus:NAME"
                        .into(),
            });
        }
        let name = iface.to_string();
        match kernel_has_can() {
            Err(libc::EAFNOSUPPORT) => return Err(Error::NoKernelCan { iface: name }),
            Err(e) => {
                return Err(Error::Io {
                    bus: name,
                    op: "create a CAN socket",
                    cause: io::Error::from_raw_os_error(e),
                });
            }
            Ok(()) => {}
        }
        let sock = match CanFdSocket::open(iface) {
            Ok(s) => s,
            Err(e) => {
                return Err(match io_kind(&e) {
                    Some(libc::ENODEV) if interface_exists(iface) => Error::NotCan {
                        iface: name,
                        what: "the interface".into(),
                    },
                    Some(libc::ENODEV) => Error::NoSuchInterface { iface: name },
                    Some(libc::EAFNOSUPPORT) => Error::NoKernelCan { iface: name },
                    _ => Error::Io {
                        bus: name,
                        op: "open the CAN socket",
                        cause: e,
                    },
                });
            }
        };
        let fd = sock.as_raw_fd();
        // The ioctl reaches the device through any socket; sysfs is the
        // fallback where a kernel refuses it on CAN sockets.
        let mtu = match interface_mtu(fd, iface) {
            Ok(m) => m,
            Err(e) => std::fs::read_to_string(format!("/sys/class/net/{iface}/mtu"))
                .ok()
                .and_then(|t| t.trim().parse().ok())
                .ok_or_else(|| Error::Io {
                    bus: name.clone(),
                    op: "read the interface MTU",
                    cause: e,
                })?,
        };
        if mtu != CAN_MTU && mtu != CANFD_MTU {
            return Err(Error::NotCan {
                iface: name,
                what: format!("an interface with MTU {mtu}"),
            });
        }
        let setup = |op: &'static str, r: io::Result<()>| {
            r.map_err(|e| Error::Io {
                bus: name.clone(),
                op,
                cause: e,
            })
        };
        setup("set non-blocking", sock.set_nonblocking(true))?;
        setup("set loopback", sock.set_loopback(true))?;
        setup(
            "set receive-own-messages",
            sock.set_recv_own_msgs(opts.receive_own),
        )?;
        setup("enable receive timestamps", sock.set_recv_timestamp(true))?;
        setup(
            "set the error mask",
            sock.set_error_filter(CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED),
        )?;
        Ok(Self {
            iface: name,
            sock,
            mtu,
            counters: Counters::default(),
        })
    }

    /// The interface MTU (16 classic, 72 CAN FD) as read at open.
    pub fn mtu(&self) -> usize {
        self.mtu
    }

    fn err(&self, op: &'static str, e: io::Error) -> Error {
        match io_kind(&e) {
            Some(libc::ENETDOWN) => Error::InterfaceDown {
                iface: self.iface.clone(),
            },
            Some(libc::ENODEV) | Some(libc::ENXIO) => Error::NoSuchInterface {
                iface: self.iface.clone(),
            },
            Some(libc::ENOBUFS) | Some(libc::EAGAIN) => Error::TxQueueFull {
                bus: self.iface.clone(),
            },
            _ => Error::Io {
                bus: self.iface.clone(),
                op,
                cause: e,
            },
        }
    }

    /// Waits until readable (or an error is pending), at most `timeout`.
    fn wait_readable(&self, timeout: Duration) -> Result<bool, Error> {
        let mut pfd = libc::pollfd {
            fd: self.sock.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        let ts = libc::timespec {
            tv_sec: timeout.as_secs().min(i32::MAX as u64) as libc::time_t,
            tv_nsec: libc::c_long::from(timeout.subsec_nanos() as i32),
        };
        // SAFETY: one valid pollfd, a valid timeout, no signal mask change.
        let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
        if r < 0 {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::Interrupted {
                return Ok(false);
            }
            return Err(self.err("poll", e));
        }
        Ok(r > 0)
    }

    /// One `recvmsg`: `Ok(None)` when nothing is queued.
    fn read_one(&self) -> Result<Option<RawRx>, Error> {
        #[repr(C, align(8))]
        struct Ctrl([u8; 256]);
        let mut buf = [0u8; CANFD_MTU];
        let mut ctrl = Ctrl([0; 256]);
        let mut iov = libc::iovec {
            iov_base: buf.as_mut_ptr().cast(),
            iov_len: buf.len(),
        };
        // SAFETY: `msghdr` is plain data; all-zero is valid before filling.
        let mut msg: libc::msghdr = unsafe { std::mem::zeroed() };
        msg.msg_iov = &mut iov;
        msg.msg_iovlen = 1;
        msg.msg_control = ctrl.0.as_mut_ptr().cast();
        msg.msg_controllen = ctrl.0.len() as _;
        // SAFETY: the buffers outlive the call and their lengths are right.
        let n = unsafe { libc::recvmsg(self.sock.as_raw_fd(), &mut msg, libc::MSG_DONTWAIT) };
        if n < 0 {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::WouldBlock || e.kind() == io::ErrorKind::Interrupted {
                return Ok(None);
            }
            return Err(self.err("receive", e));
        }
        let mut kernel_ns = None;
        // SAFETY: walking the control messages the kernel wrote into `ctrl`,
        // with the libc CMSG helpers and bounds from `msg`.
        unsafe {
            let mut c = libc::CMSG_FIRSTHDR(&msg);
            while !c.is_null() {
                if (*c).cmsg_level == libc::SOL_SOCKET
                    && (*c).cmsg_type == libc::SO_TIMESTAMPNS
                    && (*c).cmsg_len as usize
                        >= libc::CMSG_LEN(std::mem::size_of::<libc::timespec>() as u32) as usize
                {
                    let ts = std::ptr::read_unaligned(libc::CMSG_DATA(c).cast::<libc::timespec>());
                    if ts.tv_sec > 0 {
                        kernel_ns = Some(ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64);
                    }
                }
                c = libc::CMSG_NXTHDR(&msg, c);
            }
        }
        let own = msg.msg_flags & libc::MSG_CONFIRM != 0;
        Ok(Some(RawRx {
            n: n as usize,
            buf,
            kernel_ns,
            own,
        }))
    }

    fn to_frame(&self, raw: &RawRx) -> Result<Option<Frame>, Error> {
        let can_id = u32::from_ne_bytes([raw.buf[0], raw.buf[1], raw.buf[2], raw.buf[3]]);
        if can_id & CAN_ERR_FLAG != 0 {
            Counters::inc(&self.counters.error_frames);
            if can_id & CAN_ERR_BUSOFF != 0 {
                Counters::inc(&self.counters.bus_off_events);
                return Err(Error::BusOff {
                    bus: self.iface.clone(),
                });
            }
            return Ok(None);
        }
        let id = if can_id & CAN_EFF_FLAG != 0 {
            CanId::extended(can_id & 0x1FFF_FFFF)?
        } else {
            CanId::standard((can_id & 0x7FF) as u16)?
        };
        let len = usize::from(raw.buf[4]);
        let frame = match raw.n {
            CAN_MTU if can_id & CAN_RTR_FLAG != 0 => Frame::remote(id, raw.buf[4].min(8))?,
            CAN_MTU => Frame::classic(id, &raw.buf[8..8 + len.min(8)])?,
            CANFD_MTU => {
                let flags = raw.buf[5];
                Frame::fd_padded(id, &raw.buf[8..8 + len.min(64)], flags & CANFD_BRS != 0)?
                    .with_esi(flags & CANFD_ESI != 0)
            }
            n => {
                return Err(Error::Io {
                    bus: self.iface.clone(),
                    op: "receive",
                    cause: io::Error::new(
                        io::ErrorKind::InvalidData,
                        format!("{n}-byte read is neither a CAN nor a CAN FD frame"),
                    ),
                });
            }
        };
        Ok(Some(frame))
    }
}

struct RawRx {
    n: usize,
    buf: [u8; CANFD_MTU],
    kernel_ns: Option<u64>,
    own: bool,
}

fn to_socketcan(frame: &Frame) -> Option<CanAnyFrame> {
    let id: Id = match frame.id() {
        CanId::Standard(i) => Id::Standard(StandardId::new(i)?),
        CanId::Extended(i) => Id::Extended(ExtendedId::new(i)?),
    };
    match frame.kind() {
        sled_protocol::FrameKind::Classic => CanDataFrame::new(id, frame.data()).map(Into::into),
        sled_protocol::FrameKind::Remote { dlc } => {
            CanRemoteFrame::new_remote(id, usize::from(dlc)).map(Into::into)
        }
        sled_protocol::FrameKind::Fd { brs, esi } => {
            let mut flags = FdFlags::empty();
            if brs {
                flags |= FdFlags::BRS;
            }
            if esi {
                flags |= FdFlags::ESI;
            }
            CanFdFrame::with_flags(id, frame.data(), flags).map(Into::into)
        }
    }
}

impl Transport for SocketCan {
    fn name(&self) -> &str {
        &self.iface
    }

    fn send(&self, frame: &Frame) -> Result<(), Error> {
        if frame.is_fd() && self.mtu < CANFD_MTU {
            return Err(Error::FrameTooLarge {
                bus: self.iface.clone(),
                len: frame.len(),
                mtu: self.mtu,
            });
        }
        let any = to_socketcan(frame).ok_or_else(|| {
            Error::Protocol(sled_protocol::Error::BadFrame(format!(
                "{frame} cannot be built as a SocketCAN frame"
            )))
        })?;
        match self.sock.write_frame(&any) {
            Ok(()) => {
                Counters::inc(&self.counters.tx_frames);
                Ok(())
            }
            Err(e) if io_kind(&e) == Some(libc::EINVAL) && frame.is_fd() => {
                // The MTU changed since open (`ip link set ... mtu 16`).
                let mtu = interface_mtu(self.sock.as_raw_fd(), &self.iface).unwrap_or(CAN_MTU);
                Err(Error::FrameTooLarge {
                    bus: self.iface.clone(),
                    len: frame.len(),
                    mtu,
                })
            }
            Err(e) => Err(self.err("send", e)),
        }
    }

    fn recv_timeout(&self, timeout: Duration) -> Result<Option<Received>, Error> {
        let start = Instant::now();
        loop {
            if let Some(raw) = self.read_one()? {
                let picked_up = monotonic_now();
                if let Some(frame) = self.to_frame(&raw)? {
                    Counters::inc(&self.counters.rx_frames);
                    let (timestamp, source) = match raw.kernel_ns {
                        Some(ns) => (realtime_to_monotonic(ns), TimestampSource::Kernel),
                        None => (picked_up, TimestampSource::Userspace),
                    };
                    return Ok(Some(Received {
                        frame,
                        timestamp,
                        source,
                        own: raw.own,
                        bus_seq: None,
                    }));
                }
                continue;
            }
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Ok(None);
            }
            self.wait_readable(timeout - elapsed)?;
        }
    }

    fn set_filters(&self, filters: &[Filter]) -> Result<(), Error> {
        let r = if filters.is_empty() {
            self.sock.set_filter_accept_all()
        } else {
            let list: Vec<CanFilter> = filters
                .iter()
                .map(|f| {
                    let mut id = f.id;
                    if f.extended {
                        id |= CAN_EFF_FLAG;
                    }
                    if f.inverted {
                        id |= CAN_INV_FILTER;
                    }
                    CanFilter::new(id, (f.mask & 0x1FFF_FFFF) | CAN_EFF_FLAG)
                })
                .collect();
            self.sock.set_filters(&list)
        };
        r.map_err(|e| self.err("set filters", e))
    }

    fn fd_capable(&self) -> bool {
        self.mtu >= CANFD_MTU
    }

    fn stats(&self) -> TransportStats {
        self.counters.snapshot()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_convert_to_socketcan() {
        use socketcan::Frame as _;
        let f = Frame::fd(CanId::standard(0x123).unwrap(), &[1; 12], true).unwrap();
        match to_socketcan(&f).unwrap() {
            CanAnyFrame::Fd(fd) => {
                assert!(fd.is_brs());
                assert_eq!(fd.data(), &[1; 12]);
                assert_eq!(fd.raw_id(), 0x123);
            }
            other => panic!("{other:?}"),
        }
        let c = Frame::classic(CanId::extended(0x1234_5678).unwrap(), &[9]).unwrap();
        match to_socketcan(&c).unwrap() {
            CanAnyFrame::Normal(n) => assert!(n.is_extended()),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn bad_names_are_refused_before_any_syscall() {
        for n in ["", "vbus:x", "a/b", "averyveryverylongname"] {
            assert!(
                matches!(
                    SocketCan::open(n, &OpenOptions::default()),
                    Err(Error::BadSpec { .. })
                ),
                "{n}"
            );
        }
    }
}
