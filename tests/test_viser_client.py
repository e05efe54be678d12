"""The headless viser test client (tests/support/viser_client.py) against small viser servers."""

from __future__ import annotations

import dataclasses
import threading
import time
from typing import Any

import numpy as np
import pytest
import viser
import viser._messages as vm
import zstandard
from support.viser_client import ProtocolError, ViserTestClient, decode_frame, encode_message
from viser.infra._infra import _append_aligned_buffers

T = 5.0  # Generous per-wait timeout; the waits normally return within tens of milliseconds.

BASE_VERTICES = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.5, 1]], dtype=np.float32)
FACES = np.array([[0, 1, 2], [1, 3, 2], [0, 1, 4]], dtype=np.uint32)
SEGMENTS = np.arange(4 * 2 * 3, dtype=np.float32).reshape(4, 2, 3)
SEGMENT_COLOURS = np.full((4, 2, 3), 200, dtype=np.uint8)
PLOT_X = np.linspace(0.0, 1.0, 50)
READY = "<i>ready</i>"


@dataclasses.dataclass
class App:
    """A small viser app with a per-client GUI and scene; records what reaches the server."""

    server: viser.ViserServer
    events: list[tuple[Any, ...]] = dataclasses.field(default_factory=list)
    connected: list[int] = dataclasses.field(default_factory=list)
    disconnected: list[int] = dataclasses.field(default_factory=list)
    handles: dict[int, dict[str, Any]] = dataclasses.field(default_factory=dict)
    lock: threading.Lock = dataclasses.field(default_factory=threading.Lock)

    def record(self, *event: Any) -> None:
        with self.lock:
            self.events.append(event)

    def events_of(self, kind: str, client_id: int | None = None) -> list[tuple[Any, ...]]:
        with self.lock:
            return [e for e in self.events if e[0] == kind and (client_id is None or e[1] == client_id)]


def build_app(server: viser.ViserServer) -> App:
    app = App(server)
    server.gui.add_markdown("shared notes")
    server.scene.add_frame("/patch", show_axes=False)
    server.scene.add_label("/shared", "everyone")

    @server.on_client_connect
    def _(client: viser.ClientHandle) -> None:
        cid = client.client_id
        gui, scene = client.gui, client.scene
        slider = gui.add_slider("Speed", min=0.0, max=10.0, step=0.5, initial_value=1.0)
        number = gui.add_number("Count", initial_value=3.0, min=0.0, max=100.0, step=1.0)
        dropdown = gui.add_dropdown("Mode", options=("slow", "fast", "turbo"), initial_value="slow")
        checkbox = gui.add_checkbox("Show lines", initial_value=True)
        notify = gui.add_button("Notify")
        remove = gui.add_button("Remove mesh")
        markdown = gui.add_markdown("speed = 1.0")
        plot = gui.add_uplot(
            data=(PLOT_X, PLOT_X**2),
            series=(viser.uplot.Series(label="x"), viser.uplot.Series(label="y", stroke="red")),
            scales={"x": viser.uplot.Scale(time=False, auto=True), "y": viser.uplot.Scale(range=(0.0, 10.0))},
            title="response",
        )
        mesh = scene.add_mesh_simple("/patch/mesh", BASE_VERTICES, FACES, color=(200, 100, 50), side="double")
        lines = scene.add_line_segments("/patch/lines", SEGMENTS, SEGMENT_COLOURS, thickness=2.0)
        scene.add_label("/patch/label", f"client {cid}", position=(0.0, 0.0, 1.5))
        with app.lock:
            app.handles[cid] = {
                "slider": slider,
                "number": number,
                "dropdown": dropdown,
                "checkbox": checkbox,
            }

        @slider.on_update
        def _(event: viser.GuiEvent) -> None:
            value = event.target.value
            app.record("slider", event.client_id, value)
            with client.atomic():
                markdown.content = f"speed = {value}"
                mesh.vertices = BASE_VERTICES * value
                plot.data = (PLOT_X, value * PLOT_X**2)

        @number.on_update
        def _(event: viser.GuiEvent) -> None:
            app.record("number", event.client_id, event.target.value)

        @dropdown.on_update
        def _(event: viser.GuiEvent) -> None:
            app.record("dropdown", event.client_id, event.target.value)

        @checkbox.on_update
        def _(event: viser.GuiEvent) -> None:
            app.record("checkbox", event.client_id, event.target.value)
            lines.visible = event.target.value

        @notify.on_click
        def _(event: viser.GuiEvent) -> None:
            app.record("click", event.client_id)
            client.add_notification("Hello", f"from the server to client {event.client_id}")

        @remove.on_click
        def _(event: viser.GuiEvent) -> None:
            app.record("remove", event.client_id)
            mesh.remove()
            notify.remove()

        with app.lock:
            app.connected.append(cid)
        # Sentinel, queued last: the per-client buffer is FIFO, so once it arrives, all of the above
        # (including the pose/visibility messages that follow each scene node's creation) has too.
        gui.add_html(READY)

    @server.on_client_disconnect
    def _(client: viser.ClientHandle) -> None:
        with app.lock:
            app.disconnected.append(client.client_id)

    return app


