//! One module per subcommand; each exposes `Args` (clap) and
//! `run(Args) -> anyhow::Result<ExitCode>`.

pub mod can;
mod common;
pub mod config;
pub mod demo;
pub mod design;
pub mod export;
pub mod filter;
pub mod log;
pub mod mock_rig;
pub mod profile;
pub mod pulse;
pub mod replay;
pub mod report;
pub mod run;
mod shot;
pub mod sim;
pub mod study;
pub mod sweep;
pub mod tune;
pub mod version;
