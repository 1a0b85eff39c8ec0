//! Reading the rig key named by `[security]`: the key the host signs
//! `HOST_Arm`/`HOST_Fire` with and the sled node checks them with.
//!
//! A key file holds 32 hex digits (a 128-bit key) and nothing else but
//! white space. It must be readable by its owner only (no group or other
//! permission bits): a key others can read lets them fire the sled, so
//! such a file is refused, not used. Every problem names the file, the
//! field and what to do, and is found before anything goes on the bus.

use std::path::{Path, PathBuf};

use sled_protocol::secoc::RigKey;

use crate::error::ConfigError;
use crate::rig::{KeySource, RigConfig};

/// How to make a key file (the text every "missing" error shows).
pub const KEYGEN_HINT: &str = "make one readable by you only, e.g. `mkdir -p ~/.config/sledctl/keys && (umask 077 && od -An -N16 -tx1 /dev/urandom | tr -d ' \\n' > FILE)`, and load the same key into the sled node";

/// `~/…` is under `$HOME`.
fn expand(path: &Path) -> PathBuf {
    if let Ok(rest) = path.strip_prefix("~")
        && let Some(home) = std::env::var_os("HOME")
    {
        return PathBuf::from(home).join(rest);
    }
    path.to_path_buf()
}

fn key_error(path: &Path, problem: impl Into<String>) -> ConfigError {
    ConfigError::Key {
        path: path.display().to_string(),
        problem: problem.into(),
    }
}

/// Reads and checks a key file.
pub fn read_key_file(path: &Path) -> Result<RigKey, ConfigError> {
    let path = expand(path);
    let meta = std::fs::metadata(&path).map_err(|e| {
        let hint = if e.kind() == std::io::ErrorKind::NotFound {
            format!(
                ": {}",
                KEYGEN_HINT.replace("FILE", &path.display().to_string())
            )
        } else {
            String::new()
        };
        key_error(&path, format!("cannot read the key file ({e}){hint}"))
    })?;
    if !meta.is_file() {
        return Err(key_error(&path, "not a regular file"));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = meta.permissions().mode() & 0o777;
        if mode & 0o077 != 0 {
            return Err(key_error(
                &path,
                format!(
                    "the key file is readable or writable by others (mode {mode:04o}): anyone who can read it can fire the sled; `chmod 600 {}` (and make a new key if others may have read it)",
                    path.display()
                ),
            ));
        }
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| key_error(&path, format!("cannot read the key file ({e})")))?;
    RigKey::from_hex(&text).map_err(|e| match e {
        sled_protocol::Error::BadKey(why) => key_error(&path, why),
        other => key_error(&path, other.to_string()),
    })
}

/// The key of a rig (the public test key, or its key file read and checked).
pub fn read_key(rig: &RigConfig) -> Result<RigKey, ConfigError> {
    match &rig.key {
        KeySource::Test => Ok(RigKey::TEST),
        KeySource::File(p) => read_key_file(p),
    }
}

/// The key of a rig for the interface it is used on: the public test key
/// only on a `vbus:` interface (a rig file given another bus on the command
/// line does not take its test key along).
pub fn key_for_interface(rig: &RigConfig, interface: &str) -> Result<RigKey, ConfigError> {
    if rig.key == KeySource::Test && !interface.starts_with("vbus:") {
        return Err(ConfigError::Key {
            path: format!("rig `{}`", rig.name),
            problem: format!(
                "the public test key is accepted on a `vbus:` interface only, not on `{interface}`: anyone can sign with it; give the rig a key_file"
            ),
        });
    }
    read_key(rig)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn write(dir: &Path, name: &str, text: &str, mode: u32) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
        p
    }

    #[test]
    fn a_good_key_file_reads_and_bad_ones_say_why() {
        let dir = tempfile::tempdir().unwrap();
        let hex = "00112233445566778899aabbccddeeff";
        let good = write(dir.path(), "good.key", &format!("{hex}\n"), 0o600);
        assert_eq!(read_key_file(&good).unwrap().to_hex(), hex);
        let cases = [
            (
                write(dir.path(), "open.key", hex, 0o644),
                "readable or writable by others (mode 0644)",
            ),
            (write(dir.path(), "group.key", hex, 0o640), "(mode 0640)"),
            (
                write(dir.path(), "short.key", "0011", 0o600),
                "expected 32 hex digits (a 128-bit key), found 4 hex digits",
            ),
            (
                write(
                    dir.path(),
                    "text.key",
                    "not a key at all, no sir.......",
                    0o600,
                ),
                "not all hex digits",
            ),
            (dir.path().join("missing.key"), "cannot read the key file"),
        ];
        for (path, says) in cases {
            let e = read_key_file(&path).unwrap_err().to_string();
            assert!(e.contains(says), "{}: {e}", path.display());
            assert!(e.contains(&path.display().to_string()), "{e}");
            assert!(e.contains("security.key_file"), "{e}");
        }
        let missing = read_key_file(&dir.path().join("missing.key"))
            .unwrap_err()
            .to_string();
        assert!(missing.contains("umask 077"), "{missing}");
    }
}
