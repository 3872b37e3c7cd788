"""The Groove MIDI Dataset's file list: ``info.csv`` read and filtered (no MIDI is opened here).

The dataset (Gillick et al., 2019; CC BY 4.0) ships ``info.csv`` beside its
``drummerN/sessionM/*.mid`` files, with each performance's style, BPM, kind
(``beat`` or ``fill``), duration and split (train / validation / test).
"""

from __future__ import annotations

import csv
import random
from dataclasses import dataclass
from pathlib import Path

INFO = "info.csv"
COLUMNS = ("style", "bpm", "beat_type", "midi_filename", "duration", "split")


class GmdError(ValueError):
    """A folder that is not the Groove MIDI Dataset (no readable info.csv)."""


@dataclass(frozen=True)
class GmdFile:
    path: Path  # the MIDI file
    style: str  # "rock", "funk", "jazz", … (info.csv's style up to its first "/")
    bpm: int
    kind: str  # "beat" or "fill"
    duration_s: float
    split: str

    @property
    def name(self) -> str:
        return self.path.stem


def read_info(root: str | Path) -> list[GmdFile]:
    """Every performance listed in ``root/info.csv``, in its order. Raises GmdError."""
    root = Path(root)
    try:
        with open(root / INFO, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise GmdError(f"{root}: no Groove MIDI Dataset here ({INFO}: {exc.strerror})") from None
    if not rows or any(c not in rows[0] for c in COLUMNS):
        raise GmdError(f"{root / INFO}: not the Groove MIDI Dataset's info.csv (needs columns {', '.join(COLUMNS)})")
    return [
        GmdFile(
            path=root / r["midi_filename"].strip(),
            style=r["style"].strip().split("/")[0],
            bpm=int(float(r["bpm"])),
            kind=r["beat_type"].strip(),
            duration_s=float(r["duration"]),
            split=r["split"].strip(),
        )
        for r in rows
    ]


def select(
    files: list[GmdFile],
    split: str,
    kind: str = "beat",
    min_seconds: float = 0.0,
    max_seconds: float = float("inf"),
    max_files: int | None = None,
    seed: int = 0,
) -> list[GmdFile]:
    """The files of one split and kind within a duration range whose MIDI exists; with ``max_files``,
    that many picked by a shuffle seeded by ``seed`` (else in info.csv's order)."""
    picked = [
        f
        for f in files
        if f.split == split and f.kind == kind and min_seconds <= f.duration_s <= max_seconds and f.path.is_file()
    ]
    if max_files is not None:
        random.Random(seed).shuffle(picked)
        picked = picked[:max_files]
    return picked


def bpm_bucket(bpm: int) -> str:
    """A tempo bucket of the benchmark tables: slow (< 90), mid (90–129), fast (≥ 130)."""
    return "slow <90" if bpm < 90 else "mid 90-129" if bpm < 130 else "fast >=130"
