//! SocketCAN against the kernel's vcan driver: classic and CAN FD
//! send/receive, own frames, filters, kernel timestamps, MTU refusal, and an
//! interface going down under a running receiver.
//!
//! These need a kernel with AF_CAN and the vcan module. Where there is none
//! (these build machines) each test prints why it skipped and passes; the
//! qemu VM of `scripts/vcan-vm` runs them against a real kernel.
//!
//! The interface is `$SLEDCTL_VCAN` (default `vcan0`). Tests that change
//! links (MTU, down) make their own `vcan` with `ip` and skip if they cannot.
//! Inside the VM (`SLEDCTL_IN_VCAN_VM`, set by `scripts/vcan-vm`) or with
//! `SLEDCTL_VCAN_REQUIRED=1`, a skip is a failure: a run that was meant to
//! test the kernel path must not pass by testing nothing.
#![allow(clippy::unwrap_used)]

use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, Instant};

use sled_can::clock::monotonic_now;
use sled_can::socketcan::SocketCan;
use sled_can::{CanId, Error, Filter, Frame, OpenOptions, TimestampSource, Transport};

/// Whether this run must exercise the kernel (no skipping).
fn required() -> bool {
    std::env::var_os("SLEDCTL_IN_VCAN_VM").is_some()
        || std::env::var("SLEDCTL_VCAN_REQUIRED").is_ok_and(|v| v == "1")
}

/// Skips the calling test with a reason, or fails it where skipping is not allowed.
fn skip(reason: &str) {
    assert!(!required(), "kernel vcan required here, but: {reason}");
    eprintln!("kernel vcan test skipped: {reason}");
}

fn iface() -> String {
    std::env::var("SLEDCTL_VCAN").unwrap_or_else(|_| "vcan0".into())
}

/// Opens the test interface, or says why the test is skipped.
fn open(name: &str, opts: OpenOptions) -> Option<SocketCan> {
    match SocketCan::open(name, &opts) {
        Ok(s) => Some(s),
        Err(e) if e.is_no_kernel_can() => {
            skip(&e.to_string());
            None
        }
        Err(e) => panic!("opening {name}: {e}"),
    }
}

fn sid(id: u16) -> CanId {
    CanId::standard(id).unwrap()
}

fn recv_matching(s: &SocketCan, id: u16, timeout: Duration) -> Option<sled_can::Received> {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if let Some(r) = s.recv_timeout(Duration::from_millis(50)).unwrap()
            && r.frame.id() == sid(id)
        {
            return Some(r);
        }
    }
    None
}

/// A vcan interface of our own, made with `ip`; removed on drop.
struct OwnVcan(String);

impl OwnVcan {
    fn new(tag: &str, mtu: Option<u32>) -> Option<Self> {
        let name = format!("sv{tag}{}", std::process::id() % 100_000);
        let ip = |args: &[&str]| {
            Command::new("ip")
                .args(args)
                .output()
                .map(|o| o.status.success())
                .unwrap_or(false)
        };
        if !ip(&["link", "add", "dev", &name, "type", "vcan"]) {
            skip("cannot create a vcan interface with `ip` (not root, or no vcan module)");
            return None;
        }
        let me = Self(name.clone());
        if let Some(m) = mtu
            && !ip(&["link", "set", &name, "mtu", &m.to_string()])
        {
            skip(&format!("cannot set the MTU of {name}"));
            return None;
        }
        if !ip(&["link", "set", &name, "up"]) {
            skip(&format!("cannot bring {name} up"));
            return None;
        }
        Some(me)
    }

    fn set_down(&self) -> bool {
        Command::new("ip")
            .args(["link", "set", &self.0, "down"])
            .status()
            .map(|s| s.success())
            .unwrap_or(false)
    }
}

impl Drop for OwnVcan {
    fn drop(&mut self) {
        let _ = Command::new("ip").args(["link", "del", &self.0]).status();
    }
}