@pytest.fixture(scope="module")
def app():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    assert server.get_port() != 0
    try:
        yield build_app(server)
    finally:
        server.stop()


def wait_built(c: ViserTestClient) -> int:
    """Wait until on_client_connect's GUI and scene have fully arrived; return the client id (the
    owner stamped on client.scene nodes)."""
    assert c.wait_for(lambda: c.find_gui(lambda g: g.props.get("content") == READY), T), c.messages
    return int(c.scene_node("/patch/label").owner)


def connect(app: App) -> tuple[ViserTestClient, int]:
    c = ViserTestClient(app.server.get_port())
    return c, wait_built(c)


# --------------------------------------------------------------------------------------------------
# Wire format, without a network: frames built the way viser's _message_producer builds them.


def producer_frame(messages: list[vm.Message], timestamp: float = 12.5) -> bytes:
    import msgspec

    buffers: list[memoryview] = []
    serialised = tuple(m.as_serializable_dict(buffers) for m in messages)
    inner = msgspec.msgpack.encode(
        {
            "messages": serialised,
            "timestampSec": timestamp,
            "binaryBufferLengths": tuple(b.nbytes for b in buffers),
        }
    )
    compressed = zstandard.ZstdCompressor(level=1).compress(inner)
    parts: list[bytes | memoryview] = [
        len(inner).to_bytes(8, "little"),
        len(compressed).to_bytes(8, "little"),
    ]
    parts.append(compressed)
    _append_aligned_buffers(parts, buffers, 16 + len(compressed))
    return b"".join(parts)


def test_decode_frame_matches_viser_encoder():
    odd = np.arange(7, dtype=np.uint8)  # 7 bytes: the next buffer needs alignment padding.
    vertices = np.random.default_rng(0).normal(size=(5, 3)).astype(np.float32)
    messages = [
        vm.SceneNodeUpdateMessage("/a", {"colors": odd}),
        vm.SceneNodeUpdateMessage("/m", {"vertices": vertices, "faces": FACES}),
        vm.GuiUpdateMessage("u", {"data": (PLOT_X, PLOT_X**2)}),
        vm.GuiUpdateMessage("v", {"value": 2.5}),
    ]
    frame = producer_frame(messages)
    decoded, timestamp = decode_frame(frame)
    assert timestamp == 12.5
    assert [m["type"] for m in decoded] == ["SceneNodeUpdateMessage"] * 2 + ["GuiUpdateMessage"] * 2
    np.testing.assert_array_equal(decoded[0]["updates"]["colors"], odd)
    got_v = decoded[1]["updates"]["vertices"]
    assert got_v.dtype == np.float32 and got_v.shape == (15,)  # The wire carries no shape.
    np.testing.assert_array_equal(got_v.reshape(5, 3), vertices)
    assert decoded[1]["updates"]["faces"].dtype == np.uint32
    x, y = decoded[2]["updates"]["data"]
    assert x.dtype == np.float64 and x.shape == (50,)
    np.testing.assert_array_equal(y, PLOT_X**2)
    assert decoded[3] == {"type": "GuiUpdateMessage", "uuid": "v", "updates": {"value": 2.5}}

    with pytest.raises(ProtocolError):
        decode_frame(frame[:-1])
    with pytest.raises(ProtocolError):
        decode_frame(frame + b"\0")
    with pytest.raises(ProtocolError):
        decode_frame(frame[:10])


