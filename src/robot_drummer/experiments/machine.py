"""Did a job have its machine to itself? CPU time of everything else on the machine while it ran.

Wall-clock columns of a report only count jobs that ran alone: a job's own
numbers mean nothing for speed if other work took half the cores. The share
of the machine's CPU capacity used by other processes over the job's wall
time is (all CPU time − this process's CPU time) / (wall time × cores), from
the kernel's counters at the start and the end (psutil), so it needs no
sampling thread. A job whose others' share exceeds :data:`SHARED_ABOVE` is
marked as shared.
"""

from __future__ import annotations

import os
import socket
import time

import psutil

# Others using more than 10 % of the machine's CPU capacity on average: a shared run.
SHARED_ABOVE = 0.10


def _busy_s() -> float:
    t = psutil.cpu_times()
    return sum(t) - t.idle - getattr(t, "iowait", 0.0)


def _own_s() -> float:
    t = psutil.Process().cpu_times()
    return t.user + t.system + t.children_user + t.children_system


def busy_processes(min_cpu_percent: float = 20.0, exclude: int | None = None) -> list[str]:
    """Other processes busy right now (name and CPU %), measured over 0.2 s — for the record only."""
    procs = [p for p in psutil.process_iter(["pid", "name"]) if p.info["pid"] not in (os.getpid(), exclude)]
    for p in procs:
        try:
            p.cpu_percent(None)
        except psutil.Error:
            pass
    time.sleep(0.2)
    out = []
    for p in procs:
        try:
            pct = p.cpu_percent(None)
        except psutil.Error:
            continue
        if pct >= min_cpu_percent:
            out.append(f"{p.info['name']}({p.info['pid']}) {pct:.0f}%")
    return out


class MachineShare:
    """Start at construction, :meth:`stop` returns the record (others' CPU share, load averages, shared?)."""

    def __init__(self) -> None:
        self.t0 = time.monotonic()
        self.busy0, self.own0 = _busy_s(), _own_s()
        self.load0 = os.getloadavg()
        self.busy_at_start = busy_processes()

    def stop(self) -> dict:
        wall = max(time.monotonic() - self.t0, 1e-9)
        cores = psutil.cpu_count() or 1
        others = max(0.0, (_busy_s() - self.busy0) - (_own_s() - self.own0))
        share = others / (wall * cores)
        return {
            "host": socket.gethostname(),
            "cores": cores,
            "wall_s": round(wall, 2),
            "others_cpu_share": round(share, 4),
            "shared": share > SHARED_ABOVE,
            "loadavg_start": [round(x, 2) for x in self.load0],
            "loadavg_end": [round(x, 2) for x in os.getloadavg()],
            "busy_at_start": self.busy_at_start,
            "busy_at_end": busy_processes(),
        }
