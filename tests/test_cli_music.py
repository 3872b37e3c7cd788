"""`robot-drummer songs` / `analyze` through the CLI, including every bad input."""

import json

import pytest

from robot_drummer.cli import main
from robot_drummer.music.songs import BUILTIN_SONGS
from tests.helpers import make_midi

REPORT_KEYS = {
    "path",
    "drums",
    "entropy",
    "npvi",
    "bpm",
    "polyphony",
    "hits",
    "contact_steps",
    "duration_s",
    "dropped_notes",
    "tempo_changes",
    "time_signature_changes",
    "mapping",
    "kit",  # "paper": the table's
    "full_kit",  # the same song on the full kit (tests/test_cli_full_kit.py)
}


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_songs_lists_builtins(capsys):
    rc, out, _ = run(capsys, "songs")
    assert rc == 0
    lines = out.strip().splitlines()
    assert [line.split()[0] for line in lines] == list(BUILTIN_SONGS)
    assert "BPM" in lines[0] and "bars" in lines[0]


def test_songs_export_then_analyze(tmp_path, capsys):
    rc, out, _ = run(capsys, "songs", "--export", str(tmp_path / "songs"))
    assert rc == 0
    files = sorted((tmp_path / "songs").glob("*.mid"))
    assert len(files) == len(BUILTIN_SONGS)
    rc, out, _ = run(capsys, "analyze", str(tmp_path / "songs"), "--json")
    assert rc == 0
    reports = json.loads(out)
    assert len(reports) == len(BUILTIN_SONGS)
    for r in reports:
        assert set(r) == REPORT_KEYS


def test_analyze_table_and_plot(tmp_path, capsys):
    plot = tmp_path / "roll.png"
    rc, out, err = run(capsys, "analyze", "builtin:rock-beat", "--plot", str(plot))
    assert rc == 0, err
    assert "Song" in out and "#Drums" in out and "Entropy" in out and "nPVI" in out and "Polyphony (%)" in out
    assert "rock-beat" in out and "38→snare" in out and "kick 12" in out
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_analyze_json_values(capsys):
    rc, out, _ = run(capsys, "analyze", "builtin:rock-beat", "--json")
    (r,) = json.loads(out)
    assert r["drums"] == 2 and r["hits"] == 40 and r["bpm"] == 100
    assert r["mapping"] == {"38": "snare", "42": "hihat"}
    assert r["dropped_notes"]["kick"] == 12 and r["npvi"] == 0
    assert r["polyphony"] == 0 and r["tempo_changes"] == 0


def test_analyze_plot_for_several_songs(tmp_path, capsys):
    rc, _, _ = run(capsys, "analyze", "builtin:rock-beat", "builtin:five-four", "--plot", str(tmp_path / "r.png"))
    assert rc == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r_five-four.png", "r_rock-beat.png"]


def test_analyze_mapping_file_and_merge(tmp_path, capsys):
    m = tmp_path / "map.toml"
    m.write_text('38 = "tom1"\n')
    rc, out, _ = run(capsys, "analyze", "builtin:rock-beat", "--json", "--mapping", str(m))
    (r,) = json.loads(out)
    assert r["mapping"]["38"] == "tom1"
    rc, out, _ = run(capsys, "analyze", "builtin:rock-beat", "--json", "--fps", "100")
    assert json.loads(out)[0]["contact_steps"] == 32


def _bad_files(tmp_path):
    good = BUILTIN_SONGS["rock-beat"].write(tmp_path / "good.mid").read_bytes()
    (tmp_path / "empty.mid").write_bytes(b"")
    (tmp_path / "text.mid").write_text("this is not midi\n")
    (tmp_path / "truncated.mid").write_bytes(good[: len(good) // 2])
    (tmp_path / "header_only.mid").write_bytes(good[:14])
    make_midi(tmp_path / "piano.mid", [[(60, 0.0, 90), (64, 0.5, 90)]], drum=False)
    make_midi(tmp_path / "kicks.mid", [[(36, 0.0, 90), (36, 0.5, 90)]])
    return {
        "missing.mid": "no such file",
        "empty.mid": "empty",
        "text.mid": "not a MIDI file",
        "truncated.mid": "corrupt or truncated",
        "header_only.mid": "corrupt or truncated",
        "piano.mid": "no drum notes",
        "kicks.mid": "only kick",
    }


@pytest.mark.parametrize(
    "case", ["missing.mid", "empty.mid", "text.mid", "truncated.mid", "header_only.mid", "piano.mid", "kicks.mid"]
)
def test_bad_input_one_line_exit_2_no_outputs(tmp_path, capsys, case):
    expected = _bad_files(tmp_path)
    before = set(tmp_path.iterdir())
    plot = tmp_path / "plot.png"
    rc, out, err = run(capsys, "analyze", str(tmp_path / case), "--plot", str(plot))
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert case in lines[0] and expected[case] in lines[0]
    assert "Traceback" not in err and out == ""
    assert set(tmp_path.iterdir()) == before  # no plot, no temp files


def test_one_bad_path_among_good_ones(tmp_path, capsys):
    _bad_files(tmp_path)
    rc, out, err = run(
        capsys, "analyze", str(tmp_path / "good.mid"), str(tmp_path / "empty.mid"), "builtin:five-four", "--json"
    )
    assert rc == 2
    assert [r["path"].split("/")[-1] for r in json.loads(out)] == ["good.mid", "builtin:five-four"]
    assert len(err.strip().splitlines()) == 1 and "empty.mid" in err


def test_folder_is_searched_recursively_and_bad_files_reported(tmp_path, capsys):
    expected = _bad_files(tmp_path)
    (tmp_path / "sub").mkdir()
    BUILTIN_SONGS["five-four"].write(tmp_path / "sub" / "deep.MIDI")
    rc, out, err = run(capsys, "analyze", str(tmp_path), "--json")
    assert rc == 2
    names = sorted(r["path"].split("/")[-1] for r in json.loads(out))
    assert names == ["deep.MIDI", "good.mid"]
    assert len(err.strip().splitlines()) == len(expected) - 1  # every bad file once (missing.mid is not on disk)


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["analyze", "builtin:nope"], "unknown built-in song"),
        (["analyze", "builtin:rock-beat", "--fps", "0"], "--fps"),
        (["analyze", "builtin:rock-beat", "--fps", "abc"], "invalid float"),
        (["analyze", "builtin:rock-beat", "--fps", "1e9"], "--fps"),
        (["analyze", "builtin:rock-beat", "--mapping", "/nonexistent.toml"], "no such mapping file"),
        (["analyze", "builtin:rock-beat", "--plot", "/nonexistent/dir/x.png"], "does not exist"),
        (["analyze"], "required"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_usage_errors(capsys, argv, fragment):
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and fragment in err, err
