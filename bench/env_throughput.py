"""Environment throughput benchmark: `python bench/env_throughput.py [N ...]` (the env-only columns of
`robot-drummer bench` on the CPU default, the native backend)."""

import sys

from robot_drummer.bench import bench_env


def main(sizes: list[int]) -> None:
    print(f"{'num_envs':>9} | {'env-steps/s':>12} | {'raw mj_step env-steps/s':>24} | {'ratio':>6}")
    for n in sizes:
        r = bench_env(n, device="cpu")
        print(f"{n:>9} | {r['env_steps_per_s']:>12.0f} | {r['raw_mj_env_steps_per_s']:>24.0f} | {r['ratio']:>6.2f}")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [64, 256])
