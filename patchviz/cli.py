"""Command line: ``patchviz solve SCENARIO``, ``patchviz serve``, ``patchviz --version``.

``patchviz solve SCENARIO [--json] [--set section.key=value ...]`` solves one scenario file
(``.toml`` / ``.json``, or the word ``default`` for the embedded one) and prints an aligned
table with units, or one JSON object with ``--json``. Bad input exits with status 2 and one line
on stderr.

``patchviz serve [--host 127.0.0.1] [--port 8080] [--preset SCENARIO] [--processes auto|N]``
starts the browser explorer (:mod:`patchviz.explorer`; with N > 1 processes behind one address,
:mod:`patchviz.app.pool`); ``patchviz`` without a command is ``patchviz serve`` and takes every
``serve`` option (``patchviz --port 8123`` is ``patchviz serve --port 8123``).

``patchviz export SCENARIO --out DIR [--formats png,svg,glb,csv,json,toml,html] [--zip]`` writes
what the explorer's export control writes, without a browser (the 3D view drawn with
matplotlib), with a progress bar on stderr. ``patchviz figures --out DIR [--grid N_XI N_ETA]``
renders every preset that reproduces a figure of the book as a PNG and writes ``index.md``
beside them (the numbers the book prints against the values computed).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import textwrap
from collections.abc import Sequence
from typing import Any, NoReturn, TextIO

from . import __version__
from .scenario import Scenario, load_scenario
from .summary import summary, transient_summary

EXIT_OK = 0
EXIT_USAGE = 2
EXPLORER_MODULE = "patchviz.explorer"


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (and exit status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _port(text: str) -> int:
    try:
        p = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; valid range: 1-65535") from None
    if not 1 <= p <= 65535:
        raise argparse.ArgumentTypeError(f"{p} is out of range; valid range: 1-65535")
    return p


def _processes(text: str) -> int | str:
    from .app.pool import MAX_PROCESSES

    if text.strip().lower() == "auto":
        return "auto"
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--processes {text!r} is not an integer or 'auto'; valid range: auto or 1..{MAX_PROCESSES}"
        ) from None
    if not 1 <= n <= MAX_PROCESSES:
        raise argparse.ArgumentTypeError(
            f"--processes {n} is out of range; valid range: auto or 1..{MAX_PROCESSES}"
        )
    return n


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="patchviz",
        description="Brush-tyre contact-patch mechanics after L. Romano, Advanced Brush Tyre Modelling "
        "(Springer 2022). Without a command: 'patchviz serve', which takes every serve option "
        "(e.g. 'patchviz --port 8123 --preset presets/fig_3_5.toml'; see 'patchviz serve --help').",
    )
    parser.add_argument("--version", action="version", version=f"patchviz {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("solve", help="solve one steady-state scenario", description="Solve one scenario.")
    p.add_argument("scenario", metavar="SCENARIO", help="a .toml or .json scenario file, or 'default'")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a scenario value, e.g. --set tyre.mu=0.8 (repeatable; value read as TOML)",
    )
    p.set_defaults(func=_cmd_solve)

    s = sub.add_parser("serve", help="start the browser explorer", description="Start the browser explorer.")
    s.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    s.add_argument("--port", type=_port, default=8080, help="port (default 8080)")
    s.add_argument(
        "--preset", metavar="SCENARIO", default="default", help="scenario to open (default: default)"
    )
    s.add_argument(
        "--processes",
        type=_processes,
        default="auto",
        help="explorer processes behind the address (default auto: 1 on loopback, one per core up to "
        "8 when --host exposes it to a network; the processes listen on loopback, each new tab goes "
        "to the least busy one)",
    )
    s.add_argument(
        "--front",
        choices=("auto", "shared", "proxy"),
        default="auto",
        help="with several processes: how they share the address (auto: shared on Linux, where the "
        "kernel hands each connection to a process; proxy: a front passes connections through)",
    )
    s.add_argument("--shared-port", action="store_true", help=argparse.SUPPRESS)  # a pool's process
    s.set_defaults(func=_cmd_serve)

    e = sub.add_parser(
        "export",
        help="export a scenario's state as files (PNG, SVG, GLB, CSV, JSON, TOML, HTML)",
        description="Export one scenario without a browser: the 3D view (matplotlib), every plot as PNG and "
        "SVG, the scene as GLB, CSV of the fields and curves, the scenario file, and an offline HTML page "
        "(a transient plays back).",
    )
    e.add_argument("scenario", metavar="SCENARIO", help="a .toml or .json scenario file, or 'default'")
    e.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    e.add_argument(
        "--formats",
        default=",".join(_export_defaults()),
        metavar="LIST",
        help="comma-separated: png, svg, glb, csv, json, toml, html, gif, mp4 "
        f"(default {','.join(_export_defaults())}; mp4 needs ffmpeg)",
    )
    e.add_argument("--size", nargs=2, type=int, default=(1280, 800), metavar=("W", "H"),
                   help="size of the 3D view PNG in pixels (default 1280 800)")  # fmt: skip
    e.add_argument("--s-bar", type=float, default=None, metavar="S",
                   help="transient: show the state at s/2a = S (default: the end of the run)")  # fmt: skip
    e.add_argument("--zip", action="store_true", help="write one zip into DIR instead of separate files")
    e.set_defaults(func=_cmd_export)

    f = sub.add_parser(
        "figures",
        help="regenerate every figure of the book from the presets, with an index",
        description="Render each preset with a figure reference (Fig. X.Y) as a PNG and write index.md "
        "setting it beside the numbers the book prints and the values computed.",
    )
    f.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    f.add_argument("--grid", nargs=2, type=_grid_int, default=None, metavar=("N_XI", "N_ETA"),
                   help="solve every figure on this grid (default: each preset's own)")  # fmt: skip
    f.add_argument("--only", default=None, metavar="LIST", help="comma-separated figures, e.g. 3.1,4.2")
    f.set_defaults(func=_cmd_figures)
    return parser


def _export_defaults() -> tuple[str, ...]:
    return ("png", "svg", "glb", "csv", "json", "toml", "html")


def _grid_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; valid range: 1-2000") from None
    if not 1 <= n <= 2000:
        raise argparse.ArgumentTypeError(f"{n} is out of range; valid range: 1-2000")
    return n


# ------------------------------------------------------------------------------------ helpers
def _fail(err: BaseException | str) -> int:
    msg = " ".join(str(err).split()) or type(err).__name__
    print(f"patchviz: error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def _load(source: str, overrides: Sequence[str] = ()) -> Scenario:
    scn = load_scenario(source)
    return scn.with_overrides(list(overrides)) if overrides else scn


_UNICODE_PROBE = "σϕμ·×"
_UNITS = {
    "k": "N/m^3",
    "kx": "N/m^3",
    "ky": "N/m^3",
    "C_sigma": "N",
    "phi": " 1/m",
    "phi_gamma": " 1/m",
    "phi_psi": " 1/m",
    "alpha": " rad",
    "gamma": " rad",
    "alpha_deg": " deg",
    "gamma_deg": " deg",
}


def _unicode_ok(stream: TextIO) -> bool:
    try:
        _UNICODE_PROBE.encode(getattr(stream, "encoding", None) or "ascii")
    except (UnicodeEncodeError, LookupError):
        return False
    return True


def _g(x: Any, spec: str = ".6g") -> str:
    if isinstance(x, str):
        return x
    return format(float(x), spec)


def format_table(scn: Scenario, d: dict[str, Any], unicode: bool = True) -> str:
    """A readable, aligned table of the :func:`summary` ``d`` of scenario ``scn``."""
    u = unicode
    mu, sig, ph, dot, times = ("μ", "σ", "ϕ", "·", "×") if u else ("mu", "sigma_", "phi", " ", "x")
    t, s, o = scn.tyre, scn.slip, scn.solve
    ref = scn.meta.get("reference")
    lines = [scn.title + (f"  [{ref}]" if ref else "")]
    stiff = ", ".join(
        f"{k} = {_g(v)} {_UNITS[k]}" for k, v in scn.tyre_spec.items() if k in ("k", "kx", "ky", "C_sigma")
    )
    carcass = "rigid carcass" if t.Cx is None else f"carcass Cx = {_g(t.Cx)} N/m, Cy = {_g(t.Cy)} N/m"
    lines.append(
        f"  tyre   {t.shape}{' (thin)' if t.thin else ''}, a = {_g(t.a)} m, b = {_g(t.b)} m, "
        f"Fz = {_g(t.Fz)} N, {mu} = {_g(t.mu)}, {stiff}, {carcass}"
    )
    given = ", ".join(f"{k} = {_g(v)}{_UNITS.get(k, '')}".rstrip() for k, v in s.values.items()) or "all zero"
    slip = f"{sig}x = {_g(s.sigma_x)}, {sig}y = {_g(s.sigma_y)}, {ph} = {_g(s.phi)} 1/m"
    if o.theory == "exact":  # the exact theory keeps camber and turn spin apart (Ch. 5)
        g_, p_ = ("γ", "ψ") if u else ("_gamma", "_psi")
        slip += f" ({ph}{g_} = {_g(s.phi_gamma)}, {ph}{p_} = {_g(s.phi_psi)})"
    lines.append(
        f"  slip   {s.definition}: {given}"
        + ("" if s.definition == "theoretical" and o.theory != "exact" else f"  ->  {slip}")
    )
    lines.append(f"  solve  {o.theory} theory, method {o.method}, grid {o.grid[0]} {times} {o.grid[1]}")
    lines.append("")
    rows = [
        ("Fx", "Fx", "N"),
        ("Fy", "Fy", "N"),
        ("Mz", "Mz", f"N{dot}m"),
        ("Ft", "Ft", "N"),
        (f"Ft/{mu}Fz" if u else "Ft/(mu Fz)", "Ft_over_muFz", ""),
        ("adhesion fraction", "adhesion_fraction", ""),
        ("adhesion length", "adhesion_length", "m"),
        ("pneumatic trail", "trail", "m"),
        (f"{sig}cr" if u else "sigma_cr", "sigma_cr", ""),
        (f"{ph}cr" if u else "phi_cr", "phi_cr", "1/m"),
        ("C" + (sig if u else "_sigma"), "C_sigma", "N"),
    ]
    width = max(len(r[0]) for r in rows) + 2
    for label, key, unit in rows:
        if key not in d or isinstance(d[key], list):
            continue
        lines.append(f"  {label:<{width}}{_g(d[key], '>14.6g')}  {unit}".rstrip())
    method = str(d.get("method", ""))
    if d.get("model"):
        method += f" ({d['model']})"
    lines.append(f"  {'method':<{width}}{method}")
    for note in d.get("notes") or []:
        lines += textwrap.wrap(
            str(note), width=100, initial_indent=f"  {'note':<{width}}", subsequent_indent=" " * (width + 2)
        )
    eqs = d.get("equations") or []
    if eqs:
        text = ", ".join(e if str(e).startswith("(") else f"({e})" for e in map(str, eqs))
        lines += textwrap.wrap(
            text, width=100, initial_indent=f"  {'equations':<{width}}", subsequent_indent=" " * (width + 2)
        )
    return "\n".join(lines)


def _print(text: str, stream: TextIO | None = None) -> None:
    stream = stream or sys.stdout
    try:
        print(text, file=stream)
        stream.flush()
    except BrokenPipeError:  # e.g. piped into head
        pass


def _explorer() -> Any:
    """The explorer module (``serve(scenario, host=, port=) -> int``), imported on demand so that
    ``patchviz solve`` never loads viser."""
    return importlib.import_module(EXPLORER_MODULE)


# ------------------------------------------------------------------------------------ commands
def format_transient_table(scn: Scenario, d: dict[str, Any]) -> str:
    """Readable summary of a transient run: the forces at a few travelled distances per model."""
    s = d["s"]
    picks = sorted({0, len(s) // 4, len(s) // 2, (3 * len(s)) // 4, len(s) - 1})
    ref = scn.meta.get("reference", "")
    lines = [f"{scn.title}  [{ref}]" if ref else scn.title,
             f"  transient over {d['distance']:g} m, initial condition: {d['initial']}", ""]  # fmt: skip
    for name, out in d["models"].items():
        lines.append(f"  {name}")
        lines.append(f"    {'s (m)':>10} {'Fx (N)':>10} {'Fy (N)':>10} {'Mz (N m)':>10}")
        for i in picks:
            lines.append(f"    {s[i]:10.4g} {out['Fx'][i]:10.4g} {out['Fy'][i]:10.4g} {out['Mz'][i]:10.4g}")
    return "\n".join(lines)


def _solve_and_print(source: str, overrides: Sequence[str], as_json: bool) -> int:
    try:
        scn = _load(source, overrides)
        from . import api  # imported here: numba and the solvers load only when solving

        if scn.transient is not None:
            d = transient_summary(scn, api.solve_transient(scn))
            text = json.dumps(d, indent=None if len(d["s"]) > 50 else 2, allow_nan=False)
            _print(text if as_json else format_transient_table(scn, d))
            return EXIT_OK
        d = summary(scn, api.solve(scn))
    except (ValueError, OSError, NotImplementedError) as e:
        return _fail(e)
    if as_json:
        _print(json.dumps(d, indent=2, allow_nan=False))
    else:
        _print(format_table(scn, d, unicode=_unicode_ok(sys.stdout)))
    return EXIT_OK


def _cmd_solve(args: argparse.Namespace) -> int:
    return _solve_and_print(args.scenario, args.overrides, args.json)


def _cmd_serve(args: argparse.Namespace) -> int:
    try:
        scn = _load(args.preset)
    except ValueError as e:
        return _fail(e)
    try:
        from .app.pool import auto_processes, serve_pool

        n = auto_processes(args.host) if args.processes == "auto" else int(args.processes)
        if n > 1:
            front = getattr(args, "front", "auto")
            return serve_pool(args.preset, host=args.host, port=args.port, processes=n, front=front)
        extra = {"shared_port": True} if getattr(args, "shared_port", False) else {}
        return int(_explorer().serve(scn, host=args.host, port=args.port, **extra) or 0)
    except OSError as e:  # e.g. the address is not available
        return _fail(f"cannot serve on {args.host}:{args.port}: {e}")


class ProgressBar:
    """A one-line text progress bar on a stream (stderr): ``[#####-----]  50 % message``."""

    def __init__(self, stream: TextIO | None = None, width: int = 30):
        self.stream = stream or sys.stderr
        self.width = width
        self._last = ""
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._shown = -1

    def __call__(self, fraction: float, message: str) -> None:
        f = min(max(float(fraction), 0.0), 1.0)
        n = int(round(f * self.width))
        pct = int(f * 100)
        line = f"[{'#' * n}{'-' * (self.width - n)}] {pct:3d} % {message}"[:110]
        if self._tty:
            self.stream.write("\r" + line.ljust(len(self._last)))
        elif pct != self._shown or f >= 1.0:  # a log: one line per change of the percentage
            self.stream.write(line + "\n")
        self._shown = pct
        self._last = line
        self.stream.flush()

    def close(self) -> None:
        if self._tty and self._last:
            self.stream.write("\n")
            self.stream.flush()


def _out_dir(text: str) -> Any:
    from pathlib import Path

    out = Path(text)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {text}: not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"--out {text}: cannot create the folder: {e.strerror or e}") from None
    return out


