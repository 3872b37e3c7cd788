"""``robot-drummer view``: watch a policy play a song live, in a browser (viser) or a MuJoCo window.

The rollout is stepped live on the native backend
(:class:`~robot_drummer.native.env.NativePlayEnv`, one rollout; fast on a CPU)
by mjlab's viewer loop (:class:`mjlab.viewer.base.BaseViewer`: real-time
pacing by a sim-time budget, play/pause, single step, restart, speed
1/32×…8×). mjlab's own viewers (``ViserPlayViewer``, ``NativeMujocoViewer``)
read an mjlab env's Warp simulation, which steps ≈20× slower than real time on
a CPU, so the two front ends here draw the plain MuJoCo model instead:

* ``web`` — mjviser's :class:`~mjviser.ViserMujocoScene` on a viser server
  (works headless: open the printed URL), with a control panel (Pause/Play,
  Step, Restart, Speed) and a score panel (song time, the next contact goals,
  correct/wrong/missed so far, the last hits);
* ``native`` — ``mujoco.viewer.launch_passive`` (needs a display): Space
  pause/play, → single step, Backspace or R restart, + / − speed, 0 = 1×.

In both, a drum head flashes for 0.12 s after each hit, as in ``play --video``
(warm white when the hit was a target, red when wrong), and the heads the
contact goals ask for within the next 0.2 s are ringed in blue, stronger as
the strike approaches. At the end of the song (tail included) the rollout
restarts by itself.

``max_steps`` (``--max-steps``) stops the viewer after that many env steps and
prints a summary; tests use it to run the viewer headless.
"""

from __future__ import annotations

import contextlib
import io
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import mujoco
import numpy as np
import torch
from mjlab.viewer import ViewerConfig
from mjlab.viewer.base import BaseViewer, EnvProtocol

from robot_drummer.evaluate.rollout import PEDAL_LIMBS, STICK_NAMES, HitRows
from robot_drummer.music.chain import ContactChain
from robot_drummer.music.feet import FeetPart
from robot_drummer.music.kit import DRUMS, PEDALS
from robot_drummer.music.song import whole_kit_chain
from robot_drummer.native.env import NativePlayEnv
from robot_drummer.options.evaluate import check_viewer
from robot_drummer.options.task import TaskOptions
from robot_drummer.planner.feet import plan_feet
from robot_drummer.render.video import FLASH_S, place_camera
from robot_drummer.runs import make_env
from robot_drummer.scene_cfg import CameraCfg, scene_camera
from robot_drummer.sim.names import KIT, scoped, skin_geom_name
from robot_drummer.tasks.drumming.baselines import baseline_policy
from robot_drummer.tasks.drumming.drumming_env_cfg import viewer_config

GOAL_WINDOW_S = 0.2  # heads targeted within this time are ringed
HIT_RGB = (255, 250, 215)  # the video's flash (0.35·head + 0.65·warm white), as RGB
WRONG_RGB = (255, 80, 60)
GOAL_RGB = (60, 140, 255)


def camera_pose(camera: CameraCfg) -> tuple[np.ndarray, np.ndarray]:
    """(position, look-at point) of a scene camera (MuJoCo's free-camera convention), as viser places one."""
    az, el = np.deg2rad(camera.azimuth), np.deg2rad(camera.elevation)
    direction = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    lookat = np.array(camera.lookat)
    return lookat - camera.distance * direction, lookat


@dataclass
class Hit:
    """A hit of the live rollout: a row of the hit log (:meth:`HitRows.row`, as ``play`` writes hits.json)."""

    time_s: float
    step: int
    drum: str
    stick: str
    force_n: float
    velocity: int | None
    target_velocity: int | None
    result: str
    articulation: str | None = None  # a hi-hat hit's on the full kit

    @property
    def correct(self) -> bool:
        return self.result == "correct"


