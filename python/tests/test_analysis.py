"""`filter_cfc`, `iso18571`, `hic` and `pulse` against the CLI and the
standards' own checks."""

import json
import warnings

import numpy as np
import pytest

import sledctl


def _belt(cli, rec, tmp_path):
    path = tmp_path / "belt.csv"
    cli("log", "export", rec, "--channel", "belt_load", "--csv", path)
    return path


@pytest.mark.parametrize(
    "cfc,options,flags",
    [
        (60, {}, []),
        (180, dict(padding="even", pad_length="100 samples", start="rest"), ["--padding", "even", "--pad-length", "100 samples", "--start", "rest"]),
        (600, dict(iso6487=True), ["--iso6487"]),
        (1000, dict(convention="iso6487", padding="constant"), ["--convention", "iso6487", "--padding", "constant"]),
    ],
)
def test_filter_cfc_equals_sledctl_filter(cli, demo_record, tmp_path, cfc, options, flags):
    src = _belt(cli, demo_record, tmp_path)
    out = tmp_path / "out.csv"
    summary = json.loads(cli("filter", "--cfc", cfc, src, "--out", out, "--json", *flags).stdout)
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    want = np.array([float(v) for _, v in rows])
    values = np.array([float(line.split(",")[1]) for line in src.read_text().splitlines()[1:]])
    with warnings.catch_warnings():
        # The CLI prints them; here only the numbers are compared.
        warnings.simplefilter("ignore", sledctl.FilterWarning)
        got, info = sledctl.filter_cfc(values, summary["sample_rate_hz"], cfc, summary=True, **options)
    assert np.array_equal(got, want)
    for k in ("samples", "sample_rate_hz", "cfc", "convention", "ends", "pad_samples", "design_frequency_hz", "minus_3db_hz"):
        assert info[k] == summary[k], k


def test_filter_bad_input_names_the_argument():
    x = np.zeros(1000)
    with pytest.raises(ValueError, match="cfc"):
        sledctl.filter_cfc(x, 10_000, -5)
    with pytest.raises(ValueError, match="--pad-length"):
        sledctl.filter_cfc(x, 10_000, 60, pad_length="10 furlongs")
    with pytest.raises(ValueError, match="padding"):
        sledctl.filter_cfc(x, 10_000, 60, padding="mirror")
    with pytest.raises(ValueError, match="values"):
        sledctl.filter_cfc(np.zeros((2, 2)), 10_000, 60)


def test_a_low_rate_warns_as_the_cli_does():
    with pytest.warns(sledctl.FilterWarning):
        # CFC 1000 at 10 kHz: the -3 dB point 6 % off the class (the CLI warns too).
        sledctl.filter_cfc(np.sin(np.arange(2000) / 50.0), 10_000, 1000)


def test_iso18571_of_a_curve_with_itself_is_one_and_scaled_is_rated_down():
    t = np.arange(2000) * 1e-4
    ref = 5000 * np.exp(-(((t - 0.08) / 0.016) ** 2))
    same = sledctl.iso18571(ref, ref)
    assert same["total"] == 1.0 and same["grade"] == "excellent"
    low = sledctl.iso18571(ref, 0.8 * ref)
    assert 0.0 < low["total"] < 1.0 and low["magnitude"] < 1.0 and low["phase"] == 1.0
    # Sampled at 20 kHz it is resampled onto 10 kHz first: every other sample.
    t2 = np.arange(4001) * 5e-5
    ref2 = 5000 * np.exp(-(((t2 - 0.08) / 0.016) ** 2))
    half = sledctl.iso18571(ref2, 0.8 * ref2, rate_hz=20_000)
    direct = sledctl.iso18571(ref2[::2], 0.8 * ref2[::2])
    assert half == pytest.approx(direct)
    with pytest.raises(ValueError, match="comparison"):
        sledctl.iso18571(ref, ref[:-1])
    with pytest.raises(ValueError, match="rate_hz"):
        sledctl.iso18571(ref, ref, rate_hz=0)


def test_hic_of_a_half_sine():
    t = np.arange(0, 0.1, 1e-4)
    a = np.where(t < 0.05, 60 * np.sin(np.pi * t / 0.05), 0.0)
    h15 = sledctl.hic(t, a, window="15 ms")
    h36 = sledctl.hic(t, a, window="36 ms")
    assert 0 < h15["value"] < h36["value"]
    assert h15["t2_s"] - h15["t1_s"] <= 0.015 + 1e-9
    with pytest.raises(ValueError, match="window"):
        sledctl.hic(t, a, window="15 kg")


def test_pulse_equals_pulse_show(cli, cli_json, tmp_path):
    p = sledctl.pulse("fig17:3", rate_hz=10_000)
    assert p.summary == cli_json("pulse", "show", "fig17:3", "--json")
    csv = tmp_path / "p.csv"
    cli("pulse", "show", "fig17:3", "--rate", "10000", "--csv", csv)
    rows = [line.split(",") for line in csv.read_text().splitlines()[1:]]
    # The CSV has six decimals.
    assert len(rows) == len(p.accel_g)
    assert np.allclose(p.time_s, [float(r[0]) for r in rows], rtol=0, atol=5e-7)
    assert np.allclose(p.accel_g, [float(r[1]) for r in rows], rtol=0, atol=5e-7)
    with pytest.raises(ValueError, match="fig17:42"):
        sledctl.pulse("fig17:42")
