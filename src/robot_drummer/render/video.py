"""Video of a performance: MuJoCo offscreen rendering + ffmpeg (from imageio-ffmpeg).

Frames are rendered at 30 fps from the recorded 50 Hz joint positions of
rollout 0, with the scene's fixed camera (:func:`robot_drummer.scene_cfg.scene_camera`:
both sticks and all six drums); a drum head flashes bright for 0.12 s after each of its hits. The WAV is muxed
in with the bundled ffmpeg so audio and video share one clock (frame k shows
time k/30 s after the rollout's first step; the audio is cut to the same
window).

Offscreen OpenGL: ``MUJOCO_GL=egl`` (Debian libegl1 libegl-mesa0
libgl1-mesa-dri) is used when unset, falling back to OSMesa (libosmesa6).
The renderer is closed explicitly so EGL prints nothing at exit.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

# Before mujoco's GL context module is loaded: headless EGL unless the user chose.
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from robot_drummer.music.kit import DRUMS
from robot_drummer.scene_cfg import CameraCfg, scene_camera
from robot_drummer.sim.names import KIT, scoped, skin_geom_name

FPS = 30
FLASH_S = 0.12


def use_offscreen_gl() -> None:
    """Headless EGL for MuJoCo's renderer unless the user chose a backend. MuJoCo picks its GL backend
    when it is first imported, so a command that renders calls this before importing the simulator."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    if os.environ["MUJOCO_GL"] == "egl":
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def ffmpeg_exe() -> str:
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


def place_camera(cam, camera: CameraCfg) -> None:
    """Make ``cam`` (an ``MjvCamera``: a renderer's, a viewer window's) the free camera ``camera``."""
    import mujoco

    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = camera.lookat
    cam.distance, cam.azimuth, cam.elevation = camera.distance, camera.azimuth, camera.elevation


def render_frames(
    mj_model,
    qpos: np.ndarray,
    control_fps: float,
    hit_times: dict[str, list[float]],
    width: int = 640,
    height: int = 480,
    progress: bool = True,
):
    """Yield RGB frames ``[H, W, 3]`` at 30 fps for joint positions sampled at ``control_fps``.

    ``hit_times`` are seconds from the first recorded state, per drum.
    """
    import mujoco
    from tqdm import tqdm

    use_offscreen_gl()
    model = mj_model
    data = mujoco.MjData(model)
    heads = {d: model.geom(scoped(KIT, skin_geom_name(d))).id for d in DRUMS}
    full_kit = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, scoped(KIT, skin_geom_name("kick"))) >= 0
    if full_kit:  # the bass drum flashes with its kicks, the hi-hat with its chicks too
        heads["kick"] = model.geom(scoped(KIT, skin_geom_name("kick"))).id
        hit_times = dict(hit_times) | {"hihat": [*hit_times.get("hihat", ()), *hit_times.get("hihat_pedal", ())]}
    base_rgba = {d: model.geom_rgba[g].copy() for d, g in heads.items()}
    cam = mujoco.MjvCamera()
    place_camera(cam, scene_camera(full_kit))  # the full kit's: the pedals in view
    n_frames = int(np.floor(len(qpos) / control_fps * FPS))
    renderer = mujoco.Renderer(model, height=height, width=width)
    try:
        for f in tqdm(range(n_frames), desc="render", unit="frame", disable=not progress):
            t = f / FPS
            k = min(len(qpos) - 1, int(round(t * control_fps)))
            data.qpos[: qpos.shape[1]] = qpos[k]
            mujoco.mj_forward(model, data)
            for d, g in heads.items():
                lit = any(0 <= t - h < FLASH_S for h in hit_times.get(d, ()))
                model.geom_rgba[g] = (
                    0.3 * base_rgba[d] + 0.7 * np.array([1.0, 0.55, 0.05, 1.0]) if lit else base_rgba[d]
                )
            renderer.update_scene(data, camera=cam)
            # Shadows cost 4x per frame in software GL (llvmpipe); the scene reads fine without.
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            yield renderer.render()
    finally:
        for d, g in heads.items():
            model.geom_rgba[g] = base_rgba[d]
        renderer.close()


def write_video(frames, path: str | Path, wav: str | Path | None = None, width: int = 640, height: int = 480) -> Path:
    """Encode frames to H.264 MP4 (and mux ``wav`` as AAC) with the bundled ffmpeg, atomically."""
    import imageio_ffmpeg

    path = Path(path)
    silent = path.with_name(f".{path.stem}.video.mp4")
    writer = imageio_ffmpeg.write_frames(
        str(silent), (width, height), fps=FPS, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=8, quality=7
    )
    writer.send(None)
    try:
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
    finally:
        writer.close()
    tmp = path.with_name(f".{path.stem}.tmp.mp4")
    try:
        if wav is not None:
            cmd = [
                ffmpeg_exe(),
                "-y",
                "-loglevel",
                "error",
                "-i",
                str(silent),
                "-i",
                str(wav),
                "-c:v",
                "copy",
                "-c:a",
                "aac",
                "-b:a",
                "160k",
                "-map",
                "0:v:0",
                "-map",
                "1:a:0",
                str(tmp),
            ]
            subprocess.run(cmd, check=True, capture_output=True)
            tmp.replace(path)
        else:
            silent.replace(path)
    finally:
        silent.unlink(missing_ok=True)
        tmp.unlink(missing_ok=True)
    return path


def probe(path: str | Path) -> dict:
    """Duration (s), frame rate and whether there is an audio stream, read with ffmpeg."""
    p = subprocess.run([ffmpeg_exe(), "-hide_banner", "-i", str(path)], capture_output=True, text=True)
    text = p.stderr
    import re

    dur = re.search(r"Duration: (\d+):(\d+):([\d.]+)", text)
    seconds = int(dur.group(1)) * 3600 + int(dur.group(2)) * 60 + float(dur.group(3)) if dur else float("nan")
    fps = re.search(r"(\d+(?:\.\d+)?) fps", text)
    return {
        "duration_s": seconds,
        "fps": float(fps.group(1)) if fps else float("nan"),
        "has_audio": "Audio:" in text,
        "has_video": "Video:" in text,
    }
