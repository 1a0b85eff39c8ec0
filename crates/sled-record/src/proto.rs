//! The binary (protobuf) encoding of signal blocks and raw CAN frames, and its schemas.
//!
//! JSON cannot keep up with a crash DAQ (256 channels at 20 kHz: docs/performance.md), so
//! signal groups and CAN frames are written as protobuf messages, with the schema of each
//! topic in the file as a `FileDescriptorSet` (MCAP schema encoding `protobuf`), which
//! Foxglove and the Python `mcap-protobuf-support` package decode without any `.proto` file.
//!
//! - A **signal block** is one message per group per block of consecutive rows (the rows of a
//!   group within [`crate::RecordOptions::block_interval`] of log time of the first one): the
//!   first row's log time (`block_t0_ns`, also the message's log time), each row's time as
//!   the difference from the row before (`block_dt_ns`, zigzag varints; 0 for the first), and
//!   one packed `repeated double` per signal, named as the signal, in its unit. A group
//!   sampled at 2 kHz or slower gets one row per message (so Foxglove plots every sample at
//!   its own time); a 20 kHz DAQ gets 10 rows per message (the default 0.5 ms).
//! - A **CAN frame** is one message per frame: `bus_time_ns`, `id`, the flags as booleans and
//!   `data` as bytes (the field names of the JSON encoding, `bus_time` as ns).
//!
//! The schemas are built at run time from the group's signal names (they are the field
//! names), as `prost-types` descriptors: no `protoc`, no generated code. The messages are
//! written and read by hand here: a block is a few tags and `memcpy`s of little-endian
//! doubles, which is the whole point of the encoding.

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

use crate::types::{CanFrame, FrameFlags};

/// The MCAP message and schema encodings of the binary topics.
pub const ENCODING: &str = "protobuf";
/// The field names of a block's times, which no signal of a group may take.
pub const BLOCK_T0_FIELD: &str = "block_t0_ns";
pub const BLOCK_DT_FIELD: &str = "block_dt_ns";
/// Field numbers: the times, then signal `k` at `FIRST_SIGNAL_FIELD + k`.
const T0_NUM: u32 = 1;
const DT_NUM: u32 = 2;
const FIRST_SIGNAL_FIELD: u32 = 3;
/// The schema name of a CAN frame (as in the JSON encoding).
pub const CAN_FRAME_SCHEMA: &str = "sledctl.CanFrame";

const WIRE_VARINT: u32 = 0;
const WIRE_FIXED64: u32 = 1;
const WIRE_LEN: u32 = 2;

/// A protobuf identifier made of a group path segment (`daq-0` -> `daq_0`, `0x` -> `_0x`).
fn ident(segment: &str) -> String {
    let mut s: String = segment
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}

/// The full message name of a group's block (`sledctl.measured.sled`,
/// `sledctl.sim.lockstep.loads`): also the MCAP schema name, as Foxglove requires.
pub fn block_schema_name(kind_name: &str, group: &str) -> String {
    let mut parts = vec!["sledctl".to_string()];
    parts.extend(kind_name.split('.').map(ident));
    parts.extend(group.split('/').map(ident));
    parts.join(".")
}

fn field(name: &str, number: u32, label: Label, ty: Type) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(number as i32),
        label: Some(label as i32),
        r#type: Some(ty as i32),
        // The field's JSON name is its own name: Foxglove shows the signal as named.
        json_name: Some(name.to_string()),
        ..Default::default()
    }
}

