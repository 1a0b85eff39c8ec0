//! The shipped configuration files, embedded in the binary so `sledctl`
//! works from any directory: the pulse catalog, the mock and lab rigs, seat
//! presets A/B/C, the mock rig's sensor file and the example tests. The files under `rig-config/` are
//! the source; these are the same bytes.

use sled_pulse::Catalog;

use crate::error::{ConfigError, Diagnostic};
use crate::{RigConfig, SeatPreset, TestConfig, parse_pulses, parse_rig, parse_seat, parse_test};

/// Every shipped file: its path in the repository and its text.
pub const FILES: &[(&str, &str)] = &[
    (
        "rig-config/pulses/fig17.toml",
        include_str!("../../../rig-config/pulses/fig17.toml"),
    ),
    (
        "rig-config/pulses/fig3.toml",
        include_str!("../../../rig-config/pulses/fig3.toml"),
    ),
    (
        "rig-config/pulses/regulatory.toml",
        include_str!("../../../rig-config/pulses/regulatory.toml"),
    ),
    (
        "rig-config/rigs/mock.toml",
        include_str!("../../../rig-config/rigs/mock.toml"),
    ),
    (
        "rig-config/sensors/mock.toml",
        include_str!("../../../rig-config/sensors/mock.toml"),
    ),
    (
        "rig-config/rigs/lab-can0.toml",
        include_str!("../../../rig-config/rigs/lab-can0.toml"),
    ),
    (
        "rig-config/seats/A.toml",
        include_str!("../../../rig-config/seats/A.toml"),
    ),
    (
        "rig-config/seats/B.toml",
        include_str!("../../../rig-config/seats/B.toml"),
    ),
    (
        "rig-config/seats/C.toml",
        include_str!("../../../rig-config/seats/C.toml"),
    ),
    (
        "rig-config/tests/standard.toml",
        include_str!("../../../rig-config/tests/standard.toml"),
    ),
    (
        "rig-config/tests/far25-562-test2.toml",
        include_str!("../../../rig-config/tests/far25-562-test2.toml"),
    ),
];

/// A shipped file's text by its repository path.
pub fn file(path: &str) -> Option<&'static str> {
    FILES.iter().find(|(p, _)| *p == path).map(|(_, t)| *t)
}

fn get(path: &str) -> Result<&'static str, ConfigError> {
    file(path).ok_or_else(|| {
        ConfigError::Invalid(vec![Diagnostic {
            file: path.to_string(),
            line: 1,
            column: 1,
            field: String::new(),
            message: "not a shipped file".into(),
        }])
    })
}

/// The shipped pulse catalog: Figure 17, the Figure 3 families and the
/// regulatory pulses.
pub fn catalog() -> Result<Catalog, ConfigError> {
    let mut all = Catalog::new();
    for (path, text) in FILES
        .iter()
        .filter(|(p, _)| p.starts_with("rig-config/pulses/"))
    {
        let c = parse_pulses(path, text)?;
        all.extend(c).map_err(|e| {
            ConfigError::Invalid(vec![Diagnostic {
                file: (*path).to_string(),
                line: 1,
                column: 1,
                field: String::new(),
                message: e.to_string(),
            }])
        })?;
    }
    Ok(all)
}

/// The mock rig (userspace virtual bus).
pub fn mock_rig() -> Result<RigConfig, ConfigError> {
    let path = "rig-config/rigs/mock.toml";
    let text = get(path)?;
    let mut rig = parse_rig(path, text)?;
    crate::sensor::attach(&mut rig, path, text, |p| get(p).map(str::to_string))?;
    Ok(rig)
}

/// The example lab rig on `can0`.
pub fn lab_rig() -> Result<RigConfig, ConfigError> {
    let path = "rig-config/rigs/lab-can0.toml";
    parse_rig(path, get(path)?)
}

/// Seat preset `A`, `B` or `C`.
pub fn seat_preset(name: &str) -> Result<SeatPreset, ConfigError> {
    let path = format!("rig-config/seats/{}.toml", name.trim().to_ascii_uppercase());
    let text = file(&path).ok_or_else(|| {
        ConfigError::Invalid(vec![Diagnostic {
            file: name.to_string(),
            line: 1,
            column: 1,
            field: "seat".into(),
            message: format!(
                "no built-in seat preset `{name}`: expected A, B or C, or a path to a preset file"
            ),
        }])
    })?;
    parse_seat(&path, text)
}

/// The report's standard case (pulse 3, preset B, 5660 lbf, QUO 0.2).
pub fn standard_test() -> Result<TestConfig, ConfigError> {
    let path = "rig-config/tests/standard.toml";
    parse_test(path, get(path)?, &catalog()?)
}

/// The example 14 CFR 25.562 test 2.
pub fn far25_test2() -> Result<TestConfig, ConfigError> {
    let path = "rig-config/tests/far25-562-test2.toml";
    parse_test(path, get(path)?, &catalog()?)
}
