//! The generated codec against the DBC model it was generated from:
//! round trips of every message, agreement with the run-time decoder signal
//! for signal, and malformed frames counted instead of panicking.
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use sled_protocol::msg::{self, Message};
use sled_protocol::{CanId, CanMessage, Database, Decoder, Error, Frame, builtin};

fn db() -> &'static Database {
    builtin().unwrap()
}

/// A payload with every signal set to a random valid raw value.
fn valid_payload(m: &sled_protocol::MessageDef, seeds: &[u64]) -> Vec<u8> {
    let mut data = vec![0u8; m.len];
    for (s, seed) in m.signals.iter().zip(seeds.iter().cycle()) {
        let raw: i128 = if !s.values.is_empty() {
            i128::from(s.values[(*seed as usize) % s.values.len()].0)
        } else {
            let (mut lo, mut hi) = s.raw_limits();
            if let (Some(min), Some(max)) = (s.min, s.max) {
                // Raw limits of the physical range (factor > 0 here).
                lo = lo.max(((min - s.offset) / s.factor).ceil() as i128);
                hi = hi.min(((max - s.offset) / s.factor).floor() as i128);
            }
            let span = (hi - lo + 1) as u128;
            // Mix in the ends of the range, where rounding bites.
            match seed % 7 {
                0 => lo,
                1 => hi,
                _ => lo + ((*seed as u128 * 0x9E37_79B9) % span) as i128,
            }
        };
        s.insert(&mut data, raw);
    }
    data
}

fn frame_for(m: &sled_protocol::MessageDef, data: &[u8]) -> Frame {
    let id = if m.extended {
        CanId::extended(m.id).unwrap()
    } else {
        CanId::standard(m.id as u16).unwrap()
    };
    if m.fd {
        Frame::fd(id, data, m.brs).unwrap()
    } else {
        Frame::classic(id, data).unwrap()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, ..ProptestConfig::default() })]

    /// Valid payload → typed message → payload is the identity, and the
    /// typed values equal the run-time decoder's, signal by signal.
    #[test]
    fn every_message_round_trips_and_agrees_with_the_model(
        which in 0usize..64,
        seeds in prop::collection::vec(any::<u64>(), 1..40),
    ) {
        let db = db();
        let m = &db.messages[which % db.messages.len()];
        let data = valid_payload(m, &seeds);
        let frame = frame_for(m, &data);
        let typed = Message::decode(&frame).unwrap();
        prop_assert_eq!(typed.name(), m.name.as_str());
        let again = typed.to_frame().unwrap();
        prop_assert_eq!(again, frame);
        let dynamic = db.decode(&frame).unwrap();
        let mut visited = Vec::new();
        typed.visit_signals(&mut |name, v| visited.push((name, v)));
        prop_assert_eq!(visited.len(), dynamic.signals.len());
        for ((name, v), d) in visited.iter().zip(&dynamic.signals) {
            prop_assert_eq!(*name, d.signal.name.as_str());
            prop_assert!((v - d.value).abs() <= 1e-9 * d.value.abs().max(1.0), "{} {} vs {}", name, v, d.value);
        }
    }

    /// Any bytes with any identifier: decoded or refused with a reason, never
    /// a panic; the typed and run-time decoders accept exactly the same
    /// frames; accepted frames re-encode to the same defined bits.
    #[test]
    fn arbitrary_frames_never_panic(
        id in 0u16..0x800,
        use_known in any::<bool>(),
        which in 0usize..64,
        fd in any::<bool>(),
        len in 0usize..=64,
        bytes in prop::collection::vec(any::<u8>(), 64),
    ) {
        let db = db();
        let id = if use_known { db.messages[which % db.messages.len()].id as u16 } else { id };
        let id = CanId::standard(id).unwrap();
        let frame = if fd { Frame::fd_padded(id, &bytes[..len], true).unwrap() } else { Frame::classic(id, &bytes[..len.min(8)]).unwrap() };
        let mut dec = Decoder::new();
        let typed = dec.decode_result(&frame);
        let dynamic = db.decode(&frame);
        prop_assert_eq!(typed.is_ok(), dynamic.is_ok(), "{:?} vs {:?}", typed, dynamic);
        if let Ok(m) = typed {
            let again = m.to_frame().unwrap();
            // Undefined bits are zero on re-encoding; defined ones match.
            let model = db.message_by_id(id.raw(), false).unwrap();
            for s in &model.signals {
                prop_assert_eq!(s.extract(again.data()), s.extract(frame.data()), "{}", s.name);
            }
            prop_assert_eq!(dec.stats().decoded, 1);
        } else {
            prop_assert_eq!(dec.stats().refused(), 1);
        }
    }

    /// Physical values round to the nearest step, within half a step.
    #[test]
    fn scaled_values_round_to_the_nearest_step(a in -655.36f64..655.34, v in -32.768f64..32.767, p in -2147.0f64..2147.0) {
        let m = msg::SledMotion { seq: 1, node_time_us: 2, accel_mps2: a, velocity_mps: v, position_m: p, valve_pos_pct: 0.0 };
        let back = msg::SledMotion::from_frame(&m.to_frame().unwrap()).unwrap();
        prop_assert!((back.accel_mps2 - a).abs() <= 0.01 + 1e-9);
        prop_assert!((back.velocity_mps - v).abs() <= 0.0005 + 1e-12);
        prop_assert!((back.position_m - p).abs() <= 0.5e-6 + 1e-9);
    }
}

