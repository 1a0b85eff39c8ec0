"""sledctl from Python: the seat-passenger simulator, crash-sled records,
CFC filters, ISO/TS 18571 ratings, HIC and the pulse catalog.

Thin bindings over the Rust libraries the ``sledctl`` command line uses
(the native module ``sledctl._sledctl``): the same inputs (quantities as
strings with units, ``"5660 lbf"``, ``"0.3 s"``), the same numbers to the
last digit, the same error messages (as ``ValueError``). Long calls release
the GIL. Parameter studies, in-process or on a Dask cluster, are in
:mod:`sledctl.study`. See docs/python.md.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _sledctl

__all__ = [
    "Peak",
    "Simulation",
    "Channel",
    "Record",
    "Pulse",
    "FilterWarning",
    "simulate",
    "read_record",
    "filter_cfc",
    "iso18571",
    "hic",
    "pulse",
    "set_list",
]

__version__: str = _sledctl.__version__

ArrayLike = Union[Sequence[float], np.ndarray]
SetArg = Union[None, Mapping[str, Union[str, float, int]], Iterable[str]]


class FilterWarning(UserWarning):
    """A CFC filter warning (a sample rate low for the class, a shortened
    padding): what ``sledctl filter`` prints to standard error."""


def _f64(name: str, values: ArrayLike) -> bytes:
    try:
        a = np.ascontiguousarray(values, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: not an array of numbers ({e})") from None
    if a.ndim != 1:
        raise ValueError(f"{name}: expected a one-dimensional array, got shape {a.shape}")
    return a.tobytes()


def _array(b: bytes) -> np.ndarray:
    a = np.frombuffer(b, dtype=np.float64)
    return a


def set_list(set: SetArg) -> List[str]:
    """Table II overrides as ``CODE=VALUE`` strings (what ``--set`` takes):
    from a mapping ``{"CAY2F": "0 lb*s/in", "RB": 9000}`` (a bare number is
    in the code's Table II unit) or an iterable of ``"CODE=VALUE"``."""
    if set is None:
        return []
    if isinstance(set, str):
        return [set]
    if isinstance(set, Mapping):
        out = []
        for code, value in set.items():
            if isinstance(value, bool) or not isinstance(value, (str, int, float)):
                raise ValueError(
                    f"set: {code}={value!r}: expected a number or a quantity string"
                )
            out.append(f"{code}={value}")
        return out
    out = list(set)
    for s in out:
        if not isinstance(s, str):
            raise ValueError(f"set: {s!r} is not a CODE=VALUE string")
    return out


def _opt_str(name: str, v: Any) -> Optional[str]:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (str, int, float)):
        raise ValueError(f"{name}: expected a quantity string such as '2 in', got {v!r}")
    return str(v)


# ---------------------------------------------------------------- simulate


class Peak(float):
    """A peak: the number (signed, in the variable's unit) with ``t_s``,
    when it happened. Prints as the number, compares as the number."""

    t_s: float

    def __new__(cls, value: float, t_s: float) -> "Peak":
        p = super().__new__(cls, value)
        p.t_s = t_s
        return p

    @property
    def value(self) -> float:
        return float(self)

    def as_dict(self) -> Dict[str, float]:
        """As ``sim --json`` writes it: ``{"value": …, "t_s": …}``."""
        return {"value": float(self), "t_s": self.t_s}


@dataclass
class Simulation:
    """One run of the simulator (what ``sledctl sim`` prints)."""

    #: The peaks by the keys of ``sim --json``'s ``"peaks"``, in the
    #: report's order (the ten design variables first).
    peaks: Dict[str, Peak]
    #: ``time_s``, ``floor_decel_g`` and every key of ``peaks``, one sample
    #: per ``interval``.
    series: Dict[str, np.ndarray]
    #: The unit of each series.
    units: Dict[str, str]
    #: Integrator steps taken.
    steps: int
    #: Wall time of the run, s.
    wall_time_s: float
    #: When the seat failed (front legs collapsed), s; None if it held.
    seat_failed_s: Optional[float]
    #: The whole ``sledctl sim --json`` document of this run.
    document: Dict[str, Any] = field(repr=False)

    def to_pandas(self):  # pragma: no cover - needs pandas
        """The series as a ``pandas.DataFrame`` indexed by ``time_s``."""
        import pandas as pd

        return pd.DataFrame(self.series).set_index("time_s")


