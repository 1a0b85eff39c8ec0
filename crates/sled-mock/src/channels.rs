//! Which simulator output each DAQ channel measures.
//!
//! In order: the channel's `[mock.channel.NAME] source`; else the design
//! variable its `sim` names (so the measured channel and the simulated one it
//! is compared with have the same sign convention); else by its name:
//!
//! | channel name | output | why |
//! | --- | --- | --- |
//! | `pelvis_accel_x`, `head_accel_x`, `chest_accel_x`, `seat_accel_x` | `ACCX1`, `ACCX6`, `ACCX4`, `ACCXS` | absolute x acceleration, x forward (SAE J211) |
//! | `…_accel_z` | `−ACCY1`, `−ACCY6`, `−ACCY4`, `−ACCYS` | SAE J211 z is down, the model's y is up |
//! | `…_accel_y` | `0` | the model is planar: no lateral motion (the input reads its noise) |
//! | a design-variable name (`belt_load`, `harness_load`, …) | that design variable | |
//! | a Table I code, any case (`pb`, `ACCX6`) | that channel | |
//!
//! Values are converted from the model's units (lb, in, G, in/s) to the
//! channel's unit. A DAQ channel none of these fits is a configuration error
//! naming the key that would fix it.

use sled_config::mock::OutputSource;
use sled_config::{ChannelConfig, SimOutput};
use sled_model::{CHANNELS, Sample, UNITS};
use sled_units::convert_value;

use crate::Error;
use crate::seat::Outputs;

/// A field of a [`Sample`].
#[derive(Debug, Clone, Copy, PartialEq)]
enum Field {
    AccX(usize),
    AccY(usize),
    Pb,
    Ph,
    Pc,
    Ryf,
    Ryr,
    Rsx,
    /// Anything else, by its index in [`CHANNELS`] (slower: builds the row).
    Index(usize),
}

impl Field {
    fn of(code: &str) -> Option<Field> {
        let index = CHANNELS.iter().position(|c| *c == code)?;
        let digit = |p: &str| -> Option<usize> {
            let rest = code.strip_prefix(p)?;
            if rest == "S" {
                Some(0)
            } else {
                rest.parse::<usize>().ok().filter(|i| (1..=8).contains(i))
            }
        };
        Some(if let Some(i) = digit("ACCX") {
            Field::AccX(i)
        } else if let Some(i) = digit("ACCY") {
            Field::AccY(i)
        } else {
            match code {
                "PB" => Field::Pb,
                "PH" => Field::Ph,
                "PC" => Field::Pc,
                "RYF" => Field::Ryf,
                "RYR" => Field::Ryr,
                "RSX" => Field::Rsx,
                _ => Field::Index(index),
            }
        })
    }

    fn get(self, s: &Sample) -> f64 {
        match self {
            Field::AccX(i) => s.accx_g[i],
            Field::AccY(i) => s.accy_g[i],
            Field::Pb => s.pb_lbf,
            Field::Ph => s.ph_lbf,
            Field::Pc => s.pc_lbf,
            Field::Ryf => s.ryf_lbf,
            Field::Ryr => s.ryr_lbf,
            Field::Rsx => s.rsx_lbf,
            Field::Index(i) => s.values().get(i).copied().unwrap_or(0.0),
        }
    }
}

/// How a channel's physical value is taken from the model's outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pick {
    Model { field: FieldRef, factor: f64 },
    Design { output: SimOutput, factor: f64 },
    Zero,
}

/// Opaque reference to a simulator field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldRef(Field);

impl Pick {
    /// The channel's physical value, in its unit.
    #[inline]
    pub fn value(&self, o: &Outputs) -> f64 {
        match *self {
            Pick::Model { field, factor } => field.0.get(&o.sample) * factor,
            Pick::Design { output, factor } => design_value(o, output) * factor,
            Pick::Zero => 0.0,
        }
    }

    /// The output as written for people (`-ACCY6`, `belt_load`, `0`).
    pub fn describe(&self, source: &OutputSource) -> String {
        match source {
            OutputSource::Model { code, sign } => {
                format!("{}{code}", if *sign < 0.0 { "-" } else { "" })
            }
            OutputSource::Sim { output, sign } => {
                format!("{}{}", if *sign < 0.0 { "-" } else { "" }, output.name())
            }
            OutputSource::Zero => "0 (noise only)".into(),
        }
    }
}

fn design_value(o: &Outputs, output: SimOutput) -> f64 {
    let d = &o.design;
    match output {
        SimOutput::SeatDisplacement => d.seat_displacement_in,
        SimOutput::BeltLoad => d.belt_load_lbf,
        SimOutput::FrontLegVertical => d.front_leg_vertical_lbf,
        SimOutput::RearLegVertical => d.rear_leg_vertical_lbf,
        SimOutput::HorizontalSeat => d.horizontal_seat_lbf,
        SimOutput::PelvisDisplacement => d.pelvis_displacement_in,
        SimOutput::PelvisDecel => d.pelvis_decel_g,
        SimOutput::HeadVelocity => d.head_velocity_ips,
        SimOutput::HarnessLoad => d.harness_load_lbf,
        SimOutput::BeltStretch => d.belt_stretch_in,
    }
}

