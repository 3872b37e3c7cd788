"""MuJoCo's offscreen GL backend is chosen before MuJoCo is first imported, whoever imports it."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="EGL is the default on Linux only")
def test_the_planner_importing_mujoco_first_still_gets_headless_egl():
    """play --video renders headless: the planner imports MuJoCo before mjlab (which also defaults to EGL) is
    loaded, and MuJoCo reads MUJOCO_GL once, at that first import."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    code = (
        "import robot_drummer.planner.poses; from mujoco.rendering.classic import gl_context;"
        " print(gl_context.GLContext.__module__)"
    )
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip().endswith("egl"), p.stdout
