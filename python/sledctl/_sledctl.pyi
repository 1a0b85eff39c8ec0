"""Type stubs of the native module (python/src/lib.rs). Use the wrappers in
``sledctl`` and ``sledctl.study``: they turn these raw results (JSON text,
float64 bytes) into dicts and NumPy arrays."""

from typing import Dict, List, Optional, Tuple

__version__: str

def simulate(
    *,
    test: Optional[str] = ...,
    seat: Optional[str] = ...,
    pulse: Optional[str] = ...,
    pulses_dir: Optional[str] = ...,
    load_limiter: Optional[str] = ...,
    quo: Optional[float] = ...,
    slack: Optional[str] = ...,
    harness: bool = ...,
    harness_slack: Optional[str] = ...,
    set: List[str] = ...,
    zero_damping: bool = ...,
    law: str = ...,
    method: str = ...,
    t_end: str = ...,
    interval: str = ...,
) -> Tuple[str, List[str], List[str], List[bytes]]: ...
def sweep_cases(
    *,
    study: Optional[str] = ...,
    pulses: Optional[str] = ...,
    seats: Optional[str] = ...,
    load_limiters: Optional[str] = ...,
    slack: Optional[str] = ...,
    quo: Optional[str] = ...,
    vary: Optional[str] = ...,
    set: List[str] = ...,
    zero_damping: bool = ...,
    harness: bool = ...,
    harness_slack: Optional[str] = ...,
    law: str = ...,
    method: str = ...,
    t_end: str = ...,
    pulses_dir: Optional[str] = ...,
    indices: Optional[List[int]] = ...,
    threads: Optional[int] = ...,
) -> Tuple[str, int, float]: ...
def read_record(
    path: str,
) -> Tuple[
    str,
    List[Tuple[str, str, str, str, str, str, bytes, bytes]],
    str,
    str,
    List[Tuple[str, str, bytes]],
]: ...
def filter_cfc_raw(
    values: bytes,
    rate_hz: float,
    cfc: float,
    *,
    padding: str = ...,
    pad_length: str = ...,
    start: str = ...,
    convention: str = ...,
    iso6487: bool = ...,
    corner_tolerance_pct: float = ...,
) -> Tuple[bytes, str]: ...
def iso18571_raw(reference: bytes, comparison: bytes, rate_hz: float) -> str: ...
def hic_raw(time_s: bytes, accel_g: bytes, window: str) -> str: ...
def pulse_raw(
    id: str, *, rate_hz: float = ..., pulses_dir: Optional[str] = ...
) -> Tuple[str, bytes, bytes]: ...
def table2_codes() -> Dict[str, str]: ...
