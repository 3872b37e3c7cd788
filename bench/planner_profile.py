"""Where a planner set-up's time goes: simulated control steps and seconds per stage, one process.

    python bench/planner_profile.py ../shared/midi/groove_funk.mid --json out.json

Plans each song with an empty table cache (the poses solved once up front, not timed) in this process
(one worker: every simulation is seen by the profiler) under ``cProfile``, and attributes each
simulated control step (:meth:`robot_drummer.planner.scene.Sim.step`) and its seconds to its caller:
the closed loop's depth predictions (``choose``: a downstroke about to start; ``re-plan``: one under
way), its travel guard, the performance itself, the repair pass's replay and its candidate edits, and
the open-loop replay. Profiling slows Python down (not MuJoCo's step): the shares, not the totals,
are the result. Steps per song step are the set-up's cost in MuJoCo's own unit.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import sys
import tempfile
import time
from pathlib import Path

from common import load_songs, write_json

os.environ.setdefault("MJLAB_WARP_QUIET", "1")

# (file suffix, function) of Sim.step's callers → stage name.
STAGES = {
    ("planner/timing.py", "predict"): "predict",
    ("planner/timing.py", "strikes_early"): "travel guard",
    ("planner/timing.py", "control_step"): "performance",
    ("planner/repair.py", "run"): "repair replay",
    ("planner/repair.py", "play"): "repair edits",
    ("planner/scene.py", "replay"): "replays",
}


def _stage(func: tuple) -> str:
    return next((name for (f, fn), name in STAGES.items() if func[0].endswith(f) and func[2] == fn), "other")


def profile_song(chain, cfg) -> dict:
    """Control steps and seconds per stage of one cold set-up (this process only)."""
    from robot_drummer.planner.plan import plan_song

    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    plan_song(chain, cfg, workers=1)
    prof.disable()
    wall = time.perf_counter() - t0
    stats = pstats.Stats(prof).stats  # ty: ignore[unresolved-attribute]  (pstats' documented dict)
    steps: dict[str, int] = {}
    seconds: dict[str, float] = {}
    for func, (_, _, _, _, callers) in stats.items():
        if func[2] != "step" or not func[0].endswith("planner/scene.py"):
            continue
        for caller, (_, nc, _, ct) in callers.items():
            stage = _stage(caller)
            steps[stage] = steps.get(stage, 0) + nc
            seconds[stage] = seconds.get(stage, 0.0) + ct
    # predict's callers split it into decisions about to start a stroke and re-plans of one under way.
    for func, (_, _, _, _, callers) in stats.items():
        if func[2] == "predict" and func[0].endswith("planner/timing.py"):
            total = sum(ct for (_, _, _, ct) in callers.values())
            choose = sum(ct for c, (_, _, _, ct) in callers.items() if c[2] in ("choose", "predict_depths"))
            share = choose / total if total else 0.0
            for d, name in ((steps, "predict"), (seconds, "predict")):
                v = d.pop(name, 0)
                d["predict: choose"], d["predict: re-plan"] = type(v)(v * share), type(v)(v * (1 - share))
    return {"wall_s": round(wall, 1), "steps": steps, "seconds": {k: round(v, 1) for k, v in seconds.items()}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="+", help="MIDI files, folders or builtin:NAME")
    ap.add_argument("--json", metavar="PATH", help="write {meta, rows} here")
    args = ap.parse_args()

    from robot_drummer.options.task import TaskOptions
    from robot_drummer.planner.params import PlannerParams
    from robot_drummer.planner.poses import build_poses

    cfg = TaskOptions(planner=PlannerParams()).planner_cfg()  # the standalone planner's defaults
    os.environ["ROBOT_DRUMMER_CACHE"] = tempfile.mkdtemp(prefix="planner-profile-")
    build_poses(cfg)  # solved once: the poses are per robot and kit, not per song
    rows = []
    for song in load_songs(args.songs):
        for f in (Path(os.environ["ROBOT_DRUMMER_CACHE"]) / "planner").glob("table-*.npz"):
            f.unlink()  # every song's set-up from an empty table cache
        row = {"song": song.name, "song_steps": song.chain.num_steps, **profile_song(song.chain, cfg)}
        rows.append(row)
        print(json.dumps(row), flush=True)
    if not rows:
        print("error: no song could be read", file=sys.stderr)
        return 2
    stages = sorted({k for r in rows for k in r["steps"]}, key=lambda k: -sum(r["steps"].get(k, 0) for r in rows))
    print(
        "\n| song | song steps | profiled wall (s) | " + " | ".join(f"{s}: steps/song step (s)" for s in stages) + " |"
    )
    print("|---|---|---|" + "---|" * len(stages))
    for r in rows:
        cells = [f"{r['steps'].get(s, 0) / r['song_steps']:.1f} ({r['seconds'].get(s, 0):.0f})" for s in stages]
        print(f"| {r['song']} | {r['song_steps']} | {r['wall_s']} | " + " | ".join(cells) + " |")
    if args.json:
        write_json(args.json, "planner_profile", rows=rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
