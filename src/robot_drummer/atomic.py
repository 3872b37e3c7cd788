"""Atomic file writes: a temporary file in the same folder, then a rename.

A run killed mid-write leaves the previous file (or none), never half a file.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def write_bytes(path: str | Path, data: bytes) -> Path:
    """``data`` into ``path`` through a temporary file of its own (concurrent writers of one cache entry
    each replace it whole); a failed write leaves no temporary file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def write_text(path: str | Path, text: str) -> Path:
    return write_bytes(path, text.encode())


def write_json(path: str | Path, data) -> Path:
    return write_text(path, json.dumps(data, indent=2, default=float))


def save_figure(fig, path: str | Path) -> Path:
    """Save a matplotlib figure (format from the suffix) atomically, and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")
    try:
        fig.savefig(tmp)
        tmp.replace(path)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return path
