"""The speeds of a study: parsed from the command line and checked, one definition
for sweeps and Monte Carlo studies."""

from __future__ import annotations

import numpy as np

from .._checks import check_positive

__all__ = ["check_speeds", "parse_speeds"]


def check_speeds(speeds, name="speeds"):
    """Speeds as a 1-D float array, each finite and > 0, at least one."""
    arr = np.atleast_1d(np.asarray(check_positive(name, speeds), float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must list at least one speed (m/s) in a 1-D list, got shape {arr.shape}")
    return arr


def parse_speeds(text: str):
    """``"25:150:5"`` (start:stop:step, stop included) or ``"25,50,80"`` → list of speeds.

    Raises:
        ValueError: naming ``--speeds`` for anything else, or non-positive speeds.
    """
    try:
        if ":" in text:
            parts = [float(v) for v in text.split(":")]
            if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0]:
                raise ValueError
            n = int(np.floor((parts[1] - parts[0]) / parts[2] + 1e-9)) + 1
            speeds = [parts[0] + k * parts[2] for k in range(n)]
        else:
            speeds = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--speeds must be start:stop:step or a comma-separated list in m/s, got {text!r}") from None
    if not speeds or not all(0 < v < float("inf") for v in speeds):
        raise ValueError(f"--speeds must list positive, finite speeds in m/s, got {text!r}")
    return speeds
