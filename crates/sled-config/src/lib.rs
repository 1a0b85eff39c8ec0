//! Rig, seat, channel, test and pulse-catalog configuration.
//!
//! TOML files under `rig-config/`, values written with their units (`5660
//! lbf`, `25 kN`, `25 g`, `200 ms`, `5 in`; imperial and SI both work, see
//! `sled-units`). Every problem becomes a [`Diagnostic`] naming the file,
//! line, column and field and saying what was expected; a file is read to
//! the end so that all of its problems are reported at once
//! ([`ConfigError::Invalid`] holds them in file order).
//!
//! Parsing is pure (`parse_*` take the file's name and text); [`load`] reads
//! files and resolves what a test refers to; [`builtin`] holds the shipped
//! files, embedded, so `sledctl` works from any directory. Values are handed
//! out in SI, except seat presets, which are in Table II's units.
#![forbid(unsafe_code)]

pub mod builtin;
pub mod catalog;
pub mod channel;
mod error;
pub mod key;
pub mod load;
pub mod mock;
pub mod protocol;
pub mod pulses;
pub mod rig;
pub mod seat;
pub mod sensor;
mod source;
pub mod test_def;
pub mod uncertainty;
pub mod walk;

pub use channel::{Calibration, Cfc, ChannelConfig, ChannelSource, SimOutput, SledSignal};
pub use error::{ConfigError, Diagnostic};
pub use rig::{
    CanConfig, CanMode, ControlConfig, DataAcceptance, KeySource, NodeConfig, NodeKind, RigConfig,
    SledConfig, Transport,
};
pub use seat::SeatPreset;
pub use sensor::{Sensor, SensorFile, SensorKind, UsedSensor};
pub use source::Source;
pub use test_def::{LoadLimiter, PulseRef, SeatRef, TestConfig};
pub use uncertainty::{Distribution, Reading, UncertainInput, UncertaintySpec, Written};

use sled_pulse::Catalog;
use walk::{Ctx, Table, parse_document};

/// What a configuration file is, from its top-level tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// `[rig]`: a rig.
    Rig,
    /// `[seat]`: a seat preset.
    Seat,
    /// `[test]`: a test definition.
    Test,
    /// `[[pulse]]` / `[[family]]`: pulse catalog entries.
    Pulses,
    /// A `.csv` table of (time, g): one tabulated pulse.
    PulseTable,
    /// `[[sensor]]`: a sensor file (crate::sensor).
    Sensors,
}

impl FileKind {
    /// A word for messages.
    pub fn name(self) -> &'static str {
        match self {
            FileKind::Rig => "rig",
            FileKind::Seat => "seat preset",
            FileKind::Test => "test",
            FileKind::Pulses => "pulse catalog",
            FileKind::PulseTable => "tabulated pulse",
            FileKind::Sensors => "sensor file",
        }
    }
}

fn run<T>(
    name: &str,
    text: &str,
    f: impl FnOnce(Table<'_, '_>, &mut Ctx<'_>) -> Option<T>,
) -> Result<T, ConfigError> {
    let src = Source::new(name, text);
    let mut ctx = Ctx::new(&src);
    let Some(doc) = parse_document(&src, &mut ctx) else {
        return Err(ConfigError::Invalid(ctx.into_diagnostics()));
    };
    let value = f(Table::root(&doc), &mut ctx);
    match value {
        Some(v) if !ctx.has_errors() => Ok(v),
        _ => {
            let mut d = ctx.into_diagnostics();
            if d.is_empty() {
                // A reader gave up without saying why: never pass silently.
                d.push(Diagnostic {
                    file: name.to_string(),
                    line: 1,
                    column: 1,
                    field: String::new(),
                    message: "the file is incomplete".into(),
                });
            }
            Err(ConfigError::Invalid(d))
        }
    }
}

/// Parses a rig file.
pub fn parse_rig(name: &str, text: &str) -> Result<RigConfig, ConfigError> {
    run(name, text, rig::parse)
}

/// Parses a seat preset file.
pub fn parse_seat(name: &str, text: &str) -> Result<SeatPreset, ConfigError> {
    run(name, text, seat::parse)
}

/// Parses a test definition; pulse and acceptance ids are checked against
/// `catalog`. Seat and pulse *files* it names are checked by [`load`].
pub fn parse_test(name: &str, text: &str, catalog: &Catalog) -> Result<TestConfig, ConfigError> {
    run(name, text, |t, ctx| test_def::parse(t, ctx, catalog))
}

/// Reads the `[uncertainty]` section of a seat preset or test file
/// (`None` when it has none); the file's other tables are not looked at
/// here (`parse_seat` / `parse_test` check them, and this section too).
pub fn parse_uncertainty(name: &str, text: &str) -> Result<Option<UncertaintySpec>, ConfigError> {
    run(name, text, |mut root, ctx| {
        uncertainty::parse_section(&mut root, ctx)
    })
}

/// Parses a pulse catalog file.
pub fn parse_pulses(name: &str, text: &str) -> Result<Catalog, ConfigError> {
    run(name, text, pulses::parse)
}

/// Parses a sensor file.
pub fn parse_sensors(name: &str, text: &str) -> Result<SensorFile, ConfigError> {
    run(name, text, sensor::parse)
}

/// Which kind of file `text` is, from its top-level keys.
pub fn detect_kind(name: &str, text: &str) -> Result<FileKind, ConfigError> {
    run(name, text, |mut root, ctx| {
        let kinds = [
            ("rig", FileKind::Rig),
            ("seat", FileKind::Seat),
            ("test", FileKind::Test),
            ("pulse", FileKind::Pulses),
            ("family", FileKind::Pulses),
            ("sensor", FileKind::Sensors),
        ];
        let found: Vec<FileKind> = kinds
            .iter()
            .filter(|(k, _)| root.has(k))
            .map(|(_, kind)| *kind)
            .collect();
        let mut distinct = found.clone();
        distinct.dedup();
        match distinct.as_slice() {
            [one] => Some(*one),
            [] => {
                ctx.error(
                    &(0..0),
                    "",
                    "not a sledctl configuration: expected a [rig], [seat] or [test] table, or [[pulse]] / [[family]] / [[sensor]] entries",
                );
                None
            }
            _ => {
                ctx.error(
                    &(0..0),
                    "",
                    "mixes kinds of configuration: a file is a rig, a seat preset, a test, a pulse catalog or a sensor file",
                );
                None
            }
        }
    })
}

/// Checks a file of any kind, reporting all of its problems.
pub fn check(name: &str, text: &str, catalog: &Catalog) -> Result<FileKind, ConfigError> {
    let kind = detect_kind(name, text)?;
    match kind {
        FileKind::Rig => parse_rig(name, text).map(|_| kind),
        FileKind::Seat => parse_seat(name, text).map(|_| kind),
        FileKind::Test => parse_test(name, text, catalog).map(|_| kind),
        FileKind::Pulses | FileKind::PulseTable => parse_pulses(name, text).map(|_| kind),
        FileKind::Sensors => parse_sensors(name, text).map(|_| kind),
    }
}
