#!/usr/bin/env bash
# `make demo`: the main job on a built-in song, on a CPU, in about 10 minutes:
# score → PPO training → full-song evaluation → performance MIDI/WAV/MP4/plot.
set -euo pipefail
RD="${RD:-.venv/bin/robot-drummer}"
SONG="${SONG:-builtin:rock-beat}"
RUN="${RUN:-runs/demo}"
ITERS="${ITERS:-150}"

echo "== 1/4 the score"
"$RD" songs
"$RD" analyze "$SONG"

echo "== 2/4 training (PPO, 128 envs, $ITERS iterations, CPU; reward preset 'fast')"
rm -rf "$RUN"
"$RD" train --song "$SONG" --preset fast --num-envs 128 --iterations "$ITERS" --run-dir "$RUN"

echo "== 3/4 full-song evaluation (paper's per-timestep F1 and onset F1)"
"$RD" evaluate "$RUN" --rollouts 4 --json "$RUN/eval.json"
echo "-- for comparison: the random baseline and the planner drummer (no training)"
"$RD" evaluate --policy random --song "$SONG" --rollouts 4 --json "$RUN/eval_random.json" | sed -n 3p
"$RD" evaluate --policy planner --song "$SONG" --rollouts 1 --json "$RUN/eval_planner.json" | sed -n 3p

echo "== 4/4 the performance: MIDI, drum-roll plot, audio, video with sound"
"$RD" play "$RUN" --video --audio --midi --plot
echo "-- and the planner drummer playing the same song (no training)"
"$RD" play --policy planner --song "$SONG" --video --audio --midi --plot --out "$RUN/planner"

f1=$(.venv/bin/python -c "import json; r = json.load(open('$RUN/eval.json')); print(f\"F1 {r['f1']['mean']:.3f}, onset F1 {r['onset_f1']['mean']:.3f}\")")
echo
echo "Demo done: the trained policy reached $f1 on $SONG (random policy and planner: see above)."
echo "Outputs: $RUN/play/ (performance.mp4, performance.wav, performance.mid, drumroll.png, hits.json), the planner's in $RUN/planner/; TensorBoard: tensorboard --logdir $RUN"