@dataclass
class PlaybackCfg:
    """The part of an env config mjlab's viewer loop reads (the scene's default camera)."""

    viewer: ViewerConfig = field(default_factory=viewer_config)


@dataclass
class Playback:
    """One live rollout of a song on the native backend, in the env interface mjlab's viewer loop drives.

    ``policy``: "planner", "zero", "random" or a callable ``obs TensorDict -> actions [1, 15]``.
    """

    chain: ContactChain
    task: TaskOptions
    policy_spec: str | Callable
    seed: int = 0
    hits: list[Hit] = field(default_factory=list)
    total_steps: int = 0
    restarts: int = 0
    # Steps beyond this are not taken: the viewer loop checks for its end once per frame, after
    # several env steps at high speed, so the limit is enforced here.
    max_steps: int | None = None
    feet: FeetPart | None = None  # the full kit's (task.drum_kit "full"): what the feet play

    def __post_init__(self) -> None:
        # The play env (a residual run's plan computed with a bar).
        self.play = cast(
            "NativePlayEnv",
            make_env(self.chain, self.task, play=True, backend="native", num_envs=1, nthread=1, progress=True),
        )
        self.num_envs = 1
        self.device = "cpu"
        self.step_dt = 1.0 / self.task.fps
        self.cfg = PlaybackCfg(viewer_config(self.task.full_kit))  # BaseViewer reads the camera from env.cfg.viewer
        whole = self.chain if self.feet is None else whole_kit_chain(self.chain, self.feet.chain)
        self.names, self.targets = whole.drum_names, whole.targets > 0
        self.rows = HitRows.of(whole)
        self._gen = torch.Generator().manual_seed(self.seed)
        self.policy: Callable
        if callable(self.policy_spec):
            self.policy = self.policy_spec
        else:
            self.policy, _ = baseline_policy(
                self.policy_spec, self.chain, self.task, self.play, self._gen, progress=True
            )
        if self.feet is not None and self.policy_spec == "planner":  # else the legs hold their pose
            cfg, play = self.task.planner_cfg(), self.play
            play.set_feet_plan(plan_feet(cfg, self.feet, self.chain, play.start_step, play.end_step))
        self.reset()

    # ------------------------------------------------------- env interface
    @property
    def unwrapped(self) -> Playback:
        return self

    def reset(self):
        self.obs = self.play.reset()
        self.episode_hits: list[Hit] = []
        return self.obs

    def get_observations(self):
        return self.obs

    def step(self, actions: torch.Tensor):
        if self.max_steps is not None and self.total_steps >= self.max_steps:
            return self.obs, None, None, None
        step = int(self.play.song_step[0])
        self.obs = self.play.step(actions)
        hits, force, onset = self.play.step_hits()
        pedals = self.play.step_feet()  # the full kit's
        closed = None if pedals is None else bool(pedals[3][0])
        for s, d in zip(*np.nonzero(hits[0]), strict=False):
            self._add(step, d, STICK_NAMES[s], force[0, s, d], onset[0, s, d], closed)
        if pedals is not None:
            for d in np.flatnonzero(pedals[0][0]):  # the columns after the stick drums'
                self._add(step, len(DRUMS) + d, PEDAL_LIMBS[PEDALS[d]], pedals[1][0, d], pedals[2][0, d])
        self.total_steps += 1
        if self.play.song_step[0] > self.play.end_step:  # the song is over: play it again
            self.restarts += 1
            self.reset()
        return self.obs, None, None, None

    def _add(self, step: int, column: int, player: str, force: float, substep: int, closed: bool | None = None) -> None:
        """Record a hit of the whole kit's ``column`` (its onset at physics substep ``substep`` of the step)."""
        hit = Hit(**self.rows.row(step, column, player, force, substep / self.play.decimation, closed))
        self.hits.append(hit)
        self.episode_hits.append(hit)

    def close(self) -> None:
        self.play.close()

    # ------------------------------------------------------------- state
    @property
    def song_step(self) -> int:
        return int(self.play.song_step[0])

    @property
    def time_s(self) -> float:
        """Song time of the state shown (the start of the next step)."""
        return self.song_step / self.chain.fps

    @property
    def qpos(self) -> np.ndarray:
        return self.play.qpos[0]

    def flashes(self) -> dict[str, bool]:
        """Drums lit now → whether the hit was correct (as the video: FLASH_S after each hit)."""
        t = self.time_s
        lit: dict[str, bool] = {}
        for h in reversed(self.episode_hits):
            if t - h.time_s >= FLASH_S:
                break
            if 0 <= t - h.time_s:
                # The heads drawn are the stick drums': a chick lights the hi-hat (as in the video); a kick
                # shows as the beater's swing.
                drum = "hihat" if h.drum == "hihat_pedal" else h.drum
                if drum in DRUMS:
                    lit[drum] = lit.get(drum, False) or h.correct
        return lit

    def goals(self, window_s: float = GOAL_WINDOW_S) -> dict[str, float]:
        """Drums a contact goal asks for within ``window_s`` → closeness in (0, 1] (1 = this step)."""
        t, n = self.song_step, max(1, int(round(window_s * self.chain.fps)))
        out: dict[str, float] = {}
        for k in range(n):
            s = t + k
            if 0 <= s < self.chain.num_steps:
                for d in np.flatnonzero(self.targets[s]):
                    out.setdefault(self.names[d], 1.0 - k / n)
        return out

    def score(self) -> dict[str, int]:
        """Correct / wrong hits and missed targets of the current pass through the song, so far."""
        hit_cells = {(h.step, h.drum) for h in self.episode_hits if h.correct}
        passed = min(self.song_step, self.chain.num_steps)
        targets = int(self.targets[: max(passed, 0)].sum())
        missed = targets - len({c for c in hit_cells if c[0] < passed})
        return {
            "correct": len(hit_cells),
            "wrong": sum(not h.correct for h in self.episode_hits),
            "missed": max(missed, 0),
        }


