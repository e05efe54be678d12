"""The one scene writer: :class:`~patchviz.viz.scene.SceneData` into a viser scene.

The live explorer writes each frame of a browser tab into ``client.scene``; the offline HTML
playback writes each frame of a run into a throwaway server's scene, whose serializer records
the messages. Both go through :class:`SceneWriter`, so a frame looks the same in both.

What it sends. A node keeps its handle between frames and only what changed is sent:

- one-colour meshes update their vertices (and faces, when the grid changes) in place (the
  colour and opacity are the node's signature; a new signature replaces the node);
- per-vertex-coloured meshes are sent as a binary glTF, either as a new ``glb_data`` of the
  node (the live view; the client re-parses it) or as a new node (the playback); the GLB is assembled
  here from the vertex, colour and index arrays with the index buffer cached while the faces
  stay the same (the topology of a surface does not change while a slider moves), which
  costs a fraction of a trimesh export;
- line segments and labels update their points, colours, thickness, text and position in
  place, each only when it differs from what was last sent;
- nodes under ``prefix`` that the new scene no longer has are removed.

Ownership: one writer per scene and per thread of writing (a session's render worker, one
export), never shared; it holds no lock.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np

from ..viz.scene import MeshItem, SceneData

try:  # the messages that carry changed node properties (viser's own setters send them too)
    from viser._messages import SceneNodeUpdateMessage as _NodeUpdate
    from viser._messages import SetPositionMessage as _SetPosition
except ImportError:  # pragma: no cover - another viser layout: the plain setters are used
    _NodeUpdate = _SetPosition = None

_GLB_MAGIC = 0x46546C67  # "glTF"
_JSON_CHUNK = 0x4E4F534A
_BIN_CHUNK = 0x004E4942
_FLOAT, _UBYTE, _USHORT, _UINT = 5126, 5121, 5123, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


def set_props(handle: Any, **props: Any) -> None:
    """Assign scene-node properties in one update message.

    The values must already have the dtypes of the node's props (float32 points, uint8
    colours, str, float) and must not be modified afterwards (the writer builds new arrays every
    frame): viser's generic setter would cast, compare and copy each array and send one
    message per property, which costs more than building the frame's lines. Falls back to the
    plain setters when the handle does not look as expected."""
    impl = getattr(handle, "_impl", None)
    node_props = getattr(impl, "props", None)
    api = getattr(impl, "api", None)
    if _NodeUpdate is None or node_props is None or api is None or getattr(impl, "removed", False):
        for k, v in props.items():
            setattr(handle, k, v)
        return
    for k, v in props.items():
        setattr(node_props, k, v)
    api._queue_scene_message(_NodeUpdate(impl.name, dict(props)))


def set_position(handle: Any, position: tuple[float, float, float]) -> None:
    """``handle.position = position`` for a tuple of three finite floats that differs from the
    node's position (the writer compares with what it last sent): stored and queued as viser's
    setter does, without its casting and comparison. Falls back to the plain setter when the
    handle does not look as expected."""
    impl = getattr(handle, "_impl", None)
    current = getattr(impl, "position", None)
    api = getattr(impl, "api", None)
    if (
        _SetPosition is None
        or not isinstance(current, np.ndarray)
        or current.shape != (3,)
        or api is None
        or getattr(impl, "removed", False)
    ):
        handle.position = position
        return
    current[:] = position
    api._queue_scene_message(_SetPosition(impl.name, position))


def _same(a: np.ndarray | None, b: np.ndarray) -> bool:
    """Whether array ``a`` (what was last sent; None: nothing) holds the same values as ``b``
    of the same dtype and shape: the same object, or the same bytes (scene arrays are finite,
    so that is equality, up to the sign of zero, which at most sends an array again)."""
    if a is b:
        return True
    if a is None or a.shape != b.shape or a.dtype != b.dtype:
        return False
    return a.tobytes() == b.tobytes()


_SHORT_MAX = 65535  # vertices a 16-bit index can name


def index_buffer(faces: np.ndarray, n_vertices: int) -> bytes:
    """``faces`` as the GLB's index buffer: little-endian uint16 for at most 65536 vertices,
    uint32 beyond."""
    return np.ascontiguousarray(faces, dtype="<u2" if n_vertices <= _SHORT_MAX else "<u4").tobytes()


def _pad4(b: bytes, fill: bytes = b"\x00") -> bytes:
    return b + fill * (-len(b) % 4)


# the glTF JSON of :func:`mesh_glb` (what ``json.dumps(..., separators=(",", ":"))`` of its
# document gives), with the numbers that change from mesh to mesh left as fields
_GLB_JSON = (
    '{"asset":{"version":"2.0","generator":"patchviz"},"scene":0,"scenes":[{"nodes":[0]}],'
    '"nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0,"COLOR_0":1},'
    '"indices":2,"mode":4}]}],"buffers":[{"byteLength":%d}],"bufferViews":['
    '{"buffer":0,"byteOffset":0,"byteLength":%d,"target":' + str(_ARRAY_BUFFER) + "},"
    '{"buffer":0,"byteOffset":%d,"byteLength":%d,"target":' + str(_ARRAY_BUFFER) + "},"
    '{"buffer":0,"byteOffset":%d,"byteLength":%d,"target":' + str(_ELEMENT_ARRAY_BUFFER) + "}],"
    '"accessors":[{"bufferView":0,"componentType":' + str(_FLOAT) + ',"count":%d,"type":"VEC3",'
    '"min":[%s,%s,%s],"max":[%s,%s,%s]},{"bufferView":1,"componentType":' + str(_UBYTE) + ","
    '"normalized":true,"count":%d,"type":"VEC4"},{"bufferView":2,"componentType":%d,"count":%d,'
    '"type":"SCALAR"}]}'
)


def mesh_glb(
    vertices: np.ndarray, faces: np.ndarray, vertex_colors: np.ndarray, index_bytes: bytes | None = None
) -> bytes:
    """A binary glTF 2.0 of one triangle mesh with per-vertex RGBA colours (unlit geometry,
    viser's default material), in the coordinates given (viser's scene frame).

    ``vertices`` (n, 3) float, ``faces`` (m, 3) int, ``vertex_colors`` (n, 3|4) uint8;
    ``index_bytes`` is :func:`index_buffer` of ``faces`` (pass it to reuse a cached buffer).
    The indices are 16-bit when every vertex can be named so (fewer than 65536 vertices, which
    halves the largest part of a surface's GLB), 32-bit otherwise. The arrays are copied once,
    into the GLB."""
    v = np.ascontiguousarray(vertices, dtype="<f4")
    c = np.asarray(vertex_colors)
    if c.shape[1] == 3:
        c = np.concatenate([c, np.full((c.shape[0], 1), 255, dtype=np.uint8)], axis=1)
    c = np.ascontiguousarray(c, dtype=np.uint8)
    idx = index_bytes if index_bytes is not None else index_buffer(faces, v.shape[0])
    n = v.shape[0]
    wide = n > _SHORT_MAX
    n_idx = len(idx) // (4 if wide else 2)
    n_vb, n_cb = v.nbytes, c.nbytes
    # the bounds per coordinate (float32 values as Python floats); over the rows of a
    # transposed copy, which is several times cheaper than numpy's reduction along axis 0
    vt = v.T.copy()
    lo, hi = vt.min(axis=1).tolist(), vt.max(axis=1).tolist()
    off_c = n_vb
    off_i = off_c + n_cb
    js = (
        _GLB_JSON
        % (
            off_i + len(idx),
            n_vb,
            off_c,
            n_cb,
            off_i,
            len(idx),
            n,
            *map(repr, lo),
            *map(repr, hi),
            n,
            _UINT if wide else _USHORT,
            n_idx,
        )
    ).encode("ascii")
    js += b" " * (-len(js) % 4)
    n_bin = off_i + len(idx)
    pad = -n_bin % 4
    n_bin += pad
    total = 12 + 8 + len(js) + 8 + n_bin
    return b"".join(
        (
            struct.pack("<III", _GLB_MAGIC, 2, total),
            struct.pack("<II", len(js), _JSON_CHUNK),
            js,
            struct.pack("<II", n_bin, _BIN_CHUNK),
            v.reshape(-1).view(np.uint8).data,
            c.reshape(-1).data,
            idx,
            b"\x00" * pad,
        )
    )


MAX_COLOUR_BANDS = 256


def colour_bands(name: str, m: MeshItem, most: int) -> list[tuple[str, MeshItem]]:
    """``m`` (per-vertex colours) as at most ``most`` one-colour meshes: each face takes the mean
    of its vertices' RGB, rounded to the finest palette step (4, 8, 16, 32 or 64) that leaves at
    most ``most`` colours (beyond that the commonest ``most`` and the nearest of them); the faces
    of one colour form one mesh (its used vertices only), named ``{name}_{RRGGBB}`` after the
    palette colour, so that a band keeps its node from one frame to the next; opaque, as the
    live view's GLB is drawn (it has no material, so its vertex alpha and the mesh's opacity do
    not blend)."""
    fc = m.vertex_colors[m.faces, :3].astype(np.float32).mean(axis=1)  # (F, 3)
    for step in (4, 8, 16, 32, 64):
        q = np.clip(np.rint(fc / step) * step, 0, 255).astype(np.uint32)
        key = (q[:, 0] << 16) | (q[:, 1] << 8) | q[:, 2]
        keys, inverse = np.unique(key, return_inverse=True)
        if len(keys) <= most:
            break
    else:  # still too many: the commonest colours stay, every other face takes its nearest one
        keep = np.sort(np.argsort(np.bincount(inverse))[::-1][:most])
        palette = q[np.unique(inverse, return_index=True)[1]][keep].astype(np.float32)  # (most, 3)
        nearest = np.argmin(((q[:, None, :].astype(np.float32) - palette[None]) ** 2).sum(axis=2), axis=1)
        keys, inverse = keys[keep], nearest
    order = np.argsort(inverse, kind="stable")
    bounds = np.searchsorted(inverse[order], np.arange(len(keys) + 1))
    out = []
    for j, k in enumerate(keys):
        faces = m.faces[order[bounds[j] : bounds[j + 1]]]
        used, local = np.unique(faces, return_inverse=True)
        r, g, b = ((int(k) >> sh) & 255 for sh in (16, 8, 0))
        out.append((
            f"{name}_{int(k):06x}",
            MeshItem(
                vertices=np.ascontiguousarray(m.vertices[used]),
                faces=local.reshape(-1, 3).astype(np.uint32),
                color=(r, g, b),
                opacity=1.0,
                double_sided=m.double_sided,
            ),
        ))  # fmt: skip
    return out


class SceneWriter:
    """Writes scenes into one viser scene API (``client.scene`` or a server's ``scene``)."""

    def __init__(self, scene_api: Any, glb_in_place: bool = False, colour_bands: int = 0):
        """How a per-vertex-coloured mesh (the stress surface) is written:

        - ``glb_in_place``: as a GLB whose node gets the new ``glb_data`` when it changes (the
          live view: no remove and re-create per frame);
        - ``colour_bands`` > 0: as at most that many one-colour meshes, the faces grouped by
          their colour rounded to a palette (:func:`colour_bands`). The offline playback does
          this: a browser hides a GLB from the moment its data changes until it has parsed the
          new one, which in software WebGL outlasts a drawn frame, so frames showed no surface;
          a one-colour mesh is drawn in the frame that changes it;
        - neither: as a GLB whose node is replaced."""
        if glb_in_place and colour_bands:
            raise ValueError("SceneWriter: glb_in_place and colour_bands exclude each other")
        if not (isinstance(colour_bands, int) and 0 <= colour_bands <= MAX_COLOUR_BANDS):
            raise ValueError(
                f"SceneWriter: colour_bands = {colour_bands!r}; "
                f"valid range: integer in [0, {MAX_COLOUR_BANDS}]"
            )
        self.api = scene_api
        self.glb_in_place = glb_in_place
        self.colour_bands = colour_bands
        self._nodes: dict[str, tuple[Any, str, Any]] = {}  # name -> (handle, kind, signature)
        self._sent: dict[str, Any] = {}  # name -> the last values sent (skip unchanged ones)
        self._index: dict[str, tuple[np.ndarray, bytes, int]] = {}  # name -> (faces, index buffer, vertices)
        self._faces: dict[str, tuple[np.ndarray]] = {}  # one-colour mesh name -> (faces last sent,)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._nodes)

    def clear(self) -> None:
        """Forget the handles (the scene they belong to is gone with its client)."""
        self._nodes.clear()
        self._sent.clear()
        self._index.clear()
        self._faces.clear()

    def _index_bytes(self, name: str, faces: np.ndarray, n_vertices: int) -> bytes:
        """:func:`index_buffer` of ``faces``, from the cache while the node's faces and its
        number of vertices are unchanged."""
        hit = self._index.get(name)
        if hit is not None and hit[2] == n_vertices and _same(hit[0], faces):
            return hit[1]
        b = index_buffer(faces, n_vertices)
        self._index[name] = (
            faces if not faces.flags.writeable else np.array(faces, copy=True),
            b,
            n_vertices,
        )
        return b

    def _mesh(self, name: str, m: MeshItem) -> None:
        old = self._nodes.get(name)
        if m.vertex_colors is not None:
            glb = mesh_glb(
                m.vertices, m.faces, m.vertex_colors, self._index_bytes(name, m.faces, len(m.vertices))
            )
            if old is not None and old[1] == "glb" and self.glb_in_place:
                if self._sent.get(name) != glb:  # else: the same surface as the last frame
                    # the client re-parses a node's GLB when its data changes, so the node
                    # stays and only its data is sent (no remove and re-create bookkeeping)
                    set_props(old[0], glb_data=glb)
                    self._sent[name] = glb
                return
            if old is not None and old[1] == "glb" and self._sent.get(name) == glb:
                return  # the same surface as the last frame
            if old is not None:
                old[0].remove()
            handle = self.api.add_glb(name, glb, cast_shadow=False, receive_shadow=False)
            self._nodes[name] = (handle, "glb", None)
            self._sent[name] = glb
            return
        sig = (m.color, round(m.opacity, 4), m.double_sided)
        if old is not None and old[1] == "simple" and old[2] == sig:
            # in place, also when the grid changes (the client re-sizes the node's buffers)
            changed: dict[str, Any] = {}
            if not _same(self._sent.get(name), m.vertices):
                changed["vertices"] = m.vertices
            faces0 = self._faces.get(name)
            if faces0 is None or not _same(faces0[0], m.faces):
                changed["faces"] = m.faces
                self._faces[name] = (m.faces,)
            if changed:
                set_props(old[0], **changed)
                self._sent[name] = m.vertices
            return
        if old is not None:
            old[0].remove()
        handle = self.api.add_mesh_simple(
            # opacity None: an opaque material (a transparent one, even at opacity 1, is sorted
            # with the translucent meshes and can hide behind one drawn before it)
            name, m.vertices, m.faces, color=tuple(int(c) for c in m.color),
            opacity=None if m.opacity >= 1.0 else m.opacity,
            side="double" if m.double_sided else "front", flat_shading=False,
            cast_shadow=False, receive_shadow=False,
        )  # fmt: skip
        self._nodes[name] = (handle, "simple", sig)
        self._sent[name] = m.vertices
        self._faces[name] = (m.faces,)

    def write(self, scene: SceneData, prefix: str) -> None:
        """Write ``scene``; remove the nodes under ``prefix`` that it no longer has."""
        seen = set()
        for name, m in scene.meshes.items():
            if self.colour_bands and m.vertex_colors is not None:
                for band_name, band in colour_bands(name, m, self.colour_bands):
                    seen.add(band_name)
                    self._mesh(band_name, band)
                continue
            seen.add(name)
            self._mesh(name, m)
        for name, ln in scene.lines.items():
            seen.add(name)
            old = self._nodes.get(name)
            if old is not None and old[1] == "lines":  # update in place: no new handle
                handle = old[0]
                last = self._sent.get(name, (None, None))
                changed: dict[str, Any] = {}
                if not _same(last[0], ln.points):
                    changed["points"] = ln.points
                if not _same(last[1], ln.colors):
                    changed["colors"] = ln.colors
                if old[2] != ln.thickness:
                    changed["thickness"] = float(ln.thickness)
                    self._nodes[name] = (handle, "lines", ln.thickness)
                if changed:
                    set_props(handle, **changed)
                self._sent[name] = (ln.points, ln.colors)
                continue
            if old is not None:
                old[0].remove()
            handle = self.api.add_line_segments(
                name, ln.points, ln.colors, thickness=ln.thickness, thickness_units="screen"
            )
            self._nodes[name] = (handle, "lines", ln.thickness)
            self._sent[name] = (ln.points, ln.colors)
        for name, lb in scene.labels.items():
            seen.add(name)
            old = self._nodes.get(name)
            pos = tuple(float(c) for c in lb.position)
            if old is not None and old[1] == "label":
                if old[2] != lb.text:
                    set_props(old[0], text=lb.text)
                    self._nodes[name] = (old[0], "label", lb.text)
                if self._sent.get(name) != pos:
                    set_position(old[0], pos)
                    self._sent[name] = pos
                continue
            if old is not None:
                old[0].remove()
            self._nodes[name] = (self.api.add_label(name, lb.text, position=pos), "label", lb.text)
            self._sent[name] = pos
        for name in [n for n in self._nodes if n.startswith(prefix) and n not in seen]:
            self._nodes.pop(name)[0].remove()
            self._sent.pop(name, None)
            self._index.pop(name, None)
            self._faces.pop(name, None)
