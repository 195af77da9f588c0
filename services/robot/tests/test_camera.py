"""The overhead camera: frame shape, metric depth, and intrinsics/extrinsics that project true."""

from __future__ import annotations

import numpy as np
import pytest

from common.scenes import CUBE_SIZE, TABLE_X, TABLE_Y, load_scene
from services.robot.camera import frame_arrays
from services.robot.world_model import TABLE_TOP_Z, World, scene_frame, settle


@pytest.fixture(scope="module")
def sorting_frame():
    scene = load_scene("sorting-05")
    world = World(scene)
    settle(world)
    return world, scene_frame(scene, seq=7)


def _project(frame, point_base):
    transform = np.array(frame.extrinsics).reshape(4, 4)
    p = np.linalg.inv(transform) @ np.append(point_base, 1.0)
    u = frame.fx * p[0] / p[2] + frame.cx
    v = frame.fy * p[1] / p[2] + frame.cy
    return u, v, p[2]


def test_frame_has_the_declared_size(sorting_frame):
    _, frame = sorting_frame
    rgb, depth = frame_arrays(frame)
    assert (frame.width, frame.height, frame.seq) == (640, 480, 7)
    assert rgb.shape == (480, 640, 3) and depth.shape == (480, 640)


def test_depth_is_metric_along_the_optical_axis(sorting_frame):
    _, frame = sorting_frame
    _, depth = frame_arrays(frame)
    u, v, z = _project(frame, np.array([0.8, 0.3, TABLE_TOP_Z]))
    assert depth[round(v), round(u)] == pytest.approx(z, abs=2e-3)


def test_cubes_project_where_they_are(sorting_frame):
    world, frame = sorting_frame
    rgb, depth = frame_arrays(frame)
    for cube_id, channel in (("cube_red_1", 0), ("cube_blue_1", 2)):
        top = world.cube_position(cube_id) + np.array([0, 0, CUBE_SIZE / 2])
        u, v, z = _project(frame, top)
        pixel = rgb[round(v), round(u)].astype(int)
        assert pixel[channel] > 2 * max(np.delete(pixel, channel)), (cube_id, pixel)
        assert depth[round(v), round(u)] == pytest.approx(z, abs=3e-3)


def test_the_whole_table_top_is_in_view(sorting_frame):
    _, frame = sorting_frame
    for x in TABLE_X:
        for y in TABLE_Y:
            u, v, _ = _project(frame, np.array([x, y, TABLE_TOP_Z]))
            assert 0 <= u < frame.width and 0 <= v < frame.height, (x, y, u, v)


def test_a_closed_lid_covers_its_bin_and_an_open_one_does_not(sorting_frame):
    world, frame = sorting_frame
    rgb, _ = frame_arrays(frame)
    # sorting-05: the left bin is open (its brown floor shows), the right one closed (grey lid).
    for bin_id, closed in (("bin_left", False), ("bin_right", True)):
        x, y = world.bin_position(bin_id)
        u, v, _ = _project(frame, np.array([x - 0.03, y, TABLE_TOP_Z + 0.01]))
        r, g, b = rgb[round(v), round(u)].astype(int)
        is_grey = abs(r - b) < 20
        assert is_grey == closed, (bin_id, (r, g, b))


def test_one_draw_gives_the_colour_and_depth_of_mujocos_own_two(sorting_frame):
    import threading

    import mujoco

    from services.robot.camera import CAMERA_NAME, HEIGHT, OVERHEAD_QUALITY, WIDTH
    from services.robot.offscreen import OffscreenCamera

    world, _ = sorting_frame
    camera = OffscreenCamera(world.model, CAMERA_NAME, WIDTH, HEIGHT, quality=OVERHEAD_QUALITY)
    saved = world.model.vis.quality.offsamples
    world.model.vis.quality.offsamples = OVERHEAD_QUALITY["offsamples"]
    reference = mujoco.Renderer(world.model, height=HEIGHT, width=WIDTH)
    world.model.vis.quality.offsamples = saved
    try:
        rgb, depth = camera.render(world.data, depth=True)
        reference.update_scene(world.data, camera=CAMERA_NAME)
        assert np.array_equal(rgb, reference.render())
        reference.enable_depth_rendering()
        reference.update_scene(world.data, camera=CAMERA_NAME)
        assert np.allclose(depth, reference.render(), atol=1e-5)
        assert world.model.vis.quality.offsamples == saved     # the model's own is kept
        errors = []
        thread = threading.Thread(target=lambda: errors.append(
            pytest.raises(RuntimeError, camera.render, world.data)))
        thread.start()
        thread.join()
        assert errors and "thread that made it" in str(errors[0].value)
    finally:
        camera.close()
        reference.close()
