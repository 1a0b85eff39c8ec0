//! What a shot is run with and what it gives back: the options, the
//! observer a front end implements, and the result.

use super::*;

/// How a shot is run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Where the record goes (`logs/` by default in the binary).
    pub out_dir: PathBuf,
    /// Skip the operator's confirmation.
    pub yes: bool,
    /// From the record's creation to t = 0, s.
    pub countdown_s: f64,
    /// What the control thread asks the OS for.
    pub rt: RtRequest,
    /// The record's id (default `<test id>-<UTC time>`).
    pub record_id: Option<String>,
    /// The bus to use instead of the rig file's interface.
    pub bus: Option<String>,
    /// How long to wait for every node, s.
    pub connect_timeout_s: f64,
    /// DAQ settling before the pre-shot window, and the window, s.
    pub preshot_settle_s: f64,
    pub preshot_window_s: f64,
    /// Recording after the shot has ended, s.
    pub post_shot_s: f64,
    /// Set by Ctrl-C or `abort` on stdin: abort now.
    pub abort_flag: Arc<AtomicBool>,
    /// Send `HOST_Reset(ClearFaults)` to a sled with latched faults.
    pub reset_faults: bool,
    /// Software identity for the record (`sledctl 0.1.0 (abc123)`).
    pub software: String,
    /// Consecutive control-loop overruns that abort a shot.
    pub overrun_abort_streak: u32,
    /// The prediction corridor beside the shot ([`crate::corridor`]), or
    /// none.
    pub corridor: Option<CorridorOptions>,
    /// The day the sensors' calibrations are judged on (default: today, UTC).
    pub today: sled_time::Date,
    /// The operator's reason to shoot with an expired sensor calibration (recorded).
    pub calibration_override: Option<String>,
    /// The live view's tap (`sled-live`): offered every topic and message the record
    /// writes, on the recorder's writer thread; `None`: no live view.
    pub live: Option<sled_record::SharedTap>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            out_dir: PathBuf::from("logs"),
            yes: false,
            countdown_s: 3.0,
            rt: RtRequest::default(),
            record_id: None,
            bus: None,
            connect_timeout_s: 5.0,
            preshot_settle_s: 0.1,
            preshot_window_s: 0.3,
            post_shot_s: 0.3,
            abort_flag: Arc::new(AtomicBool::new(false)),
            reset_faults: false,
            software: format!("sled-host {}", env!("CARGO_PKG_VERSION")),
            overrun_abort_streak: 5,
            corridor: None,
            today: sled_time::today_utc(),
            calibration_override: None,
            live: None,
        }
    }
}

/// A live status line's values.
#[derive(Debug, Clone)]
pub struct LiveStatus {
    pub state: HostState,
    /// s since fire (negative: countdown).
    pub t_s: f64,
    pub velocity_mps: f64,
    pub position_m: f64,
    pub accel_g: f64,
    /// A few peak loads since fire: (channel, value, unit).
    pub peaks: Vec<(String, f64, String)>,
    pub overruns: u64,
}

/// What the runner tells the terminal. Every method has a default that
/// does nothing, so tests and scripts implement only what they show.
pub trait Observer {
    /// The plan, before anything touches the rig.
    fn plan(&mut self, _plan: &Plan) {}
    /// Ask the operator; `false` cancels the shot. Fails closed: an observer
    /// that does not ask never fires (use `RunOptions::yes` to skip asking).
    fn confirm(&mut self, _plan: &Plan) -> bool {
        false
    }
    /// A step of the sequence began (`connecting`, `uploading the profile`).
    fn step(&mut self, _text: &str) {}
    /// Something the operator should see.
    fn note(&mut self, _level: Level, _text: &str) {}
    /// The prediction corridor, once it is ready: before the confirmation
    /// when the operator is asked, else while the shot runs.
    fn corridor(&mut self, _plan: &Plan, _corridor: &Corridor) {}
    /// The pre-shot checks' results.
    fn preshot(&mut self, _results: &[ChannelZero]) {}
    /// 10 times a second while the record is open.
    fn live(&mut self, _s: &LiveStatus) {}
    /// Post-shot work: `total` steps.
    fn post_start(&mut self, _total: u64) {}
    fn post_step(&mut self, _done: u64, _what: &str) {}
    fn post_end(&mut self) {}
}