#[test]
fn missing_interface_and_missing_kernel_support_are_told_apart() {
    match SocketCan::open("nosuchcan9", &OpenOptions::default()) {
        Err(e @ Error::NoSuchInterface { .. }) | Err(e @ Error::NoKernelCan { .. }) => {
            assert!(e.is_no_kernel_can());
            let text = e.to_string();
            assert!(
                text.contains("nosuchcan9")
                    && (text.contains("ENODEV") || text.contains("EAFNOSUPPORT")),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
    // `lo` exists but is not CAN: not-CAN on a CAN kernel, no-AF_CAN here.
    match SocketCan::open("lo", &OpenOptions::default()) {
        Err(Error::NotCan { .. }) | Err(Error::NoKernelCan { .. }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn classic_and_fd_frames_round_trip() {
    let Some(tx) = open(&iface(), OpenOptions::default()) else {
        return;
    };
    let rx = open(&iface(), OpenOptions::default()).unwrap();
    rx.set_filters(&[Filter::standard(0x3A0, 0x7F0)]).unwrap();
    let classic = Frame::classic(sid(0x3A1), &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap();
    tx.send(&classic).unwrap();
    let got = recv_matching(&rx, 0x3A1, Duration::from_secs(2)).expect("classic frame");
    assert_eq!(got.frame, classic);
    assert!(!got.own);
    if tx.fd_capable() {
        let fd = Frame::fd(sid(0x3A2), &[0x5A; 64], true).unwrap();
        tx.send(&fd).unwrap();
        let got = recv_matching(&rx, 0x3A2, Duration::from_secs(2)).expect("FD frame");
        // The kernel adds CANFD_FDF on receive; our frame keeps BRS/ESI only.
        assert!(got.frame.is_fd() && got.frame.brs());
        assert_eq!(got.frame.data(), fd.data());
        let ext = Frame::fd(CanId::extended(0x1B0_0000).unwrap(), &[1; 12], false).unwrap();
        rx.set_filters(&[]).unwrap();
        tx.send(&ext).unwrap();
        let deadline = Instant::now() + Duration::from_secs(2);
        let mut seen = false;
        while !seen && Instant::now() < deadline {
            if let Some(r) = rx.recv_timeout(Duration::from_millis(50)).unwrap() {
                seen = r.frame == ext;
            }
        }
        assert!(seen, "extended FD frame");
    } else {
        eprintln!(
            "{}: MTU {} (classic only), FD part skipped",
            iface(),
            tx.mtu()
        );
    }
}

#[test]
fn own_frames_come_back_marked_and_timestamps_are_kernel_ones() {
    let Some(me) = open(&iface(), OpenOptions { receive_own: true }) else {
        return;
    };
    me.set_filters(&[Filter::exact(sid(0x3B0))]).unwrap();
    let before = monotonic_now();
    me.send(&Frame::classic(sid(0x3B0), &[7]).unwrap()).unwrap();
    let got = recv_matching(&me, 0x3B0, Duration::from_secs(2)).expect("own frame");
    let after = monotonic_now();
    assert!(got.own, "MSG_CONFIRM marks own frames");
    assert_eq!(got.source, TimestampSource::Kernel);
    assert!(
        got.timestamp >= before - Duration::from_millis(5)
            && got.timestamp <= after + Duration::from_millis(5),
        "{} not in [{before}, {after}]",
        got.timestamp
    );
    let other = open(&iface(), OpenOptions::default()).unwrap();
    other.set_filters(&[Filter::exact(sid(0x3B1))]).unwrap();
    other
        .send(&Frame::classic(sid(0x3B1), &[8]).unwrap())
        .unwrap();
    assert!(
        recv_matching(&other, 0x3B1, Duration::from_millis(200)).is_none(),
        "own frames only on request"
    );
}

#[test]
fn filters_pass_only_matching_identifiers() {
    let Some(tx) = open(&iface(), OpenOptions::default()) else {
        return;
    };
    let rx = open(&iface(), OpenOptions::default()).unwrap();
    rx.set_filters(&[Filter::standard(0x3C0, 0x7F8), Filter::exact(sid(0x3D5))])
        .unwrap();
    for id in [0x3BF, 0x3C0, 0x3C7, 0x3C8, 0x3D5, 0x3D6] {
        tx.send(&Frame::classic(sid(id), &[]).unwrap()).unwrap();
    }
    let mut ids = Vec::new();
    while let Some(r) = rx.recv_timeout(Duration::from_millis(200)).unwrap() {
        ids.push(r.frame.id().raw());
    }
    assert_eq!(ids, vec![0x3C0, 0x3C7, 0x3D5]);
}

#[test]
fn fd_frame_larger_than_the_mtu_is_refused_clearly() {
    let Some(v) = OwnVcan::new("m", Some(16)) else {
        return;
    };
    let Some(s) = open(&v.0, OpenOptions::default()) else {
        return;
    };
    assert_eq!(s.mtu(), 16);
    assert!(!s.fd_capable());
    match s.send(&Frame::fd(sid(0x100), &[0; 64], true).unwrap()) {
        Err(
            e @ Error::FrameTooLarge {
                len: 64, mtu: 16, ..
            },
        ) => {
            assert!(e.to_string().contains("mtu 72"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    s.send(&Frame::classic(sid(0x100), &[1]).unwrap()).unwrap();
}

#[test]
fn interface_going_down_is_an_error_not_a_hang() {
    let Some(v) = OwnVcan::new("d", None) else {
        return;
    };
    let Some(s) = open(&v.0, OpenOptions::default()) else {
        return;
    };
    let s = Arc::new(s);
    let rx = Arc::clone(&s);
    // The bound is for a hang, not for speed: under qemu without KVM
    // (scripts/vcan-vm) `ip link set down` alone has taken seconds, and a
    // 5 s bound failed once in CI with the error still to come.
    let receiver = std::thread::spawn(move || {
        let deadline = Instant::now() + Duration::from_secs(60);
        while Instant::now() < deadline {
            match rx.recv_timeout(Duration::from_secs(1)) {
                Ok(_) => continue,
                Err(e) => return Some(e),
            }
        }
        None
    });
    std::thread::sleep(Duration::from_millis(100));
    assert!(v.set_down(), "ip link set down");
    let err = receiver
        .join()
        .unwrap()
        .expect("the receiver saw no error within 60 s");
    assert!(
        matches!(
            err,
            Error::InterfaceDown { .. } | Error::NoSuchInterface { .. }
        ),
        "{err}"
    );
    match s.send(&Frame::classic(sid(0x100), &[]).unwrap()) {
        Err(Error::InterfaceDown { .. }) => {}
        other => panic!("{other:?}"),
    }
}

/// Writes one raw `struct can_frame` with the error flag set, as a
/// controller's driver would report a bus error. vcan loops it back to the
/// sockets whose error mask matches its class bits.
fn send_error_frame(name: &str, class: u32) -> bool {
    use socketcan::Socket;
    use std::os::fd::AsRawFd;
    let Ok(raw) = socketcan::CanSocket::open(name) else {
        return false;
    };
    let mut buf = [0u8; 16];
    buf[..4].copy_from_slice(&(0x2000_0000u32 | class).to_ne_bytes());
    buf[4] = 8;
    // SAFETY: a 16-byte buffer written to a CAN_RAW socket's descriptor,
    // which lives until the end of this function.
    let n = unsafe { libc::write(raw.as_raw_fd(), buf.as_ptr().cast(), buf.len()) };
    n == 16
}

#[test]
fn error_frames_are_counted_and_bus_off_is_an_error() {
    let Some(s) = open(&iface(), OpenOptions::default()) else {
        return;
    };
    // A controller-problem error frame (CAN_ERR_CRTL): counted, not delivered.
    assert!(send_error_frame(&iface(), 0x04), "writing an error frame");
    let deadline = Instant::now() + Duration::from_secs(2);
    while s.stats().error_frames == 0 && Instant::now() < deadline {
        match s.recv_timeout(Duration::from_millis(50)) {
            Ok(Some(r)) => assert!(r.frame.id().raw() < 0x800, "{r:?}"),
            Ok(None) => {}
            Err(e) => panic!("a controller error frame is not fatal: {e}"),
        }
    }
    assert_eq!(s.stats().error_frames, 1);
    assert_eq!(s.stats().bus_off_events, 0);
    // Bus-off (CAN_ERR_BUSOFF): an error the caller must act on.
    assert!(send_error_frame(&iface(), 0x40), "writing a bus-off frame");
    let deadline = Instant::now() + Duration::from_secs(2);
    let err = loop {
        assert!(Instant::now() < deadline, "no bus-off reported within 2 s");
        if let Err(e) = s.recv_timeout(Duration::from_millis(50)) {
            break e;
        }
    };
    assert!(matches!(err, Error::BusOff { .. }), "{err}");
    assert!(err.to_string().contains(&iface()), "{err}");
    assert_eq!(s.stats().bus_off_events, 1);
    assert_eq!(s.stats().error_frames, 2);
}