class _HeadGeometry:
    """World pose and size of each drum head (the kit is fixed)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        self.ids = {d: model.geom(scoped(KIT, skin_geom_name(d))).id for d in DRUMS}
        self.pos, self.quat, self.radius, self.half = {}, {}, {}, {}
        for d, g in self.ids.items():
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, data.geom_xmat[g])
            self.pos[d], self.quat[d] = data.geom_xpos[g].copy(), q
            self.radius[d], self.half[d] = float(model.geom_size[g, 0]), float(model.geom_size[g, 1])
        self.normal = {d: data.geom_xmat[g].reshape(3, 3)[:, 2].copy() for d, g in self.ids.items()}


class DrumViewer(BaseViewer):
    """mjlab's viewer loop over a :class:`Playback`; subclasses draw it."""

    def __init__(self, playback: Playback, speed: float = 1.0, frame_rate: float = 30.0) -> None:
        # Of an env's config the viewer loop reads only ``cfg.viewer``: a Playback has just that part.
        super().__init__(cast("EnvProtocol", playback), playback.policy, frame_rate=frame_rate)
        self.playback = playback
        self.flashed: list[tuple[int, str]] = []  # (env step, drum) each time a head lit up on screen
        self._lit: dict[str, bool] = {}
        self._stop = False
        self.max_steps: int | None = None  # stop after this many env steps (BaseViewer's count restarts)
        if speed not in self.SPEED_MULTIPLIERS:
            raise ValueError(f"speed must be one of {[self._format_speed(s) for s in self.SPEED_MULTIPLIERS]}")
        self._speed_index = self.SPEED_MULTIPLIERS.index(speed)
        self._time_multiplier = speed

    def stop(self) -> None:
        """Ask the loop to end (thread-safe)."""
        self._stop = True

    def is_running(self) -> bool:
        return not self._stop and (self.max_steps is None or self.playback.total_steps < self.max_steps)

    def sync_viewer_to_env(self) -> None:
        pass

    def _note_flashes(self) -> dict[str, bool]:
        lit = self.playback.flashes()
        for d in lit:
            if d not in self._lit:
                self.flashed.append((self.playback.total_steps, d))
        self._lit = lit
        return lit

    def summary(self) -> str:
        pb = self.playback
        by_drum: dict[str, int] = {}
        for _, d in self.flashed:
            by_drum[d] = by_drum.get(d, 0) + 1
        drums = ", ".join(f"{d} {n}" for d, n in sorted(by_drum.items())) or "none"
        return (
            f"viewer stopped after {pb.total_steps} env steps ({pb.total_steps * pb.step_dt:.1f} s of song,"
            f" {pb.restarts} restart(s)); heads flashed {len(self.flashed)} times ({drums});"
            f" {sum(h.correct for h in pb.hits)} correct, {sum(not h.correct for h in pb.hits)} wrong hits"
        )