def test_encoded_client_messages_deserialise_on_the_server():
    camera = {
        "type": "ViewerCameraMessage",
        "wxyz": (1.0, 0.0, 0.0, 0.0),
        "position": np.array([0.0, 0.0, 3.0]),
        "fov": 1.2,
        "near": 0.01,
        "far": 100.0,
        "image_height": 480,
        "image_width": 640,
        "look_at": [0, 0, 0],
        "up_direction": [0, 0, 1],
    }
    message = vm.Message.deserialize(encode_message(camera))
    assert isinstance(message, vm.ViewerCameraMessage) and message.position == (0.0, 0.0, 3.0)
    update = vm.Message.deserialize(
        encode_message({"type": "GuiUpdateMessage", "uuid": "u", "updates": {"value": np.float32(2)}})
    )
    assert isinstance(update, vm.GuiUpdateMessage) and update.updates == {"value": 2.0}


# --------------------------------------------------------------------------------------------------
# Against a live server.


def test_client_sees_per_client_gui_and_scene(app):
    c, cid = connect(app)
    with c:
        kinds = {
            "Speed": "slider",
            "Count": "number",
            "Mode": "dropdown",
            "Show lines": "checkbox",
            "Notify": "button",
            "Remove mesh": "button",
        }
        for label, kind in kinds.items():
            component = c.gui_by_label(label, kind)
            assert component is not None, label
            assert component.type == f"Gui{kind.capitalize()}Message"
        slider = c.gui_by_label("Speed", "GuiSliderMessage")
        assert (slider.props["min"], slider.props["max"], slider.props["step"]) == (0.0, 10.0, 0.5)
        assert c.gui_value(slider.uuid) == 1.0
        assert c.gui_value(c.gui_by_label("Mode").uuid) == "slow"
        assert c.gui_by_label("Mode").props["options"] == ["slow", "fast", "turbo"]
        assert c.gui_value(c.gui_by_label("Show lines").uuid) is True
        assert c.gui_by_label("Speed", "number") is None
        assert [b.label for b in c.find_gui(lambda g: g.kind == "button")] == ["Notify", "Remove mesh"]
        assert c.markdown_texts() == ["shared notes", "speed = 1.0"]

        (plot,) = c.uplots()
        assert plot.props["title"] == "response"
        x, y = plot.props["data"]
        assert x.dtype == np.float64 and x.shape == (50,) and y.shape == (50,)
        np.testing.assert_allclose(y, PLOT_X**2)
        assert [s["label"] for s in plot.props["series"]] == ["x", "y"]

        mesh = c.scene_node("/patch/mesh")
        assert mesh.kind == "mesh" and mesh.owner == str(cid) and not mesh.virtual
        assert mesh.props["vertices"].shape == (5, 3) and mesh.props["vertices"].dtype == np.float32
        assert mesh.props["faces"].shape == (3, 3) and mesh.props["faces"].dtype == np.uint32
        np.testing.assert_array_equal(mesh.props["vertices"], BASE_VERTICES)
        assert tuple(mesh.props["color"]) == (200, 100, 50) and mesh.props["side"] == "double"
        lines = c.scene_node("/patch/lines")
        assert lines.type == "LineSegmentsMessage" and lines.visible
        assert lines.props["points"].shape == (4, 2, 3) and lines.props["colors"].dtype == np.uint8
        np.testing.assert_array_equal(lines.props["points"], SEGMENTS)
        np.testing.assert_array_equal(lines.props["colors"], SEGMENT_COLOURS)
        label = c.scene_node("/patch/label")
        assert label.props["text"] == f"client {cid}" and label.position == (0.0, 0.0, 1.5)

        # server.scene is broadcast (owner ""); the real server frame "/patch" outranks the virtual
        # parent the client scope created for its children.
        assert c.scene_node("/shared").owner == "" and c.scene_node("/shared").props["text"] == "everyone"
        assert c.scene_node("/patch").owner == "" and not c.scene_node("/patch").virtual
        assert c.scene_node("/patch", owner=str(cid)).virtual
        assert {"/patch", "/patch/mesh", "/patch/lines", "/patch/label", "/shared"} <= set(c.scene_names())
        assert c.bytes_received > 0 and c.messages[0].t_recv <= c.messages[-1].t_recv
        assert not c.errors and not c.warnings


