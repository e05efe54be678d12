"""Presets: the shipped scenario files and the user's own, kept in a user data folder.

Shipped presets are the ``*.toml`` files of the repository's ``presets/`` folder, installed with
the package as ``patchviz.preset_files``. User presets are written to ``<data>/presets`` where
``<data>`` is ``$PATCHVIZ_HOME`` or ``$XDG_DATA_HOME/patchviz`` (default
``~/.local/share/patchviz``); they never overwrite shipped files, and their names are
sanitised so a write can never leave that folder.
"""

from __future__ import annotations

import os
import re
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .scenario import Scenario, dumps_scenario, load_scenario, summary_of_file

MAX_NAME = 64
MAX_USER_PRESETS = 500
MAX_TITLE = 120  # characters of a title shown in a menu
_NAME_RE = re.compile(r"[^A-Za-z0-9_\-]+")
_RESERVED = frozenset(
    ["CON", "PRN", "AUX", "NUL"] + [f"COM{i}" for i in range(10)] + [f"LPT{i}" for i in range(10)]
)


@dataclass(frozen=True)
class PresetEntry:
    """One preset: ``label`` for menus, ``path`` to the file, ``user`` when from the user folder."""

    label: str
    path: Path
    user: bool = False


def user_data_dir() -> Path:
    """The user's data folder (not created here)."""
    env = os.environ.get("PATCHVIZ_HOME")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_DATA_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".local" / "share"
    return base / "patchviz"


def user_preset_dir() -> Path:
    return user_data_dir() / "presets"


def shipped_preset_dir() -> Path:
    """Folder of the shipped presets: ``patchviz/preset_files`` when installed from a wheel,
    the repository's ``presets/`` in a source checkout or an editable install."""
    here = Path(__file__).resolve().parent
    for cand in (here / "preset_files", here.parent / "presets"):
        if cand.is_dir() and any(cand.glob("*.toml")):
            return cand
    raise FileNotFoundError(f"no shipped presets found next to {here}")


def sanitise_name(name: str) -> str:
    """A safe file stem from a user-typed name: letters, digits, '-' and '_' only, at most
    MAX_NAME characters, never a name Windows reserves (CON, NUL, COM1, ...).

    Raises ValueError when nothing usable is left.
    """
    text = name if isinstance(name, str) else str(name)
    stem = _NAME_RE.sub("_", text.strip()[: 4 * MAX_NAME]).strip("._-")[:MAX_NAME].rstrip("._-")
    if not stem:
        shown = text if len(text) <= 80 else text[:77] + "..."
        raise ValueError(f"name = {shown!r} is not usable; valid: 1-{MAX_NAME} letters, digits, '-' or '_'")
    if stem.upper() in _RESERVED:
        stem += "_"
    return stem


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def user_file_path(subfolder: str, name: str, suffix: str) -> Path:
    """``<user data>/<subfolder>/<sanitised name><suffix>``, resolved and checked to lie inside
    that folder (no path traversal, no write through a symlink that leaves it) and outside the
    shipped presets. The folder is created. ``suffix`` is e.g. ".toml" or ".glb"."""
    if not re.fullmatch(r"[a-z0-9_]+", subfolder):
        raise ValueError(f"subfolder = {subfolder!r} is not valid; valid: lower-case letters, digits, _")
    if not re.fullmatch(r"(\.[A-Za-z0-9]{1,8}){1,2}", suffix):
        raise ValueError(f"suffix = {suffix!r} is not valid; valid: e.g. '.toml', '.glb', '.viser'")
    stem = sanitise_name(name)
    folder = user_data_dir() / subfolder
    folder.mkdir(parents=True, exist_ok=True)
    root = folder.resolve()
    path = (folder / f"{stem}{suffix}").resolve()
    if not _inside(path, root) or path.parent != root:
        raise ValueError(f"name = {name!r} would write outside the user folder {root}")
    try:
        shipped = shipped_preset_dir().resolve()
    except FileNotFoundError:
        shipped = None
    if shipped is not None and _inside(path, shipped):
        raise ValueError(
            f"name = {name!r} would write into the shipped presets ({shipped}); valid: a user data "
            "folder ($PATCHVIZ_HOME) outside the package"
        )
    return path


def list_presets(extra_dirs: tuple[Path, ...] = ()) -> list[PresetEntry]:
    """Shipped presets (default first, then by name), then the user's."""
    out: list[PresetEntry] = []
    shipped = sorted(shipped_preset_dir().glob("*.toml"), key=lambda p: (p.stem != "default", p.stem))
    out += [PresetEntry(p.stem, p) for p in shipped]
    for d in extra_dirs:
        out += [PresetEntry(p.stem, p) for p in sorted(Path(d).glob("*.toml"))]
    udir = user_preset_dir()
    if udir.is_dir():
        out += [PresetEntry(f"user: {p.stem}", p, user=True) for p in sorted(udir.glob("*.toml"))]
    return out


def preset_title(entry: PresetEntry) -> str:
    """The menu title of a preset: its ``meta.title`` on one line (at most MAX_TITLE characters),
    prefixed with "user: " for the user's own; the file's name when the file has no title or
    cannot be read (a listing never fails on one bad file)."""
    try:
        title = summary_of_file(entry.path, _meta_title)
    except ValueError:
        title = None
    text = " ".join(title.split()) if isinstance(title, str) else ""
    if len(text) > MAX_TITLE:
        text = text[: MAX_TITLE - 1].rstrip() + "…"
    if not text:
        return entry.label
    return f"user: {text}" if entry.user else text


def _meta_title(d: dict[str, Any]) -> str | None:
    meta = d.get("meta", {})
    return meta.get("title") if isinstance(meta, dict) else None


def preset_titles(extra_dirs: tuple[Path, ...] = ()) -> list[tuple[str, str]]:
    """(name, title) of every preset of :func:`list_presets`, in its order: ``name`` is the
    entry's ``label`` (e.g. "fig_3_5", "user: mine"), ``title`` its :func:`preset_title`
    (e.g. "Fig. 3.5: lateral stress in pure spin, ϕ = 15 1/m"). Titles are unique: a title
    that repeats an earlier one gets its name in brackets."""
    out: list[tuple[str, str]] = []
    seen: set[str] = set()
    for entry in list_presets(extra_dirs):
        title = preset_title(entry)
        if title in seen:
            title = f"{title} ({entry.label})"
        seen.add(title)
        out.append((entry.label, title))
    return out


def load_preset(entry: PresetEntry) -> Scenario:
    """Load and validate a preset (ValueError with the file name on any problem)."""
    return load_scenario(entry.path)


def save_user_preset(scenario: Scenario, name: str) -> Path:
    """Write ``scenario`` as ``<user presets>/<sanitised name>.toml`` and return the path.

    The write is atomic (a temporary file renamed over the old one, so a failed write loses
    nothing); at most MAX_USER_PRESETS files are kept, a new name beyond that is refused.
    """
    path = user_file_path("presets", name, ".toml")
    if not path.exists():
        count = sum(1 for _ in path.parent.glob("*.toml"))
        if count >= MAX_USER_PRESETS:
            raise ValueError(
                f"{count} user presets already; valid: at most {MAX_USER_PRESETS} (overwrite or delete one)"
            )
    text = dumps_scenario(scenario, "toml")
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
