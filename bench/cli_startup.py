"""Wall-clock seconds of the command line's answers that must be instant: --help and bad input.

    python bench/cli_startup.py                 # every case 5 times, the median and the worst
    python bench/cli_startup.py --repeats 10 --out bench/results

Each case runs the installed ``robot-drummer`` script in a fresh process (as a user types it) and
records its wall clock, exit status and whether stderr held one line. The machine's load average
is recorded too: on a shared machine the times are upper bounds. Writes cli_startup.json/.csv.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import machine_meta, write_results

CASES = [
    ["--help"],
    ["train", "--help"],
    ["evaluate", "--help"],
    ["play", "--help"],
    ["export", "--help"],
    ["view", "--help"],
    ["experiment", "--help"],
    ["bench", "--help"],
    ["evaluate", "--policy", "zero", "--song", "builtin:rock-beat", "--rollouts", "0"],
    ["train", "--song", "builtin:rock-beat", "--num-envs", "-3"],
    ["export", "{tmp}"],
    ["view", "/nonexistent"],
    ["train", "--song", "{tmp}/missing.mid"],
    ["evaluate", "--policy", "zero", "--song", "{tmp}/missing.mid"],
]


def time_case(exe: str, argv: list[str]) -> tuple[float, int, int]:
    t0 = time.perf_counter()
    p = subprocess.run([exe, *argv], capture_output=True, text=True, stdin=subprocess.DEVNULL, check=False)
    return time.perf_counter() - t0, p.returncode, len(p.stderr.strip().splitlines())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="bench/results")
    args = ap.parse_args()
    exe = str(Path(sys.executable).with_name("robot-drummer"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for case in CASES:
            argv = [a.replace("{tmp}", tmp) for a in case]
            runs = [time_case(exe, argv) for _ in range(args.repeats)]
            seconds = [r[0] for r in runs]
            rows.append(
                {
                    "command": "robot-drummer " + " ".join(case),
                    "median_s": round(statistics.median(seconds), 3),
                    "max_s": round(max(seconds), 3),
                    "exit_status": runs[-1][1],
                    "stderr_lines": runs[-1][2],
                    "load_average_1min": round(os.getloadavg()[0], 2),
                }
            )
            r = rows[-1]
            print(f"{r['median_s']:6.2f} s (max {r['max_s']:.2f}, exit {r['exit_status']})  {r['command']}", flush=True)
    write_results(
        Path(args.out), "cli_startup", machine_meta("python bench/cli_startup.py " + " ".join(sys.argv[1:])), rows
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