/// An observer that shows nothing.
#[derive(Debug, Default)]
pub struct Quiet;
impl Observer for Quiet {}

/// How the shot ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "lowercase")]
pub enum Outcome {
    Completed,
    Aborted {
        reason: String,
    },
    /// The operator did not confirm: nothing was touched, no record.
    Declined,
}

/// A channel's peaks: measured, lockstep-simulated, predicted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelPeaks {
    pub channel: String,
    pub unit: String,
    /// The simulator output it is compared with, if any.
    pub sim: Option<String>,
    pub measured: Option<f64>,
    pub measured_time_s: Option<f64>,
    /// In the channel's unit.
    pub lockstep: Option<f64>,
    pub prediction: Option<f64>,
    /// The prediction's 90 % band, in the channel's unit (with a corridor).
    pub band: Option<ChannelBand>,
    /// Whether the measured peak lies inside it.
    pub inside_band: Option<bool>,
}

/// A design variable's peaks (the simulator's units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimPeaks {
    pub name: String,
    pub unit: String,
    pub lockstep: Option<f64>,
    pub lockstep_time_s: Option<f64>,
    pub prediction: f64,
    pub prediction_time_s: f64,
}

/// What a shot produced.
#[derive(Debug, Clone, Serialize)]
pub struct ShotResult {
    #[serde(flatten)]
    pub outcome: Outcome,
    pub record: Option<PathBuf>,
    /// The confirmation of the sled's safe state after an abort.
    pub safe_confirmation: Option<String>,
    pub peaks: Vec<ChannelPeaks>,
    /// Sled peaks since fire: acceleration (g), velocity (m/s), position (m).
    pub sled_peak_accel_g: Option<f64>,
    pub sled_peak_velocity_mps: Option<f64>,
    pub sled_peak_position_m: Option<f64>,
    /// Every design variable's peaks, lockstep and predicted.
    pub simulated: Vec<SimPeaks>,
    /// The prediction corridor, when one was computed.
    pub corridor: Option<sled_record::shot::CorridorMeta>,
    pub acceptance: Option<Verdict>,
    pub realtime: String,
    pub loop_timing: Option<LoopSummary>,
    pub setpoint_latency: Option<LoopSummary>,
    pub allocations_on_control_thread: Option<u64>,
    pub preshot: Vec<ChannelZero>,
    /// Samples missing per stream and channel against the rig's limits (`sledctl.gaps`).
    pub missing_samples: Option<sled_record::shot::GapsMeta>,
    pub warnings: Vec<String>,
    /// The measured sled acceleration, (s from fire, m/s²): for tuning.
    #[serde(skip)]
    pub measured_sled: Vec<(f64, f64)>,
    #[serde(skip)]
    pub command_mps2: Vec<f64>,
}

impl ShotResult {
    pub(super) fn declined() -> ShotResult {
        ShotResult {
            outcome: Outcome::Declined,
            record: None,
            safe_confirmation: None,
            peaks: Vec::new(),
            sled_peak_accel_g: None,
            sled_peak_velocity_mps: None,
            sled_peak_position_m: None,
            simulated: Vec::new(),
            corridor: None,
            acceptance: None,
            realtime: String::new(),
            loop_timing: None,
            setpoint_latency: None,
            allocations_on_control_thread: None,
            preshot: Vec::new(),
            missing_samples: None,
            warnings: Vec::new(),
            measured_sled: Vec::new(),
            command_mps2: Vec::new(),
        }
    }

    /// `completed` or `aborted` (or `declined`).
    pub fn outcome_word(&self) -> &'static str {
        match self.outcome {
            Outcome::Completed => "completed",
            Outcome::Aborted { .. } => "aborted",
            Outcome::Declined => "declined",
        }
    }

    pub fn abort_reason(&self) -> Option<&str> {
        match &self.outcome {
            Outcome::Aborted { reason } => Some(reason),
            _ => None,
        }
    }
}
