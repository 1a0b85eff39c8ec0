//! `sledctl`: the hardware-in-the-loop controller for crash-sled seat tests.
//!
//! A thin binary over the workspace's libraries: each subcommand lives in its
//! own module under `cmd/`, parses its arguments with clap, calls the
//! libraries, and prints text or (with `--json`) one JSON document. Errors
//! are reported once, here, with their context chain.

mod cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Hardware-in-the-loop controller for crash-sled seat tests (USAAVLABS TR 67-17).
#[derive(Debug, Parser)]
#[command(name = "sledctl", version, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The build identity of this binary.
    Version(cmd::version::Args),
    /// The pulse catalog: list pulses, show one.
    Pulse(cmd::pulse::Args),
    /// Validate configuration files, reporting every error with file and line.
    Config(cmd::config::Args),
    /// The command trajectory for a pulse and whether the rig can fly it.
    Profile(cmd::profile::Args),
    /// SAE J211 / ISO 6487 CFC filtering of a `time_s,value` CSV channel.
    Filter(cmd::filter::Args),
    /// The report's design tools: load limiter, floor distortion, head impact.
    Design(cmd::design::Args),
    /// The recorded tests: list them, show one, export a channel to CSV.
    Log(cmd::log::Args),
    /// The report of a recorded shot: Figures 9-13, scores, acceptance, HTML.
    Report(cmd::report::Args),
    /// Re-simulate a recorded shot with the same or other parameters and re-score it.
    Replay(cmd::replay::Args),
    /// A recorded shot as CSV per channel or an ISO-MME (ISO/TS 13499) folder.
    Export(cmd::export::Args),
    /// One run of the seat–passenger simulator: peaks, time series, plots.
    Sim(cmd::sim::Args),
    /// Chapter 2 parameter studies in parallel: maxima over pulses, seats,
    /// load-limiter settings, slack, QUO or any Table II code.
    Sweep(cmd::sweep::Args),
    /// The report's studies as atlases: `study chapter2` runs every curve
    /// group of Chapter 2 and checks the report's observations.
    Study(cmd::study::Args),
    /// CAN bus tools: dump, send, decode (through the DBC), bus budget.
    Can(cmd::can::Args),
    /// Run the mock rig (sled node, DAQ nodes, plant, seat, sensors) on a bus.
    MockRig(cmd::mock_rig::Args),
    /// One shot: plan, confirm, arm, fire, control, record, simulate, report.
    Run(cmd::run::Args),
    /// The standard test on the mock rig in this process: record, simulate, report.
    Demo(cmd::demo::Args),
    /// Shot-to-shot pulse tuning (ILC) until the pulse meets its acceptance rule.
    Tune(cmd::tune::Args),
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("SLEDCTL_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        // Colours only on a terminal: a log captured to a file stays text.
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Version(args) => cmd::version::run(args),
        Command::Pulse(args) => cmd::pulse::run(args),
        Command::Config(args) => cmd::config::run(args),
        Command::Profile(args) => cmd::profile::run(args),
        Command::Filter(args) => cmd::filter::run(args),
        Command::Design(args) => cmd::design::run(args),
        Command::Log(args) => cmd::log::run(args),
        Command::Report(args) => cmd::report::run(args),
        Command::Replay(args) => cmd::replay::run(args),
        Command::Export(args) => cmd::export::run(args),
        Command::Sim(args) => cmd::sim::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Study(args) => cmd::study::run(args),
        Command::Can(args) => cmd::can::run(args),
        Command::MockRig(args) => cmd::mock_rig::run(args),
        Command::Run(args) => cmd::run::run(args),
        Command::Demo(args) => cmd::demo::run(args),
        Command::Tune(args) => cmd::tune::run(args),
    };
    match result {
        Ok(code) => code,
        // The reader went away (`sledctl … | head`): the normal end of the
        // output, as for ripgrep, not a failure to report.
        Err(err) if closed_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Whether an error is (caused by) writing to a closed pipe.
fn closed_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
