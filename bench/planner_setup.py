"""Planner set-up time: how long ``plan_song`` takes per song, against the song's duration.

    python bench/planner_setup.py builtin:five-four builtin:full-song ../shared/midi --json out.json
    python bench/planner_setup.py builtin:tom-fills --poses-cached --workers 1

Each song is planned with an empty cache (a fresh temporary ``ROBOT_DRUMMER_CACHE``), so the
time includes solving the poses (per robot and kit; ``--poses-cached`` solves them once up front
and times the song's own set-up only) and every closed-loop variant, repair pass and replay.
Prints, per song, its duration T, the wall and CPU seconds (this process and its workers), the
ratio wall / T, and the simulated F1 of the table kept; first, the machine's raw ``mj_step`` rate on
the planner's scene (one thread). Timings mean something only on an
otherwise idle machine: the load average at the start and end of each song is recorded.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

from common import load_songs, machine_meta
from robot_drummer.planner.params import TIMINGS, PlannerParams  # standard library only

os.environ.setdefault("MJLAB_WARP_QUIET", "1")


def _cpu() -> float:
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def raw_step_rate(cfg, steps: int = 4000) -> float:
    """Physics steps per second of bare ``mj_step`` on the planner's scene, one thread, from the rest pose:
    the machine's own speed, beside which the set-up times read."""
    import mujoco

    from robot_drummer.planner.scene import Scene

    sim = Scene(cfg).start()
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(sim.scene.model, sim.data)
    return steps / (time.perf_counter() - t0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="+", help="MIDI files, folders or builtin:NAME")
    ap.add_argument("--timing", choices=TIMINGS, default=PlannerParams().timing)
    ap.add_argument("--workers", type=int, help="set-up processes (default: the cores)")
    ap.add_argument("--fast", action="store_true", help="PlannerParams(fast=True): the approximate shortcuts")
    ap.add_argument("--poses-cached", action="store_true", help="solve the poses once first; time the songs only")
    ap.add_argument("--json", metavar="PATH", help="write {meta, rows} here")
    args = ap.parse_args()
    if args.workers is not None and args.workers < 1:
        print("error: --workers must be >= 1", file=sys.stderr)
        return 2

    from robot_drummer.options.task import TaskOptions
    from robot_drummer.planner.plan import plan_song
    from robot_drummer.planner.poses import build_poses

    params = PlannerParams(timing=args.timing, fast=args.fast)
    cfg = TaskOptions(planner=params).planner_cfg()
    raw = raw_step_rate(cfg)
    print(f"raw mj_step rate of the planner's scene: {raw:.0f} physics steps/s (one thread)", flush=True)
    poses_dir = tempfile.mkdtemp(prefix="planner-setup-poses-")
    if args.poses_cached:
        os.environ["ROBOT_DRUMMER_CACHE"] = poses_dir
        build_poses(cfg)
    rows = []
    for song in load_songs(args.songs):
        with tempfile.TemporaryDirectory(prefix="planner-setup-") as tmp:
            if args.poses_cached:  # the solved poses, and nothing of any song
                (Path(tmp) / "planner").mkdir()
                for f in (Path(poses_dir) / "planner").glob("poses-*.npz"):
                    (Path(tmp) / "planner" / f.name).write_bytes(f.read_bytes())
            os.environ["ROBOT_DRUMMER_CACHE"] = tmp
            load0, cpu0, t0 = os.getloadavg()[0], _cpu(), time.perf_counter()
            result = plan_song(song.chain, cfg, workers=args.workers)
            wall, cpu = time.perf_counter() - t0, _cpu() - cpu0
        duration = song.chain.num_steps / song.chain.fps
        rows.append(
            {
                "song": song.name,
                "duration_s": round(duration, 1),
                "setup_s": round(wall, 1),
                "cpu_s": round(cpu, 1),
                "ratio": round(wall / duration, 3),
                "mode": result.mode,
                "simulated_f1": {k: round(v, 3) for k, v in result.simulated_f1.items()},
                "load_avg": [round(load0, 2), round(os.getloadavg()[0], 2)],
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    if not rows:
        print("error: no song could be read", file=sys.stderr)
        return 2
    meta = machine_meta(
        "python bench/planner_setup.py " + " ".join(sys.argv[1:]),
        workers=args.workers,
        poses_cached=args.poses_cached,
        raw_mj_steps_per_s=round(raw),
        params=params.to_dict(),
    )
    print("\n| song | T (s) | set-up (s) | CPU (s) | set-up / T | table | load |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['song']} | {r['duration_s']} | {r['setup_s']} | {r['cpu_s']} | {r['ratio']} | {r['mode']} |"
            f" {r['load_avg'][0]}–{r['load_avg'][1]} |"
        )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
