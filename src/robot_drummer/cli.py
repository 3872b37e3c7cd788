"""``robot-drummer`` command line: songs, analyze (and the training commands).

Errors in the user's input (bad files, impossible options) print one line on
stderr and exit with status 2; they never show a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from robot_drummer import __version__

EXIT_USAGE = 2


class UsageError(Exception):
    """A problem with the user's input: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not usage + message
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _fail(message: str) -> None:
    print(f"robot-drummer: error: {message}", file=sys.stderr)


# --------------------------------------------------------------------- songs
def cmd_songs(args: argparse.Namespace) -> int:
    from robot_drummer.music.song import load_song
    from robot_drummer.music.songs import BUILTIN_SONGS

    if args.export:
        out = Path(args.export)
        if out.exists() and not out.is_dir():
            raise UsageError(f"{out}: exists and is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        for song in BUILTIN_SONGS.values():
            path = song.write(out / f"{song.name}.mid")
            print(path)
        return 0
    for song in BUILTIN_SONGS.values():
        s = load_song(f"builtin:{song.name}")
        used = [d for d, n in s.chain.hits_per_drum.items() if n]
        print(
            f"{song.name:<12} {song.bpm:>5g} BPM  {song.bars} bars of {song.beats_per_bar}/4  "
            f"drums: {', '.join(used)}  — {song.description}"
        )
    return 0


# ------------------------------------------------------------------- analyze
def _expand_paths(paths: list[str]) -> tuple[list[str], list[str]]:
    """Song arguments → (songs to analyse, error lines)."""
    from robot_drummer.music.song import find_midi_files, is_builtin

    songs, errors = [], []
    for p in paths:
        if is_builtin(p):
            songs.append(p)
        elif Path(p).is_dir():
            found = find_midi_files(p)
            if not found:
                errors.append(f"{p}: folder contains no .mid/.midi files")
            songs.extend(str(f) for f in found)
        else:
            songs.append(p)
    return songs, errors


def _plot_path(base: Path, name: str, many: bool) -> Path:
    return base.with_name(f"{base.stem}_{name}{base.suffix or '.png'}") if many else base


def _load_user_mapping(path: str | None) -> dict[int, str] | None:
    if path is None:
        return None
    from robot_drummer.music.mapping import load_mapping_file

    try:
        return load_mapping_file(path)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def cmd_analyze(args: argparse.Namespace) -> int:
    from robot_drummer.music.midi import MidiError
    from robot_drummer.music.song import load_song

    if args.fps <= 0:
        raise UsageError(f"--fps must be positive, got {args.fps:g}")
    if args.plot and Path(args.plot).suffix.lower() not in ("", ".png"):
        raise UsageError(f"--plot {args.plot}: only PNG output is supported")
    user_mapping = _load_user_mapping(args.mapping)
    specs, errors = _expand_paths(args.paths)
    for e in errors:
        _fail(e)
    songs = []
    for spec in specs:
        try:
            songs.append(load_song(spec, fps=args.fps, user_mapping=user_mapping, merge_articulations=args.merge_articulations))
        except MidiError as exc:
            _fail(str(exc))
            errors.append(str(exc))
    reports = [s.report() for s in songs]
    if args.json:
        print(json.dumps(reports, indent=2))
    elif songs:
        _print_table(songs, reports)
    if args.plot and songs:
        from robot_drummer.render.plots import plot_drumroll

        base = Path(args.plot)
        if not base.parent.is_dir():
            raise UsageError(f"--plot {args.plot}: folder {base.parent} does not exist")
        for s in songs:
            path = _plot_path(base, s.name, len(songs) > 1)
            plot_drumroll(s.chain.targets, s.chain.fps, path, title=f"{s.name} — contact chain @ {s.chain.fps:g} Hz")
            if not args.json:
                print(f"drum-roll plot: {path}")
    return EXIT_USAGE if errors else 0


def _print_table(songs, reports) -> None:
    header = f"{'Song':<28} | #Drums | Entropy |   nPVI |    BPM | Polyphony (%) |  Hits | Duration (s)"
    print(header)
    print("-" * len(header))
    for s, r in zip(songs, reports):
        name = s.name if len(s.name) <= 28 else s.name[:27] + "…"
        print(
            f"{name:<28} | {r['drums']:>6} | {r['entropy']:>7.2f} | {r['npvi']:>6.2f} | {r['bpm']:>6.1f} |"
            f" {r['polyphony']:>13.2f} | {r['hits']:>5} | {r['duration_s']:>12.1f}"
        )
    print()
    for s, r in zip(songs, reports):
        d = s.details()
        dropped = ", ".join(f"{k} {v}" for k, v in r["dropped_notes"].items() if v) or "none"
        tempo = f"{r['bpm']:g} BPM"
        if r["tempo_changes"]:
            tempo += f" ({r['tempo_changes']} changes, {d['bpm_min']:g}–{d['bpm_max']:g})"
        print(f"{s.name}: {s.source}")
        print(f"  mapping ({s.mapping.source}): {s.mapping.describe()}")
        print(f"  hits per drum: " + ", ".join(f"{k} {v}" for k, v in d["hits_per_drum"].items() if v))
        print(
            f"  dropped notes: {dropped} · tempo {tempo} · time-signature changes {r['time_signature_changes']}"
            f" · {r['contact_steps']} contact steps @ {d['fps']:g} Hz · {d['drum_instruments']} drum track(s)"
        )


# ---------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="robot-drummer", description="A simulated humanoid learns to play drum tracks from MIDI.")
    p.add_argument("--version", action="version", version=f"robot-drummer {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("songs", help="list the built-in songs (or export them as MIDI)")
    s.add_argument("--export", metavar="DIR", help="write the built-in songs as .mid files into DIR")
    s.set_defaults(func=cmd_songs)

    a = sub.add_parser("analyze", help="drum-track features of MIDI files (the paper's Table I)")
    a.add_argument("paths", nargs="+", metavar="PATH", help="MIDI files, folders (searched recursively) or builtin:NAME")
    a.add_argument("--json", action="store_true", help="print a JSON list instead of the table")
    a.add_argument("--mapping", metavar="F", help="TOML file overriding the note → drum mapping")
    a.add_argument("--merge-articulations", action="store_true", help="keep every articulation of a drum (default: the most frequent only)")
    a.add_argument("--fps", type=float, default=50.0, help="control rate of the contact chain in Hz (default 50)")
    a.add_argument("--plot", metavar="OUT.png", help="draw the contact chain as a drum-roll PNG (one per song)")
    a.set_defaults(func=cmd_analyze)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage errors, --help, --version
        return int(exc.code or 0)
    try:
        return int(args.func(args) or 0)
    except UsageError as exc:
        _fail(str(exc))
        return EXIT_USAGE
    except KeyboardInterrupt:
        _fail("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