fn descriptor_set(full_name: &str, message: DescriptorProto) -> Vec<u8> {
    let (package, _) = full_name.rsplit_once('.').unwrap_or(("", full_name));
    let file = FileDescriptorProto {
        name: Some(format!("{}.proto", full_name.replace('.', "/"))),
        package: (!package.is_empty()).then(|| package.to_string()),
        message_type: vec![message],
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// The `FileDescriptorSet` of a group's block message named `full_name`, one packed
/// `repeated double` per field (`fields`, in the order of the row's values).
pub fn block_descriptor(full_name: &str, fields: &[String]) -> Vec<u8> {
    let short = full_name.rsplit('.').next().unwrap_or(full_name);
    let mut fs = vec![
        field(BLOCK_T0_FIELD, T0_NUM, Label::Optional, Type::Fixed64),
        field(BLOCK_DT_FIELD, DT_NUM, Label::Repeated, Type::Sint64),
    ];
    for (k, name) in fields.iter().enumerate() {
        fs.push(field(
            name,
            FIRST_SIGNAL_FIELD + k as u32,
            Label::Repeated,
            Type::Double,
        ));
    }
    descriptor_set(
        full_name,
        DescriptorProto {
            name: Some(short.to_string()),
            field: fs,
            ..Default::default()
        },
    )
}

/// The `FileDescriptorSet` of `sledctl.CanFrame`.
pub fn can_frame_descriptor() -> Vec<u8> {
    let mut fs = vec![
        field("bus_time_ns", 1, Label::Optional, Type::Fixed64),
        field("id", 2, Label::Optional, Type::Uint32),
    ];
    for (k, name) in FLAG_FIELDS.iter().enumerate() {
        fs.push(field(name.0, 3 + k as u32, Label::Optional, Type::Bool));
    }
    fs.push(field("data", 10, Label::Optional, Type::Bytes));
    descriptor_set(
        CAN_FRAME_SCHEMA,
        DescriptorProto {
            name: Some("CanFrame".into()),
            field: fs,
            ..Default::default()
        },
    )
}

/// The flags of a frame in field order (fields 3..=9).
const FLAG_FIELDS: [(&str, FrameFlags); 7] = [
    ("extended", FrameFlags::EXTENDED),
    ("fd", FrameFlags::FD),
    ("brs", FrameFlags::BRS),
    ("esi", FrameFlags::ESI),
    ("error", FrameFlags::ERROR),
    ("rtr", FrameFlags::RTR),
    ("tx", FrameFlags::TX),
];

fn push_varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

fn push_tag(buf: &mut Vec<u8>, number: u32, wire: u32) {
    push_varint(buf, u64::from((number << 3) | wire));
}

fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

fn unzigzag(v: u64) -> i64 {
    ((v >> 1) as i64) ^ -((v & 1) as i64)
}

/// Writes one CAN frame's protobuf message into `buf` (cleared first).
pub fn frame(buf: &mut Vec<u8>, f: &CanFrame) {
    buf.clear();
    push_tag(buf, 1, WIRE_FIXED64);
    buf.extend_from_slice(&f.bus_time_ns.to_le_bytes());
    if f.id != 0 {
        push_tag(buf, 2, WIRE_VARINT);
        push_varint(buf, u64::from(f.id));
    }
    for (k, (_, flag)) in FLAG_FIELDS.iter().enumerate() {
        if f.flags.contains(*flag) {
            push_tag(buf, 3 + k as u32, WIRE_VARINT);
            buf.push(1);
        }
    }
    let data = f.payload();
    if !data.is_empty() {
        push_tag(buf, 10, WIRE_LEN);
        push_varint(buf, data.len() as u64);
        buf.extend_from_slice(data);
    }
}

/// The rows of one group being gathered into a block on the writer thread (allocated once at
/// registration, reused for every block).
#[derive(Debug, Clone)]
pub struct Block {
    t0_ns: u64,
    last_ns: u64,
    rows: usize,
    /// `block_dt_ns`, already as zigzag varints.
    dt: Vec<u8>,
    /// One column of values per signal.
    columns: Vec<Vec<f64>>,
}

impl Block {
    pub fn new(width: usize) -> Self {
        Block {
            t0_ns: 0,
            last_ns: 0,
            rows: 0,
            dt: Vec::with_capacity(256),
            columns: (0..width).map(|_| Vec::with_capacity(64)).collect(),
        }
    }

    pub fn width(&self) -> usize {
        self.columns.len()
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// The log time of the first row (the block message's log time).
    pub fn t0_ns(&self) -> u64 {
        self.t0_ns
    }

    /// Whether a row at `t_ns` belongs to the next block: this one holds `max_rows`, or the
    /// row is `interval_ns` or more after the first.
    pub fn is_full_for(&self, t_ns: u64, interval_ns: u64, max_rows: usize) -> bool {
        self.rows > 0 && (self.rows >= max_rows || t_ns.saturating_sub(self.t0_ns) >= interval_ns)
    }

    /// Adds a row (as many values as the group has signals; extra values are ignored).
    pub fn push(&mut self, t_ns: u64, values: &[f64]) {
        if self.rows == 0 {
            self.t0_ns = t_ns;
            self.last_ns = t_ns;
        }
        let dt = t_ns as i128 - self.last_ns as i128;
        push_varint(
            &mut self.dt,
            zigzag(dt.clamp(i64::MIN.into(), i64::MAX.into()) as i64),
        );
        self.last_ns = t_ns;
        for (col, v) in self.columns.iter_mut().zip(values) {
            col.push(*v);
        }
        self.rows += 1;
    }

    /// Writes the block's protobuf message into `buf` (cleared first) and empties the block.
    pub fn take_into(&mut self, buf: &mut Vec<u8>) {
        buf.clear();
        push_tag(buf, T0_NUM, WIRE_FIXED64);
        buf.extend_from_slice(&self.t0_ns.to_le_bytes());
        push_tag(buf, DT_NUM, WIRE_LEN);
        push_varint(buf, self.dt.len() as u64);
        buf.extend_from_slice(&self.dt);
        for (k, col) in self.columns.iter_mut().enumerate() {
            push_tag(buf, FIRST_SIGNAL_FIELD + k as u32, WIRE_LEN);
            push_varint(buf, (col.len() * 8) as u64);
            for v in col.iter() {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            col.clear();
        }
        self.dt.clear();
        self.rows = 0;
    }
}

/// Why a protobuf message could not be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeError(pub &'static str);

struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
}

enum Value<'a> {
    Varint(u64),
    Fixed64(u64),
    Len(&'a [u8]),
    Fixed32,
}

impl<'a> Cursor<'a> {
    fn varint(&mut self) -> Result<u64, DecodeError> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = *self
                .data
                .get(self.pos)
                .ok_or(DecodeError("a varint runs past the end"))?;
            self.pos += 1;
            v |= u64::from(b & 0x7f) << shift;
            if b < 0x80 {
                return Ok(v);
            }
        }
        Err(DecodeError("a varint is longer than 10 bytes"))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|e| *e <= self.data.len())
            .ok_or(DecodeError("a field runs past the end"))?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    /// The next field (number, value), or `None` at the end.
    fn field(&mut self) -> Result<Option<(u32, Value<'a>)>, DecodeError> {
        if self.pos >= self.data.len() {
            return Ok(None);
        }
        let tag = self.varint()?;
        let number =
            u32::try_from(tag >> 3).map_err(|_| DecodeError("a field number is too large"))?;
        let value = match (tag & 7) as u32 {
            WIRE_VARINT => Value::Varint(self.varint()?),
            WIRE_FIXED64 => {
                let b = self.take(8)?;
                Value::Fixed64(u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
            }
            WIRE_LEN => {
                let n = usize::try_from(self.varint()?)
                    .map_err(|_| DecodeError("a length is too large"))?;
                Value::Len(self.take(n)?)
            }
            5 => {
                self.take(4)?;
                Value::Fixed32
            }
            _ => return Err(DecodeError("a field has an unknown wire type")),
        };
        Ok(Some((number, value)))
    }
}

/// Reads a CAN frame message.
pub fn parse_frame(data: &[u8]) -> Result<CanFrame, DecodeError> {
    let mut c = Cursor { data, pos: 0 };
    let (mut bus_time, mut id, mut flags, mut payload) = (0u64, 0u32, FrameFlags::empty(), &[][..]);
    while let Some((number, value)) = c.field()? {
        match (number, value) {
            (1, Value::Fixed64(v)) => bus_time = v,
            (2, Value::Varint(v)) => id = v as u32,
            (3..=9, Value::Varint(v)) => {
                flags.set(FLAG_FIELDS[(number - 3) as usize].1, v != 0);
            }
            (10, Value::Len(b)) => payload = b,
            _ => {}
        }
    }
    Ok(CanFrame::new(id, flags, payload, bus_time))
}

/// The row times of a block message: (rows, first, last) log time in ns.
pub fn block_times(data: &[u8]) -> Result<(u64, u64, u64), DecodeError> {
    let mut rows = 0u64;
    let (mut first, mut last) = (u64::MAX, 0u64);
    for_each_time(data, |t| {
        rows += 1;
        first = first.min(t);
        last = last.max(t);
    })?;
    if rows == 0 {
        return Ok((0, 0, 0));
    }
    Ok((rows, first, last))
}

fn for_each_time(data: &[u8], mut f: impl FnMut(u64)) -> Result<(), DecodeError> {
    let mut c = Cursor { data, pos: 0 };
    let (mut t0, mut dts) = (0u64, &[][..]);
    while let Some((number, value)) = c.field()? {
        match (number, value) {
            (T0_NUM, Value::Fixed64(v)) => t0 = v,
            (DT_NUM, Value::Len(b)) => dts = b,
            _ => {}
        }
    }
    let mut d = Cursor { data: dts, pos: 0 };
    let mut t = t0 as i128;
    while d.pos < dts.len() {
        t += i128::from(unzigzag(d.varint()?));
        f(t.clamp(0, u64::MAX.into()) as u64);
    }
    Ok(())
}

/// Reads a block message of a group of `width` signals: calls `f(t_ns, values)` per row, a
/// value NaN where its column is missing or short.
pub fn parse_block(
    data: &[u8],
    width: usize,
    mut f: impl FnMut(u64, &[f64]),
) -> Result<(), DecodeError> {
    let mut columns: Vec<&[u8]> = vec![&[]; width];
    let mut c = Cursor { data, pos: 0 };
    while let Some((number, value)) = c.field()? {
        if let (n, Value::Len(b)) = (number, value)
            && n >= FIRST_SIGNAL_FIELD
            && let Some(col) = columns.get_mut((n - FIRST_SIGNAL_FIELD) as usize)
        {
            *col = b;
        }
    }
    let mut row = vec![f64::NAN; width];
    let mut k = 0usize;
    for_each_time(data, |t| {
        for (v, col) in row.iter_mut().zip(&columns) {
            *v = col
                .get(8 * k..8 * k + 8)
                .and_then(|b| b.try_into().ok())
                .map_or(f64::NAN, f64::from_le_bytes);
        }
        f(t, &row);
        k += 1;
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn frames_round_trip_every_flag_and_length() {
        for (id, flags, len) in [
            (0u32, FrameFlags::empty(), 0usize),
            (0x7ff, FrameFlags::TX | FrameFlags::RTR, 8),
            (
                0x1fff_ffff,
                FrameFlags::EXTENDED | FrameFlags::FD | FrameFlags::BRS | FrameFlags::ESI,
                64,
            ),
            (0x123, FrameFlags::ERROR, 3),
        ] {
            let payload: Vec<u8> = (0..len).map(|k| (k * 37) as u8).collect();
            let f = CanFrame::new(id, flags, &payload, 1_734_000_000_123_456_789);
            let mut buf = Vec::new();
            frame(&mut buf, &f);
            assert_eq!(parse_frame(&buf).unwrap(), f);
        }
    }

    #[test]
    fn blocks_round_trip_times_and_values_bit_for_bit() {
        let mut b = Block::new(3);
        let rows: Vec<(u64, [f64; 3])> = vec![
            (1_000, [1.5, f64::NAN, -0.0]),
            (1_050, [f64::INFINITY, 2.0e-300, 3.0]),
            (1_020, [4.0, 5.0, 6.0]), // out of order: a negative difference
            (u64::MAX / 2, [7.0, 8.0, 9.0]),
        ];
        for (t, v) in &rows {
            b.push(*t, v);
        }
        assert_eq!(b.rows(), 4);
        let mut buf = Vec::new();
        b.take_into(&mut buf);
        assert!(b.is_empty());
        let mut back = Vec::new();
        parse_block(&buf, 3, |t, v| back.push((t, v.to_vec()))).unwrap();
        assert_eq!(back.len(), rows.len());
        for ((t, v), (bt, bv)) in rows.iter().zip(&back) {
            assert_eq!(t, bt);
            for (a, b) in v.iter().zip(bv) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
        }
        assert_eq!(block_times(&buf).unwrap(), (4, 1_000, u64::MAX / 2));
        // A reader that knows fewer signals reads the ones it knows; more, NaN for the rest.
        let mut wide = Vec::new();
        parse_block(&buf, 4, |_, v| wide.push(v[3])).unwrap();
        assert!(wide.iter().all(|v| v.is_nan()));
    }

    #[test]
    fn blocks_split_on_rows_and_interval() {
        let mut b = Block::new(1);
        assert!(!b.is_full_for(0, 1_000, 2));
        b.push(100, &[1.0]);
        assert!(!b.is_full_for(1_099, 1_000, 2));
        assert!(b.is_full_for(1_100, 1_000, 2));
        b.push(200, &[1.0]);
        assert!(b.is_full_for(300, 1_000, 2));
    }

    #[test]
    fn damaged_messages_are_errors_not_panics() {
        let mut b = Block::new(2);
        b.push(5, &[1.0, 2.0]);
        let mut buf = Vec::new();
        b.take_into(&mut buf);
        for cut in 0..buf.len() {
            let _ = parse_block(&buf[..cut], 2, |_, _| {});
            let _ = block_times(&buf[..cut]);
            let _ = parse_frame(&buf[..cut]);
        }
        assert!(parse_block(&[0x0f], 2, |_, _| {}).is_err());
        assert!(parse_frame(&[0x0a, 0x05, 1]).is_err());
    }

    #[test]
    fn descriptors_name_every_field_as_the_schema_says() {
        let set = FileDescriptorSet::decode(
            &block_descriptor("sledctl.measured.sled", &["a".into(), "b_2".into()])[..],
        )
        .unwrap();
        let file = &set.file[0];
        assert_eq!(file.package(), "sledctl.measured");
        let m = &file.message_type[0];
        assert_eq!(m.name(), "sled");
        let names: Vec<&str> = m.field.iter().map(|f| f.name()).collect();
        assert_eq!(names, ["block_t0_ns", "block_dt_ns", "a", "b_2"]);
        assert_eq!(
            block_schema_name("sim.lockstep", "daq-1/0x"),
            "sledctl.sim.lockstep.daq_1._0x"
        );
        let can = FileDescriptorSet::decode(&can_frame_descriptor()[..]).unwrap();
        assert_eq!(can.file[0].message_type[0].field.len(), 10);
    }
}
