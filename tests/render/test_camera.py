"""One camera on the drumming scene: the video, the live viewer and mjlab's env config read scene_cfg's."""

from __future__ import annotations

import numpy as np
import pytest

from robot_drummer.scene_cfg import CAMERA, FULL_KIT_CAMERA, scene_camera


@pytest.mark.parametrize("full_kit", [False, True])
def test_every_user_reads_the_scene_camera(full_kit: bool) -> None:
    import mujoco

    from robot_drummer.render.video import place_camera
    from robot_drummer.tasks.drumming.drumming_env_cfg import viewer_config
    from robot_drummer.viewer import camera_pose

    camera = scene_camera(full_kit)
    assert camera is (FULL_KIT_CAMERA if full_kit else CAMERA)
    mj = mujoco.MjvCamera()
    place_camera(mj, camera)  # the video's and the MuJoCo window's
    assert mj.type == mujoco.mjtCamera.mjCAMERA_FREE
    assert tuple(mj.lookat) == camera.lookat
    assert (mj.distance, mj.azimuth, mj.elevation) == (camera.distance, camera.azimuth, camera.elevation)
    cfg = viewer_config(full_kit)  # mjlab's viewers
    assert (cfg.lookat, cfg.distance, cfg.azimuth, cfg.elevation) == (
        camera.lookat,
        camera.distance,
        camera.azimuth,
        camera.elevation,
    )
    position, lookat = camera_pose(camera)  # the web viewer's: as far from the look-at point, looking down
    assert np.allclose(lookat, camera.lookat)
    assert np.linalg.norm(position - lookat) == pytest.approx(camera.distance)
    assert position[2] > lookat[2]
