//! Decoding with bookkeeping: every frame is decoded or counted by why it
//! was refused (unknown identifier, wrong length, wrong format, bad value),
//! so a receiver reports malformed traffic instead of panicking on it.

use std::collections::BTreeMap;
use std::fmt;

use crate::Error;
use crate::frame::{CanId, Frame};
use crate::msg::Message;

/// At most this many distinct unknown identifiers are remembered.
const MAX_UNKNOWN_IDS: usize = 64;

/// Counters of a [`Decoder`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DecodeStats {
    pub decoded: u64,
    pub unknown_id: u64,
    pub wrong_length: u64,
    pub wrong_format: u64,
    pub bad_value: u64,
    /// Frames per unknown identifier (the first 64 identifiers seen).
    pub unknown_ids: BTreeMap<CanId, u64>,
    /// Refused frames per known message name.
    pub refused_by_message: BTreeMap<String, u64>,
    /// The most recent refusal.
    pub last_error: Option<Error>,
}

impl DecodeStats {
    /// Frames refused for any reason.
    pub fn refused(&self) -> u64 {
        self.unknown_id + self.wrong_length + self.wrong_format + self.bad_value
    }

    /// Counts one refusal.
    pub fn count(&mut self, err: &Error) {
        match err {
            Error::UnknownId { id } => {
                self.unknown_id += 1;
                if self.unknown_ids.len() < MAX_UNKNOWN_IDS || self.unknown_ids.contains_key(id) {
                    *self.unknown_ids.entry(*id).or_default() += 1;
                }
            }
            Error::WrongLength { message, .. } => {
                self.wrong_length += 1;
                *self
                    .refused_by_message
                    .entry(message.to_string())
                    .or_default() += 1;
            }
            Error::WrongFormat { message, .. } => {
                self.wrong_format += 1;
                *self
                    .refused_by_message
                    .entry(message.to_string())
                    .or_default() += 1;
            }
            Error::BadValue { message, .. } | Error::OutOfRange { message, .. } => {
                self.bad_value += 1;
                *self
                    .refused_by_message
                    .entry(message.to_string())
                    .or_default() += 1;
            }
            Error::BadFrame(_) | Error::Dbc(_) | Error::BadKey(_) | Error::BadRate(_) => {
                self.wrong_format += 1
            }
        }
        self.last_error = Some(err.clone());
    }
}

impl fmt::Display for DecodeStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} decoded, {} refused ({} unknown id, {} wrong length, {} wrong format, {} bad value)",
            self.decoded,
            self.refused(),
            self.unknown_id,
            self.wrong_length,
            self.wrong_format,
            self.bad_value
        )?;
        if !self.unknown_ids.is_empty() {
            let ids: Vec<String> = self
                .unknown_ids
                .iter()
                .map(|(id, n)| format!("{id}×{n}"))
                .collect();
            write!(f, "; unknown ids {}", ids.join(" "))?;
        }
        if let Some(e) = &self.last_error {
            write!(f, "; last: {e}")?;
        }
        Ok(())
    }
}

/// Decodes frames of the generated codec and keeps [`DecodeStats`].
#[derive(Debug, Clone, Default)]
pub struct Decoder {
    stats: DecodeStats,
}

impl Decoder {
    pub fn new() -> Self {
        Self::default()
    }

    /// The message, or `None` (counted) if the frame is not a valid one.
    pub fn decode(&mut self, frame: &Frame) -> Option<Message> {
        self.decode_result(frame).ok()
    }

    /// Like [`Decoder::decode`] but hands back the reason.
    pub fn decode_result(&mut self, frame: &Frame) -> Result<Message, Error> {
        match Message::decode(frame) {
            Ok(m) => {
                self.stats.decoded += 1;
                Ok(m)
            }
            Err(e) => {
                self.stats.count(&e);
                Err(e)
            }
        }
    }

    pub fn stats(&self) -> &DecodeStats {
        &self.stats
    }
}
