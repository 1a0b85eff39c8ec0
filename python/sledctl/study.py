"""Parameter studies: the case list of ``sledctl sweep``, run in-process on
every core, or in batches on a Dask cluster.

The plan (the case list, load limiter innermost) is built by the same Rust
function the CLI calls; each batch is one call into Rust with the GIL
released, and it re-plans on the worker (milliseconds) and runs only its
cases, so nothing but the arguments and the case numbers travels to the
workers. The rows are exactly ``sledctl sweep --json``'s ``"cases"``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, Optional, Sequence, Union

from . import _sledctl, set_list, SetArg

__all__ = ["Sweep", "sweep", "plan_size", "local_client"]

ListArg = Union[None, str, float, int, Iterable[Union[str, float, int]]]


def _comma(name: str, v: ListArg) -> Optional[str]:
    """A list (or one value, or a comma string) as the CLI's comma list."""
    if v is None:
        return None
    if isinstance(v, bool):
        raise ValueError(f"{name}: expected a value or a list of values, got {v!r}")
    if isinstance(v, (str, int, float)):
        return str(v)
    items = list(v)
    for i in items:
        if isinstance(i, bool) or not isinstance(i, (str, int, float)):
            raise ValueError(f"{name}: {i!r} is not a value")
    return ",".join(str(i) for i in items)


def _vary(v: Any) -> Optional[str]:
    """``"RB=6000lbf:10000lbf:5"`` or ``("RB", "6000 lbf", "10000 lbf", 5)``."""
    if v is None or isinstance(v, str):
        return v
    try:
        code, start, stop, steps = v
    except (TypeError, ValueError):
        raise ValueError(
            f"vary: expected 'CODE=START:STOP:STEPS' or (code, start, stop, steps), got {v!r}"
        ) from None
    return f"{code}={start}:{stop}:{steps}"


def _request(
    pulses, seats, load_limiters, slack, quo, vary, set, zero_damping, harness,
    harness_slack, study, law, method, t_end, pulses_dir,
) -> Dict[str, Any]:
    return dict(
        study=study,
        pulses=_comma("pulses", pulses),
        seats=_comma("seats", seats),
        load_limiters=_comma("load_limiters", load_limiters),
        slack=_comma("slack", slack),
        quo=_comma("quo", quo),
        vary=_vary(vary),
        set=set_list(set),
        zero_damping=bool(zero_damping),
        harness=bool(harness),
        harness_slack=None if harness_slack is None else str(harness_slack),
        law=law,
        method=method,
        t_end=str(t_end),
        pulses_dir=None if pulses_dir is None else str(pulses_dir),
    )


def _run_batch(request: Dict[str, Any], indices: List[int], threads: Optional[int]) -> List[Dict[str, Any]]:
    """One batch on a worker: one call into Rust (GIL released)."""
    rows, _, _ = _sledctl.sweep_cases(**request, indices=list(indices), threads=threads)
    return json.loads(rows)


@dataclass
class Sweep:
    """A sweep's rows, one per case in the CLI's order."""

    #: Each row exactly as ``sledctl sweep --json`` writes it in ``"cases"``.
    cases: List[Dict[str, Any]]
    #: Wall time of the whole sweep as seen from here (planning, sending,
    #: running and gathering), s.
    wall_time_s: float
    #: Batches sent (1 in-process).
    batches: int

    @property
    def cases_failed(self) -> int:
        return sum(1 for c in self.cases if c["error"] is not None)

    def to_pandas(self):  # pragma: no cover - needs pandas
        """One row per case: the set-up columns and each peak's value."""
        import pandas as pd

        flat = []
        for c in self.cases:
            r = {k: v for k, v in c.items() if k not in ("peaks", "vary")}
            if c.get("vary"):
                r["vary_code"] = c["vary"]["code"]
                r["vary_value"] = c["vary"]["value"]
            for k, p in (c.get("peaks") or {}).items():
                r[k] = p["value"]
                r[k + "_t_s"] = p["t_s"]
            flat.append(r)
        return pd.DataFrame(flat)