def simulate(
    pulse: Optional[str] = None,
    seat: Optional[str] = None,
    load_limiter: Optional[str] = None,
    quo: Optional[float] = None,
    slack: Optional[str] = None,
    harness: bool = False,
    harness_slack: Optional[str] = None,
    zero_damping: bool = False,
    set: SetArg = None,
    t_end: str = "0.3 s",
    interval: str = "0.5 ms",
    law: str = "ratchet",
    method: str = "pc",
    test: Optional[str] = None,
    pulses_dir: Optional[str] = None,
) -> Simulation:
    """One run, as ``sledctl sim`` runs it: every argument left None comes
    from ``test`` (a test definition file) or the report's standard case.

    ``load_limiter`` is a force (``"5660 lbf"``, ``"25 kN"``) or G's of
    passenger-plus-seat weight (``"25 g"``); ``slack``/``harness_slack`` are
    lengths (``"2 in"``); ``set`` overrides Table II codes; ``law`` is
    ``"ratchet"`` or ``"elastic-plastic"``, ``method`` ``"pc"`` or ``"dp"``.
    Bad input raises ``ValueError`` with the CLI's message.
    """
    if quo is not None:
        if isinstance(quo, bool) or not isinstance(quo, (int, float)):
            raise ValueError(f"quo: expected a number, got {quo!r}")
        quo = float(quo)
    doc_text, names, units, cols = _sledctl.simulate(
        test=None if test is None else str(test),
        seat=seat,
        pulse=pulse,
        pulses_dir=None if pulses_dir is None else str(pulses_dir),
        load_limiter=_opt_str("load_limiter", load_limiter),
        quo=quo,
        slack=_opt_str("slack", slack),
        harness=bool(harness),
        harness_slack=_opt_str("harness_slack", harness_slack),
        set=set_list(set),
        zero_damping=bool(zero_damping),
        law=law,
        method=method,
        t_end=str(t_end),
        interval=str(interval),
    )
    doc = json.loads(doc_text)
    peaks = {k: Peak(v["value"], v["t_s"]) for k, v in doc["peaks"].items()}
    series = {n: _array(c) for n, c in zip(names, cols)}
    return Simulation(
        peaks=peaks,
        series=series,
        units=dict(zip(names, units)),
        steps=int(doc["steps"]),
        wall_time_s=float(doc["wall_time_s"]),
        seat_failed_s=doc["seat_failed_s"],
        document=doc,
    )


# ---------------------------------------------------------------- records


@dataclass
class Channel:
    """One recorded channel in engineering units."""

    #: ``<topic>.<field>``: the name that is never ambiguous.
    path: str
    name: str
    unit: str
    #: ``measured``, ``command``, ``control``, ``simulated``, …
    kind: str
    topic: str
    #: s from the record's time origin.
    time_s: np.ndarray
    #: In ``unit``; NaN where the recorded value was not a finite number.
    values: np.ndarray
    metadata: Dict[str, str] = field(default_factory=dict)


@dataclass
class Record:
    """A record read back (complete, aborted or a ``.mcap.partial``)."""

    path: str
    #: Every channel by name; a name several channels share is keyed by
    #: their paths (``<topic>.<field>``) instead.
    channels: Dict[str, Channel]
    #: The ``/events`` log: dicts with time_s, level, source, text.
    events: List[Dict[str, Any]]
    #: State machine transitions: dicts with time_s, from, to.
    state_transitions: List[Dict[str, Any]]
    #: How the test ended: ``{"outcome": "completed"|"aborted"|"truncated", "reason": …}``.
    outcome: Dict[str, Any]
    #: The attached files (rig, test and seat files, DBC) by name.
    attachments: Dict[str, bytes]
    #: Their media types.
    attachment_types: Dict[str, str]
    #: What was read, recovered or lost (``log info --json``'s integrity).
    integrity: Dict[str, Any]
    #: The whole ``sledctl log info --json`` document.
    info: Dict[str, Any] = field(repr=False)

    def channel(self, name: str) -> Channel:
        """A channel by name or ``<topic>.<field>``, as ``sledctl log export
        --channel`` finds it (a name several kinds share means the measured
        one when there is exactly one)."""
        by_path = {c.path: c for c in self.channels.values()}
        if name in by_path:
            return by_path[name]
        named = [c for c in self.channels.values() if c.name == name]
        if len(named) == 1:
            return named[0]
        measured = [c for c in named if c.kind == "measured"]
        if len(measured) == 1:
            return measured[0]
        if named:
            raise ValueError(
                f"{self.path}: channel '{name}' is ambiguous: "
                + ", ".join(c.path for c in named)
            )
        raise ValueError(
            f"{self.path}: no channel '{name}'; available: "
            + ", ".join(sorted({c.name for c in self.channels.values()}))
        )

    @property
    def lost(self) -> bool:
        """Whether anything the recorder wrote is missing (not whole)."""
        return self.integrity.get("state") != "complete"

    def to_pandas(self):  # pragma: no cover - needs pandas
        """Every channel in one long ``pandas.DataFrame``: columns
        ``channel`` (the key of :attr:`channels`), ``time_s``, ``value``,
        ``unit`` (channels have their own rates, so one row per sample)."""
        import pandas as pd

        frames = [
            pd.DataFrame(
                {"channel": key, "time_s": c.time_s, "value": c.values, "unit": c.unit}
            )
            for key, c in self.channels.items()
        ]
        if not frames:
            return pd.DataFrame(columns=["channel", "time_s", "value", "unit"])
        return pd.concat(frames, ignore_index=True)


