//! `sledctl profile --rig FILE --pulse ID`: the command trajectory the sled
//! would be sent for a pulse, and whether the rig can fly it — every limit
//! with its value, the need and the margin — before anything is armed.
//! Exits non-zero when the pulse cannot be flown.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use sled_pulse::profile;
use sled_pulse::text::{ProfileDoc, profile_text};
use sled_units::{Dimension, Expected, parse_as};

use super::common;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Rig file (or `mock` / `lab-can0` for the shipped rigs).
    #[arg(long, value_name = "FILE")]
    rig: PathBuf,
    /// Catalog id or pulse file.
    #[arg(long, value_name = "ID")]
    pulse: String,
    /// Payload (seat, dummy, fixture) instead of the rig's planned one, e.g. `180 kg`, `400 lb`.
    #[arg(long, value_name = "MASS")]
    payload: Option<String>,
    /// A directory of the lab's own pulse files.
    #[arg(long, env = "SLEDCTL_PULSES", value_name = "DIR")]
    pulses: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Write the trajectory (time_s, accel_mps2, velocity_mps, position_m,
    /// target_accel_mps2) to this CSV file (`-`: stdout).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let catalog = common::catalog(args.pulses.as_deref())?;
    let rig = common::rig(&args.rig)?;
    let pulse = common::pulse(&args.pulse, &catalog)?;
    let limits = match &args.payload {
        Some(text) => {
            let m = parse_as(text, &Expected::dim(Dimension::MASS))
                .with_context(|| format!("--payload `{text}`"))?;
            rig.rig_limits_with_payload(m.value_si())
        }
        None => rig.rig_limits(),
    };
    let p = profile(&pulse.shape, &limits).context("building the profile")?;
    let acceptance = pulse
        .acceptance
        .as_ref()
        .map(|r| r.evaluate(&p.command_series()));
    if let Some(path) = &args.csv {
        common::write_out(path, &p.trajectory.to_csv())?;
    }
    if args.json {
        let out = ProfileDoc {
            pulse: &pulse.id,
            rig: &rig.name,
            moving_mass_kg: limits.moving_mass_kg,
            profile: &p,
            command_acceptance: acceptance,
        };
        common::print(&(serde_json::to_string_pretty(&out)? + "\n"))?;
    } else if args.csv.as_deref() != Some(std::path::Path::new("-")) {
        common::print(&profile_text(&pulse.id, &rig.name, &p, acceptance.as_ref()))?;
    }
    if !p.feasible {
        eprintln!(
            "{} cannot be flown on rig `{}`: {}",
            pulse.id,
            rig.name,
            p.failures().join("; ")
        );
    }
    Ok(if p.feasible {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