def _cmd_export(args: argparse.Namespace) -> int:
    from pathlib import Path

    bar = ProgressBar()
    try:
        from . import export

        items = export.items_for_formats(args.formats.split(","))
        export.bundle.check_size(*args.size)
        scn = _load(args.scenario)
        out = _out_dir(args.out)
        bar(0.0, "solving")
        state = export.headless_state(scn, s_bar=args.s_bar)
        files = export.export_files(state, items, size=tuple(args.size), progress=bar)
        if args.zip:
            stem = Path(args.scenario).stem if args.scenario != "default" else "default"
            target = out / f"{stem}.zip"
            target.write_bytes(export.zip_bytes(files))
            written = [target]
        else:
            written = []
            for name, data in files.items():
                p = out / name
                p.parent.mkdir(parents=True, exist_ok=True)
                p.write_bytes(data)
                written.append(p)
    except (ValueError, OSError, NotImplementedError) as e:
        bar.close()
        return _fail(e)
    bar.close()
    for note in json.loads(files["manifest.json"])["skipped"]:  # e.g. MP4 without ffmpeg
        print(f"patchviz: note: {note}", file=sys.stderr)
    _print(f"wrote {len(written)} file(s) to {out}")
    return EXIT_OK


def _cmd_figures(args: argparse.Namespace) -> int:
    bar = ProgressBar()
    try:
        from .export import figures

        out = _out_dir(args.out)
        only = tuple(x.strip() for x in args.only.split(",") if x.strip()) if args.only else None
        entries = figures.run_figures(
            out, grid=tuple(args.grid) if args.grid else None, progress=bar, only=only
        )
    except (ValueError, OSError, NotImplementedError) as e:
        bar.close()
        return _fail(e)
    bar.close()
    bad = [f"Fig. {e.figure}: {bv.label}" for e in entries for bv, v in e.values if bv.check(v) is False]
    _print(f"wrote {len(entries)} figure(s) and index.md to {out}")
    for b in bad:
        print(f"patchviz: note: differs from the book: {b}", file=sys.stderr)
    return EXIT_OK


_TOP_LEVEL_FLAGS = ("-h", "--help", "--version")


def with_default_command(argv: Sequence[str]) -> list[str]:
    """``argv`` with ``serve`` put in front when it names no command: nothing at all, or a first
    argument that is an option other than the top-level ``--help`` / ``--version`` (so
    ``patchviz --port 8123`` is ``patchviz serve --port 8123``)."""
    args = list(argv)
    if not args:
        return ["serve"]
    first = args[0]
    if first.startswith("-") and first.split("=", 1)[0] not in _TOP_LEVEL_FLAGS:
        return ["serve", *args]
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``patchviz`` console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(with_default_command(sys.argv[1:] if argv is None else argv))
    except SystemExit as e:  # --help, --version, usage errors
        return e.code if isinstance(e.code, int) else (EXIT_OK if e.code is None else EXIT_USAGE)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
