//! `sledctl … | head -1`: a reader that goes away is the normal end of the
//! output. The command stops quietly with success — no "failed printing to
//! stdout" panic, no error — as ripgrep does.
//!
//! Deterministic: the pipe is ours (`pipe(2)`), shrunk to one page, and the
//! commands print far more than that, so they are still writing when the
//! read end is closed after the first line; the `can budget` case closes it
//! before the command has written anything at all.
#![allow(clippy::unwrap_used)]

use std::fs::File;
use std::io::Read;
use std::os::fd::{FromRawFd, OwnedFd};
use std::process::{Command, Output, Stdio};

/// A pipe: (read end, write end), the write end holding at most one page.
fn small_pipe() -> (File, OwnedFd) {
    let mut fds = [0; 2];
    // SAFETY: `fds` is a valid array of two ints for pipe2 to fill.
    assert_eq!(unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) }, 0);
    // SAFETY: pipe2 succeeded, so both are open descriptors we now own.
    let (r, w) = unsafe { (File::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    // SAFETY: F_SETPIPE_SZ on an open pipe descriptor; 4096 is the minimum.
    let size = unsafe { libc::fcntl(fds[1], libc::F_SETPIPE_SZ, 4096) };
    assert!(
        size >= 4096,
        "F_SETPIPE_SZ: {}",
        std::io::Error::last_os_error()
    );
    (r, w)
}

/// Runs `sledctl args` into a one-page pipe, reads its first line, closes
/// the pipe, and returns the first line and how the command ended.
fn first_line_then_close(args: &[&str]) -> (String, Output) {
    let (mut r, w) = small_pipe();
    let child = Command::new(env!("CARGO_BIN_EXE_sledctl"))
        .args(args)
        .stdout(Stdio::from(w))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Byte by byte: read nothing past the first line.
    let mut line = Vec::new();
    let mut b = [0u8; 1];
    while r.read(&mut b).unwrap() == 1 && b[0] != b'\n' {
        line.push(b[0]);
    }
    drop(r);
    let out = child.wait_with_output().unwrap();
    (String::from_utf8(line).unwrap(), out)
}

fn ended_quietly(args: &[&str], out: &Output) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    assert!(!stderr.contains("Broken pipe"), "{args:?}: {stderr}");
    assert_eq!(out.status.code(), Some(0), "{args:?}: {stderr}");
}

#[test]
fn long_output_into_a_pipe_closed_after_the_first_line_ends_quietly() {
    // Each prints more than a page: the JSON time history of a head impact
    // (about 200 samples) and the points of a design curve.
    let cases: [&[&str]; 2] = [
        &[
            "design",
            "head-impact",
            "--foam",
            "3",
            "--thickness",
            "6in",
            "--velocity",
            "347in/s",
            "--json",
        ],
        &[
            "design",
            "head-impact",
            "--foam",
            "3",
            "--thickness",
            "2in",
            "--design-curve",
            "fig157",
            "--json",
        ],
    ];
    for args in cases {
        // The whole output, to prove it is longer than the pipe holds.
        let all = Command::new(env!("CARGO_BIN_EXE_sledctl"))
            .args(args)
            .output()
            .unwrap();
        assert!(all.status.success(), "{args:?}");
        assert!(
            all.stdout.len() > 4096 + 512,
            "{args:?}: {} bytes",
            all.stdout.len()
        );
        let first = String::from_utf8_lossy(&all.stdout)
            .lines()
            .next()
            .unwrap()
            .to_string();
        let (line, out) = first_line_then_close(args);
        assert_eq!(line, first, "{args:?}");
        ended_quietly(args, &out);
    }
}

#[test]
fn can_budget_into_a_closed_pipe_ends_quietly() {
    let args = ["can", "budget"];
    let all = Command::new(env!("CARGO_BIN_EXE_sledctl"))
        .args(args)
        .output()
        .unwrap();
    assert!(all.status.success() && all.stdout.len() > 200, "{all:?}");
    let (r, w) = small_pipe();
    drop(r); // closed before the command writes anything
    let out = Command::new(env!("CARGO_BIN_EXE_sledctl"))
        .args(args)
        .stdout(Stdio::from(w))
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    ended_quietly(&args, &out);
}
