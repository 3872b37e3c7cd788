"""The headline results: one table at the top of BENCHMARKS.md, the same in README.md, made from the sections.

    python bench/headline.py           # rewrite the block between the markers in BENCHMARKS.md and README.md
    python bench/headline.py --check   # exit 1 when either file's block is not what this script makes

No results file of ``bench/`` is committed (``bench/results/`` is git-ignored: the JSON the scripts write stays
on the machine that ran them), so every number here is read from the table (or the sentence) of the
BENCHMARKS.md section its row names; each row below says which table and column. A number is never typed
into this script: a means or a range is computed from the section's own column and said to be one. A section,
table, column or row that is missing is an error naming it, so that a renamed section or a re-measured table
cannot leave a stale headline behind. Only the standard library is imported (no simulator).

The one thing quoted from elsewhere is the paper (Shahid, Braghin, Roveda: *Robot Drummer*), by table or
section, in the "the paper" column: its songs are not distributed, so no row is a like-for-like comparison.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "BENCHMARKS.md"
README = ROOT / "README.md"
START = "<!-- headline:start -->"
END = "<!-- headline:end -->"


class DocError(Exception):
    """A section, table, column or row the headline reads is not where this script looks for it."""


# --- reading BENCHMARKS.md ------------------------------------------------------------------------------


def section_titles(doc: str) -> list[str]:
    """Every ``## `` heading of the document, in order (the text after the hashes)."""
    return [line[3:].strip() for line in doc.splitlines() if line.startswith("## ")]


def find_section(titles: list[str], cited: str) -> str | None:
    """The heading a citation names: the one equal to it, else the only one it is a prefix of (else None)."""
    if cited in titles:
        return cited
    matches = [t for t in titles if t.startswith(cited)]
    return matches[0] if len(matches) == 1 else None


def section(doc: str, title: str) -> str:
    """The body of the section whose heading is ``title`` or starts with it (exactly one must)."""
    found = find_section(section_titles(doc), title)
    if found is None:
        raise DocError(f'BENCHMARKS.md has no single section titled "{title}…"')
    body = doc.split(f"\n## {found}\n", 1)[1]
    return body.split("\n## ", 1)[0]


@dataclass
class Table:
    header: list[str]
    rows: list[list[str]]
    where: str  # for error messages: the section and the text the table follows

    def col(self, name: str, nth: int = 0) -> int:
        """Index of the ``nth`` column headed ``name`` (some tables repeat a heading, e.g. "with PPO")."""
        hits = [i for i, h in enumerate(self.header) if h == name]
        if len(hits) <= nth:
            raise DocError(f'{self.where}: no column "{name}" (columns: {", ".join(self.header)})')
        return hits[nth]

    def row(self, name: str) -> list[str]:
        """The row whose first cell is ``name`` (bold marks ignored)."""
        for r in self.rows:
            if plain(r[0]) == name:
                return r
        raise DocError(f'{self.where}: no row "{name}"')

    def variant(self, name: str) -> list[str]:
        """The row of a grid's variant ``name``: its first cell ends in "(name)"."""
        for r in self.rows:
            if plain(r[0]).endswith(f"({name})"):
                return r
        raise DocError(f'{self.where}: no row of variant "{name}"')

    def cell(self, row: str, column: str, nth: int = 0) -> str:
        return plain(self.row(row)[self.col(column, nth)])

    def values(self, column: str, keep: Callable[[str], bool] = lambda _: True) -> list[float]:
        """The column as numbers over every row but a **mean** row, where ``keep`` (of the first cell) holds."""
        i = self.col(column)
        return [num(r[i]) for r in self.rows if plain(r[0]) != "mean" and keep(plain(r[0]))]


def table(body: str, title: str, after: str | None = None) -> Table:
    """The first markdown table of section ``title`` after the first line that starts with ``after``."""
    lines = body.splitlines()
    start = 0
    if after is not None:
        hits = [i for i, line in enumerate(lines) if line.startswith(after)]
        if not hits:
            raise DocError(f'"{title}": no paragraph starting "{after}"')
        start = hits[0]
    where = f'"{title}"' + (f', the table after "{after}"' if after else ", its first table")
    for i in range(start, len(lines) - 1):
        if lines[i].startswith("|") and set(lines[i + 1].replace("|", "").strip()) <= set("-: "):
            header = cells(lines[i])
            rows = []
            for line in lines[i + 2 :]:
                if not line.startswith("|"):
                    break
                rows.append(cells(line))
            return Table(header, rows, where)
    raise DocError(f"{where}: no table")


def cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def plain(cell: str) -> str:
    return cell.replace("**", "").replace("`", "").strip()


def num(cell: str) -> float:
    """A cell's number: its first token, with the typographic minus and thousands separators undone."""
    token = plain(cell).split()[0].replace("−", "-").replace(",", "")
    try:
        return float(token)
    except ValueError:
        raise DocError(f'"{cell}" is not a number') from None


def sentence(body: str, title: str, pattern: str) -> re.Match[str]:
    """The first match of ``pattern`` in section ``title`` (line breaks read as spaces)."""
    m = re.search(pattern, " ".join(body.split()))
    if m is None:
        raise DocError(f'"{title}": no text matching {pattern!r}')
    return m


def f3(x: float) -> str:
    return f"{x:.3f}"


def span(xs: list[float]) -> str:
    return f"{f3(min(xs))}–{f3(max(xs))}"


def first(cell: str) -> str:
    """A cell's first token as written (``0.935 ± 0.021`` → ``0.935``)."""
    return plain(cell).split()[0]


# --- the rows -------------------------------------------------------------------------------------------

REAL_FILE = ("gmd_", "slakh_")  # the four files of ../shared/midi; the other rows are built-in songs

# Quoted from the paper (its table or section named), not measured here.
PAPER_SPECIALISTS = "Table I: PPO specialists 0.878–0.985 on 8 rock and metal songs (not distributed)"
PAPER_KIT = "six drums played by the sticks, no kick; one intensity"
PAPER_GENERALIST = 'a six-song PPO policy is "substantially worse on each song than specialist policies"'
PAPER_DECOMPOSITION = (
    "similar F1 (0.86–0.99) in 2–3 h instead of 8–9 h (ratio 0.22–0.38) on six songs of several minutes"
)
PAPER_TIME = "2–3 h per song on an RTX 4090 with 8,192 envs (8–9 h without temporal decomposition)"


@dataclass
class Row:
    what: str
    result: str
    paper: str
    section: str  # the title (or its unique prefix) of the section the numbers come from
    how: str  # which of its tables, columns or rows


def ablation_scale(body: str, title: str) -> tuple[str, str]:
    """(ours, the paper's) scale of the ablation grids from their section's first paragraph: "N seeds, X M
    env-steps per job" and "N seeds, X M env-steps"."""
    scale = sentence(body, title, r"([\d.]+) M env-steps per job \(the paper: [^)]*?([\d.]+) M")
    seeds = sentence(body, title, r"seeds ([\d ,and]+) \(the paper: (\d+)\)")
    n_seeds = len(re.findall(r"\d+", seeds.group(1)))
    ours = f"{n_seeds} seeds, {scale.group(1)} M env-steps per job"
    return ours, f"{seeds.group(2)} seeds, {scale.group(2)} M env-steps"


def ablation_row(
    body: str,
    title: str,
    study: str,
    after: str,
    names: dict[str, str],
    ours: str,
    paper: str,
    first_beat: Callable[[list[str]], str],
) -> Row:
    """A Table II ablation's row: its table's "ours: mean" and "paper: range over 6 songs" per variant (``names``:
    the spec's variant → how the row says it), and ``first_beat`` of the first beat's cells."""
    t = table(body, title, after=after)
    picked = {v: t.variant(v) for v in names}
    mean, theirs = t.col("ours: mean"), t.col("paper: range over 6 songs")
    return Row(
        f"The paper's {study} ablation (Table II), pure PPO at CPU scale: {len(t.header) - 4} GMD validation beats, "
        + ours,
        "F1 mean over the beats: "
        + ", ".join(f"{names[v]} {plain(r[mean])}" for v, r in picked.items())
        + f"; {t.header[1]} {first_beat([first(r[1]) for r in picked.values()])}",
        "Table II: "
        + ", ".join(f"{names[v]} {plain(r[theirs])}" for v, r in picked.items())
        + f" over six songs, {paper}",
        title,
        f'the {study} table\'s columns "ours: mean" and "paper: range over 6 songs"',
    )


