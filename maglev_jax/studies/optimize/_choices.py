"""Validation of the named choices of the optimisation layer."""

from __future__ import annotations

__all__ = ["check_choice"]


def check_choice(name: str, value, allowed) -> None:
    """Reject a value that is not one of the allowed choices.

    Arguments:
        name: the argument's name, for the message.
        value: the value given.
        allowed: the allowed values (strings).

    Returns:
        ``None``.

    Raises:
        ValueError: ``value`` is not in ``allowed``; the message lists the choices.
    """
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")
