"""The camera of one explorer client, fitted to the patch and its labels.

A framing is asked for (a new tab, a preset, a reset, a lesson step) with a view name of
:data:`patchviz.viz.scene.CAMERA_DIRECTIONS`; the render worker applies it with the first frame
drawn of the state it was asked for (:func:`patchviz.viz.scene.frame_scene`, in the 3-D view
between the docked panels, whose size the browser reports with its camera). When the 3-D view
changes size afterwards (the panels lay themselves out after the first frame, the window is
resized) and the camera is still where the framing put it, the same scene is framed again for
the new size; once the user has moved the camera, it is left alone.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.params import TyreParams
from ..viz.scene import CameraFrame, DisplayOptions, SceneData, build_static_scene, frame_scene

log = logging.getLogger(__name__)

GRACE = 1.5  # s after a framing in which a camera report of another position is not the user's


# the framings of the last patch scenes: tabs that show one state (a class following its
# lecturer) hold the same scene object (FrameCache), so one fit serves every tab of one size
_FITS: dict[tuple, tuple[SceneData, SceneData, CameraFrame]] = {}
_FITS_LOCK = threading.Lock()
_FITS_SIZE = 16


def _framing(
    view: str, w: float, h: float, fov: float, scene: SceneData, tyre: TyreParams, display: DisplayOptions
) -> tuple[SceneData, CameraFrame]:
    """The static scene of ``tyre`` and the camera that frames it with ``scene``
    (:func:`frame_scene`), from the cache when this scene object was framed for the same view,
    size and field of view. A ValueError when it cannot be framed."""
    key = (view, w, h, fov, id(scene), tyre, display)
    with _FITS_LOCK:
        hit = _FITS.get(key)
    if hit is not None and hit[0] is scene:  # the scene itself is kept: its id is not reused
        return hit[1], hit[2]
    static = build_static_scene(tyre, display)
    f = frame_scene(view, w, h, scene, static, fov=fov)
    with _FITS_LOCK:
        _FITS.pop(key, None)
        _FITS[key] = (scene, static, f)
        while len(_FITS) > _FITS_SIZE:
            _FITS.pop(next(iter(_FITS)))
    return static, f


@dataclass(frozen=True)
class _Framed:
    view: str
    scenes: tuple[SceneData, ...]
    frame: CameraFrame
    at: float  # time.monotonic() of the framing


class CameraFramer:
    """The framing of one client's camera (``client.camera``: position, look_at, fov,
    image_width, image_height, on_update)."""

    def __init__(self, client: Any, default_px: tuple[float, float]):
        self.client = client
        self.default_px = default_px
        self._lock = threading.Lock()
        self._pending: tuple[int, str] | None = None  # (first request serial, view)
        self._framed: _Framed | None = None
        self.framings = 0  # how many times the camera was framed (tests, logs)
        client.camera.on_update(self._on_camera)

    @property
    def last_frame(self) -> CameraFrame | None:
        """The camera of the last framing still in place (None once the user moved it)."""
        f = self._framed
        return None if f is None else f.frame

    def request(self, serial: int, view: str) -> None:
        """Frame ``view`` with the first frame of request ``serial`` or later."""
        with self._lock:
            self._pending = (serial, view)

    def apply(self, serial: int, scene: SceneData, tyre: TyreParams, display: DisplayOptions) -> None:
        """The worker's part: frame the patch ``scene`` (and the static scene of ``tyre``) if a
        framing waits for request ``serial``."""
        with self._lock:
            pending = self._pending
            if pending is None or serial < pending[0]:
                return
            self._pending = None
        w, h = self._size()
        try:
            static, f = _framing(pending[1], w, h, float(self.client.camera.fov), scene, tyre, display)
        except ValueError as exc:  # e.g. a 3-D view too small: keep the camera
            log.info("camera not framed: %s", exc)
            return
        self._set(pending[1], (scene, static), f)

    def _size(self) -> tuple[float, float]:
        cam = self.client.camera
        w, h = (float(getattr(cam, n, 0) or 0) for n in ("image_width", "image_height"))
        return (w, h) if w > 0 and h > 0 else self.default_px

    def _fit(self, view: str, scenes: tuple[SceneData, ...]) -> None:
        cam = self.client.camera
        w, h = self._size()
        try:
            f = frame_scene(view, w, h, *scenes, fov=float(cam.fov))
        except ValueError as exc:  # e.g. a 3-D view too small: keep the camera
            log.info("camera not framed: %s", exc)
            return
        self._set(view, scenes, f)

    def _set(self, view: str, scenes: tuple[SceneData, ...], f: CameraFrame) -> None:
        cam = self.client.camera
        with self._lock:
            self._framed = _Framed(view, scenes, f, time.monotonic())
            self.framings += 1
        with self.client.atomic():
            cam.position = f.position  # first the position (it moves look_at along), then look_at
            cam.look_at = f.look_at

    def _on_camera(self, cam: Any) -> None:
        """A camera report of the browser: frame again for a new view size, unless the user
        has moved the camera away from the framing."""
        f = self._framed
        if f is None:
            return
        size = self._size()
        tol = 1e-3 * f.frame.distance
        moved = max(
            float(np.max(np.abs(np.asarray(cam.position) - f.frame.position))),
            float(np.max(np.abs(np.asarray(cam.look_at) - f.frame.look_at))),
        )
        if moved > tol:
            if time.monotonic() - f.at > GRACE:  # the user's move: leave the camera alone
                with self._lock:
                    if self._framed is f:
                        self._framed = None
            return
        # the fit depends on the aspect only (labels scale with the view's height), up to the margin
        if math.isclose(size[0] / size[1], f.frame.width_px / f.frame.height_px, rel_tol=1e-2):
            return
        self._fit(f.view, f.scenes)