def read_record(path: str) -> Record:
    """Reads a record (``logs/<test-id>.mcap``, or the ``.mcap.partial`` a
    crash leaves) with the reader ``sledctl log`` uses: every channel as
    NumPy arrays, events, state transitions, outcome, attachments and what
    the reader recovered or lost."""
    info_text, chans, events, states, atts = _sledctl.read_record(str(path))
    info = json.loads(info_text)
    names = [c[1] for c in chans]
    channels: Dict[str, Channel] = {}
    for p, name, unit, kind, topic, meta, t, v in chans:
        key = name if names.count(name) == 1 else p
        channels[key] = Channel(
            path=p,
            name=name,
            unit=unit,
            kind=kind,
            topic=topic,
            time_s=_array(t),
            values=_array(v),
            metadata=json.loads(meta),
        )
    return Record(
        path=str(path),
        channels=channels,
        events=json.loads(events),
        state_transitions=json.loads(states),
        outcome=info["ending"],
        attachments={n: bytes(d) for n, _, d in atts},
        attachment_types={n: m for n, m, _ in atts},
        integrity=info["integrity"],
        info=info,
    )


# ---------------------------------------------------------------- analysis


def filter_cfc(
    values: ArrayLike,
    rate_hz: float,
    cfc: float,
    padding: str = "odd",
    pad_length: str = "10 ms",
    start: str = "steady",
    convention: str = "j211",
    iso6487: bool = False,
    corner_tolerance_pct: float = 3.0,
    summary: bool = False,
):
    """SAE J211-1 / ISO 6487 CFC filtering of one uniformly sampled channel,
    the function ``sledctl filter`` and the reports use; the same options
    (``padding`` odd/even/constant/none, ``pad_length`` ``"10 ms"`` or
    ``"100 samples"``, ``start`` steady/rest/mean-of-ten, ``convention``
    j211/iso6487, ``iso6487=True`` for ISO 6487's example algorithm).

    Returns the filtered values; with ``summary=True`` also the dict that
    ``sledctl filter --json`` prints (less the file names). Warnings are
    issued as :class:`FilterWarning`.
    """
    out, info_text = _sledctl.filter_cfc_raw(
        _f64("values", values),
        float(rate_hz),
        float(cfc),
        padding=padding,
        pad_length=str(pad_length),
        start=start,
        convention=convention,
        iso6487=bool(iso6487),
        corner_tolerance_pct=float(corner_tolerance_pct),
    )
    info = json.loads(info_text)
    for w in info["warnings"]:
        warnings.warn(w, FilterWarning, stacklevel=2)
    filtered = _array(out)
    return (filtered, info) if summary else filtered


def iso18571(reference: ArrayLike, comparison: ArrayLike, rate_hz: float = 10_000.0) -> Dict[str, Any]:
    """ISO/TS 18571 rating of ``comparison`` against ``reference`` (one time
    base, sampled at ``rate_hz``; resampled onto the standard's 10 kHz as
    the reports do when sampled otherwise): corridor, phase, magnitude,
    slope, total, grade and what they were computed from."""
    return json.loads(
        _sledctl.iso18571_raw(
            _f64("reference", reference), _f64("comparison", comparison), float(rate_hz)
        )
    )


def hic(time_s: ArrayLike, accel_g: ArrayLike, window: str = "15 ms") -> Dict[str, float]:
    """HIC of a resultant head acceleration in G over intervals up to
    ``window`` (``"15 ms"`` for HIC15, ``"36 ms"`` for HIC36): value, t1_s,
    t2_s, window_s."""
    return json.loads(
        _sledctl.hic_raw(_f64("time_s", time_s), _f64("accel_g", accel_g), str(window))
    )


@dataclass
class Pulse:
    """A pulse of the catalog, sampled."""

    id: str
    #: ``sledctl pulse show --json``: title, family, peak_g, duration_s, …
    summary: Dict[str, Any]
    time_s: np.ndarray
    #: Deceleration, G.
    accel_g: np.ndarray


def pulse(id: str, rate_hz: float = 10_000.0, pulses_dir: Optional[str] = None) -> Pulse:
    """A pulse by catalog id (``fig17:3``, ``fig3:LL2(ACC1=16,T1=0.02)``,
    ``far25.562:test2``) or pulse file, sampled at ``rate_hz``."""
    summary, t, a = _sledctl.pulse_raw(
        str(id), rate_hz=float(rate_hz), pulses_dir=None if pulses_dir is None else str(pulses_dir)
    )
    s = json.loads(summary)
    return Pulse(id=s.get("id", str(id)), summary=s, time_s=_array(t), accel_g=_array(a))