def rows(doc: str) -> list[Row]:
    out: list[Row] = []

    def sec(title: str) -> tuple[str, str]:
        return title, section(doc, title)

    # The full kit: "The built-ins and the shared files" table, columns "F1 paper kit" and "F1 full kit";
    # the GMD validation table's **mean** row of the same columns, "F1 full kit" per file for the count.
    title, body = sec("The full kit")
    songs = table(body, title, after="**The built-ins and the shared files**")
    paper_kit = songs.values("F1 paper kit")
    real = songs.values("F1 paper kit", keep=lambda s: s.startswith(REAL_FILE))
    full_kit = songs.values("F1 full kit")
    out.append(
        Row(
            f"The planner drummer (no training) on {len(paper_kit)} songs: the built-ins and the "
            f"{len(real)} real files of `../shared/midi`",
            f"F1 mean {f3(statistics.mean(paper_kit))} ({span(paper_kit)}); the real files "
            f"{f3(statistics.mean(real))}; on the full kit (feet on kick and hi-hat pedal) "
            f"{f3(statistics.mean(full_kit))}",
            f"{PAPER_SPECIALISTS}; {PAPER_KIT}",
            title,
            "means of the songs table's F1 columns",
        )
    )
    val = table(body, title, after="**GMD validation beats**")
    full_val = val.values("F1 full kit")
    out.append(
        Row(
            f"The planner drummer on the {len(full_val)} held-out Groove MIDI validation beats",
            f"F1 {val.cell('mean', 'F1 paper kit')} (paper kit), {val.cell('mean', 'F1 full kit')} "
            f"(full kit; {sum(x >= 0.9 for x in full_val)} of {len(full_val)} beats ≥ 0.90)",
            PAPER_KIT,
            title,
            "the GMD validation table's mean row",
        )
    )

    # Planner dynamics: the held-out table's **mean** row, columns "MAE", "MAE blind", "r", "r blind".
    title, body = sec("Planner dynamics")
    dyn = table(body, title, after="**Held out: GMD validation beats.**")
    out.append(
        Row(
            f"Dynamics (MIDI velocity from impact force) on the same {len(dyn.values('MAE'))} beats",
            f"velocity error {dyn.cell('mean', 'MAE')} MIDI units (velocity-blind planner "
            f"{dyn.cell('mean', 'MAE blind')}), Pearson r {dyn.cell('mean', 'r')} ({dyn.cell('mean', 'r blind')})",
            "one intensity: velocity is not modelled",
            title,
            "the validation table's mean row",
        )
    )

    # Generalist drummer: the validation table's **mean** row.
    title, body = sec("Generalist drummer")
    gen = table(body, title, after="**On the 12 GMD validation beats**")
    kept = sentence(body, title, r"train-split beats of [^,]+, (\d+) of them kept").group(1)
    out.append(
        Row(
            f"The generalist: one network behaviour-cloned from the planner on {kept} GMD train beats, "
            "playing beats it never saw",
            f"F1 {gen.cell('mean', 'generalist F1')}, onset F1 {gen.cell('mean', 'generalist onset F1')} "
            f"on the {len(gen.values('generalist F1'))} validation beats, {gen.cell('mean', 'generalist (s)')} s "
            f"per beat from MIDI file to score (the planner: {val.cell('mean', 'F1 paper kit')})",
            PAPER_GENERALIST,
            title,
            "the validation table's mean row",
        )
    )

    # Pure PPO: the 10-minute table, column "F1 of the last iteration"; the paper's time from the section.
    title, body = sec("Pure PPO on Groove MIDI train beats")
    ppo = table(body, title)
    last = [plain(r[ppo.col("F1 of the last iteration")]) for r in ppo.rows]
    minutes = sentence(body, title, r"for (\d+) minutes of `train` wall clock").group(1)
    out.append(
        Row(
            f"Pure PPO (the paper's method, no planner) on {len(last)} short GMD train beats, "
            f"{minutes} min of CPU training each",
            f"F1 of the last iteration {', '.join(last)}",
            PAPER_TIME,
            title,
            "the 10-minute table",
        )
    )

    # The paper's two Table II ablations, and the scale of every grid from the section's first paragraph.
    title, body = sec("The paper's ablations at CPU scale")
    ours, paper = ablation_scale(body, title)
    names = {"correct-only": "correct strikes only", "correct-wrong": "+ wrong", "full": "+ missed (full)"}
    out.append(
        ablation_row(body, title, "reward", "**Reward ablation (Table II, top)", names, ours, paper,
                     lambda xs: f"{min(xs)}–{max(xs)} with each")
    )  # fmt: skip
    names = {"none": "proprioception only", "phase": "+ phase", "goals": "+ contact goals"}
    out.append(
        ablation_row(body, title, "observation", "**Observation ablation (Table II, bottom)", names, ours, paper,
                     " / ".join)
    )  # fmt: skip

    # The multi-song study: each beat's specialist against the one policy of all beats ("its F1").
    multi = table(body, title, after="**The multi-song study")
    spec_f1 = [first(r[multi.col("specialist")]) for r in multi.rows]
    multi_f1 = [first(r[multi.col("its F1")]) for r in multi.rows]
    out.append(
        Row(
            f"The paper's multi-song policy against specialists, pure PPO at CPU scale: {len(multi.rows)} GMD "
            f"validation beats, {ours}",
            f"F1 per beat: specialists {' / '.join(spec_f1)}, one policy of all {len(multi.rows)} beats "
            + " / ".join(multi_f1),
            "one policy of six songs plays each substantially worse than its specialist (a figure, no table)",
            title,
            'the multi-song table\'s columns "specialist" and "its F1"',
        )
    )

    # The decomposition study: F1 with and without segments, and the wall clock at the highest target both reached.
    dec = table(body, title, after="**The decomposition study")
    dec_f1 = {v: dec.variant(v) for v in ("whole-song", "segments")}
    mean = dec.col("ours: mean")
    ttf = table(body, title, after="**Wall clock to a target F1**")
    timed = [r for r in ttf.rows if plain(r[ttf.col("ratio")]) != "—"]
    top = max(timed, key=lambda r: num(r[ttf.col("target F1")]))
    out.append(
        Row(
            f"The paper's temporal decomposition, pure PPO at CPU scale: {len(dec.header) - 4} GMD validation "
            f"beats, {ours}",
            f"F1 mean over the beats: whole-song episodes {plain(dec_f1['whole-song'][mean])}, 4-s segments "
            f"{plain(dec_f1['segments'][mean])}; to F1 {plain(top[ttf.col('target F1')])} on {plain(top[0])}: "
            f"{first(top[ttf.col('w/ decomposition (s)')])} s with segments, "
            f"{first(top[ttf.col('w/o decomposition (s)')])} s without (ratio {plain(top[ttf.col('ratio')])})",
            PAPER_DECOMPOSITION,
            title,
            "the decomposition table's column \"ours: mean\" and the wall-clock table's row of the highest "
            "target F1 both reached",
        )
    )

    # Time to F1: the first row of each backend whose "F1" is 1.000, its "wall s".
    title, body = sec("Time to F1 on both training backends")
    ttf = table(body, title)
    perfect = {}
    for r in ttf.rows:
        backend = plain(r[ttf.col("backend")])
        if backend not in perfect and num(r[ttf.col("F1")]) >= 1.0:
            perfect[backend] = plain(r[ttf.col("wall s")])
    if set(perfect) != {"native", "mjlab"}:
        raise DocError(f'"{title}": a backend without a row at F1 1.000 ({", ".join(perfect)})')
    envs = sentence(body, title, r"--num-envs (\d+)").group(1)
    out.append(
        Row(
            f"`make demo`'s training: pure PPO on `builtin:rock-beat`, {envs} envs, CPU",
            f"F1 1.000 after {perfect['native']} s (native backend), {perfect['mjlab']} s (mjlab)",
            "—",
            title,
            "the first row at F1 1.000 per backend",
        )
    )

    # Robust residual RL: the summary table's columns, per song, in its order.
    title, body = sec("Robust residual RL")
    rob = table(body, title)
    seeds = sentence(body, title, r"mean F1 over the (\d+) seeds").group(1)
    songs = [plain(r[0]) for r in rob.rows]

    def per_song(column: str) -> str:
        def cell(song: str) -> str:  # a run that kept its guide (iteration 0): the planner's table, not RL
            kept_guide = column.startswith("kept") and plain(rob.cell(song, "kept at iteration")).startswith("0")
            return first(rob.cell(song, column)) + (" (the guide)" if kept_guide else "")

        return " / ".join(cell(song) for song in songs)

    out.append(
        Row(
            f"Residual RL with domain randomization, the checkpoint kept on the perturbation suite, on "
            f"{len(songs)} songs ({', '.join(songs)}): every perturbation at once (weaker motors, doubled "
            "damping, a moved kit, heavier sticks, observation noise)",
            f"F1 {per_song('kept all together')}, the planner {per_song('planner all together')}, the last "
            f"iteration {per_song('last all together')}; nominal world {per_song('kept nominal')} against the "
            f"guide's {per_song('guide nominal')} (means over {seeds} seeds)",
            "trained and scored in the nominal world only",
            title,
            "the summary table's kept, last, planner and guide columns",
        )
    )

    # Guided RL: the first two tables' residual rows (by their policy cell) and "planner alone" rows.
    title, body = sec("Guided RL in a wall-clock budget")
    budget = []
    for after in ("**30 minutes on the 3½-minute built-in**", "**30 minutes on a 4-minute real song**"):
        t = table(body, title, after=after)
        guide = next(r for r in t.rows if plain(r[t.col("policy")]).startswith("planner alone"))
        rl = next(r for r in t.rows if plain(r[t.col("policy")]).startswith("residual"))
        budget.append(
            f"{plain(rl[0])}: {plain(rl[t.col('F1 of the last iteration')])} "
            f"(guide {plain(guide[t.col('best F1 (after)')])})"
        )
    out.append(
        Row(
            "Residual RL on the planner, 30 min of CPU training on a 3½- and a 4-minute song",
            f"best full-song actor: the guide itself; F1 of the last iteration {'; '.join(budget)}",
            PAPER_TIME,
            title,
            "the two 30-minute tables",
        )
    )

    # Planner set-up: "Planner set-up speed", the timing table's ratio columns and the 3½-min song's row.
    title, body = sec("Planner set-up speed")
    st = table(body, title, after="**Set-up time")
    exact, fast = st.values("exact / T"), st.values("fast / T")
    full = st.row("full-song")
    out.append(
        Row(
            f"Planner set-up on 2 cores ({len(exact)} songs: 12 GMD validation beats, the 3½-min built-in, a"
            " 4-min Slakh song; poses cached, empty table cache)",
            f"exact: {min(exact):.2f}–{max(exact):.2f} × the song's duration (the 3½-min song:"
            f" {plain(full[st.col('exact (s)')])} s, before {plain(full[st.col('before (s)')])} s);"
            f" `PlannerParams.fast`: {min(fast):.2f}–{max(fast):.2f} ×",
            "no planner: a PPO run per song",
            title,
            'columns "exact / T" and "fast / T"',
        )
    )

    # Training throughput: the native and mjlab rows, the first "env-steps/s" and the first "with PPO".
    title, body = sec("Training throughput")
    tp = table(body, title)
    speed = {
        b: (tp.cell(b, "env-steps/s"), tp.cell(b, "with PPO"), tp.cell(b, "num_envs")) for b in ("native", "mjlab")
    }
    out.append(
        Row(
            f"Training throughput on 2 CPU cores, {speed['native'][2]} envs",
            f"{speed['native'][1]} env-steps/s with PPO on the native backend ({speed['native'][0]} env only), "
            f"{speed['mjlab'][1]} on mjlab's MuJoCo Warp env ({speed['mjlab'][0]})",
            "8,192 envs in Isaac Gym on an RTX 4090",
            title,
            'columns "env-steps/s" and "with PPO"',
        )
    )

    # Command-line start-up: the largest "median (s)".
    title, body = sec("Command-line start-up")
    cli = table(body, title)
    out.append(
        Row(
            "`robot-drummer --help` and bad input",
            f"answered in ≤ {max(cli.values('median (s)')):.2f} s (median), before any simulator is imported",
            "—",
            title,
            'the largest of column "median (s)"',
        )
    )

    # Test suite: the bold "N passed in …" of its first paragraph.
    title, body = sec("Test suite")
    m = sentence(body, title, r"\*\*(\d+ passed in [^*]+?)\*\*")
    out.append(Row("`make test` on a fresh clone, 2 workers", m.group(1), "—", title, "its first paragraph"))
    return out


