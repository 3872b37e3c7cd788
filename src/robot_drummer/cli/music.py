"""``songs`` and ``analyze``: the built-in songs, and drum-track features of MIDI files (no simulator)."""

from __future__ import annotations

import argparse
import functools
import json
from collections.abc import Callable, Sequence
from pathlib import Path

from robot_drummer.cli.common import Command, add_song_loading, fail, user_mapping
from robot_drummer.errors import UsageError


class Songs(Command):
    name = "songs"
    help = "list the built-in songs (or export them as MIDI)"

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        p.add_argument("--export", metavar="DIR", help="write the built-in songs as .mid files into DIR")

    def check(self) -> None:
        out = self.args.export
        if out and Path(out).exists() and not Path(out).is_dir():
            raise UsageError(f"{out}: exists and is not a directory", "export")

    def run(self) -> int:
        from robot_drummer.music.song import load_song
        from robot_drummer.music.songs import BUILTIN_SONGS

        if self.args.export:
            out = Path(self.args.export)
            out.mkdir(parents=True, exist_ok=True)
            for song in BUILTIN_SONGS.values():
                print(song.write(out / f"{song.name}.mid"))
            return 0
        for song in BUILTIN_SONGS.values():
            s = load_song(f"builtin:{song.name}")
            used = [d for d, n in s.chain.hits_per_drum.items() if n]
            print(
                f"{song.name:<12} {song.bpm:>5g} BPM  {song.bars} bars of {song.beats_per_bar}/4  "
                f"drums: {', '.join(used)}  — {song.description}"
            )
        return 0


def _plot_path(base: Path, name: str, many: bool) -> Path:
    return base.with_name(f"{base.stem}_{name}{base.suffix or '.png'}") if many else base


class Analyze(Command):
    name = "analyze"
    help = "drum-track features of MIDI files (the paper's Table I)"

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser, argv: Sequence[str] = ()) -> None:
        p.add_argument(
            "paths",
            nargs="+",
            metavar="PATH",
            help="MIDI files, folders (searched recursively), .txt lists (one song a line) or builtin:NAME",
        )
        p.add_argument("--json", action="store_true", help="print a JSON list instead of the table")
        add_song_loading(p, kit=False)  # both kits are reported: the paper's, and the full kit's ("full_kit")
        p.add_argument("--fps", type=float, default=50.0, help="control rate of the contact chain in Hz (default 50)")
        p.add_argument("--plot", metavar="OUT.png", help="draw the contact chain as a drum-roll PNG (one per song)")

    def check(self) -> None:
        args = self.args
        if not 0 < args.fps <= 1000:
            raise UsageError(f"must be in (0, 1000] Hz, got {args.fps:g}", "fps")
        if args.plot and Path(args.plot).suffix.lower() not in ("", ".png"):
            raise UsageError(f"{args.plot}: only PNG output is supported", "plot")
        if args.plot and not Path(args.plot).parent.is_dir():
            raise UsageError(f"{args.plot}: folder {Path(args.plot).parent} does not exist", "plot")
        self.mapping = user_mapping(args)

    def run(self) -> int:
        from robot_drummer.music.arguments import expand_song_arguments
        from robot_drummer.music.mapping import MappingError
        from robot_drummer.music.midi import MidiError
        from robot_drummer.music.song import load_song

        args = self.args
        specs, errors = expand_song_arguments(args.paths)
        for e in errors:
            fail(e)
        songs, full = [], []
        load = functools.partial(
            load_song, fps=args.fps, user_mapping=self.mapping, merge_articulations=args.merge_articulations
        )
        for spec in specs:
            try:
                songs.append(load(spec))
                full.append(_full_kit(spec, load))
            except (MidiError, MappingError) as exc:  # the other songs are still analysed
                fail(str(exc))
                errors.append(str(exc))
        reports = [s.report() | {"full_kit": f} for s, f in zip(songs, full, strict=True)]
        if args.json:
            print(json.dumps(reports, indent=2))
        elif songs:
            _print_table(songs, reports)
        if args.plot and songs:
            from robot_drummer.render.plots import plot_drumroll

            base = Path(args.plot)
            for s in songs:
                path = _plot_path(base, s.name, len(songs) > 1)
                plot_drumroll(
                    s.chain.targets, s.chain.fps, path, title=f"{s.name} — contact chain @ {s.chain.fps:g} Hz"
                )
                if not args.json:
                    print(f"drum-roll plot: {path}")
        return UsageError.exit_status if errors else 0


def _full_kit(spec: str, load: Callable) -> dict | str:
    """The song's report on the full kit (kick and hi-hat pedal for the feet; ``load``: load_song with the
    command's settings), or why it has none."""
    from robot_drummer.music.midi import MidiError

    try:
        s = load(spec, kit="full")
    except MidiError as exc:  # e.g. a part of pedals only
        return str(exc)
    assert s.feet is not None
    r = s.report()
    keys = ("drums", "entropy", "npvi", "polyphony", "hits", "contact_steps", "mapping", "dropped_notes")
    return {k: r[k] for k in keys} | {
        "hits_per_drum": s.features.hits_per_drum,
        "open_hihat": int(s.feet.hihat_open.sum()),
        "mapping_text": s.mapping.describe(),
    }


def _print_table(songs, reports) -> None:
    header = f"{'Song':<28} | #Drums | Entropy |   nPVI |    BPM | Polyphony (%) |  Hits | Duration (s)"
    print(header)
    print("-" * len(header))
    for s, r in zip(songs, reports, strict=False):
        name = s.name if len(s.name) <= 28 else s.name[:27] + "…"
        print(
            f"{name:<28} | {r['drums']:>6} | {r['entropy']:>7.2f} | {r['npvi']:>6.2f} | {r['bpm']:>6.1f} |"
            f" {r['polyphony']:>13.2f} | {r['hits']:>5} | {r['duration_s']:>12.1f}"
        )
    print()
    for s, r in zip(songs, reports, strict=False):
        d = s.details()
        dropped = ", ".join(f"{k} {v}" for k, v in r["dropped_notes"].items() if v) or "none"
        tempo = f"{r['bpm']:g} BPM"
        if r["tempo_changes"]:
            tempo += f" ({r['tempo_changes']} changes, {d['bpm_min']:g}–{d['bpm_max']:g})"
        print(f"{s.name}: {s.source}")
        print(f"  mapping ({s.mapping.source}): {s.mapping.describe()}")
        print("  hits per drum: " + ", ".join(f"{k} {v}" for k, v in d["hits_per_drum"].items() if v))
        print(
            f"  dropped notes: {dropped} · tempo {tempo} · time-signature changes {r['time_signature_changes']}"
            f" · {r['contact_steps']} contact steps @ {d['fps']:g} Hz · {d['drum_instruments']} drum track(s)"
        )
        _print_full_kit(r["full_kit"])


def _print_full_kit(f: dict | str) -> None:
    if isinstance(f, str):
        print(f"  full kit: {f}")
        return
    hits = ", ".join(f"{k} {v}" for k, v in f["hits_per_drum"].items() if v)
    print(f"  full kit (--kit full): mapping {f['mapping_text']}")
    print(
        f"    {f['drums']} drums, entropy {f['entropy']:.2f}, nPVI {f['npvi']:.2f}, stick polyphony"
        f" {f['polyphony']:.2f} %, {f['hits']} hits ({hits}), {f['open_hihat']} open hi-hat"
    )
