"""Fixtures of the sledctl Python suite: the CLI to compare against (the
binary `SLEDCTL_BIN` names, set by tests/python_cli.rs to the one cargo
built) and a demo record made by it once per session."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _sledctl_bin() -> str:
    exe = os.environ.get("SLEDCTL_BIN") or shutil.which("sledctl")
    if not exe:
        pytest.exit("SLEDCTL_BIN is not set and no sledctl on PATH: the suite compares with the CLI", 2)
    return exe


@pytest.fixture(scope="session")
def cli():
    """Runs the CLI (cwd: the workspace root); returns its stdout."""
    exe = _sledctl_bin()

    def run(*args, check=True):
        out = subprocess.run([exe, *map(str, args)], cwd=ROOT, capture_output=True, text=True)
        if check and out.returncode != 0:
            raise AssertionError(f"sledctl {' '.join(map(str, args))} failed ({out.returncode}):\n{out.stderr}")
        return out

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    def run(*args):
        return json.loads(cli(*args).stdout)

    return run


@pytest.fixture(scope="session")
def demo_record(cli_json, tmp_path_factory):
    """A demo record: `sledctl demo` flies the standard test on the mock rig."""
    out = tmp_path_factory.mktemp("demo")
    v = cli_json("demo", "--out", out, "--json")
    assert v["outcome"] == "completed", v
    return Path(v["record"])
