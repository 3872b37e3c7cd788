"""The generalist's network, varied on fixed demonstrations: layer sizes, fitting passes, the last action, the data.

    python bench/generalist_fit.py runs/generalist --hidden-dims 512,256,128 1024,512,256 --epochs 40
    python bench/generalist_fit.py runs/generalist --drop-last-action --out bench/results/generalist_fit
    python bench/generalist_fit.py runs/generalist --fraction 0.5 1 --epochs 60        # a learning curve

Refits a network from scratch on the round-0 demonstrations of a finished ``robot-drummer generalist``
run (its kept files, its options but the ones varied here) and scores it as the run scores each
round: the network alone on the run's validation files, paper-metric F1, mean and per file. One row
per configuration (``--hidden-dims`` × ``--epochs``; ``--drop-last-action`` also zeroes the
last-action term of every observation, in the data and in play), written to generalist_fit.json/.csv.
``--fraction F``: the network learns from a seeded F of the kept files only, with the passes scaled by the
samples so that every fit takes the same number of gradient steps as ``--epochs`` over all of them.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import sys
import time
from pathlib import Path

from common import machine_meta, write_results


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", help="a finished generalist run directory")
    p.add_argument("--hidden-dims", nargs="+", default=["512,256,128"], help="layer sizes, comma-separated")
    p.add_argument("--epochs", type=int, nargs="+", default=[40])
    p.add_argument("--drop-last-action", action="store_true")
    p.add_argument("--fraction", type=float, nargs="+", default=[1.0], help="of the kept files, each in (0, 1]")
    p.add_argument("--out", default="bench/results/generalist_fit")
    args = p.parse_args()
    if not (Path(args.run) / "generalist.json").is_file():
        p.error(f"{args.run}: not a generalist run (no generalist.json)")
    if not all(0 < f <= 1 for f in args.fraction):
        p.error("--fraction: each in (0, 1]")
    return args


def main() -> int:
    args = parse()
    import numpy as np
    import torch
    from tensordict import TensorDict

    from robot_drummer.export import observation_layout
    from robot_drummer.generalist.demos import Demo, play_f1
    from robot_drummer.generalist.learn import DEMOS, fit_actor, new_actor
    from robot_drummer.music.song import load_song
    from robot_drummer.options.generalist import GeneralistOptions
    from robot_drummer.runs import load_run

    run = Path(args.run)
    state = json.loads((run / "generalist.json").read_text())
    cfg, _ = load_run(run)
    demos = [Demo.load(run / DEMOS / "round_0" / f"{i:04d}.npz") for i in state["kept"]]
    demos = [d for d in demos if d is not None]
    total = sum(len(d.obs) for d in demos)
    term = next(t for t in observation_layout(cfg.task) if t["name"] == "last_action")
    la = slice(term["start"], term["start"] + term["size"])
    val = [load_song(f, fps=cfg.task.fps).chain for f in state["validation_files"]]
    rows = []
    for fraction, dims, passes in itertools.product(args.fraction, args.hidden_dims, args.epochs):
        files = np.random.default_rng(0).permutation(len(demos))[: max(1, round(fraction * len(demos)))]
        x = torch.from_numpy(np.concatenate([demos[i].obs for i in sorted(files)]))
        y = torch.from_numpy(np.concatenate([demos[i].labels for i in sorted(files)]))
        if args.drop_last_action:
            x[:, la] = 0
        epochs = max(1, round(passes * total / len(x)))
        opts = GeneralistOptions(**state["options"])
        ppo = dataclasses.replace(cfg.ppo, hidden_dims=tuple(int(d) for d in dims.split(",")))
        torch.manual_seed(opts.seed)
        actor, optimizer = new_actor(ppo, x, opts.learning_rate)
        t0 = time.perf_counter()
        loss = fit_actor(actor, optimizer, x, y, epochs, opts, False, "fit")
        fit_s = time.perf_counter() - t0
        actor.eval()

        def policy(obs, actor=actor):
            o = obs["actor"].clone()
            if args.drop_last_action:
                o[:, la] = 0
            return actor(TensorDict({"actor": o}, batch_size=[len(o)]))

        f1 = [play_f1(c, cfg.task, policy) for c in val]
        rows.append({"fraction": fraction, "files": len(files), "hidden_dims": dims, "epochs": epochs,
                     "drop_last_action": args.drop_last_action,
                     "samples": len(x), "loss": round(loss, 6), "validation_f1": round(float(np.mean(f1)), 4),
                     "fit_s": round(fit_s, 1), "per_file": [round(v, 3) for v in f1]})  # fmt: skip
        print({k: v for k, v in rows[-1].items() if k != "per_file"}, flush=True)
    meta = machine_meta("python bench/generalist_fit.py " + " ".join(sys.argv[1:]), run=str(run))
    write_results(Path(args.out), "generalist_fit", meta, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
