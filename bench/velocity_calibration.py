"""Calibrate the impact → MIDI velocity model: a sweep of stroke heights and speeds, then the planner's range.

    python bench/velocity_calibration.py                       # 8 GMD train beats from ../shared/gmd
    python bench/velocity_calibration.py --files 4 --out /tmp/cal
    python bench/velocity_calibration.py --songs builtin:rock-beat builtin:tom-fills

1. **Stroke sweep.** For each (stick, drum, lift height, strike depth) the planner's poses
   (``planner.poses``) play one stroke in plain MuJoCo on the scene the env compiles: the arm settles
   at the lift, then the downstroke to that depth is commanded (a higher lift: a longer swing; a
   deeper target: a stiffer, faster PD drive). At the hit onset (the env's hit rule) it records the
   tip's speed and the peak normal force of the onset's control step — the quantity both backends'
   hit detectors report. Per drum: the force range and the Spearman correlation of force with speed.
2. **The planner's playing range.** The planner drummer (closed-loop timing, dynamics on) plays
   each calibration song (``--files`` Groove MIDI Dataset train beats, a seeded pick, or ``--songs``)
   twice on the native backend: with every target at velocity 1 (it lands each strike with its
   softest on-time stroke) and at 127 (its loudest). The median peak force of its correct hits per
   drum in each pass is ``F_soft`` / ``F_loud`` of ``functional.velocity.CALIBRATED``, printed as
   the tuple to paste there.

Writes velocity_calibration.json/.csv (the sweep's strokes; the range per drum in the meta) and .png
(force against speed per drum, and the curves) into --out.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from common import machine_meta, write_results

os.environ.setdefault("MJLAB_WARP_QUIET", "1")
SHARED_GMD = Path(__file__).resolve().parents[2] / "shared" / "gmd"


def stroke(sim, poses, s: int, d: int, h: int, depth: int, settle: int, steps: int) -> tuple[float, float] | None:
    """(tip speed m/s just before the onset, peak force N of the onset's control step), None if no hit."""
    import mujoco
    import numpy as np

    from robot_drummer.sim.hits import read_contacts

    sc = sim.scene
    m, data, threshold, dec = sc.model, sim.data, sc.cfg.force_threshold, sc.cfg.decimation
    mujoco.mj_resetData(m, data)
    data.qpos[sc.qadr] = sc.rest_qpos
    data.ctrl[sc.act] = poses.lift[s, d, h]
    for _ in range(settle):
        mujoco.mj_step(m, data)
    data.ctrl[sc.act] = poses.strike[s, d, depth]
    vel, speed = np.zeros(6), 0.0
    for k in range(steps):
        mujoco.mj_objectVelocity(m, data, mujoco.mjtObj.mjOBJ_SITE, sc.tips[s], vel, 0)
        speed = float(np.linalg.norm(vel[3:]))  # before this substep: the approach speed
        mujoco.mj_step(m, data)
        touching, force = read_contacts(data.sensordata, sc.found, sc.force)
        if touching[s, d] and force[s, d] > threshold:
            peak = float(force[s, d])
            for _ in range(dec - 1 - k % dec):  # the rest of the onset's control step
                mujoco.mj_step(m, data)
                touching, force = read_contacts(data.sensordata, sc.found, sc.force)
                if not touching[s, d]:
                    break
                peak = max(peak, float(force[s, d]))
            return speed, peak
    return None


class Sweep:
    """The planner's scene (``planner.scene.Scene``: the env's compiled model and the addresses it
    reads), its poses, and one MjData for the strokes."""

    def __init__(self):
        import mujoco

        from robot_drummer.options.task import TaskOptions
        from robot_drummer.planner.poses import build_poses
        from robot_drummer.planner.scene import Scene

        cfg = TaskOptions().planner_cfg()
        self.scene, self.params, self.poses = Scene(cfg), cfg.params, build_poses(cfg)
        self.data = mujoco.MjData(self.scene.model)

    def rows(self) -> list[dict]:
        from robot_drummer.music.kit import DRUMS

        p, out = self.params, []
        for s, side in enumerate(("left", "right")):
            for d, drum in enumerate(DRUMS):
                for h, lift in enumerate(p.lifts):
                    for k, depth in enumerate(p.presses):
                        hit = stroke(self, self.poses, s, d, h, k, p.settle_steps, p.calibrate_steps)
                        row = {"stick": side, "drum": drum, "lift_m": lift, "depth_m": depth}
                        row["speed_ms"] = round(hit[0], 3) if hit else None
                        row["force_n"] = round(hit[1], 2) if hit else None
                        out.append(row)
        return out


def summarise(rows: list[dict]) -> list[dict]:
    """Per drum: strokes that hit, force range, rank correlation of force with speed."""
    from scipy.stats import spearmanr

    from robot_drummer.music.kit import DRUMS

    out = []
    for drum in DRUMS:
        hit = [r for r in rows if r["drum"] == drum and r["force_n"] is not None]
        forces = [r["force_n"] for r in hit]
        rho = float(spearmanr([r["speed_ms"] for r in hit], forces).statistic) if len(hit) > 2 else float("nan")
        out.append(
            {
                "drum": drum,
                "strokes": len([r for r in rows if r["drum"] == drum]),
                "hits": len(hit),
                "min_force_n": min(forces, default=float("nan")),
                "max_force_n": max(forces, default=float("nan")),
                "spearman_speed_force": round(rho, 3),
            }
        )
    return out


def calibration_songs(args: argparse.Namespace) -> list[str]:
    """The calibration songs: ``--songs``, or ``--files`` GMD train beats of 5–40 s (a seeded pick)."""
    if args.songs:
        return list(args.songs)
    from robot_drummer.music.gmd import read_info, select

    return [str(f.path) for f in select(read_info(args.gmd), "train", "beat", 5.0, 40.0, args.files, args.seed)]


def playing_range(specs: list[str]) -> dict[str, dict[str, list[float]]]:
    """``{"soft"|"loud": {drum: peak forces of the planner's correct hits}}`` over the songs."""
    import numpy as np

    from robot_drummer.evaluate.rollout import rollout
    from robot_drummer.music.chain import ContactChain
    from robot_drummer.music.kit import DRUMS
    from robot_drummer.music.song import load_song
    from robot_drummer.options.task import TaskOptions
    from robot_drummer.planner.params import PlannerParams

    task = TaskOptions(planner=PlannerParams(timing="closed-loop"))
    out: dict[str, dict[str, list[float]]] = {"soft": {d: [] for d in DRUMS}, "loud": {d: [] for d in DRUMS}}
    for spec in specs:
        chain = load_song(spec, fps=task.fps).chain
        for name, level in (("soft", 1), ("loud", 127)):
            flat = ContactChain(chain.steps, chain.drums, np.where(chain.drums, level, 0), chain.sticks, chain.fps,
                                chain.num_steps, chain.name, chain.onset_times)  # fmt: skip
            ro = rollout(flat, task, "planner", 1, backend="native")
            for h in ro.hit_log(0):
                if h["result"] == "correct":
                    out[name][h["drum"]].append(h["force_n"])
        print(f"  {Path(spec).name}: {sum(len(v) for v in out['loud'].values())} loud strikes so far", flush=True)
    return out


def range_rows(forces: dict[str, dict[str, list[float]]]) -> list[dict]:
    import numpy as np

    from robot_drummer.music.kit import DRUMS

    rows = []
    for d in DRUMS:
        soft, loud = forces["soft"][d], forces["loud"][d]
        rows.append({"drum": d, "soft_strikes": len(soft), "loud_strikes": len(loud),
                     "soft_n": round(float(np.median(soft)), 1) if soft else None,
                     "loud_n": round(float(np.median(loud)), 1) if loud else None})  # fmt: skip
    return rows


def plot(rows: list[dict], summary: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from robot_drummer.functional.velocity import CALIBRATED, force_to_velocity
    from robot_drummer.music.kit import DRUMS

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for drum in DRUMS:
        hit = [r for r in rows if r["drum"] == drum and r["force_n"] is not None]
        a.scatter([r["speed_ms"] for r in hit], [r["force_n"] for r in hit], s=14, label=drum)
    a.set_xlabel("tip speed before the onset (m/s)")
    a.set_ylabel("peak normal force of the onset step (N)")
    a.set_title("strokes of the sweep")
    a.legend(fontsize=8)
    for d, drum in enumerate(DRUMS):
        f = np.geomspace(CALIBRATED.soft_n[d] * 0.8, CALIBRATED.loud_n[d] * 1.2, 100)
        b.plot(f, force_to_velocity(f, np.full(f.shape, d)), label=drum)
    b.set_xscale("log")
    b.set_xlabel("peak force (N)")
    b.set_ylabel("MIDI velocity")
    b.set_title("functional.velocity.CALIBRATED")
    b.legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gmd", default=str(SHARED_GMD), help="the Groove MIDI Dataset folder with info.csv")
    ap.add_argument("--files", type=int, default=8, help="GMD train beats the planner's range is measured on")
    ap.add_argument("--songs", nargs="+", metavar="SONG", help="calibrate on these songs instead")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="bench/results/velocity_calibration")
    args = ap.parse_args()
    sweep = Sweep()
    rows = sweep.rows()
    summary = summarise(rows)
    print(f"{'drum':8} {'hits':>9} {'force range (N)':>16} {'rho(speed, force)':>18}")
    for r in summary:
        span = f"{r['min_force_n']:.1f}–{r['max_force_n']:.1f}"
        print(f"{r['drum']:8} {r['hits']:>4}/{r['strokes']:<4} {span:>16} {r['spearman_speed_force']:>18.3f}")
    songs = calibration_songs(args)
    print(f"the planner's playing range on {len(songs)} songs (every target at velocity 1, then 127):")
    ranges = range_rows(playing_range(songs))
    for r in ranges:
        print(f"{r['drum']:8} soft {r['soft_n']} N ({r['soft_strikes']} strikes)  loud {r['loud_n']} N"
              f" ({r['loud_strikes']} strikes)")  # fmt: skip
    print(f"CALIBRATED = VelocityCurve(soft_n={tuple(r['soft_n'] for r in ranges)}, "
          f"loud_n={tuple(r['loud_n'] for r in ranges)})")  # fmt: skip
    out = Path(args.out)
    meta = machine_meta("python bench/velocity_calibration.py " + " ".join(sys.argv[1:]), sweep=summary,
                        playing_range=ranges, songs=songs)  # fmt: skip
    write_results(out, "velocity_calibration", meta, rows)
    plot(rows, summary, out / "velocity_calibration.png")
    print(f"wrote {out}/velocity_calibration.json, .csv, .png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
