"""Studies over several processes (one or more hosts) with ``jax.distributed``.

Start every process with :func:`initialize` (the same coordinator ``HOST:PORT`` and
process count, its own process id) *before* any JAX computation, i.e. before the
guideway and vehicle are built; :func:`~maglev_jax.studies.montecarlo.run_study`
then finds several processes (``jax.process_count() > 1``) and shares the study
between them:

* every process runs the same chunk loop; each chunk is split over the devices of
  all processes (``jax.devices()``, a CPU, GPU or TPU mesh alike), each process
  feeding and computing the shards of its own devices (``jax.local_devices()``);
* the metrics of every chunk are gathered to every process
  (:func:`to_host`, ``jax.experimental.multihost_utils.process_allgather``), so all
  processes end with the same results;
* process 0 alone (:func:`is_leader`) reads and writes the output directory: it
  saves each chunk as soon as it is gathered, and on resume it loads the finished
  chunks and sends them to the others (:func:`broadcast_arrays`), so every process
  computes exactly the missing chunks;
* an error on process 0 alone (an unusable output directory, a different study
  found there) is raised on every process (:func:`run_on_leader`), and processes
  started with different studies stop at once (:func:`check_same`).

On CPU the collectives go through gloo (``jax_cpu_collectives_implementation``);
on GPU through the GPU's own library. With a single process every function here
is a no-op or a plain local call.
"""

from __future__ import annotations

import hashlib
import json

import jax
import numpy as np

__all__ = ["initialize", "check_processes", "parse_coordinator", "is_leader", "process_count", "broadcast_json",
           "broadcast_arrays", "run_on_leader", "check_same", "to_host"]

_API_NAMES = ("coordinator", "num_processes", "process_id")
_FLAG_NAMES = ("--coordinator", "--num-processes", "--process-id")


def parse_coordinator(text, name: str = "coordinator") -> tuple[str, int]:
    """``HOST:PORT`` (``[IPv6]:PORT`` too) as ``(host, port)``.

    Arguments:
        text: the address, e.g. ``"10.0.0.1:8476"`` or ``"localhost:12345"``.
        name: the parameter's name for the message.

    Returns:
        ``(host, port)`` with ``1 <= port <= 65535``.

    Raises:
        ValueError: not ``HOST:PORT`` with a non-empty host and a port from 1 to 65535.
    """
    host, sep, port = str(text).rpartition(":")
    bare = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    ok = bool(sep) and bool(bare) and not any(c.isspace() for c in host) and port.isdigit() \
        and 1 <= int(port) <= 65535 and ("[" not in bare and "]" not in bare)
    if not ok:
        raise ValueError(f"{name} must be HOST:PORT with a port from 1 to 65535 (e.g. 10.0.0.1:8476), got {text!r}")
    return host, int(port)