class WebViewer(DrumViewer):
    """The viser (browser) front end; works headless. :attr:`url` is set once the server listens."""

    def __init__(
        self,
        playback: Playback,
        host: str = "127.0.0.1",
        port: int = 8080,
        on_ready: Callable[[str], None] | None = None,
        **kw,
    ) -> None:
        super().__init__(playback, **kw)
        self.host, self.port, self.on_ready = host, port, on_ready
        self.url: str | None = None
        self.server = None

    def setup(self) -> None:
        import viser
        from mjviser import ViserMujocoScene

        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: the URL is printed below
            self.server = server = viser.ViserServer(host=self.host, port=self.port, verbose=False)
        self.port = server.get_port()
        shown = "localhost" if self.host in ("127.0.0.1", "0.0.0.0", "localhost") else self.host
        self.url = f"http://{shown}:{self.port}"
        model = self.playback.play.model
        self._data = mujoco.MjData(model)
        self.scene = ViserMujocoScene(server, model, num_envs=1)
        self._add_head_overlays(server, _HeadGeometry(model))
        self._add_gui(server)
        self.sync_env_to_viewer()
        if self.on_ready is not None:
            self.on_ready(self.url)

    def _add_head_overlays(self, server, heads: _HeadGeometry) -> None:
        self._flash, self._goal = {}, {}
        for d in DRUMS:
            top = heads.pos[d] + heads.normal[d] * heads.half[d]
            self._flash[d] = server.scene.add_cylinder(
                f"/fixed_bodies/robot_drummer/flash_{d}",
                radius=heads.radius[d] * 1.02,
                height=2 * heads.half[d] + 0.006,
                color=HIT_RGB,
                position=heads.pos[d],
                wxyz=heads.quat[d],
                cast_shadow=False,
                visible=False,
            )
            self._goal[d] = server.scene.add_cylinder(
                f"/fixed_bodies/robot_drummer/goal_{d}",
                radius=heads.radius[d] * 1.3,
                height=0.004,
                color=GOAL_RGB,
                opacity=0.6,
                position=top - heads.normal[d] * 0.004,
                wxyz=heads.quat[d],
                cast_shadow=False,
                visible=False,
            )
        self._goal_shown: dict[str, float] = {}

    def _add_gui(self, server) -> None:
        import viser

        gui = server.gui
        with gui.add_folder("Robot Drummer"):
            self._status = gui.add_html("")
            self._pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            restart = gui.add_button("Restart", icon=viser.Icon.REFRESH)
            speed = gui.add_button_group("Speed", options=["Slower", "1x", "Faster"])
        with gui.add_folder("Score"):
            self._score = gui.add_html("")
        # The base is fixed: world coordinates (no tracking offset), and the video's camera (scene_cfg).
        self.scene.camera_tracking_enabled = False
        position, lookat = camera_pose(scene_camera(self.playback.task.full_kit))
        server.initial_camera.position = position
        server.initial_camera.look_at = lookat

        @server.on_client_connect
        def _(client) -> None:
            client.camera.position = position
            client.camera.look_at = lookat

        @self._pause.on_click
        def _(_) -> None:
            self.request_toggle_pause()

        @step.on_click
        def _(_) -> None:
            self.request_single_step()

        @restart.on_click
        def _(_) -> None:
            self.request_reset()

        @speed.on_click
        def _(event) -> None:
            {"Slower": self.request_speed_down, "1x": self.request_reset_speed}.get(
                event.target.value, self.request_speed_up
            )()

    def sync_env_to_viewer(self) -> None:
        pb, data = self.playback, self._data
        data.qpos[:] = pb.qpos
        mujoco.mj_kinematics(pb.play.model, data)
        self.scene.update_from_mjdata(data)
        lit = self._note_flashes()
        for d, handle in self._flash.items():
            on = d in lit
            if handle.visible != on:
                handle.visible = on
            if on:
                handle.color = HIT_RGB if lit[d] else WRONG_RGB
        goals = pb.goals()
        for d, handle in self._goal.items():
            level = round(goals.get(d, 0.0), 1)
            if self._goal_shown.get(d) != level:
                self._goal_shown[d] = level
                handle.visible = level > 0
                if level > 0:
                    handle.opacity = 0.25 + 0.65 * level
        if self._counter_tick():
            self._update_panels()

    def _counter_tick(self) -> bool:
        self._frames = getattr(self, "_frames", 0) + 1
        return self._frames % 5 == 1

    def _update_panels(self) -> None:
        st, pb = self.get_status(), self.playback
        self._pause.label = "Play" if st.paused else "Pause"
        self._status.content = (
            f"<div style='font-size:0.85em;padding:0 1em'><b>{'Paused' if st.paused else 'Playing'}</b>"
            f" · speed {st.speed_label} · {st.actual_realtime:.2f}× real time<br/>"
            f"song {pb.time_s:6.2f} s of {pb.chain.duration_s:.1f} s · step {pb.song_step}</div>"
        )
        sc = pb.score()
        nxt = ", ".join(f"{d}" for d, _ in sorted(pb.goals(0.5).items(), key=lambda kv: -kv[1])) or "—"
        last = "<br/>".join(
            f"{h.time_s:6.2f} s {h.drum} ({h.stick}) {'✓' if h.correct else '✗'}" for h in pb.episode_hits[-5:]
        )
        self._score.content = (
            f"<div style='font-size:0.85em;padding:0 1em'>next 0.5 s: {nxt}<br/>"
            f"correct {sc['correct']} · wrong {sc['wrong']} · missed {sc['missed']}<br/>{last}</div>"
        )

    def close(self) -> None:
        if self.server is not None:
            with contextlib.redirect_stdout(io.StringIO()):
                self.server.stop()
            self.server = None


