"""The compliant grip's constants: the planner's F1 and velocity correlation per pivot damping and tip damping ratio.

    python bench/grip.py                                   # rigid + three (damping, ζ) pairs on four train songs
    python bench/grip.py --pairs 0.1:0.3 --songs builtin:rock-beat

Each pair is ``StickCfg(grip="compliant", grip_damping=D, rebound_solref=(0.01, ζ))`` (the stiffness stays
``StickCfg.grip_stiffness``); the rigid grip is scored beside them. The planner alone, one native rollout per
song (docs/dynamics.md, "The compliant grip"). Writes grip.json/.csv into --out.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from common import machine_meta, write_results

os.environ.setdefault("MJLAB_WARP_QUIET", "1")

GMD = Path(__file__).resolve().parents[2] / "shared" / "gmd"  # ../shared beside the repository
# Train material only: a built-in and three GMD train beats of the velocity calibration's pick.
SONGS = (
    "builtin:rock-beat",
    str(GMD / "drummer9/session1/15_rock_120_beat_4-4.mid"),
    str(GMD / "drummer3/session2/38_rock_92_beat_4-4.mid"),
    str(GMD / "drummer1/session3/8_rock_135_beat_4-4.mid"),
)


KEYS = ("precision", "f1", "velocity_pearson", "velocity_onset_f1")


def pair(text: str) -> tuple[float, float]:
    """``DAMPING:ZETA`` (``--pairs``): the pivot's damping and the tip contact's damping ratio."""
    damping, _, zeta = text.partition(":")
    try:
        out = float(damping), float(zeta)
    except ValueError:
        raise argparse.ArgumentTypeError(f"want DAMPING:ZETA (two numbers), got {text!r}") from None
    if out[0] < 0 or not 0 < out[1]:
        raise argparse.ArgumentTypeError(f"want damping >= 0 and zeta > 0, got {text!r}")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--songs", nargs="+", default=list(SONGS))
    ap.add_argument("--pairs", nargs="+", type=pair, default=[(0.07, 0.3), (0.15, 0.2), (0.1, 0.3)],
                    metavar="DAMPING:ZETA",
                    help="pivot damping (N·m·s/rad) and the tip contact's damping ratio")  # fmt: skip
    ap.add_argument("--out", default="bench/results/grip")
    args = ap.parse_args()
    missing = [s for s in args.songs if not s.startswith("builtin:") and not Path(s).is_file()]
    if missing:
        print(f"error: no such MIDI file: {missing[0]}", file=sys.stderr)
        return 2

    import dataclasses

    from robot_drummer.evaluate.report import score_rollouts
    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.music.song import load_song
    from robot_drummer.options.evaluate import baseline_task
    from robot_drummer.scene_cfg import DrummerCfg, StickCfg

    grips = [("rigid", StickCfg())] + [
        (f"compliant {d:g}:{z:g}", StickCfg(grip="compliant", grip_damping=d, rebound_solref=(0.01, z)))
        for d, z in args.pairs
    ]
    rows = []
    for song in args.songs:
        chain = load_song(song).chain
        for name, stick in grips:
            task = dataclasses.replace(baseline_task(), drummer=DrummerCfg(stick=stick))
            sc = score_rollouts(rollout(chain, task, "planner", 1, backend="native"))
            row = {"song": chain.name, "grip": name, **{k: round(sc[k]["mean"], 4) for k in KEYS}}
            rows.append(row)
            print(f"{chain.name[:32]:<32} {name:<18} " + "  ".join(f"{k} {row[k]:.3f}" for k in KEYS), flush=True)
    meta = machine_meta("python bench/grip.py " + " ".join(sys.argv[1:]))
    write_results(Path(args.out), "grip", meta, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
