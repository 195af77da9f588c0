"""One offscreen GL context drawing one fixed camera of a model: colour, and depth on request,
from a single draw.

``mujoco.Renderer`` draws the scene once for colour and once more for depth; on this project's
software GL (llvmpipe) every draw is the expensive part (the rasterising happens when pixels
are read), so the overhead camera reads both buffers of one draw instead. Depth is made metric
the way MuJoCo's renderer does it (reverse-Z, the model's extent-scaled near and far planes).

A context belongs to the thread that made it.
"""

from __future__ import annotations

import os
import threading

import mujoco
import numpy as np
from mujoco import gl_context


class OffscreenCamera:
    """Draws ``camera`` of ``model`` at ``width`` x ``height`` into a context of its own.

    ``options`` chooses what is drawn (geom groups); ``quality`` overrides the model's
    ``vis.quality`` settings (multisampling, tessellation) for this context only: MuJoCo reads
    them when a context is made, and the model's own values are put back at once.
    """

    def __init__(self, model: mujoco.MjModel, camera: str, width: int, height: int, *,
                 options: mujoco.MjvOption | None = None,
                 quality: dict[str, int] | None = None) -> None:
        camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if camera_id < 0:
            raise ValueError(f"the model has no camera {camera!r}")
        self.model, self.width, self.height = model, width, height
        self._thread = threading.get_ident()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = camera_id
        self._options = options or mujoco.MjvOption()
        self._scene = mujoco.MjvScene(model, maxgeom=10000)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._gl = _gl_context(width, height)
        self._gl.make_current()
        saved = {name: getattr(model.vis.quality, name) for name in quality or {}}
        for name, value in (quality or {}).items():
            setattr(model.vis.quality, name, value)
        try:
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        finally:
            for name, value in saved.items():
                setattr(model.vis.quality, name, value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._depth = np.empty((height, width), dtype=np.float32)

    def render(self, data: mujoco.MjData, *, depth: bool = False
               ) -> tuple[np.ndarray, np.ndarray | None]:
        """RGB (H, W, 3) uint8 and, with ``depth``, metric depth (H, W) float32 (metres along
        the optical axis) of the current state; new arrays, rows top first."""
        if threading.get_ident() != self._thread:
            raise RuntimeError("an offscreen camera is used only from the thread that made it")
        if self._context is None:
            raise RuntimeError("the offscreen camera is closed")
        self._gl.make_current()
        mujoco.mjv_updateScene(self.model, data, self._options, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._rgb, self._depth if depth else None, self._rect,
                              self._context)
        rgb = np.flipud(self._rgb).copy()   # GL's rows are bottom first
        return rgb, (self._metric(np.flipud(self._depth)) if depth else None)

    def _metric(self, buffer: np.ndarray) -> np.ndarray:
        """Metric depth from the reverse-Z depth buffer of a perspective camera."""
        extent = self.model.stat.extent
        near = np.float32(self.model.vis.map.znear * extent)
        far = np.float32(self.model.vis.map.zfar * extent)
        c_coef = -(far + near) / (far - near)
        d_coef = -(np.float32(2) * far * near) / (far - near)
        c_coef = np.float32(-0.5) * c_coef - np.float32(0.5)
        d_coef = np.float32(-0.5) * d_coef
        return (d_coef / (buffer.astype(np.float64) + c_coef)).astype(np.float32)

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
            self._gl.free()


def _gl_context(width: int, height: int):
    try:
        return gl_context.GLContext(width, height)
    except Exception as exc:  # noqa: BLE001 - GL back ends fail in many ways
        if os.environ.get("MUJOCO_GL") == "osmesa":
            raise
        raise RuntimeError(
            f"cannot render with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r} ({exc}); "
            "set MUJOCO_GL=osmesa before starting (needs Debian's libosmesa6)") from exc
