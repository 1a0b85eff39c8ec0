"""`sledctl.read_record` against `sledctl log export` and `log info --json`
on a demo record, and on the same record cut short (`.mcap.partial`)."""

import math
import shutil

import numpy as np
import pytest

import sledctl


def _csv(text):
    lines = text.splitlines()
    head = lines[0]
    t, v = [], []
    for line in lines[1:]:
        a, b = line.split(",")
        t.append(float(a))
        v.append(math.nan if b == "NaN" else float(b))
    return head, np.array(t), np.array(v)


def _same(a, b):
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


def test_every_channel_equals_log_export(cli, cli_json, demo_record):
    rec = sledctl.read_record(demo_record)
    info = cli_json("log", "info", demo_record, "--json")
    assert rec.info == info
    assert rec.outcome == info["ending"] and rec.integrity == info["integrity"]
    assert len(rec.channels) == len(info["channels"]) > 10
    for c in rec.channels.values():
        head, t, v = _csv(cli("log", "export", demo_record, "--channel", c.path, "--csv", "-").stdout)
        assert head == f"time_s,value [{c.unit}]", c.path
        assert _same(c.time_s, t), c.path
        assert _same(c.values, v), c.path
        assert rec.channel(c.path) is c


def test_events_states_and_attachments_are_there(demo_record):
    rec = sledctl.read_record(demo_record)
    assert rec.events and {"time_s", "level", "source", "text"} <= set(rec.events[0])
    assert [s["to"] for s in rec.state_transitions]
    assert rec.attachments and all(isinstance(d, bytes) and d for d in rec.attachments.values())
    assert set(rec.attachment_types) == set(rec.attachments)
    assert rec.outcome == {"outcome": "completed", "reason": None} and not rec.lost


def test_a_partial_record_reads_what_was_recovered(cli_json, demo_record, tmp_path):
    data = demo_record.read_bytes()
    cut = tmp_path / (demo_record.stem + ".mcap.partial")
    cut.write_bytes(data[: len(data) // 2])
    rec = sledctl.read_record(cut)
    assert rec.outcome["outcome"] == "truncated" and rec.lost
    assert rec.integrity["partial_name"] is True
    assert rec.info == cli_json("log", "info", cut, "--json")
    assert any(len(c.values) for c in rec.channels.values())


def test_bad_paths_raise_value_error_naming_the_file(tmp_path):
    missing = tmp_path / "nope.mcap"
    with pytest.raises(ValueError, match="nope.mcap"):
        sledctl.read_record(missing)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(ValueError, match="junk.mcap"):
        sledctl.read_record(junk)
