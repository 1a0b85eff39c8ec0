//! The shared file's layout (`#[repr(C)]`, the same in every process that maps it): the
//! header, the member slots with their transmit queues, the ring of frames on the wire; and
//! how a frame is packed into atomic words and back.

use std::sync::atomic::{AtomicU32, AtomicU64};

use sled_protocol::{CanId, Frame};

use super::{MAX_MEMBERS, RING, TX_QUEUE};

#[repr(C)]
pub(super) struct TxEntry {
    pub(super) enq_ns: AtomicU64,
    pub(super) tx_seq: AtomicU64,
    pub(super) meta: AtomicU64,
    pub(super) data: [AtomicU64; 8],
}

#[repr(C)]
pub(super) struct MemberSlot {
    pub(super) state: AtomicU32,
    pub(super) pid: AtomicU32,
    pub(super) generation: AtomicU64,
    pub(super) tx_head: AtomicU64,
    pub(super) tx_tail: AtomicU64,
    pub(super) tx_seq: AtomicU64,
    pub(super) bus_off_from_ns: AtomicU64,
    pub(super) bus_off_until_ns: AtomicU64,
    pub(super) bus_off_events: AtomicU64,
    pub(super) tx_loss_ppm: AtomicU32,
    pub(super) rx_loss_ppm: AtomicU32,
    pub(super) rx_delay_ns: AtomicU64,
    pub(super) txq: [TxEntry; TX_QUEUE],
}

#[repr(C)]
pub(super) struct Slot {
    pub(super) stamp: AtomicU64,
    pub(super) start_ns: AtomicU64,
    pub(super) end_ns: AtomicU64,
    pub(super) meta: AtomicU64,
    pub(super) tx_seq: AtomicU64,
    pub(super) data: [AtomicU64; 8],
}

#[repr(C)]
pub(super) struct MutexCell(pub(super) std::cell::UnsafeCell<libc::pthread_mutex_t>);

#[repr(C, align(64))]
pub(super) struct Header {
    pub(super) magic: AtomicU64,
    pub(super) version: AtomicU32,
    pub(super) init_done: AtomicU32,
    pub(super) layout_size: AtomicU64,
    pub(super) nominal_bps: AtomicU32,
    pub(super) data_bps: AtomicU32,
    pub(super) fd: AtomicU32,
    pub(super) priority_inheritance: AtomicU32,
    pub(super) lock: MutexCell,
    pub(super) doorbell: AtomicU32,
    pub(super) waiters: AtomicU32,
    pub(super) commit_seq: AtomicU64,
    pub(super) bus_free_ns: AtomicU64,
    pub(super) next_event_ns: AtomicU64,
    pub(super) last_gc_ns: AtomicU64,
    pub(super) rng: AtomicU64,
    pub(super) loss_ppm: AtomicU32,
    pub(super) error_ppm: AtomicU32,
    pub(super) st_frames: AtomicU64,
    pub(super) st_lost: AtomicU64,
    pub(super) st_errors: AtomicU64,
    pub(super) st_dropped: AtomicU64,
    pub(super) st_recoveries: AtomicU64,
    pub(super) st_busy_ns: AtomicU64,
}

#[repr(C)]
pub(super) struct Shared {
    pub(super) header: Header,
    pub(super) members: [MemberSlot; MAX_MEMBERS],
    pub(super) ring: [Slot; RING],
}

pub(super) const LAYOUT_SIZE: usize = std::mem::size_of::<Shared>();

pub(super) fn ppm(p: f64) -> u32 {
    (p.clamp(0.0, 1.0) * 1e6).round() as u32
}

/// Packs a frame's identifier and format (and the sender) into one word.
pub(super) fn pack_meta(frame: &Frame, sender: usize) -> u64 {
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

pub(super) fn unpack_frame(meta: u64, words: &[u64; 8]) -> Option<Frame> {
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

pub(super) fn frame_words(frame: &Frame) -> [u64; 8] {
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

pub(super) fn sender_of(meta: u64) -> usize {
    (meta >> 56) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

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
