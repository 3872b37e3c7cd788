"""The planner drummer's feet on the full kit: kick strokes and the hi-hat pedal, closed loop.

The legs hang from the fixed pelvis, so their dynamics do not depend on the arms: the feet are planned on
their own, after (and independently of) the sticks, on the full scene's MuJoCo model
(:class:`FootSim`). Only the ankles move; hips and knees hold the leg pose.

Each foot follows its events in time order and, every control step, *predicts* by simulation from the
current state what starting the next action now would give (:meth:`FootSim.predict`), and starts it at
the first step where the prediction does not land early:

* **kick** (right foot): a press whose ankle amplitude grows with the target's MIDI velocity
  (:attr:`FeetParams.kick_press`), held until the beater's onset, then released;
* **chick** (left foot, note 44): a press onto the hi-hat stop (:attr:`FeetParams.chick_press`); while
  waiting for it the pedal is up, so the chick starts from an open hi-hat;
* **closed hi-hat** stick notes: the pedal held down *gently* (:attr:`FeetParams.hihat_hold`): the
  hi-hat is closed, but the stop's force stays under the hit threshold — no chick;
* **open hi-hat** stick notes: the pedal up (the leg pose).

Between events a foot keeps its last command: the hi-hat stays as the last note left it. After a press has
struck, the kick foot rests; the hi-hat foot holds the pedal down gently if it also plays hi-hat notes (the
hi-hat stays closed), else it rests too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from robot_drummer.music.feet import FeetPart
from robot_drummer.music.kit import DRUM_INDEX, PEDAL_FOOT, PEDAL_INDEX, PEDALS
from robot_drummer.planner.cfg import PlannerCfg
from robot_drummer.sim.hits import hit_substep, new_hit_state, pedal_sensor_addresses, read_contacts
from robot_drummer.sim.names import KIT, scoped
from robot_drummer.sim.pedals import hihat_closed
from robot_drummer.sim.pedals import joint_name as pedal_joint
from robot_drummer.sim.robot import ACTUATED_JOINTS, LEG_JOINTS, rest_pose
from robot_drummer.sim.scene import actuated_joint_indices, compile_scene

KICK, CHICK = PEDAL_INDEX["kick"], PEDAL_INDEX["hihat_pedal"]
HIHAT = DRUM_INDEX["hihat"]  # the hi-hat's column of a stick chain
# The ankle of each foot in LEG_JOINTS (left leg first): the hi-hat foot is the left, the kick foot the right.
ANKLE = {pedal: LEG_JOINTS.index(f"{side}_ankle_pitch_joint") for pedal, side in PEDAL_FOOT.items()}


@dataclass(frozen=True)
class FeetParams:
    """The feet's strokes: ankle amplitudes (rad) added to the leg pose, measured on the pedals of sim/pedals.py
    (``tests/planner/test_feet.py``)."""

    # A kick at MIDI velocity 1 and at 127: the beater's peak force (its loudness) and its speed grow with it.
    kick_press: tuple[float, float] = (0.27, 0.50)
    chick_press: tuple[float, float] = (0.36, 0.55)
    # The pedal held down: the hi-hat closed, its stop pressed by less than the hit threshold.
    hihat_hold: float = 0.30
    # Harder presses tried (amplitude added) when a press would land a step late: faster, so louder.
    faster: tuple[float, ...] = (0.06, 0.12)
    horizon: int = 10  # control steps a prediction looks ahead
    max_press: int = 8  # control steps a press is held at most without its onset


def _amplitude(bounds: tuple[float, float], velocity: float) -> float:
    return float(np.interp(velocity, [1.0, 127.0], bounds))


class FootSim:
    """One full-kit scene in plain MuJoCo, stepped by control steps with the legs' PD targets; the pedals'
    hit detector (the env's rule) and the hi-hat's state."""

    def __init__(self, cfg: PlannerCfg):
        self.cfg = cfg
        m = self.model = compile_scene(
            cfg.drummer, cfg.kit, cfg.physics_dt, cfg.force_threshold, cfg.decimation, full_kit=True
        )
        self.data = mujoco.MjData(m)
        self._scratch = mujoco.MjData(m)
        rest = rest_pose(cfg.drummer, legs=True)
        arm_q, _, arm_act = actuated_joint_indices(m, ACTUATED_JOINTS)
        leg_q, _, self.leg_act = actuated_joint_indices(m, LEG_JOINTS)
        self.data.qpos[arm_q] = [rest[j] for j in ACTUATED_JOINTS]
        self.data.qpos[leg_q] = [rest[j] for j in LEG_JOINTS]
        self.data.ctrl[arm_act] = [cfg.drummer.default_pose[j] for j in ACTUATED_JOINTS]
        self.pose = np.array([cfg.drummer.leg_pose[j] for j in LEG_JOINTS])
        self.data.ctrl[self.leg_act] = self.pose
        self.found, self.force = pedal_sensor_addresses(m)
        self.hihat_qadr = m.jnt_qposadr[m.joint(scoped(KIT, pedal_joint("hihat_pedal"))).id]
        self.hits = new_hit_state(1, None, len(PEDALS), 1)

    def step(self, data: mujoco.MjData, hits, q_legs: np.ndarray):
        """One control step of ``data`` with these leg targets; returns (hit state after it, onsets [2])."""
        data.ctrl[self.leg_act] = q_legs
        for _ in range(self.cfg.decimation):
            mujoco.mj_step(self.model, data)
            touching, force = read_contacts(data.sensordata, self.found, self.force)
            hits = hit_substep(hits, touching[None], force[None], self.cfg.force_threshold, self.cfg.decimation)
        return hits, hits.hits[0, 0].copy()

    def closed(self, data: mujoco.MjData) -> bool:
        return bool(hihat_closed(data.qpos[self.hihat_qadr]))

    def predict(self, q_legs: np.ndarray, pedal: int, want: str, steps: int) -> int | None:
        """Steps from now until ``want`` happens with ``q_legs`` held from the current state: "onset" of ``pedal``,
        or the hi-hat "closed" / "open"; None if not within ``steps``."""
        mujoco.mj_copyData(self._scratch, self.model, self.data)
        hits = _copy_hits(self.hits)
        for k in range(steps):
            hits, onsets = self.step(self._scratch, hits, q_legs)
            if want == "onset" and onsets[pedal]:
                return k
            if want != "onset" and self.closed(self._scratch) == (want == "closed"):
                return k
        return None

    def advance(self, q_legs: np.ndarray) -> np.ndarray:
        """Step the performance itself; returns the pedals' onsets [2] of the step."""
        self.hits, onsets = self.step(self.data, self.hits, q_legs)
        return onsets


def _copy_hits(h):
    out = new_hit_state(1, None, h.hits.shape[-1], 1)
    out.engaged[:], out.hits[:], out.peak[:], out.onset[:] = h.engaged, h.hits, h.peak, h.onset
    out.substep = h.substep
    return out


@dataclass(order=True)
class Event:
    """What a foot must do at song step ``step``: "onset" (a kick or a chick, of MIDI ``velocity``),
    "closed" or "open" (the hi-hat's state for a stick note)."""

    step: int
    want: str = field(compare=False)
    velocity: float = field(default=100.0, compare=False)


def _strikes(chain, pedal: int) -> list[Event]:
    """A pedal's strikes of the feet's chain as "onset" events (with their MIDI velocities)."""
    on = chain.drums[:, pedal]
    return [Event(int(s), "onset", float(v)) for s, v in zip(chain.steps[on], chain.velocities[on, pedal], strict=True)]


def foot_events(feet: FeetPart, hihat_targets: np.ndarray) -> dict[str, list[Event]]:
    """Each pedal's events in time order: the kicks; the chicks and the hi-hat notes' open/closed states."""
    hihat = _strikes(feet.chain, CHICK)
    for s in np.flatnonzero(hihat_targets):
        hihat.append(Event(int(s), "open" if feet.hihat_open[s] else "closed"))
    return {"kick": _strikes(feet.chain, KICK), "hihat_pedal": sorted(hihat)}


def plan_feet(cfg: PlannerCfg, feet: FeetPart, chain, start_step: int, end_step: int) -> FeetPlan:
    """The feet's plan of a song (``chain``: its sticks' chain, whose hi-hat notes the pedal's state serves)."""
    return FootPlanner(cfg).plan(feet, chain.targets[:, HIHAT], start_step, end_step)


@dataclass
class FeetPlan:
    """The feet's plan over the episode's steps ``start_step`` … ``end_step``.

    Attributes:
        leg_targets: ``[E, 6]`` the legs' PD targets (LEG_JOINTS) of each step.
        onsets: ``[E, 2]`` bool, the pedals' onsets the planner's own simulation played (PEDALS order).
        late: events started too late to land in their step (a press with no time for it), per pedal.
    """

    start_step: int
    leg_targets: np.ndarray
    onsets: np.ndarray
    late: dict[str, int]

    def targets_at(self, song_steps: np.ndarray) -> np.ndarray:
        """``[R, 6]`` leg targets at these song steps (held before the start and after the end)."""
        i = np.clip(np.asarray(song_steps) - self.start_step, 0, len(self.leg_targets) - 1)
        return self.leg_targets[i]


class FootPlanner:
    """Plans both feet of one song (see module docstring)."""

    def __init__(self, cfg: PlannerCfg, params: FeetParams | None = None):
        self.cfg, self.params = cfg, params or FeetParams()

    def command(self, pedal: str, event: Event) -> float:
        """The ankle amplitude (above the leg pose) of the action that serves ``event``."""
        p = self.params
        if event.want == "open":
            return 0.0
        if event.want == "closed":
            return p.hihat_hold
        return _amplitude(p.kick_press if pedal == "kick" else p.chick_press, event.velocity)

    def plan(self, feet: FeetPart, hihat_targets: np.ndarray, start_step: int, end_step: int) -> FeetPlan:
        sim = FootSim(self.cfg)
        events = foot_events(feet, hihat_targets)
        state = {
            pedal: _FootState(events[pedal], self.params.max_press, self._after_press(events[pedal]))
            for pedal in PEDALS
        }
        n = end_step - start_step + 1
        targets = np.tile(sim.pose, (n, 1))
        onsets = np.zeros((n, len(PEDALS)), bool)
        for i, step in enumerate(range(start_step, end_step + 1)):
            q = sim.pose.copy()
            for pedal in PEDALS:
                q[ANKLE[pedal]] += self._decide(sim, pedal, state[pedal], step)
            targets[i] = q
            onsets[i] = sim.advance(q)
            for pedal in PEDALS:
                state[pedal].after(onsets[i, PEDAL_INDEX[pedal]], step)
        return FeetPlan(start_step, targets, onsets, {p: state[p].late for p in PEDALS})

    def _after_press(self, events: list[Event]) -> float:
        """A foot's command once a press has struck: at rest after kicks (and after chicks when the foot plays
        nothing else); held gently among hi-hat notes, so the hi-hat stays closed."""
        return 0.0 if all(e.want == "onset" for e in events) else self.params.hihat_hold

    def _decide(self, sim: FootSim, pedal: str, st: _FootState, step: int) -> float:
        """The ankle amplitude of ``pedal``'s foot in this step."""
        st.drop_past(step)
        if st.pressing is not None or step <= st.hold_until:
            # A kick or chick on its way (held until its onset), or a hi-hat note's state until its step.
            return st.amplitude
        event = st.next()
        if event is None or event.step - step > self.params.horizon:
            return st.amplitude
        amp = self.command(pedal, event)
        if event.want != "onset" and st.amplitude == amp:  # already in the asked state: hold it to its step
            st.start(event, amp, step)
            return amp
        q = sim.pose.copy()
        q[ANKLE[pedal]] += amp
        lands = sim.predict(q, PEDAL_INDEX[pedal], event.want, self.params.horizon + 2)
        if lands is None or step + lands < event.step:
            # Too early to start, or no onset from here (the beater still on the head): meanwhile the
            # foot rests (a chick then starts from an open hi-hat).
            return 0.0 if event.want == "onset" else st.amplitude
        if step + lands > event.step and event.want == "onset":
            amp, on_time = self._faster(sim, pedal, event, step, amp)
            st.late += not on_time
        elif step + lands > event.step:
            st.late += 1
        st.start(event, amp, step)
        return amp

    def _faster(self, sim: FootSim, pedal: str, event: Event, step: int, amp: float) -> tuple[float, bool]:
        """A harder press that still lands in the event's step when this step is too late for ``amp`` (and the
        last was too early): (the first of FeetParams.faster that does, True), else (``amp``, False)."""
        for extra in self.params.faster:
            q = sim.pose.copy()
            q[ANKLE[pedal]] += amp + extra
            lands = sim.predict(q, PEDAL_INDEX[pedal], "onset", self.params.horizon + 2)
            if lands is not None and step + lands == event.step:
                return amp + extra, True
        return amp, False


class _FootState:
    """One foot's progress through its events; ``after_press``: its command once a press has struck."""

    def __init__(self, events: list[Event], max_press: int, after_press: float):
        self.events, self.i = events, 0
        self.max_press, self.after_press = max_press, after_press
        self.amplitude = 0.0  # the command held now
        self.pressing: Event | None = None
        self.pressed_at = 0
        self.hold_until = -(10**9)  # the step of the hi-hat note whose state the foot holds
        self.late = 0

    def next(self) -> Event | None:
        return self.events[self.i] if self.i < len(self.events) else None

    def drop_past(self, step: int) -> None:
        while (e := self.next()) is not None and e.step < step and e is not self.pressing:
            self.i += 1

    def start(self, event: Event, amplitude: float, step: int) -> None:
        self.amplitude = amplitude
        if event.want == "onset":
            self.pressing, self.pressed_at = event, step
        else:
            self.i += 1
            self.hold_until = event.step

    def after(self, onset: bool, step: int) -> None:
        """A press ends at its onset (or after ``max_press`` steps without one)."""
        if self.pressing is None:
            return
        if onset or step - self.pressed_at >= self.max_press:
            self.pressing = None
            self.i += 1
            self.amplitude = self.after_press