#[test]
fn malformed_frames_are_counted_by_reason() {
    let mut dec = Decoder::new();
    let hb = msg::HostHeartbeat {
        counter: 3,
        host_state: msg::HostState::Armed,
        protocol_version: 1,
    };
    let good = hb.to_frame().unwrap();
    assert!(dec.decode(&good).is_some());
    // Wrong length.
    let short = Frame::classic(good.id(), &good.data()[..2]).unwrap();
    assert!(matches!(
        dec.decode_result(&short),
        Err(Error::WrongLength { .. })
    ));
    // CAN FD frame with a classic message's identifier.
    let fd = Frame::fd(good.id(), &[0; 8], false).unwrap();
    assert!(matches!(
        dec.decode_result(&fd),
        Err(Error::WrongFormat { .. })
    ));
    // A host state that is not in the value table.
    let bad = Frame::classic(good.id(), &[3, 200, 1]).unwrap();
    assert!(matches!(
        dec.decode_result(&bad),
        Err(Error::BadValue { .. })
    ));
    // An identifier the database does not have.
    let unknown = Frame::classic(CanId::standard(0x7AB).unwrap(), &[1]).unwrap();
    assert!(matches!(
        dec.decode_result(&unknown),
        Err(Error::UnknownId { .. })
    ));
    assert!(dec.decode(&unknown).is_none());
    let st = dec.stats();
    assert_eq!(
        (
            st.decoded,
            st.wrong_length,
            st.wrong_format,
            st.bad_value,
            st.unknown_id
        ),
        (1, 1, 1, 1, 2)
    );
    assert_eq!(st.unknown_ids.values().sum::<u64>(), 2);
    let text = st.to_string();
    assert!(
        text.contains("4 refused") || text.contains("5 refused"),
        "{text}"
    );
    assert!(text.contains("7AB"), "{text}");
}

#[test]
fn out_of_range_values_are_refused_on_encode() {
    let arm = msg::HostArm {
        token: 1,
        profile_crc: 2,
        arm_window_s: 61,
        ..Default::default()
    };
    assert!(matches!(arm.to_frame(), Err(Error::OutOfRange { .. })));
    let m = msg::SledMotion {
        accel_mps2: 700.0,
        ..Default::default()
    };
    assert!(matches!(m.to_frame(), Err(Error::OutOfRange { .. })));
    let m = msg::SledMotion {
        velocity_mps: f64::NAN,
        ..Default::default()
    };
    assert!(m.to_frame().is_err());
    let s = msg::HostSetpoint {
        accel_demand_mps2: -655.37,
        ..Default::default()
    };
    assert!(s.to_frame().is_err());
}

#[test]
fn generated_constants_match_the_dbc() {
    let db = db();
    assert_eq!(msg::MESSAGES.len(), db.messages.len());
    for (info, m) in msg::MESSAGES.iter().zip(&db.messages) {
        assert_eq!(info.name, m.name);
        assert_eq!(info.id.raw(), m.id);
        assert_eq!((info.len, info.fd, info.brs), (m.len, m.fd, m.brs));
        assert_eq!(info.cycle_time_ms, m.cycle_time_ms);
        assert_eq!(info.sample_rate_hz, m.sample_rate_hz);
        assert_eq!(info.sender, m.sender);
    }
    assert_eq!(u32::from(msg::PROTOCOL_VERSION), db.protocol_version);
    assert_eq!(msg::DaqSeatSamples::LEN, 64);
    let s = msg::DaqSeatSamples::default();
    assert_eq!((s.sample.len(), s.sample[0].len()), (5, 6));
    let d = msg::DaqDummySamples::default();
    assert_eq!((d.sample.len(), d.sample[0].len()), (7, 4));
    assert_eq!(msg::HostProfileData::default().accel_mps2.len(), 31);
}

#[test]
fn sample_block_layout_is_set_major() {
    let mut s = msg::DaqSeatSamples {
        seq: 9,
        node_time_us: 0xABCDEF,
        ..Default::default()
    };
    s.sample[2][3] = -1234;
    let f = s.to_frame().unwrap();
    // Set 2, input 3 sits at bit 32 + 16 * (2 * 6 + 3).
    let off = (32 + 16 * 15) / 8;
    assert_eq!(&f.data()[off..off + 2], &(-1234i16).to_le_bytes());
    assert_eq!(&f.data()[1..4], &[0xEF, 0xCD, 0xAB]);
    let db = db();
    let d = db.decode(&f).unwrap();
    let v = d
        .signals
        .iter()
        .find(|v| v.signal.name == "Sample_2_3")
        .unwrap();
    assert_eq!(v.value, -1234.0);
}
