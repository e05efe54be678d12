"""Headless client for viser's websocket protocol, for server tests and benchmarks.

It connects like the browser does, keeps a model of what the browser would show (GUI components,
scene nodes, notifications) and sends the messages the browser sends for user input, so servers can
be tested without a browser::

    with ViserTestClient(server.get_port()) as c:
        assert c.wait_for(lambda: c.gui_by_label("Speed", "slider") is not None)
        slider = c.gui_by_label("Speed", "slider")
        dt = c.send_and_time(slider.uuid, 2.0, lambda: "2.0" in c.markdown_texts()[0])

Protocol, as implemented by the installed viser (checked against 1.1.1: ``viser/infra/_infra.py``
``_message_producer``/``_message_consumer``, ``viser/_messages.py`` and the browser sources under
``viser/client/src``: ``WebsocketClientWorker.ts``, ``BinaryMessageDecode.ts``, ``MessageHandler.tsx``,
``ControlPanel/GuiState.ts``, ``SceneTreeState.ts``, ``components/Button.tsx``):

* The websocket lives on the HTTP port; the client offers the subprotocol ``viser-v<viser.__version__>``
  and a mismatch is accepted and then closed by the server with code 1002.
* Client -> server: one binary websocket message per viser message, a msgpack map
  ``{"type": "<MessageClass>", <field>: ...}``.  The server rebuilds the dataclass from it, so every
  ``__init__`` field must be present and no unknown key may appear (either error kills the connection).
* ``on_client_connect`` fires only after the first ``ViewerCameraMessage`` (all nine fields).
* Server -> client: one binary websocket message per window of messages::

      [u64 LE] length of the msgpack payload, uncompressed
      [u64 LE] length of the zstd frame
      [zstd frame] msgpack {"messages": [...], "timestampSec": <server perf_counter>,
                            "binaryBufferLengths": [...]}
      [binary buffers, each zero-padded to start at a multiple of 8 bytes from the start of the
       websocket message]

  numpy arrays inside the messages are replaced by ``{"__binary_index": i, "dtype": "<f4"}``: the
  buffer holds the flat C-order bytes and **no shape**.  The client turns them into read-only numpy
  views of the frame; the state model reshapes the fields whose trailing shape is fixed by
  ``viser/_messages.py`` (mesh vertices/faces -> (-1, 3), line segment points/colours -> (-1, 2, 3), ...,
  see ``ARRAY_TRAILING_SHAPES``), the raw message log keeps the flat arrays exactly as sent.
* User input: a slider / number / dropdown / checkbox / text change is
  ``{"type": "GuiUpdateMessage", "uuid": u, "updates": {"value": v}}``; the browser applies the value
  to its own state first (the server does not echo it back to the sender). A button click is the same
  message with ``{"value": True}`` and no local change.
* State updates: ``GuiUpdateMessage.updates`` sets ``value`` (top level) or keys of ``props``;
  ``SceneNodeUpdateMessage.updates`` sets keys of ``props``; poses and visibility come as
  ``SetPositionMessage`` / ``SetOrientationMessage`` / ``SetSceneNodeVisibilityMessage``; removals are
  ``GuiRemoveMessage`` (one element, no cascade) and ``RemoveSceneNodeMessage`` (the named node and
  its same-owner descendants).
* Scene nodes carry ``owner`` ("" for ``server.scene``, ``str(client_id)`` for ``client.scene``) and
  ``virtual`` (auto-created parent frames). A name holds one variant per owner; the displayed one is
  ranked real client > real broadcast > virtual client > virtual broadcast, and updates/removals address
  ``(name, owner)``.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

import msgspec
import numpy as np
import viser
import viser._messages as _vm
import websockets.exceptions
import zstandard
from websockets.sync.client import ClientConnection, connect

__all__ = [
    "ARRAY_TRAILING_SHAPES",
    "FrameInfo",
    "GuiComponent",
    "Notification",
    "ProtocolError",
    "ReceivedMessage",
    "SceneNode",
    "ViserTestClient",
    "decode_frame",
    "encode_message",
]


class ProtocolError(RuntimeError):
    """A server frame that does not follow the wire format."""


# --------------------------------------------------------------------------------------------------
# Message catalogue, taken from the installed viser so that new component types are picked up.

_ALL_MESSAGE_CLASSES = {cls.__name__: cls for cls in _vm.Message.get_subclasses()}
GUI_COMPONENT_TYPES = frozenset(
    n for n, c in _ALL_MESSAGE_CLASSES.items() if "GuiComponentMessage" in c._tags
)
SCENE_NODE_TYPES = frozenset(n for n, c in _ALL_MESSAGE_CLASSES.items() if "SceneNodeMessage" in c._tags)

# Trailing shapes of array props, from the field docs in viser/_messages.py. A flat wire array whose
# size is a multiple of the trailing size is reshaped to (-1, *trailing). "colors"-like fields that may
# also be a single (3,) colour are kept (3,) when they hold exactly 3 values.
ARRAY_TRAILING_SHAPES: dict[tuple[str, str], tuple[int, ...]] = {
    ("MeshMessage", "vertices"): (3,),
    ("MeshMessage", "faces"): (3,),
    ("SkinnedMeshMessage", "vertices"): (3,),
    ("SkinnedMeshMessage", "faces"): (3,),
    ("SkinnedMeshMessage", "bone_wxyzs"): (4,),
    ("SkinnedMeshMessage", "bone_positions"): (3,),
    ("SkinnedMeshMessage", "skin_indices"): (4,),
    ("SkinnedMeshMessage", "skin_weights"): (4,),
    ("BatchedMeshesMessage", "vertices"): (3,),
    ("BatchedMeshesMessage", "faces"): (3,),
    ("BatchedMeshesMessage", "batched_wxyzs"): (4,),
    ("BatchedMeshesMessage", "batched_positions"): (3,),
    ("BatchedMeshesMessage", "batched_colors"): (3,),
    ("BatchedGlbMessage", "batched_wxyzs"): (4,),
    ("BatchedGlbMessage", "batched_positions"): (3,),
    ("BatchedAxesMessage", "batched_wxyzs"): (4,),
    ("BatchedAxesMessage", "batched_positions"): (3,),
    ("PointCloudMessage", "points"): (3,),
    ("PointCloudMessage", "colors"): (3,),
    ("LineSegmentsMessage", "points"): (2, 3),
    ("LineSegmentsMessage", "colors"): (2, 3),
    ("ArrowMessage", "points"): (2, 3),
    ("ArrowMessage", "colors"): (3,),
    ("CatmullRomSplineMessage", "points"): (3,),
    ("CubicBezierSplineMessage", "points"): (3,),
    ("CubicBezierSplineMessage", "control_points"): (3,),
}
_SINGLE_COLOUR_FIELDS = {"colors", "batched_colors"}


def _shape_array(node_type: str, key: str, value: Any) -> Any:
    trailing = ARRAY_TRAILING_SHAPES.get((node_type, key))
    if trailing is None or not isinstance(value, np.ndarray) or value.ndim != 1:
        return value
    per_item = math.prod(trailing)
    if value.size % per_item != 0:
        return value
    if key in _SINGLE_COLOUR_FIELDS and value.size == 3 and trailing == (3,):
        return value
    return value.reshape((-1, *trailing))


def _shape_props(node_type: str, props: dict[str, Any]) -> dict[str, Any]:
    return {k: _shape_array(node_type, k, v) for k, v in props.items()}


# --------------------------------------------------------------------------------------------------
# Wire format.

_HEADER = 16


def _resolve_binary(obj: Any, frame: bytes, offsets: list[int], lengths: list[int]) -> Any:
    """Replace ``{"__binary_index": i, "dtype": d}`` placeholders by numpy views of ``frame``
    (same test as viser's ``is_binary_placeholder`` and the browser's BinaryMessageDecode.ts)."""
    if isinstance(obj, dict):
        if "__binary_index" in obj and "dtype" in obj:
            index = obj["__binary_index"]
            if not isinstance(index, int) or not 0 <= index < len(lengths):
                raise ProtocolError(f"binary index {index!r} out of range ({len(lengths)} buffers)")
            dtype = np.dtype(obj["dtype"])
            nbytes = lengths[index]
            if nbytes % dtype.itemsize:
                raise ProtocolError(f"buffer {index}: {nbytes} bytes is not a whole number of {dtype}")
            if nbytes == 0:
                return np.empty(0, dtype=dtype)
            return np.frombuffer(frame, dtype=dtype, count=nbytes // dtype.itemsize, offset=offsets[index])
        return {k: _resolve_binary(v, frame, offsets, lengths) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_resolve_binary(v, frame, offsets, lengths) for v in obj]
    return obj


def decode_frame(
    frame: bytes, decompressor: zstandard.ZstdDecompressor | None = None
) -> tuple[list[dict[str, Any]], float | None]:
    """Decode one server -> client websocket message into ``(messages, server_timestamp)``.

    Arrays become read-only numpy views of ``frame`` (flat, as on the wire). Raises ProtocolError
    when the lengths in the header, the zstd payload or the binary section do not add up.
    """
    if not isinstance(frame, (bytes, bytearray)):
        raise ProtocolError(f"expected a binary frame, got {type(frame).__name__}")
    frame = bytes(frame)
    if len(frame) < _HEADER:
        raise ProtocolError(f"frame of {len(frame)} bytes is shorter than the 16-byte header")
    raw_len = int.from_bytes(frame[0:8], "little")
    comp_len = int.from_bytes(frame[8:16], "little")
    if _HEADER + comp_len > len(frame):
        raise ProtocolError(f"compressed length {comp_len} exceeds frame of {len(frame)} bytes")
    dctx = decompressor if decompressor is not None else zstandard.ZstdDecompressor()
    try:
        inner = dctx.decompress(frame[_HEADER : _HEADER + comp_len], max_output_size=raw_len)
    except zstandard.ZstdError as e:
        raise ProtocolError(f"zstd payload does not decompress: {e}") from e
    if len(inner) != raw_len:
        raise ProtocolError(f"msgpack payload is {len(inner)} bytes, header says {raw_len}")
    payload = msgspec.msgpack.decode(inner)
    if not isinstance(payload, dict) or not isinstance(payload.get("messages"), list):
        raise ProtocolError("payload is not a map with a 'messages' list")
    lengths = list(payload.get("binaryBufferLengths") or ())
    offsets: list[int] = []
    offset = _HEADER + comp_len
    for n in lengths:
        offset += (-offset) % 8  # Each buffer starts 8-byte aligned, measured from the frame start.
        offsets.append(offset)
        offset += n
    if offset != len(frame):
        raise ProtocolError(f"binary section ends at byte {offset}, frame has {len(frame)} bytes")
    messages = payload["messages"]
    if lengths:
        messages = [_resolve_binary(m, frame, offsets, lengths) for m in messages]
    return messages, payload.get("timestampSec")


def _to_wire(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _to_wire(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_wire(v) for v in value]
    return value


def encode_message(message: dict[str, Any]) -> bytes:
    """Encode a client -> server message (a map with "type") the way the browser does."""
    if not isinstance(message.get("type"), str):
        raise ValueError("a message needs a 'type' naming its viser message class")
    return msgspec.msgpack.encode(_to_wire(message))


# --------------------------------------------------------------------------------------------------
# State records. They are immutable snapshots: an update replaces the record, so what a query
# returned never changes under the caller.


@dataclasses.dataclass(frozen=True)
class ReceivedMessage:
    index: int  # Position in the client's message log (see mark()).
    frame: int  # Index of the websocket message it arrived in.
    t_recv: float  # time.perf_counter() when that websocket message was received.
    server_timestamp: float | None  # The server's time.perf_counter() when it sent the frame.
    type: str
    data: dict[str, Any] | None  # Decoded message, arrays flat as on the wire; None if not kept.


@dataclasses.dataclass(frozen=True)
class FrameInfo:
    index: int
    t_recv: float
    nbytes: int
    first_message: int
    n_messages: int
    server_timestamp: float | None


def _short_kind(type_name: str) -> str:
    name = type_name[: -len("Message")] if type_name.endswith("Message") else type_name
    return (name[3:] if name.startswith("Gui") else name).lower()


@dataclasses.dataclass(frozen=True)
class GuiComponent:
    uuid: str
    type: str  # Message class, e.g. "GuiSliderMessage".
    container_uuid: str | None
    props: dict[str, Any]
    value: Any  # None for components without a value (markdown, folders, plots, ...).
    has_value: bool
    message_index: int  # Index of the creating message in the log.

    @property
    def kind(self) -> str:
        """Short lower-case type: "slider", "number", "dropdown", "checkbox", "button", "uplot", ..."""
        return _short_kind(self.type)

    @property
    def label(self) -> str | None:
        return self.props.get("label")


@dataclasses.dataclass(frozen=True)
class SceneNode:
    name: str
    type: str  # Message class, e.g. "MeshMessage".
    owner: str  # "" for server.scene, str(client_id) for client.scene.
    virtual: bool
    props: dict[str, Any]
    wxyz: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)
    position: tuple[float, ...] = (0.0, 0.0, 0.0)
    visible: bool = True
    message_index: int = -1  # the message that created the node
    update_index: int = -1  # the last message that created it or changed one of its props

    @property
    def kind(self) -> str:
        """Short lower-case type: "mesh", "linesegments", "label", "frame", ..."""
        return _short_kind(self.type)

    @property
    def rank(self) -> int:
        """Display rank (SceneTreeState.ts variantRank): real client > real broadcast > virtual."""
        return (0 if self.virtual else 2) + (1 if self.owner != "" else 0)


@dataclasses.dataclass(frozen=True)
class Notification:
    uuid: str
    props: dict[str, Any]
    active: bool  # False once RemoveNotificationMessage arrived.

    @property
    def title(self) -> str:
        return self.props.get("title", "")

    @property
    def body(self) -> str:
        return self.props.get("body", "")


def _type_matches(component: GuiComponent, type_: str | None) -> bool:
    if type_ is None:
        return True
    return component.type == type_ or component.kind == type_.lower()


def _look_at_wxyz(position: np.ndarray, look_at: np.ndarray, up: np.ndarray) -> tuple[float, ...]:
    """Orientation of T_world_camera in the OpenCV convention (+Z forward, +Y down)."""
    forward = look_at - position
    if np.linalg.norm(forward) < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-12:  # Looking along the up direction: pick any right vector.
        right = np.cross(forward, np.array([1.0, 0.0, 0.0]))
        if np.linalg.norm(right) < 1e-12:
            right = np.cross(forward, np.array([0.0, 1.0, 0.0]))
    right = right / np.linalg.norm(right)
    down = np.cross(forward, right)
    rotation = np.stack([right, down, forward], axis=1)
    return tuple(float(x) for x in viser.transforms.SO3.from_matrix(rotation).wxyz)


class _Watcher:
    __slots__ = ("predicate", "event", "t_hit", "error")

    def __init__(self, predicate: Callable[[], bool]) -> None:
        self.predicate = predicate
        self.event = threading.Event()
        self.t_hit: float | None = None
        self.error: BaseException | None = None


# --------------------------------------------------------------------------------------------------


class ViserTestClient:
    """A synchronous, thread-safe stand-in for a browser tab connected to a viser server.

    A background thread receives and decodes every frame and applies it to the state model under a
    lock; all queries return snapshots. Predicates given to ``wait_for`` / ``send_and_time`` are
    evaluated after each received frame (in the receiver thread, so they must be quick and must not
    block) and every ``poll`` seconds (for predicates on state outside the client).
    """

    DEFAULT_CAMERA: dict[str, Any] = {
        # Browser defaults (client/src/InitialCameraState.ts), OpenCV T_world_camera.
        "position": (3.0, 3.0, 3.0),
        "look_at": (0.0, 0.0, 0.0),
        "up_direction": (0.0, 0.0, 1.0),
        "fov": 75.0 * math.pi / 180.0,
        "near": 0.01,
        "far": 1000.0,
        "image_height": 480,
        "image_width": 640,
    }

    def __init__(
        self,
        port: int,
        host: str = "127.0.0.1",
        *,
        timeout: float = 5.0,
        send_initial_camera: bool = True,
        wait_ready: bool = True,
        keep_payloads: bool = True,
        version: str | None = None,
        poll: float = 0.005,
        headers: dict[str, str] | None = None,
    ) -> None:
        """Connect to ws://host:port and (by default) send the first camera message, which makes the
        server run on_client_connect, then wait for the end of the server's replay backlog
        (ReplayDoneMessage). ``keep_payloads=False`` keeps only types and times in the message log
        (for long benchmarks); ``version`` overrides the subprotocol version (to test rejection);
        ``headers`` go with the websocket handshake (e.g. a ``Cookie``, as a browser sends it)."""
        self.host = host
        self.port = int(port)
        self.poll = float(poll)
        self.keep_payloads = keep_payloads
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._send_lock = threading.Lock()
        self._decompressor = zstandard.ZstdDecompressor()

        self._messages: list[ReceivedMessage] = []
        self._frames: list[FrameInfo] = []
        self._bytes_received = 0
        self._last_recv: float | None = None
        self._gui: dict[str, GuiComponent] = {}
        self._scene: dict[tuple[str, str], SceneNode] = {
            ("", ""): SceneNode(name="", type="FrameMessage", owner="", virtual=False, props={})
        }
        self._notifications: dict[str, Notification] = {}
        self._modals: dict[str, dict[str, Any]] = {}
        self._panels: dict[str, dict[str, Any]] = {}
        self._commands: dict[str, dict[str, Any]] = {}
        self._replay_done = False
        self._watchers: list[_Watcher] = []
        self.errors: list[BaseException] = []  # Decode/apply errors in the receiver thread.
        self.warnings: list[str] = []  # Updates the browser would reject (unknown uuid/prop).
        self.close_code: int | None = None
        self.close_reason: str | None = None
        self._closed = threading.Event()

        cam = dict(self.DEFAULT_CAMERA)
        cam["wxyz"] = None
        self._camera = cam

        self.subprotocol = f"viser-v{version if version is not None else viser.__version__}"
        self._ws: ClientConnection = connect(
            f"ws://{host}:{self.port}",
            subprotocols=[self.subprotocol],  # type: ignore[list-item]
            max_size=None,
            compression=None,
            additional_headers=headers,
            open_timeout=timeout,
            close_timeout=timeout,
        )
        self._thread = threading.Thread(
            target=self._receive_loop, name=f"viser-test-client:{port}", daemon=True
        )
        self._thread.start()
        try:
            if send_initial_camera:
                self.send_camera()
            if wait_ready and not self.wait_ready(timeout):
                raise ConnectionError(
                    f"no ReplayDoneMessage from ws://{host}:{port} within {timeout} s"
                    f" (close code {self.close_code}, reason {self.close_reason!r})"
                )
        except BaseException:
            self.close()
            raise

    # ---------------------------------------------------------------------------------- lifecycle

    def close(self, timeout: float = 5.0) -> None:
        """Close the websocket (code 1000) and join the receiver thread. Idempotent."""
        try:
            self._ws.close()
        except Exception:  # Closing an already broken connection.
            pass
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def __enter__(self) -> ViserTestClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """True once the connection is closed (by either side)."""
        return self._closed.is_set()

    def wait_closed(self, timeout: float = 5.0) -> bool:
        return self._closed.wait(timeout)

    def wait_ready(self, timeout: float = 5.0) -> bool:
        """Wait for ReplayDoneMessage, the server's end-of-backlog marker for this connection; False
        on timeout or if the connection closed first (e.g. code 1002 for a version mismatch)."""
        self.wait_for(lambda: self._replay_done or self.closed, timeout)
        return self._replay_done

    # ---------------------------------------------------------------------------------- receiving

    def _receive_loop(self) -> None:
        try:
            while True:
                try:
                    frame = self._ws.recv()
                except websockets.exceptions.ConnectionClosed:
                    break
                t_recv = time.perf_counter()
                try:
                    messages, server_ts = decode_frame(frame, self._decompressor)  # type: ignore[arg-type]
                except Exception as e:  # Recorded; the loop keeps going.
                    with self._lock:
                        self.errors.append(e)
                        self._bytes_received += len(frame)
                    continue
                self._ingest(frame, t_recv, messages, server_ts)
        finally:
            self.close_code = self._ws.close_code
            self.close_reason = self._ws.close_reason
            with self._changed:
                self._closed.set()
                self._run_watchers(time.perf_counter())
                self._changed.notify_all()

    def _ingest(
        self, frame: bytes | str, t_recv: float, messages: list[dict[str, Any]], server_ts: Any
    ) -> None:
        with self._changed:
            frame_index = len(self._frames)
            first = len(self._messages)
            for msg in messages:
                mtype = msg.get("type", "?") if isinstance(msg, dict) else "?"
                index = len(self._messages)
                self._messages.append(
                    ReceivedMessage(
                        index=index,
                        frame=frame_index,
                        t_recv=t_recv,
                        server_timestamp=server_ts,
                        type=mtype,
                        data=msg if self.keep_payloads else None,
                    )
                )
                try:
                    self._apply(msg, index)
                except Exception as e:  # Recorded; later messages still apply.
                    self.errors.append(e)
            self._frames.append(
                FrameInfo(
                    index=frame_index,
                    t_recv=t_recv,
                    nbytes=len(frame),
                    first_message=first,
                    n_messages=len(messages),
                    server_timestamp=server_ts,
                )
            )
            self._bytes_received += len(frame)
            self._last_recv = t_recv
            # The whole window is applied before any predicate sees it (client.atomic() semantics).
            self._run_watchers(t_recv)
            self._changed.notify_all()

    def _run_watchers(self, t: float) -> None:
        for watcher in list(self._watchers):
            if watcher.event.is_set():
                continue
            try:
                hit = bool(watcher.predicate())
            except Exception as e:  # Re-raised in the waiting thread.
                watcher.error = e
                watcher.event.set()
                continue
            if hit:
                watcher.t_hit = t
                watcher.event.set()

    def _apply(self, msg: dict[str, Any], index: int) -> None:
        mtype = msg["type"]
        if mtype in GUI_COMPONENT_TYPES:
            self._gui[msg["uuid"]] = GuiComponent(
                uuid=msg["uuid"],
                type=mtype,
                container_uuid=msg.get("container_uuid"),
                props=dict(msg.get("props") or {}),
                value=msg.get("value"),
                has_value="value" in msg,
                message_index=index,
            )
        elif mtype in SCENE_NODE_TYPES:
            owner = msg.get("owner", "")
            self._scene[(msg["name"], owner)] = SceneNode(
                name=msg["name"],
                type=mtype,
                owner=owner,
                virtual=bool(msg.get("virtual", False)),
                props=_shape_props(mtype, dict(msg.get("props") or {})),
                message_index=index,
                update_index=index,
            )
        elif mtype == "GuiUpdateMessage":
            self._apply_gui_updates(msg["uuid"], msg["updates"])
        elif mtype == "GuiRemoveMessage":
            self._gui.pop(msg["uuid"], None)
        elif mtype == "SceneNodeUpdateMessage":
            key = (msg["name"], msg.get("owner", ""))
            node = self._scene.get(key)
            if node is None:
                self.warnings.append(f"SceneNodeUpdateMessage for missing node {key}")
                return
            props = dict(node.props)
            props.update(_shape_props(node.type, msg["updates"]))
            self._scene[key] = dataclasses.replace(node, props=props, update_index=index)
        elif mtype in ("SetPositionMessage", "SetOrientationMessage", "SetSceneNodeVisibilityMessage"):
            key = (msg["name"], msg.get("owner", ""))
            node = self._scene.get(key)
            if node is None:  # The browser parks these until the node exists; so do we, by ignoring.
                return
            if mtype == "SetPositionMessage":
                node = dataclasses.replace(node, position=tuple(msg["position"]))
            elif mtype == "SetOrientationMessage":
                node = dataclasses.replace(node, wxyz=tuple(msg["wxyz"]))
            else:
                node = dataclasses.replace(node, visible=bool(msg["visible"]))
            self._scene[key] = node
        elif mtype == "RemoveSceneNodeMessage":
            name, owner = msg["name"], msg.get("owner", "")
            prefix = name.rstrip("/") + "/"
            for key in [
                k for k in self._scene if k[1] == owner and (k[0] == name or k[0].startswith(prefix))
            ]:
                if key != ("", ""):
                    del self._scene[key]
        elif mtype in ("NotificationShowMessage", "NotificationUpdateMessage"):
            self._notifications[msg["uuid"]] = Notification(msg["uuid"], dict(msg["props"]), True)
        elif mtype == "RemoveNotificationMessage":
            note = self._notifications.get(msg["uuid"])
            if note is not None:
                self._notifications[msg["uuid"]] = dataclasses.replace(note, active=False)
        elif mtype == "GuiModalMessage":
            self._modals[msg["uuid"]] = msg
        elif mtype == "GuiCloseModalMessage":
            self._modals.pop(msg["uuid"], None)
        elif mtype == "GuiPanelMessage":
            self._panels[msg["uuid"]] = msg
        elif mtype == "GuiPanelRemoveMessage":
            self._panels.pop(msg["uuid"], None)
        elif mtype == "RegisterCommandMessage":
            self._commands[msg["uuid"]] = msg
        elif mtype == "CommandUpdateMessage":
            command = self._commands.get(msg["uuid"])
            if command is not None:
                command = dict(command)
                command["props"] = {**command["props"], **msg["updates"]}
                self._commands[msg["uuid"]] = command
        elif mtype == "RemoveCommandMessage":
            self._commands.pop(msg["uuid"], None)
        elif mtype == "ReplayDoneMessage":
            self._replay_done = True
        elif mtype == "SetCameraPositionMessage":
            self._camera["position"] = tuple(msg["position"])
        elif mtype == "SetCameraLookAtMessage":
            self._camera["look_at"] = tuple(msg["look_at"])
        elif mtype == "SetCameraUpDirectionMessage":
            self._camera["up_direction"] = tuple(msg["position"])  # Sic: the field is "position".
        elif mtype in ("SetCameraFovMessage", "SetCameraNearMessage", "SetCameraFarMessage"):
            field = mtype[len("SetCamera") : -len("Message")].lower()
            self._camera[field] = float(msg[field])

    def _apply_gui_updates(self, uuid: str, updates: dict[str, Any]) -> None:
        """ControlPanel/GuiState.ts applyGuiConfigUpdate: "value" is top level, anything else must be
        an existing prop (the browser logs and ignores unknown ones)."""
        component = self._gui.get(uuid)
        if component is None:
            self.warnings.append(f"GuiUpdateMessage for unknown uuid {uuid}: {sorted(updates)}")
            return
        props = component.props
        value = component.value
        for key, v in updates.items():
            if key == "value":
                value = v
            elif key in props:
                if props is component.props:
                    props = dict(props)
                props[key] = v
            else:
                self.warnings.append(f"GuiUpdateMessage for unknown prop {key!r} of {component.type} {uuid}")
        self._gui[uuid] = dataclasses.replace(component, props=props, value=value)

    # ---------------------------------------------------------------------------------- log

    @property
    def messages(self) -> list[ReceivedMessage]:
        with self._lock:
            return list(self._messages)

    @property
    def frames(self) -> list[FrameInfo]:
        with self._lock:
            return list(self._frames)

    @property
    def bytes_received(self) -> int:
        """Total size of all websocket messages received from the server."""
        with self._lock:
            return self._bytes_received

    @property
    def last_receive_time(self) -> float | None:
        with self._lock:
            return self._last_recv

    def mark(self) -> int:
        """Index of the next message to arrive; pass it to messages_since()."""
        with self._lock:
            return len(self._messages)

    def messages_since(self, mark: int, type: str | None = None) -> list[ReceivedMessage]:
        with self._lock:
            return [m for m in self._messages[mark:] if type is None or m.type == type]

    def wait_for_message(
        self,
        type: str,
        since: int = 0,
        predicate: Callable[[ReceivedMessage], bool] | None = None,
        timeout: float = 5.0,
    ) -> ReceivedMessage | None:
        """First message of ``type`` at index >= ``since`` (matching ``predicate``), waiting for it."""

        def find() -> ReceivedMessage | None:
            for m in self._messages[since:]:
                if m.type == type and (predicate is None or predicate(m)):
                    return m
            return None

        found: list[ReceivedMessage] = []

        def check() -> bool:
            m = find()
            if m is not None:
                found.append(m)
            return m is not None

        return found[0] if self.wait_for(check, timeout) else None

    # ---------------------------------------------------------------------------------- queries

    def gui_components(self) -> list[GuiComponent]:
        """All GUI components, in creation order."""
        with self._lock:
            return sorted(self._gui.values(), key=lambda c: c.message_index)

    def find_gui(self, predicate: Callable[[GuiComponent], bool]) -> list[GuiComponent]:
        with self._lock:
            return [c for c in self.gui_components() if predicate(c)]

    def gui_by_label(self, label: str, type: str | None = None) -> GuiComponent | None:
        """The component whose props.label equals ``label`` (and whose type is ``type``, given as the
        message class "GuiSliderMessage" or the short kind "slider"); None if there is none. Raises
        LookupError if several match (use find_gui then)."""
        found = self.find_gui(lambda c: c.props.get("label") == label and _type_matches(c, type))
        if len(found) > 1:
            raise LookupError(f"{len(found)} GUI components labelled {label!r}: {[c.type for c in found]}")
        return found[0] if found else None

    def gui(self, uuid: str) -> GuiComponent | None:
        with self._lock:
            return self._gui.get(uuid)

    def gui_value(self, uuid: str) -> Any:
        """Current value of a GUI input; KeyError for an unknown uuid."""
        with self._lock:
            return self._gui[uuid].value

    def markdown_texts(self) -> list[str]:
        """Contents of all markdown components, in creation order."""
        return [c.props.get("_markdown", "") for c in self.find_gui(lambda c: c.type == "GuiMarkdownMessage")]

    def uplots(self) -> list[GuiComponent]:
        """All uPlot components; ``props["data"]`` is the list of 1-D numpy arrays (x, y1, ...)."""
        return self.find_gui(lambda c: c.type == "GuiUplotMessage")

    def notifications(self, active_only: bool = False) -> list[Notification]:
        with self._lock:
            return [n for n in self._notifications.values() if n.active or not active_only]

    def scene_node(self, name: str, owner: str | None = None) -> SceneNode | None:
        """The displayed variant of ``name`` (or the variant of a given owner); None if absent."""
        with self._lock:
            if owner is not None:
                return self._scene.get((name, owner))
            variants = [n for (nm, _), n in self._scene.items() if nm == name]
            return max(variants, key=lambda n: n.rank) if variants else None

    def scene_nodes(self) -> list[SceneNode]:
        """Displayed variant of every scene name (the root "" excluded), sorted by name."""
        return [n for n in (self.scene_node(name) for name in self.scene_names()) if n is not None]

    def scene_names(self, include_virtual: bool = True) -> list[str]:
        with self._lock:
            names = {
                nm for (nm, _), n in self._scene.items() if nm != "" and (include_virtual or not n.virtual)
            }
            return sorted(names)

    def modals(self) -> list[dict[str, Any]]:
        with self._lock:
            return list(self._modals.values())

    def panels(self) -> list[dict[str, Any]]:
        with self._lock:
            return list(self._panels.values())

    def commands(self) -> list[dict[str, Any]]:
        with self._lock:
            return list(self._commands.values())

    @property
    def camera(self) -> dict[str, Any]:
        """Camera fields as last sent, with Set*Camera* messages from the server applied."""
        with self._lock:
            return dict(self._camera)

    # ---------------------------------------------------------------------------------- actions

    def send(self, message: dict[str, Any]) -> None:
        """Send a raw client -> server message ({"type": ..., fields...}); ConnectionError if the
        connection is closed."""
        data = encode_message(message)
        try:
            with self._send_lock:
                self._ws.send(data)
        except websockets.exceptions.ConnectionClosed as e:
            raise ConnectionError(f"cannot send {message['type']}: {e}") from e

    def set_gui_value(self, uuid: str, value: Any) -> None:
        """What the browser does when the user moves a slider, types a number, picks a dropdown
        option, ticks a checkbox, edits a text/vector/colour: apply locally, then send the update."""
        value = _to_wire(value)
        with self._lock:
            component = self._gui.get(uuid)
            if component is not None:
                self._gui[uuid] = dataclasses.replace(component, value=value)
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})

    def click_button(self, uuid: str) -> None:
        """A button click (components/Button.tsx): GuiUpdateMessage with value True, no local change."""
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": True}})

    def send_camera(
        self,
        *,
        wxyz: Iterable[float] | None = None,
        position: Iterable[float] | None = None,
        look_at: Iterable[float] | None = None,
        up_direction: Iterable[float] | None = None,
        fov: float | None = None,
        near: float | None = None,
        far: float | None = None,
        image_height: int | None = None,
        image_width: int | None = None,
    ) -> dict[str, Any]:
        """Send a ViewerCameraMessage. Omitted fields keep their current values; without ``wxyz`` the
        orientation is the OpenCV look-at rotation from position, look_at and up_direction. Returns
        the message sent."""
        with self._lock:
            cam = self._camera
            for key, val in (("position", position), ("look_at", look_at), ("up_direction", up_direction)):
                if val is not None:
                    cam[key] = tuple(float(x) for x in val)
            for key, val in (("fov", fov), ("near", near), ("far", far)):
                if val is not None:
                    cam[key] = float(val)
            if image_height is not None:
                cam["image_height"] = int(image_height)
            if image_width is not None:
                cam["image_width"] = int(image_width)
            if wxyz is not None:
                q = tuple(float(x) for x in wxyz)
            else:
                q = _look_at_wxyz(
                    np.asarray(cam["position"], float),
                    np.asarray(cam["look_at"], float),
                    np.asarray(cam["up_direction"], float),
                )
            cam["wxyz"] = q
            message = {
                "type": "ViewerCameraMessage",
                "wxyz": list(q),
                "position": list(cam["position"]),
                "fov": cam["fov"],
                "near": cam["near"],
                "far": cam["far"],
                "image_height": cam["image_height"],
                "image_width": cam["image_width"],
                "look_at": list(cam["look_at"]),
                "up_direction": list(cam["up_direction"]),
            }
        self.send(message)
        return message

    # ---------------------------------------------------------------------------------- waiting

    def _wait(
        self, predicate: Callable[[], bool], timeout: float, action: Callable[[], None] | None = None
    ) -> float | None:
        """perf_counter time at which ``predicate`` became true (receive time of the frame that made
        it true, or the poll time), or None on timeout. ``action`` runs after the watcher is
        registered, so no frame it provokes can be missed."""
        watcher = _Watcher(predicate)
        with self._lock:
            if action is None and predicate():
                return time.perf_counter()
            self._watchers.append(watcher)
        try:
            if action is not None:
                action()
            deadline = time.perf_counter() + timeout
            while True:
                remaining = deadline - time.perf_counter()
                if watcher.event.wait(max(0.0, min(self.poll, remaining))):
                    if watcher.error is not None:
                        raise watcher.error
                    return watcher.t_hit
                with self._lock:
                    if not watcher.event.is_set() and predicate():
                        return time.perf_counter()
                if remaining <= 0:
                    return None
        finally:
            with self._lock:
                self._watchers.remove(watcher)

    def wait_for(self, predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
        """Wait until ``predicate()`` is true; False on timeout. Exceptions from it propagate."""
        return self._wait(predicate, timeout) is not None

    def wait_quiet(self, quiet: float = 0.3, timeout: float = 5.0) -> bool:
        """Wait until no message has arrived for ``quiet`` seconds (counting from this call at the
        earliest); False if the server is still talking after ``timeout``."""
        start = time.perf_counter()
        deadline = start + timeout
        while True:
            with self._lock:
                last = self._last_recv
            since = start if last is None else max(start, last)
            now = time.perf_counter()
            if now - since >= quiet:
                return True
            if now >= deadline:
                return False
            time.sleep(min(since + quiet - now, deadline - now, 0.05) + 1e-4)

    def send_and_time(
        self, uuid: str, value: Any, until_predicate: Callable[[], bool], timeout: float = 5.0
    ) -> float:
        """Set a GUI value and return the seconds until ``until_predicate()`` became true, measured
        from just before the send to the receipt of the frame that made it true. Raises TimeoutError.
        """
        with self._lock:
            if until_predicate():
                raise ValueError("until_predicate is already true before sending: nothing to time")
        t0 = 0.0

        def act() -> None:
            nonlocal t0
            t0 = time.perf_counter()
            self.set_gui_value(uuid, value)

        t_hit = self._wait(until_predicate, timeout, action=act)
        if t_hit is None:
            raise TimeoutError(f"predicate still false {timeout} s after setting {uuid} to {value!r}")
        return max(0.0, t_hit - t0)
