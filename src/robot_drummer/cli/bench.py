"""``bench``: env-steps/s of the training env (or of evaluation rollouts) against raw ``mj_step``."""

from __future__ import annotations

import argparse
import json

from robot_drummer.cli.common import DEVICES, Command, check_device
from robot_drummer.errors import UsageError


class Bench(Command):
    name = "bench"
    help = "env-steps/s of the training env (or --rollout: of evaluation rollouts) vs raw mj_step"
    simulator = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("--device", choices=DEVICES, default="cpu")
        p.add_argument("--num-envs", type=int, nargs="+", default=[64, 256, 1024])
        p.add_argument("--steps", type=int, default=50, help="timed env steps per size (default 50)")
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
        rows = []
        for n in args.num_envs:
            rows.append(bench_env(n, device=dev.split(":")[0], steps=args.steps))
            if not args.json:
                r = rows[-1]
                if len(rows) == 1:
                    print(f"{'num_envs':>9} | {'env-steps/s':>12} | {'raw mj_step env-steps/s':>24} | {'ratio':>6}")
                print(
                    f"{r['num_envs']:>9} | {r['env_steps_per_s']:>12.0f} | {r['raw_mj_env_steps_per_s']:>24.0f}"
                    f" | {r['ratio']:>6.2f}"
                )
        if args.json:
            print(json.dumps(rows, indent=2))
        return 0
