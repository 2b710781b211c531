"""What the command's modules share: the bad-input error and common arguments."""

from __future__ import annotations

__all__ = ["InputError", "add_codesign_arguments"]


class InputError(Exception):
    """Bad user input: reported in one line with exit code 2."""


def add_codesign_arguments(p) -> None:
    """``optimize``'s ``--design`` (with ``ems``, the levitation co-design) and the
    co-design's constraint settings."""
    p.add_argument("--design", choices=("paper", "per-frame", "ems"), default="paper",
                   help="four parameters shared by all frames, or four per frame (default paper); ems: the "
                        "levitation co-design of a levitation.type = 'ems' car (gap_gain, velocity_gain, "
                        "current_gain, ks, cs) under stability, air-gap and current constraints")
    p.add_argument("--sigma-min", type=float, default=0.5, metavar="S",
                   help="--design ems: required stability margin, growth rate <= -S in 1/s (0.5)")
    p.add_argument("--gap-fraction", type=float, default=0.5, metavar="F",
                   help="--design ems: allowed air-gap variation as a fraction of the nominal gap (0.5)")
    p.add_argument("--speeds", metavar="LIST",
                   help="--design ems: comma-separated speeds or start:stop:step in m/s; the objective is "
                        "the mean over them (default simulation.speed)")