class NativeViewer(DrumViewer):
    """The MuJoCo window front end (``mujoco.viewer.launch_passive``; needs a display)."""

    KEYS = {32: "pause", 262: "step", 259: "restart", 82: "restart", 61: "faster", 334: "faster", 45: "slower"}

    def setup(self) -> None:
        import mujoco.viewer

        model = self.playback.play.model
        self._model, self._data = model, mujoco.MjData(model)
        self._heads = _HeadGeometry(model)
        self._rgba = {d: model.geom_rgba[g].copy() for d, g in self._heads.ids.items()}
        before = set(threading.enumerate())
        self._handle = mujoco.viewer.launch_passive(model, self._data, key_callback=self._key)
        with self._handle.lock():  # the video's camera (scene_cfg)
            place_camera(self._handle.cam, scene_camera(self.playback.task.full_kit))
        # Its window thread (a daemon) must finish tearing down before the interpreter exits, or glfw's
        # exit handler crashes it: close() joins it.
        self._threads = [t for t in threading.enumerate() if t not in before]

    def _key(self, key: int) -> None:
        action = self.KEYS.get(key) or ("1x" if key == 48 else None)
        {
            "pause": self.request_toggle_pause,
            "step": self.request_single_step,
            "restart": self.request_reset,
            "faster": self.request_speed_up,
            "slower": self.request_speed_down,
            "1x": self.request_reset_speed,
        }.get(action or "", lambda: None)()

    def is_running(self) -> bool:
        return super().is_running() and self._handle.is_running()

    def sync_env_to_viewer(self) -> None:
        pb, m, h = self.playback, self._model, self._handle
        lit = self._note_flashes()
        goals = pb.goals()
        with h.lock():
            self._data.qpos[:] = pb.qpos
            mujoco.mj_forward(m, self._data)
            for d, g in self._heads.ids.items():
                base = self._rgba[d]
                if d in lit:
                    glow = np.array([*(np.array(HIT_RGB if lit[d] else WRONG_RGB) / 255), 1.0])
                    m.geom_rgba[g] = 0.35 * base + 0.65 * glow
                else:
                    m.geom_rgba[g] = base
            scn = h.user_scn
            scn.ngeom = 0
            for d, level in goals.items():
                if scn.ngeom >= scn.maxgeom:
                    break
                g = scn.geoms[scn.ngeom]
                top = self._heads.pos[d] + self._heads.normal[d] * self._heads.half[d]
                mujoco.mjv_initGeom(
                    g,
                    mujoco.mjtGeom.mjGEOM_CYLINDER,
                    np.array([self._heads.radius[d] * 1.3, 0.002, 0.0]),
                    top,
                    self._data.geom_xmat[self._heads.ids[d]],
                    np.array([*(np.array(GOAL_RGB) / 255), 0.25 + 0.65 * level], dtype=np.float32),
                )
                scn.ngeom += 1
        st, sc = self.get_status(), pb.score()
        h.set_texts(  # takes the viewer's lock itself (not re-entrant): outside the block above
            (
                None,
                None,
                f"{'Paused' if st.paused else 'Playing'} {st.speed_label}\nsong {pb.time_s:.2f} s",
                f"correct {sc['correct']}  wrong {sc['wrong']}  missed {sc['missed']}",
            )
        )
        h.sync()

    def close(self) -> None:
        self._handle.close()
        for t in self._threads:
            t.join(timeout=10)
        for d, g in self._heads.ids.items():
            self._model.geom_rgba[g] = self._rgba[d]


