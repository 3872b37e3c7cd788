import numpy as np
import pytest

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.features import chain_features, normalized_entropy, npvi, polyphony_percent


@pytest.mark.parametrize(
    "intervals, expected",
    [([1, 2, 3], 53.33), ([3, 3, 6], 33.33), ([4, 6, 8], 34.29), ([2, 2, 2, 2], 0.0)],
)
def test_npvi_reference_vectors(intervals, expected):
    assert npvi(intervals) == pytest.approx(expected, abs=0.005)


def test_npvi_is_scale_invariant_and_degenerate_cases():
    assert npvi([0.1, 0.2, 0.3]) == pytest.approx(npvi([1, 2, 3]))
    assert npvi([]) == 0.0
    assert npvi([5.0]) == 0.0
    with pytest.raises(ValueError):
        npvi([1, 0, 2])


def test_entropy_known_distributions():
    assert normalized_entropy([10, 10, 10, 10]) == pytest.approx(1.0)
    assert normalized_entropy([7, 0, 0]) == 0.0
    assert normalized_entropy([]) == 0.0
    # Two drums, p = (3/4, 1/4): H / log 2
    h = -(0.75 * np.log(0.75) + 0.25 * np.log(0.25)) / np.log(2)
    assert normalized_entropy([30, 10, 0, 0, 0, 0]) == pytest.approx(h)
    assert h == pytest.approx(0.8113, abs=1e-4)


def test_polyphony_of_constructed_chain():
    drums = np.zeros((4, 6), dtype=bool)
    drums[0, [0]] = True
    drums[1, [0, 3]] = True  # two drums: not polyphonic in the paper's sense
    drums[2, [0, 3, 4]] = True  # three
    drums[3, [1, 2, 3, 5]] = True  # four
    chain = ContactChain([0, 10, 20, 30], drums)
    assert polyphony_percent(chain) == pytest.approx(50.0)
    f = chain_features(chain)
    assert f.hits == 10 and f.contact_steps == 4 and f.drums == 6
    assert f.npvi == 0.0  # equal intervals


def test_npvi_uses_contact_steps_not_individual_hits():
    # Steps at 0, 10, 30, 60 → intervals 10, 20, 30 → 53.33; the duplicate drum
    # in step 10 must not create a zero interval.
    drums = np.zeros((4, 6), dtype=bool)
    drums[:, 0] = True
    drums[1, 3] = True
    chain = ContactChain([0, 10, 30, 60], drums)
    assert chain_features(chain).npvi == pytest.approx(53.33, abs=0.005)
