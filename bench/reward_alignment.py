"""Is the reward the score? The planner's performance, perturbed, under each reward term and the paper's F1.

For each song the planner drummer's action table is perturbed in controlled ways — k % of the strokes
shifted by ±1–2 control steps, dropped (the arm holds its pose), doubled at a wrong time, slowed down, or
all actions jittered — and every variant is played once over the whole song in the native training env
(one env per variant, from the rest pose: each step's reward terms are the ones PPO is trained on, weighted
as the preset weights them; the episode is the whole song, not a training segment). Per variant: the
episode return of each term and in total, and the full-song F1 (paper metric). The rank correlation
(Spearman) of each term's return with F1 over the variants says which terms agree with the score and which
pull the other way.

    python bench/reward_alignment.py builtin:rock-beat builtin:funk-16ths builtin:fill-groove --preset paper

writes reward_alignment.json/.csv (rows: song × variant) and .png into --out and prints per song the
correlations and the variants' table.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from common import load_songs, save_song_rows
from robot_drummer.options.presets import DEFAULT_PRESET, PRESETS

os.environ.setdefault("MJLAB_WARP_QUIET", "1")

PRE, POST = 6, 2  # a stroke's window around its contact step: the downstroke and the rebound


def perturbations(seed: int) -> list[tuple[str, dict]]:
    """(name, parameters) of every variant; the identity first."""
    out: list[tuple[str, dict]] = [("planner", {})]
    for k in (0.1, 0.25, 0.5):
        out += [(f"shift {d:+d} × {k:.0%}", {"kind": "shift", "k": k, "d": d}) for d in (-2, -1, 1, 2)]
        out += [(f"drop {k:.0%}", {"kind": "drop", "k": k}), (f"add {k:.0%}", {"kind": "add", "k": k})]
    out += [(f"slow ×{s:g}", {"kind": "slow", "s": s}) for s in (1.5, 2.0)]
    out += [(f"jitter σ {s:g}", {"kind": "jitter", "s": s}) for s in (0.05, 0.15)]
    return [(name, {**p, "seed": seed}) for name, p in out]


def perturb(actions: np.ndarray, contacts: np.ndarray, p: dict) -> np.ndarray:
    """The action table ``[T, 15]`` (row i = episode step i) with the perturbation ``p`` applied."""
    a = actions.copy()
    if "kind" not in p:  # the planner itself
        return a
    rng = np.random.default_rng(p["seed"])
    t_max = len(a) - 1
    kind = p["kind"]
    if kind == "jitter":
        return a + rng.normal(0.0, p["s"], a.shape)
    if kind == "slow":  # every stroke stretched around its contact step
        for c in contacts:
            for t in range(max(0, c - int(PRE * p["s"])), min(t_max, c + POST) + 1):
                a[t] = actions[int(np.clip(c + round((t - c) / p["s"]), 0, t_max))]
        return a
    chosen = rng.choice(contacts, size=max(1, round(p["k"] * len(contacts))), replace=False)
    for c in sorted(chosen):
        window = range(max(0, c - PRE), min(t_max, c + POST) + 1)
        if kind == "shift":
            for t in window:
                a[t] = actions[int(np.clip(t - p["d"], 0, t_max))]
        elif kind == "drop":
            for t in window:
                a[t] = actions[max(0, c - PRE)]
        else:  # add: the stroke again, half-way to the next contact
            later = contacts[contacts > c]
            gap = int(later[0] - c) if len(later) else 2 * (PRE + POST)
            off = max(PRE + POST, gap // 2)
            for t in window:
                if 0 <= t + off <= t_max:
                    a[t + off] = actions[t]
    return a


def play(chain, task, tables: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Play each ``[V, T, 15]`` table once over the whole song: (return per weighted term ``[V]``, F1 ``[V]``)."""
    import torch

    from robot_drummer.metrics import timestep_prf
    from robot_drummer.music.kit import NUM_DRUMS
    from robot_drummer.runs import make_env

    v = len(tables)
    env = make_env(chain, task, backend="native", num_envs=v)
    returns = {row.name: np.zeros(v) for row, _, _ in env.rewards}  # the terms of weight ≠ 0
    hits = np.zeros((v, chain.num_steps, NUM_DRUMS), dtype=bool)
    try:
        with torch.inference_mode():
            for i in range(tables.shape[1]):
                step = int(env.song.step[0])
                _, _, done, _ = env.step(torch.from_numpy(tables[:, i]).float())
                for name, value in env.step_rewards.items():
                    returns[name] += value.numpy()
                if 0 <= step < chain.num_steps:
                    hits[:, step] = env.sim.hit_state.hits.any(axis=1)
                if bool(done.all()):
                    break
    finally:
        env.close()
    targets = np.asarray(chain.targets) > 0
    return returns, np.array([timestep_prf(targets, h).f1 for h in hits])


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    from scipy.stats import spearmanr

    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return float("nan")
    return float(spearmanr(x, y).statistic)