def check_processes(coordinator, num_processes, process_id, *, flags: bool = False):
    """Check the three settings of a run over several processes.

    Arguments:
        coordinator: ``HOST:PORT`` of process 0's coordination service, or ``None``.
        num_processes: the number of processes (``>= 1``), or ``None``.
        process_id: this process's index, ``0`` to ``num_processes - 1``, or ``None``.
        flags: name the command-line flags (``--num-processes``) in messages
            instead of the keyword arguments (``num_processes``).

    Returns:
        ``None`` when none of the three is given (a single process), else
        ``(coordinator, num_processes, process_id)`` checked.

    Raises:
        ValueError: only some of the three given, a malformed address, a count
            below 1 or an id outside ``0 .. num_processes - 1``.
    """
    names = _FLAG_NAMES if flags else _API_NAMES
    values = (coordinator, num_processes, process_id)
    given = [v is not None for v in values]
    if not any(given):
        return None
    if not all(given):
        missing = " and ".join(n for n, g in zip(names, given) if not g)
        raise ValueError(f"{names[0]}, {names[1]} and {names[2]} go together (every process gets all three); "
                         f"missing {missing}")
    parse_coordinator(coordinator, names[0])
    for name, v in ((names[1], num_processes), (names[2], process_id)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{name} must be an integer, got {v!r}")
    if num_processes < 1:
        raise ValueError(f"{names[1]} must be an integer >= 1, got {num_processes}")
    if not 0 <= process_id < num_processes:
        raise ValueError(f"{names[2]} must be from 0 to {num_processes - 1} ({names[1]} - 1), got {process_id}")
    return str(coordinator), int(num_processes), int(process_id)


def initialize(coordinator: str, num_processes: int, process_id: int, *, timeout_s: int = 300,
               flags: bool = False) -> None:
    """Join this process to a run over ``num_processes`` processes (``jax.distributed``).

    Call it in every process before any JAX computation (before building the
    models). On CPU the cross-process collectives use gloo unless
    ``jax_cpu_collectives_implementation`` is set already (e.g. to ``"mpi"``).
    Calling it again in a process that has joined the same run does nothing.

    Arguments:
        coordinator: ``HOST:PORT`` where process 0 serves the coordination
            service (the address of process 0's host, reachable from all hosts).
        num_processes: the number of processes, ``>= 1``.
        process_id: this process's index, ``0`` to ``num_processes - 1``.
        timeout_s: how long to wait for all processes to join (s).
        flags: name the command-line flags in error messages.

    Returns:
        ``None``; afterwards ``jax.devices()`` lists the devices of every process.

    Raises:
        ValueError: bad settings (see :func:`check_processes`), or none given.
        RuntimeError: JAX has computed something already in this process, the
            process has joined another run, or the processes did not all join
            within ``timeout_s``.
    """
    checked = check_processes(coordinator, num_processes, process_id, flags=flags)
    if checked is None:
        names = _FLAG_NAMES if flags else _API_NAMES
        raise ValueError(f"{names[0]}, {names[1]} and {names[2]} are needed to join a run over several processes")
    coordinator, num_processes, process_id = checked
    if jax.distributed.is_initialized():
        if (jax.process_count(), jax.process_index()) == (num_processes, process_id):
            return
        raise RuntimeError(f"this process has joined a run of {jax.process_count()} processes as process "
                           f"{jax.process_index()} already")
    # (JAX refuses, with a RuntimeError, once it has computed anything in this process)
    if not getattr(jax.config, "jax_cpu_collectives_implementation", None):
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(coordinator_address=coordinator, num_processes=num_processes,
                               process_id=process_id, initialization_timeout=int(timeout_s))
    _connect()


def _connect() -> None:
    """A first collective over every device, so the processes connect now; gloo's
    one-line connection report on stdout is sent to stderr (stdout carries results)."""
    import ctypes
    import os
    import sys

    from jax.experimental import multihost_utils

    try:
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(2, 1)
    except (OSError, ValueError):  # no file descriptors 1 and 2 to swap
        saved = None
    try:
        multihost_utils.sync_global_devices("maglev_jax.studies.distributed.initialize")
        try:
            ctypes.CDLL(None).fflush(None)  # what the C library holds for fd 1 goes out now
        except (OSError, AttributeError, TypeError):
            pass
    finally:
        if saved is not None:
            os.dup2(saved, 1)
            os.close(saved)


def process_count() -> int:
    """The number of processes of the run (1 without :func:`initialize`)."""
    return jax.process_count()


def is_leader() -> bool:
    """Whether this is process 0, the one that reads and writes files."""
    return jax.process_index() == 0


def broadcast_json(value):
    """Process 0's JSON-able ``value`` on every process (``value`` itself for one process).

    Arguments:
        value: anything :func:`json.dumps` takes (ignored on the other processes).

    Returns:
        Process 0's value, decoded from JSON on the other processes.
    """
    if jax.process_count() == 1:
        return value
    from jax.experimental import multihost_utils

    data = np.frombuffer(json.dumps(value).encode(), np.uint8) if is_leader() else np.zeros(0, np.uint8)
    n = int(multihost_utils.broadcast_one_to_all(np.asarray([data.size], np.int32))[0])
    if not is_leader():
        data = np.zeros(n, np.uint8)
    data = multihost_utils.broadcast_one_to_all(data)
    return json.loads(np.asarray(data, np.uint8).tobytes().decode())


def broadcast_arrays(arrays: dict | None) -> dict:
    """Process 0's dict of numpy arrays on every process.

    Arguments:
        arrays: ``name -> array`` on process 0 (ignored, may be ``None``, on the others).

    Returns:
        The same dict, equal bit for bit, on every process.
    """
    if jax.process_count() == 1:
        return dict(arrays or {})
    from jax.experimental import multihost_utils

    spec = broadcast_json({k: [list(np.shape(v)), np.asarray(v).dtype.str] for k, v in (arrays or {}).items()}
                          if is_leader() else None)
    if not spec:
        return {}
    dtypes = {k: np.dtype(d) for k, (_, d) in spec.items()}
    # bools travel as uint8 (the broadcast is a sum with zeros from the other processes)
    send = {k: (np.asarray(arrays[k]) if is_leader() else np.zeros(shape, dtypes[k])).astype(
        np.uint8 if dtypes[k].kind == "b" else dtypes[k]) for k, (shape, _) in spec.items()}
    got = multihost_utils.broadcast_one_to_all(send)
    return {k: np.asarray(got[k]).astype(dtypes[k]) for k in spec}


def run_on_leader(fn):
    """Call ``fn()`` on process 0 alone; a ``ValueError`` it raises is raised on every process.

    Arguments:
        fn: a function of no arguments (e.g. opening the output directory).

    Returns:
        ``fn()``'s value on process 0, ``None`` on the others.

    Raises:
        ValueError: ``fn`` raised one on process 0 (the same message everywhere).
    """
    if jax.process_count() == 1:
        return fn()
    result, error = None, None
    if is_leader():
        try:
            result = fn()
        except ValueError as e:
            error = e
    message = broadcast_json(None if error is None else (str(error) or type(error).__name__))
    if message is not None:
        if error is not None:
            raise error
        raise ValueError(message)
    return result


def check_same(value, what: str) -> None:
    """Check that every process runs with the same JSON-able ``value``.

    Arguments:
        value: this process's description (e.g. a study's identity).
        what: what a difference means, for the message.

    Raises:
        ValueError: on every process, when some process's value differs from
            process 0's (the message lists those processes).
    """
    if jax.process_count() == 1:
        return
    from jax.experimental import multihost_utils

    digest = np.frombuffer(hashlib.sha256(json.dumps(value, sort_keys=True).encode()).digest(), np.uint8)
    every = np.asarray(multihost_utils.process_allgather(digest))
    bad = [i for i in range(every.shape[0]) if not np.array_equal(every[i], every[0])]
    if bad:
        raise ValueError(f"process(es) {bad} run a different study from process 0 ({what}); start every "
                         "process with the same parameters and flags")


def to_host(tree):
    """The arrays of ``tree`` as numpy arrays on this host, whole.

    An array split over the devices of several processes (not fully addressable)
    is gathered to every process (``process_allgather``); any other is fetched
    from its devices (``jax.device_get``).

    Arguments:
        tree: a pytree of arrays (e.g. the metrics of a chunk).

    Returns:
        The same pytree of numpy arrays, equal on every process.
    """
    def one(x):
        if isinstance(x, jax.Array) and not x.is_fully_addressable:
            from jax.experimental import multihost_utils

            return np.asarray(multihost_utils.process_allgather(x, tiled=True))
        return np.asarray(jax.device_get(x))

    return jax.tree.map(one, tree)
