//! `sledctl version`: the build identity recorded in every test's metadata.

use std::process::ExitCode;

use serde::Serialize;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// What identifies this build of `sledctl`.
#[derive(Debug, Clone, Serialize)]
pub struct BuildInfo {
    pub version: &'static str,
    pub git_commit: &'static str,
    pub rustc: &'static str,
    pub profile: &'static str,
}

pub const BUILD: BuildInfo = BuildInfo {
    version: env!("CARGO_PKG_VERSION"),
    git_commit: env!("SLEDCTL_GIT_COMMIT"),
    rustc: env!("SLEDCTL_RUSTC"),
    profile: env!("SLEDCTL_PROFILE"),
};

/// What every record names as its software: the version and the commit
/// the binary was built from (`build.rs`).
pub fn software() -> String {
    format!("sledctl {} ({})", BUILD.version, BUILD.git_commit)
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let text = if args.json {
        serde_json::to_string_pretty(&BUILD)? + "\n"
    } else {
        format!(
            "sledctl {} ({}, {} build, {})\n",
            BUILD.version, BUILD.git_commit, BUILD.profile, BUILD.rustc
        )
    };
    super::common::print(&text)?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Records name the commit they were recorded with (they said "unknown
    /// commit" while the shot options read a variable build.rs never set).
    #[test]
    fn the_software_of_a_record_names_the_build_commit() {
        let s = software();
        assert!(s.contains(BUILD.git_commit), "{s}");
        assert!(!s.contains("unknown commit"), "{s}");
        assert!(s.starts_with(&format!("sledctl {} (", env!("CARGO_PKG_VERSION"))));
    }
}