def test_slider_reaches_server_and_atomic_response_arrives_together(app):
    c, cid = connect(app)
    with c:
        slider = c.gui_by_label("Speed", "slider")
        mark = c.mark()
        c.set_gui_value(slider.uuid, 2.5)
        assert c.gui_value(slider.uuid) == 2.5  # Applied locally, as the browser does.
        assert c.wait_for(lambda: "speed = 2.5" in c.markdown_texts(), T)
        assert app.events_of("slider", cid) == [("slider", cid, 2.5)]
        assert app.handles[cid]["slider"].value == 2.5

        vertices = c.scene_node("/patch/mesh").props["vertices"]
        assert vertices.shape == (5, 3) and vertices.dtype == np.float32
        np.testing.assert_allclose(vertices, BASE_VERTICES * 2.5)
        np.testing.assert_allclose(c.uplots()[0].props["data"][1], 2.5 * PLOT_X**2)

        # client.atomic(): the markdown, vertex and plot updates travel in one frame.
        (md,) = [m for m in c.messages_since(mark, "GuiUpdateMessage") if "_markdown" in m.data["updates"]]
        (verts,) = c.messages_since(mark, "SceneNodeUpdateMessage")
        (plot,) = [m for m in c.messages_since(mark, "GuiUpdateMessage") if "data" in m.data["updates"]]
        assert md.frame == verts.frame == plot.frame
        assert verts.data["updates"]["vertices"].shape == (15,)  # The log keeps the wire form.
        assert all(m.index >= mark for m in c.messages_since(mark))

        latency = c.send_and_time(slider.uuid, 4.0, lambda: "speed = 4.0" in c.markdown_texts(), T)
        assert 0.0 < latency < T
        np.testing.assert_allclose(c.scene_node("/patch/mesh").props["vertices"], BASE_VERTICES * 4.0)
        with pytest.raises(ValueError):
            c.send_and_time(slider.uuid, 4.0, lambda: "speed = 4.0" in c.markdown_texts(), T)


def test_number_dropdown_checkbox_reach_server(app):
    c, cid = connect(app)
    with c:
        c.set_gui_value(c.gui_by_label("Count").uuid, 7)
        c.set_gui_value(c.gui_by_label("Mode").uuid, "turbo")
        c.set_gui_value(c.gui_by_label("Show lines").uuid, False)
        assert c.wait_for(lambda: len(app.events_of("checkbox", cid)) == 1, T)
        assert c.wait_for(lambda: not c.scene_node("/patch/lines").visible, T)
        assert app.events_of("number", cid) == [("number", cid, 7.0)]
        assert app.events_of("dropdown", cid) == [("dropdown", cid, "turbo")]
        assert app.events_of("checkbox", cid) == [("checkbox", cid, False)]
        handles = app.handles[cid]
        assert (handles["number"].value, handles["dropdown"].value, handles["checkbox"].value) == (
            7.0,
            "turbo",
            False,
        )
        assert c.gui_value(c.gui_by_label("Mode").uuid) == "turbo"


def test_button_click_notification_and_removals(app):
    c, cid = connect(app)
    with c:
        c.click_button(c.gui_by_label("Notify", "button").uuid)
        assert c.wait_for(lambda: len(c.notifications()) == 1, T)
        (note,) = c.notifications()
        assert (note.title, note.body, note.active) == ("Hello", f"from the server to client {cid}", True)
        assert app.events_of("click", cid) == [("click", cid)]

        c.click_button(c.gui_by_label("Remove mesh").uuid)
        assert c.wait_for(lambda: c.scene_node("/patch/mesh") is None, T)
        assert c.wait_for(lambda: c.gui_by_label("Notify") is None, T)
        assert "/patch/mesh" not in c.scene_names() and c.scene_node("/patch/lines") is not None
        assert app.events_of("remove", cid) == [("remove", cid)]