/// The unit a design variable is in (`sled_model::DesignVariables`).
/// The unit the simulator gives `output` in (`sled_model::DesignVariables::signals`).
fn design_unit(output: SimOutput) -> Result<&'static str, Error> {
    sled_model::DesignVariables::signal_unit(output.name())
        .ok_or_else(|| Error::Config(format!("no simulator output `{}`", output.name())))
}

/// The built-in mapping by channel name.
pub fn by_name(name: &str) -> Option<OutputSource> {
    let body = [
        ("pelvis", "1"),
        ("head", "6"),
        ("chest", "4"),
        ("seat", "S"),
    ];
    for (part, i) in body {
        for (axis, sign, prefix) in [("x", 1.0, "ACCX"), ("z", -1.0, "ACCY")] {
            if name == format!("{part}_accel_{axis}") {
                let code = format!("{prefix}{i}");
                let code = CHANNELS.iter().find(|c| **c == code)?;
                return Some(OutputSource::Model { code, sign });
            }
        }
        if name == format!("{part}_accel_y") {
            return Some(OutputSource::Zero);
        }
    }
    if let Some(output) = SimOutput::from_name(name) {
        return Some(OutputSource::Sim { output, sign: 1.0 });
    }
    let upper = name.to_ascii_uppercase();
    CHANNELS
        .iter()
        .find(|c| **c == upper)
        .map(|code| OutputSource::Model { code, sign: 1.0 })
}

/// The source of a DAQ channel: explicit, by `sim`, or by name.
pub fn source_of(
    ch: &ChannelConfig,
    explicit: Option<OutputSource>,
) -> Result<OutputSource, Error> {
    if let Some(s) = explicit {
        return Ok(s);
    }
    if let Some(output) = ch.sim {
        return Ok(OutputSource::Sim { output, sign: 1.0 });
    }
    by_name(&ch.name).ok_or_else(|| {
        Error::Config(format!(
            "channel `{}`: the mock rig does not know which simulator output it measures; add `[mock.channel.{}]` with `source = \"CODE\"` (a Table I channel such as `ACCX6` or `-ACCY6`, a design variable such as `belt_load`, or `0`)",
            ch.name, ch.name
        ))
    })
}

/// The pick for a source, converting into the channel's unit.
pub fn pick(ch: &ChannelConfig, src: &OutputSource) -> Result<Pick, Error> {
    let conv = |from: &str, sign: f64| -> Result<f64, Error> {
        convert_value(1.0, from, &ch.unit)
            .map(|f| f * sign)
            .map_err(|e| {
                Error::Config(format!(
                    "channel `{}`: cannot measure an output in `{from}` in `{}`: {e}",
                    ch.name, ch.unit
                ))
            })
    };
    match *src {
        OutputSource::Model { code, sign } => {
            let i = CHANNELS
                .iter()
                .position(|c| *c == code)
                .ok_or_else(|| Error::Config(format!("no simulator channel `{code}`")))?;
            let unit = match UNITS[i] {
                "G" => "g",
                u => u,
            };
            let field = Field::of(code)
                .ok_or_else(|| Error::Config(format!("no simulator channel `{code}`")))?;
            Ok(Pick::Model {
                field: FieldRef(field),
                factor: conv(unit, sign)?,
            })
        }
        OutputSource::Sim { output, sign } => Ok(Pick::Design {
            output,
            factor: conv(design_unit(output)?, sign)?,
        }),
        OutputSource::Zero => Ok(Pick::Zero),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_map_to_model_outputs_with_sae_signs() {
        assert_eq!(
            by_name("head_accel_z"),
            Some(OutputSource::Model {
                code: "ACCY6",
                sign: -1.0
            })
        );
        assert_eq!(
            by_name("pelvis_accel_x"),
            Some(OutputSource::Model {
                code: "ACCX1",
                sign: 1.0
            })
        );
        assert_eq!(by_name("head_accel_y"), Some(OutputSource::Zero));
        assert_eq!(
            by_name("belt_load"),
            Some(OutputSource::Sim {
                output: SimOutput::BeltLoad,
                sign: 1.0
            })
        );
        assert_eq!(
            by_name("tac6"),
            Some(OutputSource::Model {
                code: "TAC6",
                sign: 1.0
            })
        );
        assert_eq!(by_name("spare_input"), None);
    }

    #[test]
    fn fields_read_the_sample() {
        let mut s = Sample::default();
        s.accx_g[6] = -12.5;
        s.accy_g[0] = 3.0;
        s.pb_lbf = 2000.0;
        s.v6_ips = 40.0;
        let o = Outputs {
            sample: s,
            design: s.design(),
        };
        for (code, want) in [
            ("ACCX6", -12.5),
            ("ACCYS", 3.0),
            ("PB", 2000.0),
            ("V6", 40.0),
        ] {
            let f = Field::of(code).unwrap();
            assert_eq!(f.get(&o.sample), want, "{code}");
        }
        let head_kn = Pick::Design {
            output: SimOutput::BeltLoad,
            factor: convert_value(1.0, "lbf", "kN").unwrap(),
        };
        assert!((head_kn.value(&o) - 8.896_443).abs() < 1e-5);
    }
}
