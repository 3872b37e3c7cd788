"""Where a grid's jobs run: here (one after another, or a process pool), or as Ray tasks on a cluster.

* ``local``: ``workers`` = 1 runs the jobs one after another in this process;
  more runs them in a pool of that many processes (:mod:`concurrent.futures`).
  The default is one job per 2 cores (a 2-core machine: one at a time; each
  job's torch and MuJoCo threads use the cores it has).
* ``ray``: one Ray task per job on an existing cluster (``ray.init(address=…)``),
  each asking for ``cpus_per_job`` CPUs and, with ``--device cuda``, one GPU,
  so Ray's scheduler places them. The experiment directory must be on a
  filesystem every node sees (the jobs write their run directories there).

Either way every job goes through :func:`~robot_drummer.experiments.jobs.run_job_safely`
(a failure is a ``failed`` record), and ``on_result`` sees each record as it comes in.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from robot_drummer.errors import UsageError
from robot_drummer.experiments.jobs import run_job_safely
from robot_drummer.experiments.spec import Job, Spec

CPUS_PER_JOB = 2
Callback = Callable[[Job, dict], None]


def default_workers(device: str) -> int:
    """Local pool size: one job per CPUS_PER_JOB cores on a CPU; one at a time on a GPU."""
    if device != "cpu":
        return 1
    return max(1, (os.cpu_count() or 1) // CPUS_PER_JOB)


def init_worker() -> None:
    """A pool or Ray worker starts warp as the CLI does: log level WARNING, no CUDA-driver warning, no load lines."""
    import warnings

    from robot_drummer.console import init_warp

    os.environ.setdefault("MJLAB_WARP_QUIET", "1")
    warnings.filterwarnings("ignore", category=FutureWarning, module=r"torch\.jit.*")  # rsl_rl's import, as the CLI
    init_warp()


def run_local(
    spec: Spec,
    budget: str,
    jobs: list[Job],
    exp_dir: Path,
    device: str,
    workers: int,
    on_result: Callback,
    progress: bool = False,
) -> list[dict]:
    records = []
    if workers <= 1:
        for job in jobs:
            rec = run_job_safely(spec, budget, job, exp_dir, device, progress)
            on_result(job, rec)
            records.append(rec)
        return records
    import multiprocessing

    # spawn: a fresh interpreter per worker (forking a process that has warp/torch state is unsafe).
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=init_worker) as pool:
        futures = {pool.submit(run_job_safely, spec, budget, job, exp_dir, device, False): job for job in jobs}
        for fut in as_completed(futures):
            job = futures[fut]
            try:
                rec = fut.result()
            except Exception as exc:  # the worker process itself died (e.g. out of memory)
                rec = {**job.to_json(), "status": "failed", "error": f"worker died: {type(exc).__name__}: {exc}"}
            on_result(job, rec)
            records.append(rec)
    return records


def ray_job(args: tuple[Spec, str, Job, Path, str]) -> dict:
    """One Ray task: a job on whichever node Ray chose (no progress bar there)."""
    spec, budget, job, exp_dir, device = args
    init_worker()
    return run_job_safely(spec, budget, job, exp_dir, device, progress=False)


class LaunchError(UsageError, RuntimeError):
    """The cluster cannot run the grid (unreachable, or no GPU for the device cuda); one line."""


def connect_ray(address: str, device: str) -> None:
    """Join the Ray cluster at ``address`` (before anything is written); LaunchError if it cannot run the jobs."""
    import logging
    import socket

    import ray

    host, _, port = address.rpartition("/")[2].rpartition(":")
    if host and port.isdigit():
        # Ray retries an unreachable head for minutes, printing a warning every few seconds: ask once first.
        try:
            socket.create_connection((host, int(port)), timeout=5).close()
        except OSError as exc:
            raise LaunchError(f"{address}: no Ray cluster answers there ({exc})", "address") from None
    try:
        ray.init(address=address, log_to_driver=False, logging_level=logging.ERROR)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise LaunchError(f"{address}: cannot join the Ray cluster ({str(exc).splitlines()[0]})", "address") from None
    if device != "cpu" and ray.cluster_resources().get("GPU", 0) < 1:
        ray.shutdown()
        # Tasks asking for a GPU would wait forever on a cluster without one.
        raise LaunchError(f"cuda: the Ray cluster at {address} has no GPU", "device")


def run_ray(
    spec: Spec,
    budget: str,
    jobs: list[Job],
    exp_dir: Path,
    device: str,
    on_result: Callback,
    cpus_per_job: int = CPUS_PER_JOB,
) -> list[dict]:
    """Run the jobs as Ray tasks on the cluster :func:`connect_ray` joined; disconnects at the end."""
    import ray

    try:
        cpus = min(cpus_per_job, max(1, int(ray.cluster_resources().get("CPU", 1))))
        task = ray.remote(num_cpus=cpus, num_gpus=1 if device != "cpu" else 0, max_retries=0)(ray_job)
        # Ray places each task on a node with a free GPU and sets CUDA_VISIBLE_DEVICES: "cuda" is that GPU.
        job_device = "cpu" if device == "cpu" else "cuda:0"
        root = Path(exp_dir).resolve()
        pending = {task.remote((spec, budget, job, root, job_device)): job for job in jobs}
        records = []
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            job = pending.pop(ready[0])
            try:
                rec = ray.get(ready[0])
            except Exception as exc:  # the task's worker died; the job can be re-run (it resumes)
                rec = {**job.to_json(), "status": "failed", "error": f"ray task failed: {type(exc).__name__}: {exc}"}
                rec["error"] = rec["error"].splitlines()[0]
            on_result(job, rec)
            records.append(rec)
        return records
    finally:
        ray.shutdown()
