"""What the command line shows: warp's CUDA-driver warning filtered out, quiet exits on closed pipes.

Warp's C++ runtime writes ``Warp CUDA warning: Could not find or load the
NVIDIA CUDA driver…`` straight to file descriptor 2 when it initialises on a
machine without a GPU; Python's ``sys.stderr`` never sees it, so it is
filtered at the descriptor level: :func:`filter_fd` points fd 2 at a
temporary file around the initialisation and replays every other line.
:func:`init_warp` initialises warp that way once, so later (lazy)
initialisations by mjlab or mujoco_warp print nothing.

:func:`stdout_to_devnull` is what the Python documentation recommends after a
``BrokenPipeError`` (``… | head``): later writes and the flush at exit go to
``/dev/null`` instead of raising again.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Generator, Iterable

CUDA_DRIVER_WARNING = "Could not find or load the NVIDIA CUDA driver"
EXIT_BROKEN_PIPE = 128 + 13  # 141: what a shell reports for a process killed by SIGPIPE


@contextlib.contextmanager
def filter_fd(fd: int = 2, drop: Iterable[str] = (CUDA_DRIVER_WARNING,)) -> Generator[None, None, None]:
    """Capture everything written to ``fd`` (C code included) and replay the lines not containing ``drop``."""
    drop = tuple(drop)
    stream = {1: sys.stdout, 2: sys.stderr}.get(fd)
    try:
        saved = os.dup(fd)
    except OSError:  # fd closed: nothing to filter
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        if stream is not None:
            with contextlib.suppress(Exception):
                stream.flush()
        os.dup2(tmp.fileno(), fd)
        try:
            yield
        finally:
            if stream is not None:
                with contextlib.suppress(Exception):
                    stream.flush()
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            kept = b"".join(line for line in tmp if not any(d.encode() in line for d in drop))
            if kept:
                with contextlib.suppress(OSError):
                    os.write(fd, kept)


def init_warp() -> None:
    """Import and initialise warp with its log level at WARNING and the CUDA-driver warning dropped."""
    with filter_fd(2):
        import warp as wp

        wp.config.log_level = wp.LOG_WARNING
        wp.init()


def stdout_to_devnull() -> None:
    """After a BrokenPipeError: send stdout to /dev/null so the flush at exit does not fail again."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
