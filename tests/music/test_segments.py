import numpy as np
import pytest

from robot_drummer.music.chain import ContactChain
from robot_drummer.music.segments import segment_chain


def _chain(n, gap=5):
    drums = np.zeros((n, 6), dtype=bool)
    drums[:, 3] = True
    return ContactChain(np.arange(n) * gap + 2, drums, num_steps=n * gap + 20)


@pytest.mark.parametrize("n, m", [(10, 1), (10, 3), (11, 4), (7, 7), (100, 9)])
def test_segments_cover_chain_with_balanced_sizes(n, m):
    chain = _chain(n)
    segs = segment_chain(chain, num_segments=m)
    assert len(segs) == m
    sizes = [s.num_contacts for s in segs]
    assert sum(sizes) == n and max(sizes) - min(sizes) <= 1
    assert segs[0].first_contact == 0 and segs[-1].last_contact == n - 1
    for a, b in zip(segs, segs[1:], strict=False):
        assert b.first_contact == a.last_contact + 1
        assert b.start_step == a.end_step == chain.steps[a.last_contact] + 1
    assert segs[0].start_step == 0 and segs[-1].end_step == chain.num_steps
    for s in segs:
        assert s.first_step == chain.steps[s.first_contact] and s.last_step == chain.steps[s.last_contact]
        assert s.start_step <= s.first_step <= s.last_step < s.end_step


def test_segments_by_size_and_duration():
    chain = _chain(10)  # contact steps every 5 steps = 0.1 s, spanning 0.92 s
    assert len(segment_chain(chain, contacts_per_segment=4)) == 3
    assert len(segment_chain(chain, contacts_per_segment=20)) == 1
    assert len(segment_chain(chain, segment_seconds=0.3)) == 3
    assert len(segment_chain(chain, num_segments=50)) == 10  # never more segments than contact steps


def test_segment_options_validated():
    chain = _chain(5)
    with pytest.raises(ValueError):
        segment_chain(chain)
    with pytest.raises(ValueError):
        segment_chain(chain, num_segments=2, contacts_per_segment=2)
    with pytest.raises(ValueError):
        segment_chain(chain, num_segments=0)
