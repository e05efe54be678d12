"""The camera fitted to the patch and its labels (:func:`patchviz.viz.scene.fit_camera`): for the
presets of Figs. 3.6 and 5.3 (and the default) in the 3-D view between the docked panels at a
projector's 1280 x 720 and at 1400 x 900, every label's text box and the whole patch project
inside the view, the patch fills it, and the camera is as near as that allows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from patchviz import api, lessons
from patchviz.scenario import load_scenario
from patchviz.viz.scene import (
    CAMERA_DIRECTIONS,
    CAMERA_MARGIN_PX,
    DisplayOptions,
    LabelItem,
    build_patch_scene,
    build_static_scene,
    fit_camera,
    frame_scene,
    framing_items,
    label_size_px,
    project_px,
)

# the 3-D view between the docked panels, measured in Chromium (canvas bounding box): the window
# less 384 px of plots on the left and 384 px of controls on the right
PANELS_PX = 768
WINDOWS = [(1280, 720), (1400, 900)]
PRESETS = ["fig_3_6", "fig_5_3", "default"]


def _scenes(name: str):
    scn = load_scenario("default" if name == "default" else f"presets/{name}.toml")
    scn = scn.with_solve(grid=[40, 12])
    r = api.solve(scn)
    d = DisplayOptions()
    return build_patch_scene(r, d, scenario=scn), build_static_scene(scn.tyre, d), scn


def _pinhole(position, look_at, fov, w, h, pts):
    """An independent projection (three.js's lookAt with +Z up, then the perspective divide)."""
    pos, at = np.asarray(position, float), np.asarray(look_at, float)
    z_axis = pos - at
    z_axis /= np.linalg.norm(z_axis)  # camera looks along −z
    x_axis = np.cross([0.0, 0.0, 1.0], z_axis)
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    rel = np.asarray(pts, float) - pos
    xc, yc, zc = rel @ x_axis, rel @ y_axis, rel @ z_axis
    f = 1.0 / math.tan(fov / 2)
    ndc_x = f * (h / w) * xc / -zc
    ndc_y = f * yc / -zc
    return np.column_stack([(ndc_x + 1) * w / 2, (1 - ndc_y) * h / 2])


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize(("win_w", "win_h"), WINDOWS)
def test_labels_and_patch_project_inside_the_view_between_the_panels(preset, win_w, win_h):
    patch, static, scn = _scenes(preset)
    w, h = win_w - PANELS_PX, win_h
    frame = frame_scene("patch", w, h, patch, static)
    points, labels = framing_items(patch, static)
    names = set(patch.labels)
    assert "/patch/labels/force" in names and "/patch/labels/wheel" in names
    assert {lb.text for lb in labels} >= {patch.labels["/patch/labels/force"].text,
                                          patch.labels["/patch/labels/wheel"].text}  # fmt: skip
    tol = 0.5  # px
    anchors = project_px(frame, np.array([lb.position for lb in labels]))
    np.testing.assert_allclose(anchors, _pinhole(frame.position, frame.look_at, frame.fov, w, h,
                                                 [lb.position for lb in labels]), atol=1e-6)  # fmt: skip
    for lb, (x, y) in zip(labels, anchors):
        bw, bh = label_size_px(lb.text, h)
        assert x >= CAMERA_MARGIN_PX - tol and x + bw <= w - CAMERA_MARGIN_PX + tol, (lb.text, x, bw, w)
        assert y >= CAMERA_MARGIN_PX - tol and y + bh <= h - CAMERA_MARGIN_PX + tol, (lb.text, y, bh, h)
    px = project_px(frame, points)
    assert px[:, 0].min() >= CAMERA_MARGIN_PX - tol and px[:, 0].max() <= w - CAMERA_MARGIN_PX + tol
    assert px[:, 1].min() >= CAMERA_MARGIN_PX - tol and px[:, 1].max() <= h - CAMERA_MARGIN_PX + tol
    # the patch fills the view: its outline spans most of the width (the long force label and
    # the domain labels of Fig. 5.3 take the rest)
    a, b = scn.tyre.a, scn.tyre.b
    corners = np.array([[x, y, 0.0] for x in (-a, a) for y in (-b, b)])
    span = np.ptp(project_px(frame, corners)[:, 0]) / w
    assert span > (0.45 if preset == "fig_5_3" else 0.6), span
    # as near as possible: something touches the margin (a nearer camera would cut it)
    right = np.concatenate([px[:, 0], anchors[:, 0] + [label_size_px(lb.text, h)[0] for lb in labels]])
    left = np.concatenate([px[:, 0], anchors[:, 0]])
    bottom = np.concatenate([px[:, 1], anchors[:, 1] + [label_size_px(lb.text, h)[1] for lb in labels]])
    top = np.concatenate([px[:, 1], anchors[:, 1]])
    slack = min(left.min() - CAMERA_MARGIN_PX, w - CAMERA_MARGIN_PX - right.max())
    slack_v = min(top.min() - CAMERA_MARGIN_PX, h - CAMERA_MARGIN_PX - bottom.max())
    assert min(slack, slack_v) < 1.0, (slack, slack_v)


def test_every_lesson_view_has_a_direction_and_frames():
    patch, static, _ = _scenes("default")
    assert set(CAMERA_DIRECTIONS) == set(lessons.CAMERA_VIEWS)
    for view in CAMERA_DIRECTIONS:
        f = frame_scene(view, 512, 720, patch, static)
        d = np.asarray(f.position) - np.asarray(f.look_at)
        v = np.asarray(CAMERA_DIRECTIONS[view], float)
        np.testing.assert_allclose(d / np.linalg.norm(d), v / np.linalg.norm(v), atol=1e-9)
        assert math.isclose(np.linalg.norm(d), f.distance, rel_tol=1e-9)


def test_a_wider_view_brings_the_camera_nearer():
    """Fig. 5.3 is framed by its width (the force label, the domain labels), the default by its
    height too (the wheel's label above the patch): a wider view brings the first nearer."""
    for preset, gain in (("fig_5_3", 0.8), ("default", 1.0)):
        patch, static, _ = _scenes(preset)
        narrow = frame_scene("patch", 512, 720, patch, static)
        wide = frame_scene("patch", 1200, 720, patch, static)
        assert wide.distance <= gain * narrow.distance + 1e-12, (preset, wide.distance, narrow.distance)


def test_a_label_is_kept_whole_on_the_side_its_text_runs():
    """The text runs right of and below its position: a label at the right end of a row of points
    pushes the camera back (or the view left) until its whole box is inside."""
    pts = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    bare = fit_camera(pts, [], (0.0, -1.0, 0.0), 600, 400)
    lab = [LabelItem("a long label at the right end", np.array([1.0, 0.0, 0.0]))]
    f = fit_camera(pts, lab, (0.0, -1.0, 0.0), 600, 400)
    (x, _), = project_px(f, lab[0].position[None])  # fmt: skip
    assert x + label_size_px(lab[0].text, 400)[0] <= 600 - CAMERA_MARGIN_PX + 0.5
    assert f.distance > bare.distance


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        (dict(width_px=0), ["width_px", "0", "[16, 16384]"]),
        (dict(height_px=math.nan), ["height_px", "nan"]),
        (dict(fov=0.0), ["fov", "(0.05, 3)"]),
        (dict(view=(0.0, 0.0, 0.0)), ["view", "non-zero"]),
        (dict(margin_px=-1.0), ["margin_px", "-1"]),
    ],
)
def test_bad_input_names_the_parameter(kw, words):
    args = dict(points=np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]], labels=[], view=(0, -1, 1),
                width_px=512, height_px=720)  # fmt: skip
    args.update(kw)
    with pytest.raises(ValueError) as e:
        fit_camera(**args)
    for w in words:
        assert w in str(e.value), (w, str(e.value))
    with pytest.raises(ValueError, match="view = 'behind'"):
        frame_scene("behind", 512, 720, *_scenes("default")[:2])