def block(doc: str) -> str:
    """The generated block, markers included."""
    lines = [
        START,
        "<!-- Made by `python bench/headline.py` from the BENCHMARKS.md sections its last column names (each with"
        " its command, date and commit): edit those, then re-run it. -->",
        "",
        "| what | measured | the paper | section of [BENCHMARKS.md](BENCHMARKS.md) |",
        "| --- | --- | --- | --- |",
    ]
    for r in rows(doc):
        lines.append(f'| {r.what} | {r.result} | {r.paper} | "{r.section}" ({r.how}) |')
    lines.append(END)
    return "\n".join(lines)


def replace_block(text: str, new: str, path: Path) -> str:
    if text.count(START) != 1 or text.count(END) != 1 or text.index(START) > text.index(END):
        raise DocError(f"{path.name}: needs exactly one {START} … {END} block")
    head, rest = text.split(START, 1)
    return head + new + rest.split(END, 1)[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a file's block differs; write nothing")
    args = ap.parse_args(argv)
    try:
        doc = DOC.read_text()
        new = block(doc)
        stale = []
        for path in (DOC, README):
            text = path.read_text()
            updated = replace_block(text, new, path)
            if updated != text:
                stale.append(path.name)
                if not args.check:
                    path.write_text(updated)
    except DocError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.check and stale:
        print(f"stale headline in {', '.join(stale)}: run python bench/headline.py", file=sys.stderr)
        return 1
    for name in stale:
        print(f"rewrote the headline of {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
