"""``bench``: env-steps/s of the training env (or of evaluation rollouts) against raw ``mj_step``."""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Sequence

from robot_drummer.cli.common import (
    BACKEND,
    DEVICE,
    Command,
    add_options,
    add_settings,
    check_backend_argument,
    check_device,
    given_backends,
)
from robot_drummer.errors import UsageError
from robot_drummer.options.evaluate import default_backend

# --backend: the run's field (RunConfig.backend), several at once: each is benchmarked.
BACKENDS_TO_TIME = tuple(dataclasses.replace(s, many=True, help=f"{s.help}; several: each") for s in BACKEND)


class Bench(Command):
    name = "bench"
    help = "env-steps/s of the training env (or --rollout: of evaluation rollouts) vs raw mj_step"
    simulator = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        add_options(p, DEVICE[:1])  # --device (one GPU: no --gpu-ids)
        p.add_argument("--num-envs", type=int, nargs="+", default=[64, 256, 1024])
        p.add_argument("--steps", type=int, default=50, help="timed env steps per size (default 50)")
        add_settings(p, BACKENDS_TO_TIME)  # the training env(s) to benchmark
        p.add_argument(
            "--ppo-iterations",
            type=int,
            default=2,
            help="also time PPO training (rollouts + updates) for N iterations per size (default 2; 0: env only)",
        )
        p.add_argument(
            "--rollout", action="store_true", help="benchmark native full-song rollouts (policy included) instead"
        )
        p.add_argument(
            "--num-rollouts", type=int, nargs="+", default=[1, 20], help="rollout batch sizes (default 1 20)"
        )
        p.add_argument("--json", action="store_true")

    def check(self) -> None:
        args = self.args
        if any(n < 1 for n in args.num_envs + args.num_rollouts) or args.steps < 1:
            raise UsageError("--num-envs, --num-rollouts and --steps must be >= 1")
        if args.ppo_iterations < 0:
            raise UsageError("must be >= 0", "ppo_iterations")
        check_backend_argument(args)
        if args.rollout and given_backends(args):
            raise UsageError("--rollout benchmarks the native play env; --backend picks the training envs", "backend")
        if args.rollout and args.device != "cpu":
            raise UsageError("--rollout benchmarks the native CPU backend (use --device cpu)")
        check_device(args)

    def run(self) -> int:
        return self._rollouts() if self.args.rollout else self._envs()

    def _rollouts(self) -> int:
        from robot_drummer.bench import bench_rollout

        args = self.args
        rows = []
        for n in args.num_rollouts:
            rows.append(bench_rollout(n, steps=max(args.steps, 100)))
            r = rows[-1]
            if not args.json:
                if len(rows) == 1:
                    print(
                        f"{'rollouts':>8} | {'threads':>7} | {'rollout env-steps/s':>19}"
                        f" | {'raw mj_step env-steps/s':>24} | {'ratio':>6}"
                    )
                print(
                    f"{r['num_rollouts']:>8} | {r['threads']:>7} | {r['rollout_env_steps_per_s']:>19.0f}"
                    f" | {r['raw_mj_env_steps_per_s']:>24.0f} | {r['ratio']:>6.2f}"
                )
        if args.json:
            print(json.dumps(rows, indent=2))
        return 0

    def _envs(self) -> int:
        from robot_drummer.bench import bench_env
        from robot_drummer.cli.common import device

        args = self.args
        dev = device(args)
        backends = given_backends(args) or [default_backend(dev)]
        rows = []
        for backend in backends:
            for n in args.num_envs:
                rows.append(
                    bench_env(n, dev.split(":")[0], args.steps, backend=backend, ppo_iterations=args.ppo_iterations)
                )
                if not args.json:
                    self._print_row(rows[-1], first=len(rows) == 1)
        if args.json:
            print(json.dumps(rows, indent=2))
        return 0

    @staticmethod
    def _print_row(r: dict, first: bool) -> None:
        if first:
            print(
                f"{'backend':>7} | {'num_envs':>8} | {'env-steps/s':>11} | {'with PPO':>8}"
                f" | {'raw mj_step env-steps/s':>24} | {'ratio':>5} | {'with PPO':>8}"
            )
        train = f"{r['train_env_steps_per_s']:>8.0f}" if "train_env_steps_per_s" in r else f"{'-':>8}"
        train_ratio = f"{r['train_ratio']:>8.2f}" if "train_ratio" in r else f"{'-':>8}"
        print(
            f"{r['backend']:>7} | {r['num_envs']:>8} | {r['env_steps_per_s']:>11.0f} | {train}"
            f" | {r['raw_mj_env_steps_per_s']:>24.0f} | {r['ratio']:>5.2f} | {train_ratio}"
        )
