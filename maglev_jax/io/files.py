"""Output files that survive interruption and say what produced them.

* :func:`atomic_write_bytes`, :func:`atomic_write_text`, :func:`atomic_write_json`,
  :func:`atomic_savez`: write through a temporary file in the same directory,
  ``fsync`` it, then ``os.replace`` it onto the target. A reader, or a resumed
  study, sees either the complete old file or the complete new one, never a
  partial write, even after ``SIGKILL`` or a power cut (the rename is atomic on
  POSIX file systems).
* :func:`json_safe` / :func:`dumps_json`: JSON text with every non-finite float
  (NaN, ±inf) written as ``null``: reported metrics never carry NaN (which is
  not valid JSON either).
* :func:`run_metadata`: the provenance block stored in every result file
  (parameters, seed, package, JAX, diffrax and equinox versions, creation time).
"""

from __future__ import annotations

import datetime
import io
import json
import math
import os
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np
from .._version import __version__

__all__ = ["atomic_write_bytes", "atomic_write_text", "atomic_write_json", "atomic_savez", "json_safe",
           "dumps_json", "run_metadata", "prepare_out_dir"]


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file, ``fsync``, rename).

    Arguments:
        path: target file; its directory must exist.
        data: the complete contents.

    Returns:
        ``Path(path)``.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """:func:`atomic_write_bytes` of UTF-8 ``text``."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def json_safe(obj):
    """A copy of ``obj`` (dicts, lists, tuples, numbers, numpy scalars and arrays)
    with every non-finite float replaced by ``None`` and numpy values turned into
    Python ones."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if hasattr(obj, "shape") and hasattr(obj, "dtype"):  # a JAX array
        return json_safe(np.asarray(obj))
    return obj


def dumps_json(obj, indent: int | None = 2) -> str:
    """JSON text of :func:`json_safe` ``(obj)`` (``allow_nan=False``: NaN cannot slip
    through), with a final newline."""
    return json.dumps(json_safe(obj), indent=indent, allow_nan=False) + "\n"


def atomic_write_json(path, obj, indent: int | None = 2) -> Path:
    """Write :func:`dumps_json` ``(obj)`` to ``path`` atomically."""
    return atomic_write_text(path, dumps_json(obj, indent))


def atomic_savez(path, metadata: dict | None = None, compressed: bool = False, **arrays) -> Path:
    """Save ``arrays`` as an ``.npz`` file atomically.

    Arguments:
        path: target file (the name should end in ``.npz``).
        metadata: optional JSON-able dict, stored as the 0-d string array
            ``"metadata"`` (read back with ``json.loads(str(z["metadata"]))``).
        compressed: ``np.savez_compressed`` instead of ``np.savez``.
        **arrays: the arrays.
    """
    buf = io.BytesIO()
    if metadata is not None:
        arrays = {**arrays, "metadata": np.asarray(dumps_json(metadata, None).strip())}
    (np.savez_compressed if compressed else np.savez)(buf, **arrays)
    return atomic_write_bytes(path, buf.getvalue())


def prepare_out_dir(out_dir, flag: str = "--out") -> Path:
    """Create ``out_dir`` (and its parents) for writing.

    Raises:
        ValueError: naming ``flag`` when the path is an existing file or cannot be
            created (permissions, read-only file system).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{flag} must be a directory, but {str(out)!r} is a file")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{flag}: cannot create directory {str(out)!r}: {e.strerror or e}") from None
    if not os.access(out, os.W_OK):
        raise ValueError(f"{flag}: directory {str(out)!r} is not writable")
    return out


def _version(module: str):
    try:
        mod = __import__(module)
    except ImportError:
        return None
    return getattr(mod, "__version__", None)


def run_metadata(parameters: dict | None = None, seed: int | None = None, command: str | None = None,
                 **extra) -> dict:
    """Provenance of a result file.

    Arguments:
        parameters: the full parameter set (e.g. ``Config.data``, the TOML file's
            layout) that produced the result.
        seed: the random seed (``None`` when the run draws nothing at random).
        command: what produced it (e.g. ``"maglev-jax sweep"``).
        **extra: further JSON-able entries (speeds, chunk size, ...).

    Returns:
        Dict with ``parameters``, ``seed``, ``command``, ``maglev_jax_version``,
        ``jax_version``, ``jaxlib_version``, ``diffrax_version``,
        ``equinox_version``, ``numpy_version``, ``python_version``, ``platform``,
        ``jax_backend``, ``x64`` and ``created`` (ISO 8601 with the UTC offset),
        followed by ``extra``.
    """
    import jax

    try:
        backend = jax.default_backend()
    except RuntimeError:
        backend = None
    meta = {
        "parameters": json_safe(parameters) if parameters is not None else None,
        "seed": None if seed is None else int(seed),
        "command": command,
        "maglev_jax_version": __version__,
        "jax_version": jax.__version__,
        "jaxlib_version": _version("jaxlib"),
        "diffrax_version": _version("diffrax"),
        "equinox_version": _version("equinox"),
        "numpy_version": np.__version__,
        "python_version": sys.version.split()[0],
        "platform": platform.platform(),
        "jax_backend": backend,
        "x64": bool(jax.config.jax_enable_x64),
        "created": datetime.datetime.now(datetime.timezone.utc).astimezone().isoformat(timespec="seconds"),
    }
    meta.update(json_safe(extra))
    return meta
