//! Room for a shot's record, decided before anything is armed: what the shot will record per
//! second (from the plan and the rig), the record's estimated size
//! ([`sled_record::space::SizeModel`]), the free-space check (refused below three times the
//! estimate, naming free and needed space), the reservation and the fallback directory the
//! recorder is given, and the live view's tap ([`crate::runner::RunOptions::live`]).

use std::path::{Path, PathBuf};

use sled_config::NodeKind;
use sled_record::RecordOptions;
use sled_record::space::{self, RecordLoad, SizeModel};

use crate::error::Result;
use crate::lockstep::design_signals;
use crate::plan::Plan;
use crate::runner::RunOptions;

/// Sample sets a DAQ frame carries at least (the DBC packs 5 to 7): frames per second are at
/// most the sample rate over this.
const MIN_SETS_PER_FRAME: f64 = 5.0;
/// Seconds recorded besides the countdown, the pre-shot checks, the pulse and the post-shot
/// time: connecting, uploading, confirming. A shot that runs longer (an operator slow to
/// confirm) outgrows the reservation, not the free space: three times the estimate is there.
const MARGIN_S: f64 = 5.0;

/// What the shot records per second and for how long, pure: every channel at its node's
/// sample rate, the command, setpoint, loop timing and lockstep groups at the control rate,
/// every CAN frame, for the pre-shot checks, the countdown, the pulse and the post-shot time.
pub fn record_load(plan: &Plan, opts: &RunOptions) -> RecordLoad {
    let rig = &plan.req.rig;
    let control_hz = rig.control.rate_hz;
    let design = design_signals().len();
    // One row per sample set of each node, holding that node's channels.
    let mut groups: Vec<(f64, usize)> = rig
        .nodes
        .iter()
        .map(|n| {
            let channels = rig.channels.iter().filter(|c| c.node == n.name).count();
            (n.sample_rate_hz.unwrap_or(control_hz), channels)
        })
        .filter(|(_, channels)| *channels > 0)
        .collect();
    groups.extend([
        (control_hz, 4), // the command trajectory
        (control_hz, 2), // setpoint and feedback
        (control_hz, 6), // loop timing
        (control_hz, design),
        (control_hz, design),
    ]);
    let mut frames_per_s = 2.0 * control_hz; // setpoints out, sled motion back
    for n in &rig.nodes {
        frames_per_s += 1.0 / n.heartbeat_period_s.max(1e-3);
        if n.kind == NodeKind::Daq {
            frames_per_s += n.sample_rate_hz.unwrap_or(0.0) / MIN_SETS_PER_FRAME;
        }
    }
    let pulse_s = plan.command_mps2.len() as f64 * plan.period_ns as f64 * 1e-9;
    RecordLoad {
        groups,
        can_frames_per_s: frames_per_s,
        other_per_s: 20.0,
        duration_s: opts.preshot_settle_s
            + opts.preshot_window_s
            + opts.countdown_s
            + pulse_s
            + opts.post_shot_s
            + MARGIN_S,
        fixed_bytes: 256 * 1024,
    }
}

/// The recorder's options for this shot, once its directory is known to have the room:
/// refused (before arming) when `out_dir` has less than three times the estimate free; the
/// estimate reserved in the file; the rig's fallback directory (default: the user's state
/// directory) for a record whose disk fails anyway.
pub fn record_options(plan: &Plan, opts: &RunOptions) -> Result<RecordOptions> {
    let estimate = SizeModel::MEASURED.estimate_bytes(&record_load(plan, opts));
    space::check_room(&opts.out_dir, estimate)?;
    Ok(RecordOptions {
        reserve_bytes: estimate,
        fallback_dir: fallback_dir(plan.req.rig.record.fallback_dir.as_deref()),
        tap: opts.live.clone(),
        ..RecordOptions::default()
    })
}

/// The fallback directory: the rig file's (`~/` is the user's home), else
/// `$XDG_STATE_HOME/sledctl/records`, else `~/.local/state/sledctl/records`.
fn fallback_dir(configured: Option<&str>) -> Option<PathBuf> {
    let home = std::env::var_os("HOME").map(PathBuf::from);
    let state = std::env::var_os("XDG_STATE_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute());
    resolve_fallback(configured, home.as_deref(), state.as_deref())
}

/// [`fallback_dir`] without the environment.
fn resolve_fallback(
    configured: Option<&str>,
    home: Option<&Path>,
    xdg_state: Option<&Path>,
) -> Option<PathBuf> {
    match configured {
        Some(c) => match c.strip_prefix("~/") {
            Some(rest) => home.map(|h| h.join(rest)),
            None => Some(PathBuf::from(c)),
        },
        None => xdg_state
            .map(Path::to_path_buf)
            .or_else(|| home.map(|h| h.join(".local/state")))
            .map(|s| s.join("sledctl").join("records")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fallback_is_the_rig_files_else_the_state_directory() {
        let home = Path::new("/home/op");
        assert_eq!(
            resolve_fallback(Some("~/spill"), Some(home), None),
            Some(PathBuf::from("/home/op/spill"))
        );
        assert_eq!(
            resolve_fallback(Some("/var/sled"), Some(home), None),
            Some(PathBuf::from("/var/sled"))
        );
        assert_eq!(
            resolve_fallback(None, Some(home), Some(Path::new("/state"))),
            Some(PathBuf::from("/state/sledctl/records"))
        );
        assert_eq!(
            resolve_fallback(None, Some(home), None),
            Some(PathBuf::from("/home/op/.local/state/sledctl/records"))
        );
        assert_eq!(resolve_fallback(None, None, None), None);
    }
}