def test_two_clients_are_independent(app):
    a, id_a = connect(app)
    b, id_b = connect(app)
    with a, b:
        assert id_a != id_b
        per_client = {"Speed", "Count", "Mode", "Show lines", "Notify", "Remove mesh"}
        uuids_a = {g.uuid for g in a.find_gui(lambda g: g.label in per_client)}
        uuids_b = {g.uuid for g in b.find_gui(lambda g: g.label in per_client)}
        assert len(uuids_a) == len(uuids_b) == 6 and not uuids_a & uuids_b
        shared = [g.uuid for g in a.find_gui(lambda g: g.props.get("_markdown") == "shared notes")]
        assert shared == [g.uuid for g in b.find_gui(lambda g: g.props.get("_markdown") == "shared notes")]
        assert a.scene_node("/patch/label").props["text"] == f"client {id_a}"
        assert b.scene_node("/patch/label").props["text"] == f"client {id_b}"

        b_mark = b.mark()
        a.set_gui_value(a.gui_by_label("Speed").uuid, 6.0)
        assert a.wait_for(lambda: "speed = 6.0" in a.markdown_texts(), T)
        assert b.wait_quiet(0.2, T)
        assert b.markdown_texts() == ["shared notes", "speed = 1.0"]
        np.testing.assert_array_equal(b.scene_node("/patch/mesh").props["vertices"], BASE_VERTICES)
        assert b.messages_since(b_mark) == []
        assert (
            app.events_of("slider", id_a) == [("slider", id_a, 6.0)] and app.events_of("slider", id_b) == []
        )
        assert app.handles[id_b]["slider"].value == 1.0


def test_close_fires_on_client_disconnect(app):
    c, cid = connect(app)
    assert cid in app.connected and cid not in app.disconnected
    c.close()
    assert c.closed and c.close_code == 1000
    assert c.wait_for(lambda: cid in app.disconnected, T)
    c.close()  # Idempotent.


def test_on_client_connect_waits_for_the_first_camera_message(app):
    with ViserTestClient(app.server.get_port(), send_initial_camera=False) as c:
        # The server replays its broadcast state right away (shared GUI, server.scene) ...
        assert c.wait_for(lambda: "shared notes" in c.markdown_texts(), T)
        assert c.scene_node("/shared") is not None
        # ... but the per-client GUI only follows the first ViewerCameraMessage.
        before = len(app.connected)
        time.sleep(0.2)
        assert len(app.connected) == before and c.gui_by_label("Speed") is None
        sent = c.send_camera(position=(2.0, 0.0, 1.0), look_at=(0.0, 0.0, 0.0), fov=1.0)
        cid = wait_built(c)
        camera = app.server.get_clients()[cid].camera
        np.testing.assert_allclose(camera.position, (2.0, 0.0, 1.0))
        np.testing.assert_allclose(camera.wxyz, sent["wxyz"])
        # OpenCV convention: the camera's +Z axis points from the position to the look-at point.
        forward = viser.transforms.SO3(np.asarray(sent["wxyz"])).as_matrix()[:, 2]
        np.testing.assert_allclose(forward, -np.array([2.0, 0.0, 1.0]) / np.sqrt(5.0), atol=1e-9)


def test_version_mismatch_is_rejected(app):
    with pytest.raises(ConnectionError):
        ViserTestClient(app.server.get_port(), version="0.0.0", timeout=2.0)
    c = ViserTestClient(app.server.get_port(), version="0.0.0", send_initial_camera=False, wait_ready=False)
    assert c.wait_closed(T)
    assert c.close_code == 1002 and c.messages == []


def test_wait_quiet_and_message_log(app):
    c, _ = connect(app)
    with c:
        assert c.wait_quiet(0.1, T)
        mark = c.mark()
        assert c.messages_since(mark) == []
        n_bytes = c.bytes_received
        c.set_gui_value(c.gui_by_label("Speed").uuid, 3.0)
        found = c.wait_for_message("SceneNodeUpdateMessage", since=mark, timeout=T)
        assert found is not None and found.index >= mark and found.server_timestamp is not None
        assert c.bytes_received > n_bytes
        assert c.frames[-1].t_recv == c.messages[-1].t_recv
        t0 = time.perf_counter()
        assert not c.wait_for(lambda: False, 0.05)
        assert time.perf_counter() - t0 >= 0.05
