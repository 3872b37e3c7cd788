"""BENCHMARKS.md as the current results: its headline is what bench/headline.py makes of its sections, and every
citation of it in src/ and bench/ names a section it has.

The citation syntax, the one way code and comments refer to BENCHMARKS.md: ``BENCHMARKS.md, "Section title"`` on one
line, the title being a section's heading (the text after ``## ``) or a prefix of exactly one heading — the headings
end in the command that measured them, which a citation may leave out.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from headline import DocError, find_section, section_titles, table  # noqa: E402  (bench/ is not a package)

CITATION = re.compile(r'BENCHMARKS\.md, "([^"\n]+)"')
# The generator itself names the file and its sections as data (and fails on a section it cannot find).
NOT_CITATIONS = {ROOT / "bench" / "headline.py"}


def _titles() -> list[str]:
    return section_titles((ROOT / "BENCHMARKS.md").read_text())


def _scanned() -> list[Path]:
    files = []
    for top in ("src", "bench"):
        for path in sorted((ROOT / top).rglob("*")):
            if not path.is_file() or "__pycache__" in path.parts or path in NOT_CITATIONS:
                continue
            if path.relative_to(ROOT).parts[:2] == ("bench", "results"):
                continue
            try:
                path.read_text()
            except UnicodeDecodeError:  # checkpoints, chains
                continue
            files.append(path)
    assert len(files) > 20
    return files


def citations(text: str) -> tuple[list[tuple[int, str]], list[tuple[int, str]]]:
    """(line, cited title) of each citation in ``text``, and (line, line text) of each mention of BENCHMARKS
    that is not one."""
    found, bad = [], []
    for n, line in enumerate(text.splitlines(), 1):
        for m in re.finditer("BENCHMARKS", line):
            c = CITATION.match(line, m.start())
            if c:
                found.append((n, c.group(1)))
            else:
                bad.append((n, line.strip()))
    return found, bad


def test_the_headline_of_benchmarks_and_readme_is_what_the_script_makes():
    run = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "headline.py"), "--check"], capture_output=True, text=True, cwd=ROOT
    )
    assert run.returncode == 0, run.stderr + run.stdout


def test_benchmarks_opens_with_the_headline():
    doc = (ROOT / "BENCHMARKS.md").read_text()
    assert doc.index("<!-- headline:start -->") < doc.index("\n## ")


def test_every_citation_of_benchmarks_in_src_and_bench_names_one_of_its_sections():
    titles = _titles()
    missing, malformed, cited = [], [], 0
    for path in _scanned():
        found, bad = citations(path.read_text())
        where = path.relative_to(ROOT)
        cited += len(found)
        missing += [f'{where}:{n}: "{title}"' for n, title in found if find_section(titles, title) is None]
        malformed += [f"{where}:{n}: {line}" for n, line in bad]
    assert not malformed, 'not of the form BENCHMARKS.md, "Section title" (on one line):\n' + "\n".join(malformed)
    assert not missing, "no section of BENCHMARKS.md has (or starts with) this title:\n" + "\n".join(missing)
    assert cited > 10


def test_the_citation_check_rejects_what_it_should():
    titles = ["Planner dynamics (`bench/gmd.py`)", "Planner: the edge margin (`bench/guide_noise.py`)", "Planner: x"]
    found, bad = citations('# BENCHMARKS.md, "Planner dynamics"; see BENCHMARKS.md ("Planner: x")\n# BENCHMARKS.md')
    assert found == [(1, "Planner dynamics")] and [n for n, _ in bad] == [1, 2]
    assert find_section(titles, "Planner dynamics") == titles[0]  # a prefix of one heading
    assert find_section(titles, "Planner: x") == titles[2]  # a whole heading, though a prefix of none other
    assert find_section(titles, "Planner") is None  # a prefix of several
    assert find_section(titles, "Planner: higher lifts") is None


def test_a_grid_table_finds_a_variants_row_or_says_which_is_missing():
    body = "**Ablation**\n\n| variant | a |\n| --- | ---: |\n| **correct strikes only** (`correct-only`) | 0.6 |\n"
    t = table(body, "T", after="**Ablation")
    assert t.variant("correct-only")[1] == "0.6"
    with pytest.raises(DocError, match='no row of variant "full"'):
        t.variant("full")