def study(song, preset: str, seed: int) -> list[dict]:
    from robot_drummer.mdp.episode import max_episode_steps, split_song
    from robot_drummer.options.evaluate import baseline_task
    from robot_drummer.planner.plan import Planner

    task = PRESETS[preset](baseline_task()).replace(decomposition=False, music_state_init=False)
    chain = song.chain
    seg = split_song(chain, task, play=True)[0]
    start = int(chain.steps[seg.first_contact]) - task.lead_in_steps
    length = max_episode_steps([seg], task)
    # The play episode's window (as evaluate's planner baseline: the same table, from the same cache).
    planner = Planner(chain, task.planner_cfg(), start_step=start, end_step=seg.last_step + task.tail_steps)
    base = np.asarray(planner.action_at(np.arange(start, start + length)), dtype=np.float64)
    contacts = np.asarray(chain.steps) - start
    variants = perturbations(seed)
    tables = np.stack([perturb(base, contacts, p) for _, p in variants])
    returns, f1 = play(chain, task, tables)
    total = sum(returns.values())
    rows = []
    for i, (name, _) in enumerate(variants):
        row = {"song": song.name, "variant": name, "f1": round(float(f1[i]), 4), "return": round(float(total[i]), 3)}
        row.update({f"return[{t}]": round(float(r[i]), 3) for t, r in returns.items()})
        rows.append(row)
    corr = {"return": spearman(total, f1), **{t: spearman(r, f1) for t, r in returns.items()}}
    rows.append({"song": song.name, "variant": "spearman vs F1", **{k: round(v, 3) for k, v in corr.items()}})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("songs", nargs="+", help="MIDI files, folders or builtin:NAME")
    ap.add_argument("--preset", choices=tuple(PRESETS), default=DEFAULT_PRESET, help="the reward's preset")
    ap.add_argument("--seed", type=int, default=0, help="which strokes a perturbation picks")
    ap.add_argument("--out", default="bench/results/reward_alignment")
    args = ap.parse_args()
    rows: list[dict] = []
    for song in load_songs(args.songs):
        song_rows = study(song, args.preset, args.seed)
        rows += song_rows
        _print(song_rows)
    meta = save_song_rows(args.out, "reward_alignment", rows, preset=args.preset)
    if meta is None:
        return 1
    _plot(rows, meta, os.path.join(args.out, "reward_alignment.png"))
    return 0


def _print(rows: list[dict]) -> None:
    terms = [k for k in rows[0] if k.startswith("return[")]
    names = [t[len("return[") : -1] for t in terms]
    print(f"\n{rows[0]['song']}")
    print(f"{'variant':<18} {'F1':>6} {'return':>9} " + " ".join(f"{n[:12]:>12}" for n in names))
    for r in rows[:-1]:
        print(f"{r['variant']:<18} {r['f1']:>6.3f} {r['return']:>9.2f} " + " ".join(f"{r[t]:>12.2f}" for t in terms))
    c = rows[-1]
    print(f"{'Spearman vs F1':<18} {'':>6} {c['return']:>9.2f} " + " ".join(f"{c[n]:>12.2f}" for n in names))


def _plot(rows: list[dict], meta: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = [r for r in rows if r["variant"] != "spearman vs F1"]
    terms = ["return", *[k for k in data[0] if k.startswith("return[")]]
    fig, axes = plt.subplots(1, len(terms), figsize=(3 * len(terms), 3), squeeze=False)
    for ax, term in zip(axes[0], terms, strict=True):
        for song in dict.fromkeys(r["song"] for r in data):
            rs = [r for r in data if r["song"] == song]
            ax.scatter([r["f1"] for r in rs], [r[term] for r in rs], s=10, label=song)
        ax.set_xlabel("F1 (paper metric)")
        ax.set_title(term, fontsize=8)
    axes[0][0].legend(fontsize=6)
    fig.suptitle(f"reward vs score — {meta['machine']}, {meta['date']}, preset {meta['preset']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
