import numpy as np
import pytest

from robot_drummer.music.mapping import apply_user_mapping, auto_mapping, load_mapping_file


def _pitches(counts: dict[int, int]) -> np.ndarray:
    return np.array([n for n, c in counts.items() for _ in range(c)])


def test_articulation_selection_keeps_most_frequent():
    m = auto_mapping(_pitches({42: 30, 46: 5, 44: 2, 38: 10, 37: 12, 36: 8, 56: 3}))
    assert m.notes == {37: "snare", 42: "hihat"}
    assert m.dropped == {36: "kick", 38: "articulation", 44: "articulation", 46: "articulation", 56: "unmapped"}


def test_merge_articulations_keeps_all_on_drum():
    m = auto_mapping(_pitches({42: 30, 46: 5, 38: 10, 37: 12}), merge_articulations=True)
    assert m.notes == {37: "snare", 38: "snare", 42: "hihat", 46: "hihat"}
    assert m.dropped == {}


def test_two_most_used_toms_ordered_by_pitch():
    # 45 (low tom) most used, then 50 (high tom); 43 rarely used.
    m = auto_mapping(_pitches({45: 9, 50: 4, 43: 1}))
    assert m.notes == {50: "tom1", 45: "tom2"}
    assert m.dropped == {43: "articulation"}
    merged = auto_mapping(_pitches({45: 9, 50: 4, 43: 1}), merge_articulations=True)
    assert merged.notes[43] == "tom2"  # folds onto the nearer (lower) tom
    single = auto_mapping(_pitches({41: 3}))
    assert single.notes == {41: "tom1"}


def test_cymbals_crash_and_ride():
    m = auto_mapping(_pitches({49: 3, 57: 2, 51: 20, 53: 4}))
    assert m.notes == {49: "cymbal1", 51: "cymbal2"}
    assert m.dropped == {53: "articulation", 57: "articulation"}
    only_crashes = auto_mapping(_pitches({49: 3, 57: 5}))
    assert only_crashes.notes == {57: "cymbal1", 49: "cymbal2"}
    only_ride = auto_mapping(_pitches({51: 3}))
    assert only_ride.notes == {51: "cymbal2"}


def test_user_mapping_file_overrides(tmp_path):
    f = tmp_path / "map.toml"
    f.write_text('[mapping]\n37 = "snare"\n56 = "cymbal1"\n42 = "none"\n99 = "tom1"\n')
    user = load_mapping_file(f)
    auto = auto_mapping(_pitches({38: 10, 37: 2, 42: 5, 56: 1}))
    m = apply_user_mapping(auto, user, {38, 37, 42, 56})
    assert m.notes == {37: "snare", 38: "snare", 56: "cymbal1"}
    assert m.dropped == {42: "user"}
    assert m.source == "auto+user"


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("38 = 'cowbell'", "unknown drum"),
        ("x = 'snare'", "not a MIDI note"),
        ("300 = 'snare'", "outside"),
        ("38 = ", "not a valid TOML"),
        ("", "no 'note"),
    ],
)
def test_bad_mapping_files(tmp_path, text, fragment):
    f = tmp_path / "map.toml"
    f.write_text(text)
    with pytest.raises(ValueError, match=fragment):
        load_mapping_file(f)
