"""`sledctl.simulate` against `sledctl sim --json`: the same peaks to the
last digit, and the CLI's messages for bad input."""

import numpy as np
import pytest

import sledctl

# (Python keyword arguments, the same run on the command line)
CASES = [
    (dict(pulse="fig17:3", seat="B", zero_damping=True), ["--pulse", "fig17:3", "--seat", "B", "--zero-damping"]),
    (dict(pulse="fig17:1", seat="A", load_limiter="5660 lbf", quo=0.2), ["--pulse", "fig17:1", "--seat", "A", "--load-limiter", "5660 lbf", "--quo", "0.2"]),
    (dict(pulse="fig17:5", seat="C", load_limiter="25g", slack="2 in", t_end="0.25 s"), ["--pulse", "fig17:5", "--seat", "C", "--load-limiter", "25g", "--slack", "2 in", "--t-end", "0.25 s"]),
    (dict(pulse="fig17:2", seat="B", harness=True, harness_slack="1 in", set={"RB": 9000, "CAY2F": "0 lb*s/in"}), ["--pulse", "fig17:2", "--seat", "B", "--harness-slack", "1 in", "--set", "RB=9000", "--set", "CAY2F=0 lb*s/in"]),
    (dict(pulse="fig17:4", seat="A", law="elastic-plastic", method="dp", quo=-0.1), ["--pulse", "fig17:4", "--seat", "A", "--law", "elastic-plastic", "--method", "dp", "--quo=-0.1"]),
    (dict(), []),
]


@pytest.mark.parametrize("kwargs,args", CASES, ids=[" ".join(a) or "standard" for _, a in CASES])
def test_peaks_equal_the_cli_to_the_last_digit(cli_json, kwargs, args):
    cli = cli_json("sim", *args, "--json")
    sim = sledctl.simulate(**kwargs)
    assert set(sim.peaks) == set(cli["peaks"]) and len(sim.peaks) == 13
    assert {k: p.as_dict() for k, p in sim.peaks.items()} == cli["peaks"]
    # The whole document but the wall time.
    for doc in (sim.document, cli):
        doc.pop("wall_time_s")
    assert sim.document == cli
    assert sim.steps == cli["steps"]


def test_the_done_when_line_prints_the_cli_number(cli_json):
    cli = cli_json("sim", "--pulse", "fig17:3", "--seat", "B", "--zero-damping", "--json")
    got = sledctl.simulate(pulse="fig17:3", seat="B", zero_damping=True).peaks["belt_load_lbf"]
    assert str(got) == repr(cli["peaks"]["belt_load_lbf"]["value"])


def test_series_hold_every_peak_key_with_units_and_reach_the_peaks():
    sim = sledctl.simulate(pulse="fig17:3", seat="B", zero_damping=True, interval="0.1 ms")
    assert list(sim.series) == ["time_s", "floor_decel_g", *sim.peaks]
    assert set(sim.units) == set(sim.series)
    assert sim.units["time_s"] == "s" and sim.units["belt_load_lbf"] == "lb"
    t = sim.series["time_s"]
    assert t.dtype == np.float64 and len(t) > 2000
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(0.3, abs=1e-4)
    for k, p in sim.peaks.items():
        s = sim.series[k]
        assert len(s) == len(t)
        if k in ("cushion_moment_lbin", "head_accel_g"):
            continue  # spikes shorter than 0.1 ms
        # Sampled every 0.1 ms (a run of its own: sampling moves the steps),
        # the series reaches each design variable's peak within 1 %.
        assert abs(np.max(np.abs(s)) - abs(p)) <= 0.01 * abs(p) + 1e-9, k


BAD = [
    (dict(load_limiter="5660 furlongs"), "load_limiter"),
    (dict(slack="2 kg"), "slack"),
    (dict(t_end="-1 s"), "t_end"),
    (dict(set={"NOPE": 1}), "NOPE"),
    (dict(pulse="fig17:99"), "--pulse"),
    (dict(seat="Z"), "Z"),
    (dict(law="rubber"), "law"),
    (dict(method="euler"), "method"),
    (dict(quo="a lot"), "quo"),
]


@pytest.mark.parametrize("kwargs,named", BAD, ids=[n for _, n in BAD])
def test_bad_input_raises_value_error_naming_the_argument(kwargs, named):
    with pytest.raises(ValueError, match=named):
        sledctl.simulate(**kwargs)


def test_bad_input_gives_the_cli_message(cli):
    out = cli("sim", "--pulse", "fig17:99", "--json", check=False)
    assert out.returncode != 0
    with pytest.raises(ValueError) as e:
        sledctl.simulate(pulse="fig17:99")
    # The CLI prints "error: <message and its causes>".
    assert out.stderr.strip() == f"error: {e.value}"
