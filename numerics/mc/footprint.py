"""The memory a Monte Carlo run takes, measured: parent and workers together.

A run's workers are separate processes, so the parent's own peak (``ru_maxrss``) misses
them, and the children's (``RUSAGE_CHILDREN``) is the largest single child's, not their
sum.  :func:`peak_memory` runs the workload in a fresh interpreter (so that nothing an
earlier workload left in memory is counted) and watches its whole process tree in
``/proc``:

- **PSS** (proportional set size, ``/proc/PID/smaps_rollup``): each page shared between
  processes (the workers are forked from the parent and share its libraries and compiled
  kernels) counted once, split between them; the largest sum seen is the physical memory
  the run held.  Reading it walks the page tables (7 ms for one of these processes), so it
  is sampled every ``interval`` seconds, and a peak between two samples can be missed;
- **RSS high-water marks** (``VmHWM``, kept by the kernel for each process): their sum over
  the processes is an upper bound of the run's peak, exact for each process, but counting
  the shared pages once per process.

Linux only; elsewhere :func:`peak_memory` says so.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["peak_memory"]

_KB = 1024.0


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*/children"):
        try:
            out += [int(c) for c in task.read_text().split()]
        except (OSError, ValueError):
            pass   # the task ended between listing and reading
    return out


def _tree(pid: int) -> list[int]:
    todo, seen = [pid], []
    while todo:
        p = todo.pop()
        seen.append(p)
        todo += _children(p)
    return seen


def _field(path: str, name: str) -> float:
    """A ``name: value kB`` line of a /proc file, in bytes (0 when the process is gone)."""
    try:
        for line in Path(path).read_text().splitlines():
            if line.startswith(name + ":"):
                return float(line.split()[1]) * _KB
    except (OSError, ValueError, IndexError):
        pass
    return 0.0


_WORKLOAD = """
import json, sys, time
from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import load
scene, overrides, samples, workers, seed = json.loads(sys.argv[1])
t0 = time.perf_counter()
r = run(load(scene, overrides), samples, seed=seed, workers=workers)
print(json.dumps({"seconds": time.perf_counter() - t0}))
"""


def peak_memory(scene: str, overrides: list[str], samples: int, workers: int, seed: int = 1,
                interval: float = 0.25) -> dict:
    """Peak memory of ``run(load(scene, overrides), samples, seed=seed, workers=workers)``
    in a fresh interpreter, parent and workers together (module docstring).

    Returns ``{"pss_MB", "hwm_sum_MB", "processes", "seconds"}`` (MB = 2^20 bytes: the
    largest PSS sum sampled, the sum of every process's RSS high-water mark, the number of
    processes seen, the run's own seconds with the sampler beside it), or
    ``{"unavailable": why}`` where ``/proc`` has no ``smaps_rollup`` (not Linux, or a
    kernel before 4.14).
    """
    if not Path(f"/proc/{os.getpid()}/smaps_rollup").exists():
        return {"unavailable": "needs Linux's /proc/PID/smaps_rollup"}
    arg = json.dumps([scene, list(overrides), int(samples), int(workers), int(seed)])
    # the workload's output goes to files, not pipes: a pipe nobody reads while the loop
    # below samples would stop the workload once its buffer filled
    with tempfile.TemporaryFile("w+") as fo, tempfile.TemporaryFile("w+") as fe:
        proc = subprocess.Popen([sys.executable, "-c", _WORKLOAD, arg], stdout=fo, stderr=fe, text=True)
        peak_pss, hwm = 0.0, {}
        while proc.poll() is None:
            pids = _tree(proc.pid)
            peak_pss = max(peak_pss, sum(_field(f"/proc/{p}/smaps_rollup", "Pss") for p in pids))
            for p in pids:   # a process's high-water mark only grows: keep its last reading
                hwm[p] = max(hwm.get(p, 0.0), _field(f"/proc/{p}/status", "VmHWM"))
            time.sleep(interval)
        fo.seek(0)
        fe.seek(0)
        out, err = fo.read(), fe.read()
    if proc.returncode:
        raise RuntimeError(f"the workload {scene} {overrides} failed (exit {proc.returncode}): {err[-2000:]}")
    mb = 2.0 ** 20
    return {"pss_MB": peak_pss / mb, "hwm_sum_MB": sum(hwm.values()) / mb, "processes": len(hwm),
            "seconds": json.loads(out.strip().splitlines()[-1])["seconds"]}
