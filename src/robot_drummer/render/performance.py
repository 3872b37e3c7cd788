"""Everything ``robot-drummer play`` writes for one rollout.

* ``performance.mid`` — executed hits as GM drum notes (``render.midi_out``);
* ``drumroll.png`` — target vs executed per drum, correct/wrong/missed marked;
* ``performance.wav`` — the hits through FluidSynth (optionally with the band);
* ``performance.mp4`` — MuJoCo rendering at 30 fps with the WAV muxed in.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from robot_drummer.evaluate.rollout import Rollouts
from robot_drummer.music.song import whole_kit_chain


def _band(song_spec: str):
    from robot_drummer.music.arguments import is_builtin
    from robot_drummer.music.midi import read_midi
    from robot_drummer.render.audio import band_of

    if is_builtin(song_spec):
        return None
    band = band_of(read_midi(song_spec))
    return band if band.instruments else None


def write_outputs(
    ro: Rollouts,
    log: list[dict],
    song_spec: str,
    out: Path,
    want: set[str],
    with_band: bool = False,
    progress: bool = True,
) -> list[Path]:
    from robot_drummer.render.audio import performance_audio, shift, write_wav
    from robot_drummer.render.midi_out import hits_to_midi, write_performance_midi
    from robot_drummer.render.plots import plot_drumroll

    written = []
    fps = ro.chain.fps
    if "midi" in want:
        written.append(write_performance_midi(log, out / "performance.mid"))
    if "plot" in want:
        chain, executed, played = ro.chain, ro.executed(0), ro.velocities(0)
        if ro.pedals is not None:  # the full kit: the pedals' rows under the stick drums'
            chain = whole_kit_chain(ro.chain, ro.pedals.feet.chain)
            executed = ro.whole_kit(0)[1]
            played = np.concatenate([played, ro.pedal_velocities(0)], axis=1)
        written.append(
            plot_drumroll(
                chain.targets,
                fps,
                out / "drumroll.png",
                executed=executed,
                title=f"{Path(song_spec).name} — {ro.policy}",
                target_velocities=chain.dense_velocities,
                played_velocities=played,
                names=chain.drum_names,
            )
        )
    if "audio" in want or "video" in want:
        band = None
        if with_band:
            band = _band(song_spec)
            if band is None:
                print(f"note: {song_spec} has no instruments besides the drums; audio is drums only", file=sys.stderr)
        wave = performance_audio(hits_to_midi(log), band)
        if "audio" in want or "video" in want:
            written.append(write_wav(wave, out / "performance.wav"))
    if "video" in want:
        from robot_drummer.render.video import FPS, render_frames, write_video

        t0 = ro.steps[0] / fps  # song time of the first recorded state
        duration = np.floor(len(ro.qpos) / fps * FPS) / FPS
        clip = out / ".performance.clip.wav"
        write_wav(shift(wave, t0, duration), clip)
        hit_times = {}
        for h in log:
            if h["result"] != "missed":
                hit_times.setdefault(h["drum"], []).append(h["time_s"] - t0)
        try:
            frames = render_frames(ro.mj_model, ro.qpos, fps, hit_times, progress=progress)
            written.append(write_video(frames, out / "performance.mp4", wav=clip))
        finally:
            clip.unlink(missing_ok=True)
    return written
