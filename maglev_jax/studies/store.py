"""The resumable chunk store shared by every study (speed sweeps, Monte Carlo).

A study is cut into chunks; each finished chunk is written to its own ``.npz``
file at once (write-then-rename, :mod:`maglev_jax.io.files`), beside a JSON file
holding the study's *identity* (everything its numbers depend on). Reopening the
directory with ``resume=True`` checks the identity and hands back the finished
chunks, so an interrupted study (Ctrl-C, SIGKILL) ends with the numbers of an
uninterrupted one without recomputing what was done. Without a directory the
store keeps nothing and every chunk is computed.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io.files import atomic_savez, atomic_write_json, prepare_out_dir

__all__ = ["ChunkStore", "pad_to"]


class ChunkStore:
    """Finished chunks of one study in ``out_dir`` (or nowhere, for ``out_dir=None``).

    Arguments:
        out_dir: the directory, or ``None`` to keep nothing.
        identity: JSON-able description of the study; stored in ``meta_file`` and
            compared on resume.
        meta_file: name of the identity file in ``out_dir``.
        resume: continue a study found in ``out_dir`` (its identity must match).
        what: the study's kind for messages (``"study"``, ``"sweep"``).
        differ: what a different identity means, for the message.
        header: extra JSON-able entries of a new identity file (versions, metadata).

    Raises:
        ValueError: ``out_dir`` holds a study and ``resume`` is false, holds a
            different study, or ``resume`` without ``out_dir``.
    """

    def __init__(self, out_dir, identity: dict, *, meta_file: str, resume: bool = False, what: str = "study",
                 differ: str = "parameters differ", header: dict | None = None):
        self.identity = json.loads(json.dumps(identity))
        self.out: Path | None = None
        if out_dir is None:
            if resume:
                raise ValueError("resume needs an output directory (--out DIR)")
            return
        out = prepare_out_dir(out_dir)
        meta_path = out / meta_file
        if meta_path.exists():
            if not resume:
                raise ValueError(f"--out {str(out)!r} already holds a {what}; pass --resume to continue it "
                                 "or choose another directory")
            if json.loads(meta_path.read_text()).get("identity") != self.identity:
                raise ValueError(f"--out {str(out)!r} holds a different {what} ({differ}); "
                                 "choose another directory")
        else:
            atomic_write_json(meta_path, {"identity": self.identity, **(header or {})})
        self.out = out

    def path(self, name: str) -> Path | None:
        """The file of chunk ``name`` (``None`` without a directory)."""
        return None if self.out is None else self.out / f"{name}.npz"

    def load(self, name: str) -> dict | None:
        """The arrays of finished chunk ``name``, or ``None`` if it is not on disk."""
        path = self.path(name)
        if path is None or not path.exists():
            return None
        with np.load(path) as z:
            return {k: z[k] for k in z.files if k != "metadata"}

    def save(self, name: str, arrays: dict):
        """Write chunk ``name`` atomically (nothing without a directory)."""
        path = self.path(name)
        if path is not None:
            atomic_savez(path, **arrays)


def pad_to(values, size: int) -> np.ndarray:
    """``values`` padded to ``size`` entries with its last one (a chunk's batch keeps
    one shape, so one compiled function serves every chunk)."""
    values = np.asarray(values)
    return np.concatenate([values, np.full(size - values.size, values[-1])])
