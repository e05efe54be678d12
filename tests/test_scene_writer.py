"""The scene writer: its GLB, and what it sends when a frame changes (in place, no re-creation)."""

from __future__ import annotations

import io

import numpy as np
import pytest
import trimesh

from patchviz import api
from patchviz.export.scene_writer import SceneWriter, colour_bands, index_buffer, mesh_glb
from patchviz.scenario import default_scenario
from patchviz.viz.scene import DisplayOptions, build_patch_scene


def _grid_mesh(n_rows: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    y, x = np.meshgrid(np.arange(n_rows, dtype=float), np.arange(n, dtype=float), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.sin(x.ravel())], axis=1)
    r, i = np.meshgrid(np.arange(n_rows - 1), np.arange(n - 1), indexing="ij")
    v00 = (r * n + i).ravel()
    f = np.concatenate([np.stack([v00, v00 + 1, v00 + n], 1), np.stack([v00 + 1, v00 + n + 1, v00 + n], 1)])
    c = np.zeros((len(v), 4), dtype=np.uint8)
    c[:, 0] = np.arange(len(v)) % 256
    c[:, 3] = 255
    return v, f, c


@pytest.mark.parametrize("shape", [(5, 7), (300, 230)])  # 35 vertices (16-bit), 69000 (32-bit)
def test_glb_round_trips_through_a_gltf_reader(shape):
    v, f, c = _grid_mesh(*shape)
    glb = mesh_glb(v, f, c)
    assert len(index_buffer(f, len(v))) == f.size * (2 if len(v) <= 65535 else 4)
    mesh = trimesh.load(io.BytesIO(glb), file_type="glb", force="mesh", process=False)
    assert np.allclose(mesh.vertices, v.astype(np.float32))
    assert np.array_equal(mesh.faces, f)
    assert np.array_equal(mesh.visual.vertex_colors, c)


class _Handle:
    """A scene node as the writer sees it: assigned properties are recorded."""

    def __init__(self, log: list, name: str, kind: str, **props):
        self.name, self.kind, self.log = name, kind, log
        self.props = dict(props)
        self.removed = False

    def __setattr__(self, key, value):
        if key in ("name", "kind", "log", "props", "removed"):
            object.__setattr__(self, key, value)
            return
        self.props[key] = value
        self.log.append(("set", self.name, key))

    def remove(self):
        self.removed = True
        self.log.append(("remove", self.name))


class _Scene:
    def __init__(self):
        self.log: list = []
        self.nodes: dict[str, _Handle] = {}

    def _add(self, name, kind, **props):
        self.log.append(("add", name, kind))
        h = _Handle(self.log, name, kind, **props)
        self.nodes[name] = h
        return h

    def add_glb(self, name, glb, **kw):
        return self._add(name, "glb", glb_data=glb)

    def add_mesh_simple(self, name, vertices, faces, **kw):
        return self._add(name, "mesh", vertices=vertices, faces=faces)

    def add_line_segments(self, name, points, colors, **kw):
        return self._add(name, "lines", points=points, colors=colors)

    def add_label(self, name, text, position):
        return self._add(name, "label", text=text)


def _scene(sigma_y: float, grid: tuple[int, int]):
    scn = default_scenario().with_solve(grid=list(grid))
    s = scn.slip
    scn = scn.with_slip("theoretical", sigma_x=s.sigma_x, sigma_y=sigma_y, phi=0.0)
    return build_patch_scene(api.solve(scn), DisplayOptions(), scenario=scn)


@pytest.mark.parametrize("in_place", [True, False])
def test_a_new_frame_updates_the_nodes_it_changes(in_place):
    sc = _Scene()
    w = SceneWriter(sc, glb_in_place=in_place)
    first = _scene(0.1, (30, 10))
    w.write(first, "/patch")
    handles = dict(sc.nodes)
    sc.log.clear()
    w.write(first, "/patch")  # the same frame again: nothing is sent
    assert sc.log == []
    w.write(_scene(0.2, (30, 10)), "/patch")
    adds = [e for e in sc.log if e[0] == "add"]
    removes = [e for e in sc.log if e[0] == "remove"]
    if in_place:  # the live view: every node stays, the surface gets a new GLB
        assert adds == [] and removes == []
        assert sc.nodes["/patch/surface"] is handles["/patch/surface"]
    else:  # the playback: a new surface node, the old one removed in the same frame
        assert adds == [("add", "/patch/surface", "glb")] and removes == [("remove", "/patch/surface")]
    glb = sc.nodes["/patch/surface"].props["glb_data"]
    m = _scene(0.2, (30, 10)).meshes["/patch/surface"]
    assert glb == mesh_glb(m.vertices, m.faces, m.vertex_colors)
    # a finer grid (the frame at rest): the one-colour bound keeps its node, with new faces
    sc.log.clear()
    full = _scene(0.2, (60, 20))
    w.write(full, "/patch")
    assert ("add", "/patch/bound", "mesh") not in sc.log
    assert np.array_equal(sc.nodes["/patch/bound"].props["faces"], full.meshes["/patch/bound"].faces)
    assert np.array_equal(sc.nodes["/patch/bound"].props["vertices"], full.meshes["/patch/bound"].vertices)


def test_colour_bands_hold_every_face_in_its_palette_colour():
    m = _scene(0.1, (30, 10)).meshes["/patch/surface"]
    for most in (4, 16, 48, 256):
        bands = colour_bands("/patch/surface", m, most)
        assert 1 <= len(bands) <= most
        assert sum(len(b.faces) for _, b in bands) == len(m.faces)
        got = np.sort(np.concatenate([b.vertices[b.faces].reshape(-1, 9) for _, b in bands]), axis=0)
        assert np.array_equal(got, np.sort(m.vertices[m.faces].reshape(-1, 9), axis=0))  # the same triangles
        for name, b in bands:
            assert name == "/patch/surface_{:02x}{:02x}{:02x}".format(*b.color) and b.opacity == 1.0
            assert b.faces.max() < len(b.vertices) and len(np.unique(b.faces)) == len(b.vertices)
            # a face's colour is its vertices' mean colour, rounded by the palette's step
            mean = m.vertex_colors[m.faces, :3].astype(float).mean(axis=1)
            tri = {tuple(t) for t in b.vertices[b.faces].reshape(-1, 9).round(7)}
            own = np.array([tuple(t) in tri for t in m.vertices[m.faces].reshape(-1, 9).round(7)])
            if most >= 16:
                assert np.abs(mean[own] - np.array(b.color)).max() <= 32  # step 64 at most: half a step
    with pytest.raises(ValueError, match="colour_bands"):
        SceneWriter(_Scene(), colour_bands=-1)
    with pytest.raises(ValueError, match="exclude"):
        SceneWriter(_Scene(), glb_in_place=True, colour_bands=8)


def test_the_playback_bands_change_with_the_frame_and_none_is_a_glb():
    sc = _Scene()
    w = SceneWriter(sc, colour_bands=48)
    for sy in (0.05, 0.1, 0.2):
        frame = _scene(sy, (30, 10))
        w.write(frame, "/patch")
        live = {n for n, h in sc.nodes.items() if n.startswith("/patch/surface") and not h.removed}
        assert live == {n for n, _ in colour_bands("/patch/surface", frame.meshes["/patch/surface"], 48)}
        assert all(sc.nodes[n].kind == "mesh" for n in live)
