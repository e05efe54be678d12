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
from dataclasses import dataclass
from pathlib import Path

from .scenario import Scenario, load_scenario, save_scenario

MAX_NAME = 64
_NAME_RE = re.compile(r"[^A-Za-z0-9_\-]+")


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
    """A safe file stem from a user-typed name: letters, digits, '-' and '_' only.

    Raises ValueError when nothing usable is left.
    """
    stem = _NAME_RE.sub("_", str(name).strip()).strip("._-")[:MAX_NAME]
    if not stem:
        raise ValueError(
            f"preset name = {name!r} is not usable; valid: 1-{MAX_NAME} letters, digits, '-' or '_'"
        )
    return stem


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


def load_preset(entry: PresetEntry) -> Scenario:
    """Load and validate a preset (ValueError with the file name on any problem)."""
    return load_scenario(entry.path)


def save_user_preset(scenario: Scenario, name: str) -> Path:
    """Write ``scenario`` as ``<user presets>/<sanitised name>.toml`` and return the path."""
    stem = sanitise_name(name)
    folder = user_preset_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = (folder / f"{stem}.toml").resolve()
    if folder.resolve() not in path.parents:
        raise ValueError(f"preset name = {name!r} would write outside the user folder")
    return save_scenario(scenario, path)
