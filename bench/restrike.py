"""How fast one stick can re-strike one drum: the planner strikes it every G control steps.

    python bench/restrike.py                              # both sticks × hi-hat, snare, crash, ride; G = 3…12
    python bench/restrike.py --drums snare tom1 --gaps 4 6 8
    python bench/restrike.py --grip compliant             # the sticks on the compliant grip (StickCfg.grip)

For each (stick, drum, gap) a 20-strike chain with that stick prescribed (S_i)
is played by the planner drummer (closed-loop timing) on the native backend;
the table gives how many strikes landed in their own control step and how
many other hits there were. Writes restrike.json/.csv into --out.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from common import machine_meta, write_results

os.environ.setdefault("MJLAB_WARP_QUIET", "1")


def main() -> int:
    from robot_drummer.music.kit import DRUMS
    from robot_drummer.scene_cfg import GRIPS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drums", nargs="+", choices=DRUMS, default=["hihat", "snare", "cymbal1", "cymbal2"])
    ap.add_argument("--gaps", nargs="+", type=int, default=[3, 4, 5, 6, 7, 8, 10, 12])
    ap.add_argument("--strikes", type=int, default=20)
    ap.add_argument("--grip", choices=GRIPS, default="rigid", help="StickCfg.grip")
    ap.add_argument("--out", default="bench/results/restrike")
    args = ap.parse_args()
    if min(args.gaps) < 1 or args.strikes < 1:
        print("error: --gaps and --strikes must be >= 1", file=sys.stderr)
        return 2

    import numpy as np

    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.music.chain import ContactChain
    from robot_drummer.music.kit import DRUM_INDEX
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.planner.params import PlannerParams
    from robot_drummer.scene_cfg import DrummerCfg, StickCfg

    task = TaskOptions(planner=PlannerParams(timing="closed-loop"), drummer=DrummerCfg(stick=StickCfg(grip=args.grip)))
    rows = []
    for stick, side in enumerate(("left", "right")):
        for drum in args.drums:
            row = {"stick": side, "drum": drum}
            for gap in args.gaps:
                steps = 50 + gap * np.arange(args.strikes)
                drums = np.zeros((args.strikes, 6), bool)
                drums[:, DRUM_INDEX[drum]] = True
                sticks = np.zeros((args.strikes, 2), bool)
                sticks[:, stick] = True
                chain = ContactChain(steps, drums, sticks=sticks, name=f"{side}-{drum}-{gap}")
                ro = rollout(chain, task, "planner", num_rollouts=1, backend="native")
                hits = ro.hits[0]  # [S, 2, 6] over the recorded steps ro.steps
                landed = int(hits[np.searchsorted(ro.steps, steps), stick, DRUM_INDEX[drum]].sum())
                row[f"gap{gap}"] = landed
                row[f"other{gap}"] = int(hits.sum()) - landed
            rows.append(row)
            print(f"{side:<5} {drum:<8} " + "  ".join(f"{g}:{row[f'gap{g}']}/{args.strikes}" for g in args.gaps))
    meta = machine_meta("python bench/restrike.py " + " ".join(sys.argv[1:]), strikes=args.strikes)
    write_results(Path(args.out), "restrike", meta, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
