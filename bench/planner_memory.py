"""Planner set-up memory: peak RSS of one process doing many cold set-ups in a row.

    python bench/planner_memory.py --songs 100 --json out.json          # GMD train beats (../shared/gmd)
    python bench/planner_memory.py builtin:rock-beat builtin:five-four --repeat 20

Plans each song from an empty table cache (the poses solved once, up front) in this one process, as a
batch job or the generalist's demonstrations do, and records after each set-up the process's resident
memory (``VmRSS``), its peak so far (``VmHWM``) and the largest resident size any forked set-up worker
reached (``RUSAGE_CHILDREN``: a forked worker's RSS counts the pages it shares with this process).
Prints one JSON line per set-up and a summary: the peak, and the growth from the first set-up to the
last (what a leak would show).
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

from common import ROOT, write_json

os.environ.setdefault("MJLAB_WARP_QUIET", "1")
SHARED_GMD = ROOT.parent / "shared" / "gmd"


def memory_mb() -> dict[str, float]:
    """This process's resident memory now and at its peak, and the largest child's peak (MB)."""
    with open("/proc/self/status") as fh:
        status = {k: v for k, _, v in (line.partition(":") for line in fh)}
    kb = {k: float(status[k].split()[0]) for k in ("VmRSS", "VmHWM")}
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # kB on Linux
    return {"rss_mb": kb["VmRSS"] / 1024, "peak_mb": kb["VmHWM"] / 1024, "child_peak_mb": child / 1024}


def song_paths(args: argparse.Namespace) -> list[str]:
    if args.songs_from:
        return list(args.songs_from)
    from robot_drummer.music.gmd import read_info, select

    files = select(read_info(args.gmd), "train", "beat", 5.0, 40.0)
    return [str(f.path) for f in files[: args.songs]]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "songs_from", nargs="*", metavar="SONG", help="MIDI files or builtin:NAME (default: GMD train beats)"
    )
    ap.add_argument("--songs", type=int, default=100, help="GMD train beats of 5–40 s to plan (default 100)")
    ap.add_argument("--repeat", type=int, default=1, help="plan the song list this many times")
    ap.add_argument("--gmd", default=str(SHARED_GMD))
    ap.add_argument("--workers", type=int, help="set-up processes (default: the cores)")
    ap.add_argument("--json", metavar="PATH")
    args = ap.parse_args()
    if not args.songs_from and not (Path(args.gmd) / "info.csv").is_file():
        print(f"error: {args.gmd}/info.csv not found (give songs, or --gmd)", file=sys.stderr)
        return 2

    from robot_drummer.music.song import load_song
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.planner.cache import cache_dir
    from robot_drummer.planner.params import PlannerParams
    from robot_drummer.planner.plan import plan_song
    from robot_drummer.planner.poses import build_poses

    os.environ["ROBOT_DRUMMER_CACHE"] = tempfile.mkdtemp(prefix="planner-memory-")
    cfg = TaskOptions(planner=PlannerParams()).planner_cfg()
    build_poses(cfg)
    start = memory_mb()
    rows = []
    paths = song_paths(args) * args.repeat
    for i, path in enumerate(paths):
        for f in cache_dir().glob("table-*.npz"):
            f.unlink()  # every set-up from an empty table cache
        song = load_song(path)
        t0 = time.perf_counter()
        plan_song(song.chain, cfg, workers=args.workers)
        rows.append({"i": i, "song": song.name, "setup_s": round(time.perf_counter() - t0, 1),
                     **{k: round(v, 1) for k, v in memory_mb().items()}})  # fmt: skip
        print(json.dumps(rows[-1]), flush=True)
    if not rows:
        print("error: no song to plan", file=sys.stderr)
        return 2
    summary = {
        "setups": len(rows),
        "before_mb": round(start["rss_mb"], 1),
        "peak_mb": max(r["peak_mb"] for r in rows),
        "child_peak_mb": max(r["child_peak_mb"] for r in rows),
        "growth_mb": round(rows[-1]["rss_mb"] - rows[0]["rss_mb"], 1),
    }
    print(json.dumps(summary))
    if args.json:
        write_json(args.json, "planner_memory", summary=summary, rows=rows, meta_extra={"workers": args.workers})
    return 0


if __name__ == "__main__":
    sys.exit(main())