def plan_size(**kwargs) -> int:
    """How many cases :func:`sweep` with these arguments runs (the plan is
    built and checked, nothing is run)."""
    kwargs.pop("client", None)
    kwargs.pop("batch_size", None)
    kwargs.pop("threads", None)
    kwargs.pop("progress", None)
    req = _request(**{**_DEFAULTS, **kwargs})
    _, n, _ = _sledctl.sweep_cases(**req, indices=[], threads=1)
    return n


_DEFAULTS: Dict[str, Any] = dict(
    pulses=None, seats=None, load_limiters=None, slack=None, quo=None, vary=None,
    set=None, zero_damping=False, harness=False, harness_slack=None, study=None,
    law="ratchet", method="pc", t_end="0.3 s", pulses_dir=None,
)


def local_client(n_workers: int = 2, threads_per_worker: int = 1):
    """A ``dask.distributed.Client`` on a new ``LocalCluster`` of
    ``n_workers`` processes: the embedded cluster for trying a study.
    Close it (``client.close(); client.cluster.close()``) or use it in a
    ``with`` block."""
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=n_workers,
        threads_per_worker=threads_per_worker,
        processes=True,
        dashboard_address=None,
    )
    return Client(cluster)


def sweep(
    pulses: ListArg = None,
    seats: ListArg = None,
    load_limiters: ListArg = None,
    slack: ListArg = None,
    quo: ListArg = None,
    vary: Any = None,
    set: SetArg = None,
    zero_damping: bool = False,
    harness: bool = False,
    harness_slack: Optional[str] = None,
    study: Optional[str] = None,
    law: str = "ratchet",
    method: str = "pc",
    t_end: str = "0.3 s",
    pulses_dir: Optional[str] = None,
    client: Any = None,
    batch_size: Optional[int] = None,
    threads: Optional[int] = None,
    progress: bool = False,
) -> Sweep:
    """The case list ``sledctl sweep`` builds from the same arguments
    (``pulses=["fig17:1..5"]``, ``seats="A,B"``, ``load_limiters=["15g",
    "25g"]``, ``slack=["0in", "2in"]``, ``quo=[0.2]``,
    ``vary="RB=6000lbf:10000lbf:5"``, ``study="fig43"``, …), run and
    returned as its rows.

    ``client=None`` runs in this process on ``threads`` worker threads
    (default one per core). ``client`` a ``dask.distributed.Client``, or a
    scheduler address (``"tcp://host:8786"``), or ``"local"`` (a
    :func:`local_client` of 2 workers, closed afterwards) sends batches of
    ``batch_size`` cases (default: about four batches per worker thread),
    each one call into Rust on ``threads`` threads (default 1: Dask's
    worker threads are the parallelism). ``progress=True`` shows Dask's
    progress bar.
    """
    import time

    req = _request(
        pulses, seats, load_limiters, slack, quo, vary, set, zero_damping, harness,
        harness_slack, study, law, method, t_end, pulses_dir,
    )
    if batch_size is not None and (isinstance(batch_size, bool) or int(batch_size) < 1):
        raise ValueError(f"batch_size={batch_size!r}: must be a whole number >= 1")
    start = time.perf_counter()
    if client is None:
        rows, _, _ = _sledctl.sweep_cases(**req, indices=None, threads=threads)
        return Sweep(json.loads(rows), time.perf_counter() - start, 1)

    # Plan here first: a bad request fails before anything is sent.
    _, n, _ = _sledctl.sweep_cases(**req, indices=[], threads=1)
    own = None
    if isinstance(client, str):
        from dask.distributed import Client

        own = local_client() if client == "local" else Client(client)
        client = own
    try:
        if batch_size is None:
            workers = sum(client.nthreads().values()) or 1
            batch_size = max(1, math.ceil(n / (4 * workers)))
        batch_size = int(batch_size)
        batches = [list(range(i, min(i + batch_size, n))) for i in range(0, n, batch_size)]
        futures = [
            client.submit(_run_batch, req, b, threads or 1, pure=False) for b in batches
        ]
        if progress:
            from dask.distributed import progress as dask_progress

            dask_progress(futures)
        parts = client.gather(futures)
    finally:
        if own is not None:
            cluster = getattr(own, "cluster", None)
            own.close()
            if cluster is not None:
                cluster.close()
    rows: List[Dict[str, Any]] = [r for part in parts for r in part]
    return Sweep(rows, time.perf_counter() - start, len(batches))
