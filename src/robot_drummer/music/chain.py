"""The Rhythmic Contact Chain (paper, Sec. "Rhythmic Contact Chain").

A chain is the sequence of contact steps C_i = (D_i, t_i, V_i, S_i) at the
control rate ``fps`` (50 Hz by default):

* D_i — the set of kit drums to strike in control step ``step[i]`` (the six stick drums; a chain
  of the feet, ``drum_names=PEDALS``, has the pedals);
* t_i — its time, ``step[i] / fps`` seconds;
* V_i — per-drum MIDI velocity (0 where the drum is not in D_i);
* S_i — allowed sticks ``(left, right)``; both False means "either stick".

Quantization rule: an onset at time ``t`` goes to control step
``floor(t * fps + 0.5)`` (nearest step, halves round up). Onsets of one drum
that fall into the same step merge into one strike whose velocity is the
maximum of theirs; different drums in one step form a polyphonic step.

The dense view ``targets[T, 6]`` / ``velocities[T, 6]`` is what the simulator
reads; ``T`` covers the whole song (at least up to the last contact step).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robot_drummer.music.kit import DRUMS

CHAIN_FORMAT_VERSION = 1


@dataclass(frozen=True)
class ContactStep:
    """One contact step C_i of the chain."""

    index: int
    step: int
    time: float
    drums: tuple[str, ...]
    velocities: dict[str, int]
    sticks: tuple[str, ...]  # () = either stick


def quantize(times_s: np.ndarray, fps: float) -> np.ndarray:
    """Nearest control step of each time (halves round up)."""
    return np.floor(np.asarray(times_s, dtype=np.float64) * fps + 0.5).astype(np.int64)


class ContactChain:
    """Contact steps of a song at a fixed control rate.

    Arrays (N = number of contact steps):
        steps: ``[N]`` int, strictly increasing control-step indices.
        drums: ``[N, 6]`` bool, D_i as a mask in kit order.
        velocities: ``[N, 6]`` int, MIDI velocity per drum (0 off-target).
        sticks: ``[N, 2]`` bool, allowed sticks (left, right); all False = either.
    """

    def __init__(
        self,
        steps: np.ndarray,
        drums: np.ndarray,
        velocities: np.ndarray | None = None,
        sticks: np.ndarray | None = None,
        fps: float = 50.0,
        num_steps: int | None = None,
        name: str = "",
        onset_times: np.ndarray | None = None,
        drum_names: tuple[str, ...] = DRUMS,
    ):
        self.drum_names = tuple(drum_names)
        width = len(self.drum_names)
        steps = np.asarray(steps, dtype=np.int64).reshape(-1)
        drums = np.asarray(drums, dtype=bool).reshape(-1, width)
        n = steps.shape[0]
        if drums.shape[0] != n:
            raise ValueError(f"drums has {drums.shape[0]} rows for {n} steps")
        if velocities is None:
            velocities = np.where(drums, 100, 0)
        velocities = np.asarray(velocities, dtype=np.int64).reshape(-1, width)
        if sticks is None:
            sticks = np.zeros((n, 2), dtype=bool)
        sticks = np.asarray(sticks, dtype=bool).reshape(-1, 2)
        if velocities.shape[0] != n or sticks.shape[0] != n:
            raise ValueError("velocities/sticks must have one row per contact step")
        if n and (np.any(np.diff(steps) <= 0) or steps[0] < 0):
            raise ValueError("contact steps must be non-negative and strictly increasing")
        if n and not np.all(drums.any(axis=1)):
            raise ValueError("every contact step must strike at least one drum")
        if fps <= 0:
            raise ValueError("fps must be positive")
        last = int(steps[-1]) + 1 if n else 0
        self.steps = steps
        self.drums = drums
        self.velocities = np.where(drums, velocities, 0)
        self.sticks = sticks
        self.fps = float(fps)
        self.num_steps = max(int(num_steps or 0), last)
        self.name = name
        # The MIDI onset (s) behind each target (earliest of the notes merged into it): timing
        # errors are measured against these, not the quantized steps. Unknown: the step's time.
        quantized = np.where(drums, (steps / self.fps)[:, None], np.nan)
        if onset_times is None:
            onset_times = quantized
        onset_times = np.asarray(onset_times, dtype=np.float64).reshape(-1, width)
        if onset_times.shape[0] != n:
            raise ValueError("onset_times must have one row per contact step")
        self.onset_times = np.where(drums, np.where(np.isnan(onset_times), quantized, onset_times), np.nan)

    # ------------------------------------------------------------------ build
    @classmethod
    def from_hits(
        cls,
        times_s: np.ndarray,
        drum_ids: np.ndarray,
        velocities: np.ndarray | None = None,
        fps: float = 50.0,
        duration_s: float | None = None,
        name: str = "",
        drum_names: tuple[str, ...] = DRUMS,
    ) -> ContactChain:
        """Build a chain from individual drum onsets (times in s, indices into ``drum_names``)."""
        width = len(drum_names)
        times_s = np.asarray(times_s, dtype=np.float64).reshape(-1)
        drum_ids = np.asarray(drum_ids, dtype=np.int64).reshape(-1)
        if velocities is None:
            velocities = np.full(times_s.shape, 100)
        velocities = np.asarray(velocities, dtype=np.int64).reshape(-1)
        if not (times_s.shape == drum_ids.shape == velocities.shape):
            raise ValueError("times, drums and velocities must have the same length")
        if np.any(drum_ids < 0) or np.any(drum_ids >= width):
            raise ValueError("drum index out of range")
        q = np.maximum(quantize(times_s, fps), 0)
        uniq, inverse = np.unique(q, return_inverse=True)
        drums = np.zeros((uniq.shape[0], width), dtype=bool)
        vel = np.zeros((uniq.shape[0], width), dtype=np.int64)
        drums[inverse, drum_ids] = True
        np.maximum.at(vel, (inverse, drum_ids), velocities)
        onsets = np.full((uniq.shape[0], width), np.inf)
        np.minimum.at(onsets, (inverse, drum_ids), times_s)
        # The tolerance keeps tick rounding in MIDI files from adding a step.
        num_steps = int(np.ceil(duration_s * fps - 1e-6)) if duration_s is not None else None
        return cls(
            uniq,
            drums,
            vel,
            fps=fps,
            num_steps=num_steps,
            name=name,
            onset_times=np.where(drums, onsets, np.nan),
            drum_names=tuple(drum_names),
        )

    # ------------------------------------------------------------------ views
    def with_num_steps(self, num_steps: int) -> ContactChain:
        """The same chain over ``num_steps`` control steps (at least its last contact step + 1)."""
        return ContactChain(
            self.steps,
            self.drums,
            self.velocities,
            self.sticks,
            fps=self.fps,
            num_steps=num_steps,
            name=self.name,
            onset_times=self.onset_times,
            drum_names=self.drum_names,
        )

    def __len__(self) -> int:
        return int(self.steps.shape[0])

    def __getitem__(self, i: int) -> ContactStep:
        i = int(i)
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(i)
        names = tuple(self.drum_names[d] for d in np.flatnonzero(self.drums[i]))
        sticks = tuple(s for s, ok in zip(("left", "right"), self.sticks[i], strict=False) if ok)
        return ContactStep(
            index=i,
            step=int(self.steps[i]),
            time=float(self.steps[i] / self.fps),
            drums=names,
            velocities={n: int(self.velocities[i, self.drum_names.index(n)]) for n in names},
            sticks=sticks,
        )

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    @property
    def times(self) -> np.ndarray:
        """t_i in seconds, ``[N]``."""
        return self.steps / self.fps

    @property
    def duration_s(self) -> float:
        return self.num_steps / self.fps

    @property
    def targets(self) -> np.ndarray:
        """Dense ``[T, 6]`` float32 0/1 target matrix over all control steps."""
        out = np.zeros((self.num_steps, self.width), dtype=np.float32)
        out[self.steps] = self.drums
        return out

    @property
    def dense_onset_times(self) -> np.ndarray:
        """Dense ``[T, 6]`` MIDI onset times (s) of the targets (NaN where nothing is struck)."""
        out = np.full((self.num_steps, self.width), np.nan)
        out[self.steps] = self.onset_times
        return out

    @property
    def dense_velocities(self) -> np.ndarray:
        """Dense ``[T, 6]`` float32 MIDI velocities (0 where nothing is struck)."""
        out = np.zeros((self.num_steps, self.width), dtype=np.float32)
        out[self.steps] = self.velocities
        return out

    @property
    def hits_per_drum(self) -> dict[str, int]:
        counts = self.drums.sum(axis=0)
        return {d: int(c) for d, c in zip(self.drum_names, counts, strict=False)}

    @property
    def width(self) -> int:
        """Columns of the dense views: the number of drums the chain is over."""
        return len(self.drum_names)

    @property
    def num_hits(self) -> int:
        return int(self.drums.sum())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ContactChain):
            return NotImplemented
        return self.same_targets(other) and np.array_equal(self.onset_times, other.onset_times, equal_nan=True)

    def same_targets(self, other: ContactChain) -> bool:
        """The same contact targets (steps, drums, velocities, sticks, rate), whatever the MIDI onsets
        behind them (chains saved before onset times were kept have on-grid ones)."""
        return (
            self.fps == other.fps
            and self.drum_names == other.drum_names
            and self.num_steps == other.num_steps
            and np.array_equal(self.steps, other.steps)
            and np.array_equal(self.drums, other.drums)
            and np.array_equal(self.velocities, other.velocities)
            and np.array_equal(self.sticks, other.sticks)
        )

    def __repr__(self) -> str:
        return (
            f"ContactChain({self.name!r}, {len(self)} contact steps, {self.num_hits} hits,"
            f" {self.num_steps} steps @ {self.fps:g} Hz)"
        )

    # ------------------------------------------------------------- save/load
    def save(self, path: str | Path) -> Path:
        """Write the chain as ``.npz`` (or ``.json`` by suffix), atomically."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        if path.suffix == ".json":
            tmp.write_text(json.dumps(self.to_dict(), indent=1))
        else:
            with open(tmp, "wb") as fh:
                np.savez(
                    fh,
                    version=CHAIN_FORMAT_VERSION,
                    steps=self.steps,
                    drums=self.drums,
                    velocities=self.velocities,
                    sticks=self.sticks,
                    onset_times=self.onset_times,
                    fps=self.fps,
                    num_steps=self.num_steps,
                    name=np.array(self.name),
                    drum_names=np.array(self.drum_names),
                )
        tmp.replace(path)
        return path

    def to_dict(self) -> dict:
        return {
            "version": CHAIN_FORMAT_VERSION,
            "name": self.name,
            "fps": self.fps,
            "num_steps": self.num_steps,
            "drum_names": list(self.drum_names),
            "steps": self.steps.tolist(),
            "drums": self.drums.astype(int).tolist(),
            "velocities": self.velocities.tolist(),
            "sticks": self.sticks.astype(int).tolist(),
            # JSON has no NaN: cells without a target are null
            "onset_times": [[None if np.isnan(v) else float(v) for v in row] for row in self.onset_times],
        }

    @classmethod
    def from_dict(cls, d: dict, drum_names: tuple[str, ...] = DRUMS) -> ContactChain:
        """The inverse of :meth:`to_dict`; the chain must be over ``drum_names`` (ValueError otherwise)."""
        if tuple(d.get("drum_names", DRUMS)) != tuple(drum_names):
            raise ValueError("chain was saved with a different kit")
        n, width = len(d["steps"]), len(drum_names)
        return cls(
            np.array(d["steps"], dtype=np.int64),
            np.array(d["drums"], dtype=bool).reshape(n, width),
            np.array(d["velocities"], dtype=np.int64).reshape(n, width),
            np.array(d["sticks"], dtype=bool).reshape(n, 2),
            fps=float(d["fps"]),
            num_steps=int(d["num_steps"]),
            name=str(d.get("name", "")),
            # absent in chains saved before onset times were kept: the steps' times stand in
            onset_times=(
                np.array(d["onset_times"], dtype=np.float64).reshape(n, width) if "onset_times" in d else None
            ),
            drum_names=tuple(drum_names),
        )

    @classmethod
    def load(cls, path: str | Path, drum_names: tuple[str, ...] = DRUMS) -> ContactChain:
        path = Path(path)
        if path.suffix == ".json":
            return cls.from_dict(json.loads(path.read_text()), drum_names)
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        return cls.from_dict(
            {
                "name": str(d["name"]),
                "fps": float(d["fps"]),
                "num_steps": int(d["num_steps"]),
                "drum_names": [str(x) for x in d["drum_names"]],
                "steps": d["steps"],
                "drums": d["drums"],
                "velocities": d["velocities"],
                "sticks": d["sticks"],
                **({"onset_times": d["onset_times"]} if "onset_times" in d else {}),
            },
            drum_names,
        )