def make_viewer(
    playback: Playback,
    mode: str = "auto",
    host: str = "127.0.0.1",
    port: int = 8080,
    speed: float = 1.0,
    on_ready: Callable[[str], None] | None = None,
) -> DrumViewer:
    """The viewer front end: ``web`` (viser), ``native`` (MuJoCo window) or ``auto`` (native with a display)."""
    mode = check_viewer(mode)
    if mode == "native":
        return NativeViewer(playback, speed=speed)
    return WebViewer(playback, host=host, port=port, speed=speed, on_ready=on_ready)


def run_viewer(viewer: DrumViewer, max_steps: int | None = None) -> None:
    """Run until Ctrl+C, the window closing, or ``max_steps`` env steps (restarts included); then clean up."""
    viewer.max_steps = viewer.playback.max_steps = max_steps
    try:
        viewer.run()
    finally:
        viewer.playback.close()


def load_playback(run_dir: str | Path, checkpoint: str | None = None, seed: int = 0) -> Playback:
    """The Playback of a trained run (its env config; checkpoint as runs.resolve_checkpoint reads it)."""
    from robot_drummer.evaluate.rollout import load_run_policy

    cfg, chain, policy = load_run_policy(run_dir, checkpoint=checkpoint)
    return Playback(chain, cfg.task, policy, seed=seed)
