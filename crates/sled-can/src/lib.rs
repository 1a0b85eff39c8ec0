//! CAN transports behind one small trait.
//!
//! - [`Transport`]: send; receive with a timestamp (blocking with a timeout,
//!   or polling with a zero timeout from a real-time thread); filters.
//! - [`socketcan::SocketCan`]: real interfaces and the kernel's vcan,
//!   classic and CAN FD.
//! - [`vbus`]: a userspace virtual bus with vcan semantics for machines
//!   whose kernel has no SocketCAN, across processes, paced by bit time;
//!   and the same bus in one process for unit tests.
//! - [`clock`]: the injected clock the whole project uses.
//! - [`sim`]: what a node of a deterministic co-simulation looks like.
//!
//! Open a bus by name with [`open`]: `can0`, `vcan0`, or `vbus:NAME`
//! (optionally `vbus:NAME?bitrate=500k&dbitrate=2M&fd=1&own=1`).

pub mod clock;
pub mod player;
pub mod sim;
pub mod socketcan;
pub mod transport;
pub mod vbus;

pub use sled_protocol::{CanId, Frame, FrameKind};
pub use transport::{
    Error, Filter, OpenOptions, Received, TimestampSource, Transport, TransportStats,
};

/// Whether a bus name is the userspace virtual bus (`vbus:NAME`).
pub fn is_vbus(spec: &str) -> bool {
    spec.starts_with("vbus:")
}

/// Whether no real sled can be on this bus: the userspace virtual bus, or a
/// SocketCAN interface the kernel made without hardware (vcan, vxcan: its
/// sysfs entry lives under `/sys/devices/virtual/net/`). A physical
/// interface, or one whose kind cannot be told, counts as real.
pub fn is_virtual(spec: &str) -> bool {
    if is_vbus(spec) {
        return true;
    }
    let entry = std::path::Path::new("/sys/class/net").join(spec);
    std::fs::canonicalize(entry).is_ok_and(|p| p.starts_with("/sys/devices/virtual/"))
}

/// Opens a bus by name: `vbus:NAME[?settings]` is the virtual bus, anything
/// else a SocketCAN interface.
pub fn open(spec: &str, opts: &OpenOptions) -> Result<Box<dyn Transport>, Error> {
    if is_vbus(spec) {
        let s = vbus::VbusSpec::parse(spec)?;
        let bus = vbus::Vbus::open(&s.name, s.config)?;
        let opts = OpenOptions {
            receive_own: s.receive_own.unwrap_or(opts.receive_own),
        };
        Ok(Box::new(bus.join(opts)?))
    } else {
        Ok(Box::new(socketcan::SocketCan::open(spec, opts)?))
    }
}

/// A name for the bus safe to print as a candump interface column
/// (`vbus:rig` stays as it is; can-utils and cantools take any non-blank word).
pub fn log_name(spec: &str) -> &str {
    spec.split('?').next().unwrap_or(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn virtual_buses_are_told_from_real_interfaces() {
        assert!(is_virtual("vbus:anything"));
        // Unknown: counts as real (the safe side for the timer check).
        assert!(!is_virtual("no-such-can9"));
        // The loopback interface is made by the kernel without hardware.
        if std::path::Path::new("/sys/class/net/lo").exists() {
            assert!(is_virtual("lo"));
        }
    }
}
