"""``experiment`` (a grid of train → evaluate jobs from a spec) and ``report`` (its tables and plots)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from robot_drummer.cli.common import DEVICE, PROGRESS, Command, add_options, check_device, fail
from robot_drummer.errors import UsageError

LAUNCHERS = ("local", "ray")


class Experiment(Command):
    name = "experiment"
    help = "run a grid of train → evaluate jobs from a spec (experiments/*.toml)"
    simulator = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        from robot_drummer.experiments.spec import BUDGETS

        p.add_argument("spec", metavar="SPEC.toml")
        p.add_argument("--budget", choices=BUDGETS, default="cpu", help="scale of every job (the spec's numbers)")
        p.add_argument("--out", metavar="DIR", help="experiment directory (default runs/experiments/<name>-<budget>)")
        p.add_argument("--dry-run", action="store_true", help="validate the spec and list the jobs; write nothing")
        p.add_argument("--launcher", choices=LAUNCHERS, default="local", help="where jobs run (default local)")
        p.add_argument("--address", help="with --launcher ray: the Ray cluster's address (host:port, or auto)")
        p.add_argument("--jobs", type=int, help="local: jobs at a time (default: one per 2 cores; 1 on a GPU)")
        add_options(p, DEVICE[:1] + PROGRESS)  # --device (of every job), --no-progress

    def check(self) -> None:
        from robot_drummer.experiments.grid import check_experiment_dir, default_out
        from robot_drummer.experiments.spec import load_spec

        args = self.args
        if args.launcher == "ray" and not args.address:
            raise UsageError("--launcher ray needs --address ADDR (the cluster's head, e.g. 10.0.0.1:6379, or auto)")
        if args.address and args.launcher != "ray":
            raise UsageError("is for --launcher ray", "address")
        if args.jobs is not None and (args.jobs < 1 or args.launcher != "local"):
            raise UsageError("N (>= 1) sizes the local pool", "jobs")
        if args.launcher == "local" and not args.dry_run:
            check_device(args)
        self.spec = load_spec(args.spec)
        self.out = Path(args.out) if args.out else default_out(self.spec, args.budget)
        check_experiment_dir(self.out, self.spec, args.budget)
        self.spec.songs_for(args.budget)  # a budget's song rule that cannot be met: one line, before anything runs
        self.simulator = not args.dry_run

    def run(self) -> int:
        args, spec = self.args, self.spec
        jobs = spec.jobs(args.budget)
        if args.dry_run:
            return self._dry_run(jobs)
        from robot_drummer.experiments import launch
        from robot_drummer.experiments.grid import start_experiment

        if args.launcher == "ray":
            try:
                import ray  # noqa: F401
            except ImportError:
                raise UsageError("--launcher ray needs Ray: pip install 'robot-drummer[ray]'") from None
            launch.connect_ray(args.address, args.device)  # before anything is written
        todo = start_experiment(self.out, spec, args.budget, args.device)
        print(f"{spec.title}: {len(jobs)} jobs, {len(jobs) - len(todo)} done already, running {len(todo)} → {self.out}")
        failed: list[str] = []

        def on_result(job, rec) -> None:
            if rec.get("status") == "done":
                f1 = ", ".join(f"{k} {v:.3f}" for k, v in rec.get("f1", {}).items())
                print(f"  done   {job.id}  F1 {f1}  (train {rec.get('train_wall_s')} s)", flush=True)
            else:
                failed.append(job.id)
                print(f"  FAILED {job.id}: {rec.get('error')}", flush=True)

        if args.launcher == "ray":
            launch.run_ray(spec, args.budget, todo, self.out, args.device, on_result)
        else:
            workers = args.jobs or launch.default_workers(args.device)
            launch.run_local(
                spec, args.budget, todo, self.out, args.device, workers, on_result, progress=not args.no_progress
            )
        if failed:
            fail(f"{len(failed)} of {len(jobs)} jobs failed ({', '.join(failed)}); re-run the command to retry them")
            return 1
        print(f"all {len(jobs)} jobs done; tables: robot-drummer report {self.out}")
        return 0

    def _dry_run(self, jobs) -> int:
        from robot_drummer.experiments.jobs import (
            completed_iterations,
            find_twin,
            job_dir,
            job_identity,
            job_status,
            trained_as,
        )

        args, spec = self.args, self.spec
        b = spec.budgets[args.budget]
        print(
            f"{spec.path}: {spec.title} — {len(jobs)} jobs at budget {args.budget}"
            f" ({b.num_envs} envs × {b.iterations} iterations, seeds {list(b.seeds)}, {b.rollouts} rollouts)"
        )
        total = to_train = 0
        for j in jobs:
            steps = b.iterations * b.num_envs * spec.run_config(j, args.budget).ppo.num_steps_per_env
            total += steps
            status, source = job_status(self.out, j), ""
            if status == "new" and (twin := find_twin(self.out, job_identity(spec, args.budget, j, args.device))):
                status, source = "reused", f"  (trained as {trained_as(twin)})"
            if status in ("new", "partial", "failed"):  # a partial job resumes from its last checkpoint
                left = b.iterations - (completed_iterations(job_dir(self.out, j)) if status == "partial" else 0)
                to_train += steps * max(left, 0) // b.iterations
            print(f"  {j.id:<48} {status:<8} {steps:>14,} env-steps  {', '.join(j.songs)}{source}")
        print(
            f"{total:,} env-steps in all, {to_train:,} still to train; experiment directory: {self.out}"
            " (dry run: nothing written)"
        )
        return 0


class Report(Command):
    name = "report"
    help = "tables (Markdown, CSV) and plots (PNG) of an experiment directory"

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        p.add_argument("experiment", metavar="EXPERIMENT_DIR")

    def check(self) -> None:
        from robot_drummer.experiments.grid import load_experiment

        load_experiment(Path(self.args.experiment))

    def run(self) -> int:
        from robot_drummer.experiments.report import write_report

        for p in write_report(Path(self.args.experiment)):
            print(p)
        return 0
