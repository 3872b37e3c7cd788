"""Song arguments as the user types them: a MIDI file, builtin:NAME, a folder or a .txt list (no MIDI library).

The command line expands and checks them with these before it reads any MIDI file.
"""

from __future__ import annotations

import re
from pathlib import Path

BUILTIN_PREFIX = "builtin:"


def is_builtin(spec: str) -> bool:
    return str(spec).startswith(BUILTIN_PREFIX)


def find_midi_files(path: str | Path) -> list[Path]:
    """``*.mid``/``*.midi`` files under a folder (recursively, sorted)."""
    path = Path(path)
    return sorted(p for p in path.rglob("*") if p.is_file() and p.suffix.lower() in (".mid", ".midi"))


def song_label(spec: str) -> str:
    """A song's short name in tables and job ids: the built-in's name or the MIDI file's stem."""
    name = spec.split(":", 1)[1] if is_builtin(spec) else Path(spec).stem
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name)


def missing_file(spec: str) -> str | None:
    """The one-line problem of a song argument that names no file (None: a built-in, or a file)."""
    return None if is_builtin(spec) or Path(spec).is_file() else f"{spec}: no such file"


def expand_song_arguments(args: list[str]) -> tuple[list[str], list[str]]:
    """Song arguments → (songs, problems): each a MIDI file, builtin:NAME, a folder or a .txt list file.

    A folder stands for its MIDI files (recursively); a ``.txt`` file lists one song argument a
    line (``#`` comments; relative paths are relative to the list file). A problem (an empty folder,
    a missing or empty list) is one line; the other arguments still count.
    """
    songs: list[str] = []
    problems: list[str] = []
    for spec in args:
        path = Path(spec)
        if is_builtin(spec):
            songs.append(spec)
        elif path.is_dir():
            found = find_midi_files(path)
            if not found:
                problems.append(f"{spec}: folder contains no .mid/.midi files")
            songs.extend(str(f) for f in found)
        elif path.suffix.lower() == ".txt":
            if not path.is_file():
                problems.append(f"{spec}: no such file")
                continue
            listed = [line.split("#", 1)[0].strip() for line in path.read_text().splitlines()]
            listed = [s if is_builtin(s) or Path(s).is_absolute() else str(path.parent / s) for s in listed if s]
            if not listed:
                problems.append(f"{spec}: the list names no song")
            songs.extend(listed)
        else:
            songs.append(spec)
    return songs, problems
