"""Shared fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import SHARED_MIDI


@pytest.fixture
def shared_midi() -> Path:
    """The real MIDI files in ../shared/midi; skips when they are absent."""
    if not SHARED_MIDI.is_dir() or not list(SHARED_MIDI.glob("*.mid")):
        pytest.skip("../shared/midi is not present")
    return SHARED_MIDI
