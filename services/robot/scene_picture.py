"""A scene's picture: the scene built and settled, seen from the viewer camera (the view of the
recordings), as PNG bytes. ``specrepair scenes NAME --png`` writes it; the web page shows it in
its scene catalogue."""

from __future__ import annotations

from common.scenes import Scene
from services.robot.viewer import ViewerRenderer
from services.robot.world_model import World, settle


def scene_png(scene: Scene) -> bytes:
    """``scene`` settled, from the viewer camera, PNG-encoded. RuntimeError when there is no GL
    here or the picture cannot be encoded."""
    import cv2

    world = World(scene)
    settle(world)
    renderer = ViewerRenderer(world.model)
    try:
        rgb = renderer.render(world.data)
    finally:
        renderer.close()
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("the picture cannot be encoded as PNG")
    return encoded.tobytes()
