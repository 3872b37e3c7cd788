"""The full kit's feet: the pedals' loudness range, and how fast the planner's feet can play.

    python bench/full_kit.py --calibrate     # peak force of the softest and loudest press from rest, per pedal
    python bench/full_kit.py                 # + the shortest repeat interval each foot plays in time

``--calibrate``: each pedal pressed from rest (feet planner's model, ``planner.feet.FootSim``) at the
ankle amplitudes the feet planner plays for MIDI velocity 1 and 127 (``FeetParams.kick_press``,
``chick_press``); the peak normal force of the strike's control step is the pedal's F_soft / F_loud of
``functional.velocity.PEDAL_CURVE``. Then, per pedal, trains of 8 strikes ``k`` control steps apart
(k = 2 … 10) are planned by ``planner.feet.FootPlanner`` and replayed: the smallest k whose every strike
lands in its step is the foot's fastest repeat (50 Hz control: k = 5 is 16th notes at 150 BPM).
Writes full_kit.json/.csv into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from common import machine_meta, write_results

INTERVALS = range(2, 11)
STRIKES = 8


def calibrate(cfg) -> list[dict]:
    """The peak force (N) of each pedal's softest and loudest press from rest."""
    from robot_drummer.music.kit import PEDALS
    from robot_drummer.planner.feet import ANKLE, FeetParams, FootSim

    p, rows = FeetParams(), []
    for i, pedal in enumerate(PEDALS):
        bounds = p.kick_press if pedal == "kick" else p.chick_press
        for velocity, amp in zip((1, 127), bounds, strict=True):
            sim = FootSim(cfg)
            for _ in range(20):  # settle at rest
                sim.advance(sim.pose)
            q = sim.pose.copy()
            q[ANKLE[pedal]] += amp
            steps = next((k for k in range(1, 13) if sim.advance(q)[i]), None)
            rows.append({"kind": "calibrate", "pedal": pedal, "velocity": velocity, "amplitude": amp,
                         "onset_steps": steps, "peak_n": round(float(sim.hits.peak[0, 0, i]), 2)})  # fmt: skip
    return rows


def fastest(cfg) -> list[dict]:
    """Per pedal and repeat interval k: how many of STRIKES strikes k steps apart land in their step."""
    from robot_drummer.music.chain import ContactChain
    from robot_drummer.music.feet import FeetPart
    from robot_drummer.music.kit import PEDALS
    from robot_drummer.planner.feet import FootPlanner

    rows = []
    for i, pedal in enumerate(PEDALS):
        for k in INTERVALS:
            steps = 20 + k * np.arange(STRIKES)
            n = int(steps[-1]) + 20
            drums = np.zeros((STRIKES, len(PEDALS)), bool)
            drums[:, i] = True
            chain = ContactChain(steps, drums, np.where(drums, 100, 0), fps=cfg.fps, num_steps=n, drum_names=PEDALS)
            feet = FeetPart(chain, np.zeros(n, bool))
            plan = FootPlanner(cfg).plan(feet, np.zeros(n), 0, n - 1)
            landed = int(plan.onsets[steps, i].sum())
            extra = int(plan.onsets[:, i].sum()) - landed
            rows.append({"kind": "repeat", "pedal": pedal, "interval_steps": k,
                         "interval_ms": round(1000 * k / cfg.fps), "landed": landed, "of": STRIKES,
                         "extra": extra})  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--calibrate", action="store_true", help="only the pedals' loudness range")
    p.add_argument("--out", default="bench/results/full_kit")
    args = p.parse_args(argv)
    from robot_drummer.options.task import TaskOptions

    cfg = TaskOptions(drum_kit="full").planner_cfg()
    rows = calibrate(cfg)
    for r in rows:
        print(f"{r['pedal']:<12} velocity {r['velocity']:3d}: ankle +{r['amplitude']:.2f} rad, onset after"
              f" {r['onset_steps']} steps, peak {r['peak_n']:6.2f} N")  # fmt: skip
    if not args.calibrate:
        rep = fastest(cfg)
        rows += rep
        for pedal in dict.fromkeys(r["pedal"] for r in rep):
            ok = [r for r in rep if r["pedal"] == pedal and r["landed"] == r["of"] and not r["extra"]]
            best = min((r["interval_steps"] for r in ok), default=None)
            line = "none" if best is None else f"{best} steps ({1000 * best / cfg.fps:.0f} ms)"
            print(f"{pedal:<12} fastest repeat with every strike in its step: {line}")
    meta = machine_meta("python bench/full_kit.py " + " ".join(sys.argv[1:] if argv is None else argv))
    write_results(Path(args.out), "full_kit", meta, rows)
    print(f"results: {args.out}/full_kit.json, full_kit.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
