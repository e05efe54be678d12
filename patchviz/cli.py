"""Command line: ``patchviz solve SCENARIO``, ``patchviz serve``, ``patchviz --version``.

``patchviz solve SCENARIO [--json] [--set section.key=value ...]`` solves one scenario file
(``.toml`` / ``.json``, or the word ``default`` for the embedded one) and prints an aligned
table with units, or one JSON object with ``--json``. Bad input exits with status 2 and one line
on stderr.

``patchviz serve [--host 127.0.0.1] [--port 8080] [--preset SCENARIO] [--processes auto|N]``
starts the browser explorer (:mod:`patchviz.explorer`; with N > 1 processes behind one address,
:mod:`patchviz.app.pool`); ``patchviz`` without a command is ``patchviz serve`` and takes every
``serve`` option (``patchviz --port 8123`` is ``patchviz serve --port 8123``). With a ``--host``
that exposes it (or ``--lecturer``) it prints the students' and the lecturer's addresses (a secret
token that leads every student tab that follows); ``--join-code CODE`` makes the page open only
with the class's code (:mod:`patchviz.app.follow`).

``patchviz export SCENARIO --out DIR [--formats png,svg,glb,csv,json,toml,html] [--zip]`` writes
what the explorer's export control writes, without a browser (the 3D view drawn with
matplotlib), with a progress bar on stderr. ``patchviz figures --out DIR [--grid N_XI N_ETA]``
renders every preset that reproduces a figure of the book, and every preset beyond the book, as
a PNG and writes ``index.md`` beside them (the numbers the book prints, or the preset's note
quotes, against the values computed).

``patchviz fit DATA --out FITTED.toml [--convention iso|sae|book] [--params C_sigma,mu,...]
[--fz F1,F2,...] [--weight uniform|slope] [--loss linear|soft_l1|huber|cauchy|arctan] [--base
SCENARIO] [--json]`` fits brush parameters to a CSV of measurements or a Magic Formula ``.tir``
(:mod:`patchviz.tyres.fit`) and writes the fitted scenario; ``patchviz compare SCENARIO DATA
[--out DIR]`` writes the overlay plots (PNG, SVG) and a residual table.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn, TextIO

from . import __version__
from .scenario import Scenario, load_scenario
from .summary import summary, transient_summary
from .viz.scene import round_off_to_zero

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


def _join_code(text: str) -> str:
    from .app.follow import check_join_code

    try:
        return check_join_code(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("join_code = ", "--join-code ")) from None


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
    p.add_argument("scenario", metavar="SCENARIO", help=SCENARIO_HELP)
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
        "--preset",
        metavar="SCENARIO",
        default="default",
        help="scenario to open: a file, a shipped preset's name (e.g. fig_5_3) or 'default' (the default)",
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
    s.add_argument(
        "--data",
        metavar="FILE",
        help="a real tyre for every tab's Data tab: a measurement CSV or a Magic Formula .tir (at most 1 MB)",
    )
    s.add_argument(
        "--convention", choices=("book", "iso", "sae"), default=None, help="sign convention of --data"
    )
    s.add_argument(
        "--presenter",
        action="store_true",
        help="every tab starts in the presenter mode (a projector: larger text and lines, fewer controls)",
    )
    s.add_argument(
        "--join-code",
        type=_join_code,
        metavar="CODE",
        help="a class's code: the page opens only from the students' address with ?code=CODE (or "
        "the lecturer's); any other request gets a short page saying so",
    )
    s.add_argument(
        "--lecturer",
        action="store_true",
        help="print a lecturer's address (with a secret token; it leads every student tab that "
        "follows) also on loopback; with a --host that exposes the explorer it is always printed",
    )
    s.add_argument("--shared-port", action="store_true", help=argparse.SUPPRESS)  # a pool's process
    s.add_argument("--class-env", action="store_true", help=argparse.SUPPRESS)  # a pool's process
    s.set_defaults(func=_cmd_serve)

    e = sub.add_parser(
        "export",
        help="export a scenario's state as files (PNG, SVG, GLB, CSV, JSON, TOML, HTML)",
        description="Export one scenario without a browser: the 3D view (matplotlib), every plot as PNG and "
        "SVG, the scene as GLB, CSV of the fields and curves, the scenario file, and an offline HTML page "
        "(a transient plays back).",
    )
    e.add_argument("scenario", metavar="SCENARIO", help=SCENARIO_HELP)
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
        help="regenerate every figure of the book and the presets beyond it, with an index",
        description="Render each preset with a figure reference (Fig. X.Y) or beyond the book as a PNG and "
        "write index.md setting it beside the numbers the book prints (or its note quotes) and the values "
        "computed.",
    )
    f.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    f.add_argument("--grid", nargs=2, type=_grid_int, default=None, metavar=("N_XI", "N_ETA"),
                   help="solve every figure on this grid (default: each preset's own)")  # fmt: skip
    f.add_argument("--only", default=None, metavar="LIST",
                   help="comma-separated figures, e.g. 3.1,4.2, preset stems beyond the book, e.g. "
                   "beyond_uniform_pressure, or beyond (all of those)")  # fmt: skip
    f.set_defaults(func=_cmd_figures)

    ft = sub.add_parser(
        "fit",
        help="fit brush parameters to measurements (CSV) or a Magic Formula file (.tir)",
        description="Fit brush-tyre parameters by bounded least squares to a CSV of measurements (units "
        "in brackets in the header) or to the curves of a Magic Formula property file (.tir), and write "
        "the fitted scenario. Prints the values with 95 %% intervals, the residuals and the fitted "
        "cornering stiffness and mu Fz (beside the Magic Formula's Kya and Dy for a .tir).",
    )
    ft.add_argument("data", metavar="DATA", help="a .csv of measurements or a .tir Magic Formula file")
    ft.add_argument("--out", required=True, metavar="FITTED.toml", help="the fitted scenario (.toml, .json)")
    ft.add_argument(
        "--convention",
        choices=("iso", "sae", "book"),
        default=None,
        help="sign convention of DATA (default: the CSV's '# convention:' line, else book; iso for a .tir)",
    )
    ft.add_argument(
        "--params",
        default=None,
        metavar="LIST",
        help="comma-separated parameters to fit (default: C_sigma,mu, with a when Mz is fitted, and the "
        "load laws C_sigma_exponent,mu_slope(,a_exponent) for several loads); valid: C_sigma, k, kx, ky, "
        "mu, a, b, a_exponent, mu_slope, C_sigma_exponent",
    )
    ft.add_argument(
        "--fz",
        default=None,
        metavar="LIST",
        help="comma-separated loads in N: the CSV points to fit (within 5 %%) or the loads at which the "
        ".tir is sampled (default FNOMIN); the first is the reference load of the load laws",
    )
    ft.add_argument(
        "--weight",
        choices=("uniform", "slope"),
        default="uniform",
        help="uniform: every point alike (favours the peak); slope: the stiffness from the slope at "
        "|alpha| <= 2 deg first, then the rest",
    )
    ft.add_argument(
        "--loss",
        choices=("linear", "soft_l1", "huber", "cauchy", "arctan"),
        default="linear",
        help="least-squares loss (the robust ones damp outliers; default linear)",
    )
    ft.add_argument(
        "--channels",
        default=None,
        metavar="LIST",
        help=".tir only: the Magic Formula curves to fit, of Fx,Fy,Mz (default Fy)",
    )
    ft.add_argument(
        "--base",
        default="default",
        metavar="SCENARIO",
        help="scenario whose other parameters are kept (default: the embedded default)",
    )
    ft.add_argument(
        "--transient-model",
        choices=("two_regime", "single_contact_point"),
        default="two_regime",
        help="transient data (a CSV with s [m] or t [s]): the relaxation length that gives the carcass "
        "stiffness, lambda = a + C_sigma/C' (6.55) or C_sigma/C' (6.11)",
    )
    ft.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    ft.set_defaults(func=_cmd_fit)

    cp = sub.add_parser(
        "compare",
        help="plots of measurements or a .tir beside a scenario's brush tyre, with residuals",
        description="Overlay a CSV of measurements or a Magic Formula file on the Gough plots of a "
        "scenario's brush tyre at its load (PNG and SVG, matplotlib) and write the residual table (CSV "
        "and Markdown).",
    )
    cp.add_argument("scenario", metavar="SCENARIO", help=SCENARIO_HELP)
    cp.add_argument("data", metavar="DATA", help="a .csv of measurements or a .tir Magic Formula file")
    cp.add_argument("--out", default=None, metavar="DIR", help="output folder (default: compare-<DATA name>)")
    cp.add_argument("--convention", choices=("iso", "sae", "book"), default=None, help="convention of DATA")
    cp.add_argument(
        "--fz",
        type=float,
        default=None,
        metavar="N",
        help="load of the plots in N (default: the scenario's); a .tir is sampled there",
    )
    cp.add_argument(
        "--channels", default="Fx,Fy,Mz", metavar="LIST", help=".tir only: curves to draw (default Fx,Fy,Mz)"
    )
    cp.add_argument("--formats", default="png,svg", metavar="LIST", help="comma-separated: png, svg")
    cp.set_defaults(func=_cmd_compare)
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


def scenario_source(source: str) -> str:
    """``source`` as :func:`load_scenario` takes it: a shipped preset's name (``fig_5_3`` or
    ``fig_5_3.toml``) stands for the shipped file when no such file exists here."""
    if source == "default" or Path(source).exists() or Path(source).parent != Path("."):
        return source
    from .presets import shipped_preset_dir

    try:
        shipped = shipped_preset_dir()
    except FileNotFoundError:
        return source
    cand = shipped / (source if Path(source).suffix == ".toml" else f"{source}.toml")
    if cand.is_file():
        return str(cand)
    if Path(source).suffix in (".toml", ".json"):
        return source  # the loader says the file is missing
    names = sorted(f.stem for f in shipped.glob("*.toml"))
    raise ValueError(
        f"scenario {source!r}: no such file and no shipped preset of that name; valid: a .toml or "
        f".json file, 'default' or a shipped preset: {', '.join(names)}"
    )


def _load(source: str, overrides: Sequence[str] = ()) -> Scenario:
    scn = load_scenario(scenario_source(source))
    return scn.with_overrides(list(overrides)) if overrides else scn


SCENARIO_HELP = "a .toml or .json scenario file, a shipped preset's name (e.g. fig_5_3), or 'default'"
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
    return format(float(x) + 0.0, spec)  # + 0.0: a negative zero is printed as 0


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
        v = d[key]
        if key in ("Fx", "Fy", "Ft", "Mz") and not isinstance(v, str):  # round-off of a vanishing force
            v = round_off_to_zero(v, t.Fz * (t.a if key == "Mz" else 1.0))
        lines.append(f"  {label:<{width}}{_g(v, '>14.6g')}  {unit}".rstrip())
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
    data = None
    try:
        scn = _load(args.preset)
        if getattr(args, "data", None):
            from .tyres.sources import load_tyre_data, overlay_channels

            data = load_tyre_data(args.data, convention=args.convention, channels=overlay_channels(args.data))
    except (ValueError, OSError) as e:
        return _fail(e)
    child: tuple[str, ...] = ("--presenter",) if getattr(args, "presenter", False) else ()
    if data is not None:
        child += ("--data", args.data) + (("--convention", args.convention) if args.convention else ())
    try:
        from .app.follow import ENV_RELAY, ClassAccess, new_token
        from .app.pool import auto_processes, serve_pool
        from .app.server import exposure_warning

        extra: dict[str, Any] = {"shared_port": True} if getattr(args, "shared_port", False) else {}
        if getattr(args, "class_env", False):  # a pool's process: the pool's lecturer, code and relay
            access = ClassAccess.from_env()
            extra.update(relay=os.environ.get(ENV_RELAY) or None, print_class=False)
        else:  # a class: a lecturer when the explorer is exposed (or asked for), the join code
            lead = getattr(args, "lecturer", False) or exposure_warning(args.host) is not None
            access = ClassAccess(new_token() if lead else None, getattr(args, "join_code", None))
        n = auto_processes(args.host) if args.processes == "auto" else int(args.processes)
        if n > 1:
            front = getattr(args, "front", "auto")
            klass = {"access": access} if access.active else {}  # a class: its lecturer and code
            where = {"host": args.host, "port": args.port, "processes": n, "front": front}
            return serve_pool(args.preset, **where, child_args=child, **klass)
        if data is not None:
            extra["data"] = data
        if getattr(args, "presenter", False):
            extra["presenter"] = True
        if access.active:
            extra["access"] = access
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
    bad = [(figures.is_beyond(e.figure), f"{figures.figure_name(e.figure)}: {bv.label}")
           for e in entries for bv, v in e.values if bv.check(v) is False]  # fmt: skip
    _print(f"wrote {len(entries)} figure(s) and index.md to {out}")
    for is_note, b in bad:
        print(
            f"patchviz: note: differs from the {'preset note' if is_note else 'book'}: {b}", file=sys.stderr
        )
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


def _float_list(text: str | None, what: str) -> list[float] | None:
    if text is None:
        return None
    out = []
    for part in text.split(","):
        try:
            x = float(part)
        except ValueError:
            raise ValueError(
                f"{what} {text!r}: {part.strip()!r} is not a number; valid: e.g. 3000,4000,5000"
            ) from None
        if not (math.isfinite(x) and x > 0):
            raise ValueError(f"{what} {text!r}: {part.strip()} is out of range; valid range: > 0 N")
        out.append(x)
    return out


def _check_out_file(out: str, data: str) -> Any:
    from pathlib import Path

    p = Path(out)
    if p.suffix.lower() not in (".toml", ".json"):
        raise ValueError(
            f"--out {out}: unsupported scenario file type {p.suffix or '(no suffix)'!r}; valid: .toml, .json"
        )
    if p.exists() and p.resolve() == Path(data).resolve():
        raise ValueError(f"--out {out} is the data file; valid: another file")
    if p.exists() and not p.is_file():
        raise ValueError(f"--out {out}: not a regular file")
    if not p.parent.is_dir():
        raise ValueError(f"--out {out}: the folder {p.parent} does not exist")
    return p


def _write_atomic(path: Any, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file beside it (never half a file)."""
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=".patchviz-", suffix=path.suffix, dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def format_fit_table(result: Any, data: Any, out: str) -> str:
    """A readable summary of a :class:`patchviz.tyres.fit.FitResult`."""
    lines = [f"brush fit to {data.source}: {result.n_points} points, loads "
             + ", ".join(f"{f:g}" for f in data.loads) + f" N (reference {result.Fz_ref:g} N), "
             f"{result.loss} loss, {result.weight} weight", ""]  # fmt: skip
    lines.append(f"  {'parameter':<18}{'value':>14}  {'95 % interval':<30} unit")
    for n in result.names:
        ci = result.ci95[n]
        ci_text = "not identifiable" if ci is None else f"[{ci[0]:.6g}, {ci[1]:.6g}]"
        lines.append(f"  {n:<18}{result.values[n]:>14.6g}  {ci_text:<30} {result.units[n]}")
    lines += ["", f"  {'residual':<18}{'RMS':>14}  {'max':>12}  {'RMS %':>7}  {'max %':>7}  (of the peak)"]
    for c, r in result.residuals.items():
        lines.append(f"  {c + ' (' + r.unit + ')':<18}{r.rms:>14.4g}  {r.max:>12.4g}  {r.rms_percent:>7.2f}  "
                     f"{r.max_percent:>7.2f}")  # fmt: skip
    if result.comparison:
        mf = result.comparison[0].Kya is not None
        k, dn = result.comparison[0].mf_names
        unit = "N/rad" if k == "Kya" else "N"
        head = f"  {'Fz (N)':>10}  {'C_sigma (' + unit + ')':>16}  {'mu Fz (N)':>10}"
        lines += [
            "",
            head + (f"  {'MF ' + k + ' (' + unit + ')':>15}  {'MF ' + dn + ' (N)':>10}" if mf else ""),
        ]
        for row in result.comparison:
            line = f"  {row.Fz:>10.5g}  {row.C_sigma:>16.6g}  {row.mu_Fz:>10.6g}"
            if mf:
                line += f"  {row.Kya:>15.6g}  {row.Dy:>10.6g}"
            lines.append(line)
    if result.favours:
        lines += ["", "  " + result.favours]
    lines += ["", f"wrote {out}"]
    return "\n".join(lines)


def _fit_transient(args: argparse.Namespace, out: Any, text: str) -> int:
    """``patchviz fit`` of a transient CSV: the carcass stiffness from the relaxation length."""
    from .scenario import dumps_scenario
    from .tyres.relaxation import fit_relaxation, parse_transient

    data = parse_transient(text, args.data, args.convention)
    r = fit_relaxation(data, _load(args.base), args.transient_model)
    payload = json.dumps(r.summary(str(out)), indent=2, allow_nan=False)
    _write_atomic(out, dumps_scenario(r.scenario, out.suffix.lower()[1:]))
    for w in r.warnings:
        print(f"patchviz: warning: {w}", file=sys.stderr)
    if args.json:
        _print(payload)
        return EXIT_OK
    ci = "not bounded" if r.carcass_ci95 is None else f"[{r.carcass_ci95[0]:.6g}, {r.carcass_ci95[1]:.6g}]"
    lo, hi = r.relaxation_ci95
    eq = "(6.55)" if args.transient_model == "two_regime" else "(6.11)"
    _print("\n".join([
        f"relaxation fit to {data.source}: {r.n_points} samples of {r.channel} against s",
        f"  relaxation length  {r.relaxation_length:.6g} m  [{lo:.6g}, {hi:.6g}]",
        f"  steady force       {r.F_inf:.6g} N",
        f"  {r.carcass_name} {eq:<14}{r.carcass:.6g} N/m  {ci}",
        f"  residual RMS       {r.residual.rms:.4g} N ({r.residual.rms_percent:.2f} % of the peak)",
        "", f"wrote {out}",
    ]))  # fmt: skip
    return EXIT_OK


def _cmd_fit(args: argparse.Namespace) -> int:
    try:
        from .tyres.fit import fit_brush
        from .tyres.sources import load_tyre_data

        out = _check_out_file(args.out, args.data)
        if args.data.lower().endswith(".csv"):
            from pathlib import Path

            from .scenario import decode_limited_text, read_limited_bytes
            from .tyres.relaxation import is_transient_csv

            text = decode_limited_text(read_limited_bytes(Path(args.data), "data file"), args.data, "CSV")
            if is_transient_csv(text):
                return _fit_transient(args, out, text)
        fz = _float_list(args.fz, "--fz")
        channels = None
        if args.channels is not None:
            channels = tuple(c.strip() for c in args.channels.split(",") if c.strip())
        data = load_tyre_data(args.data, convention=args.convention, fz=fz, channels=channels)
        base = _load(args.base)
        params = None if args.params is None else [p for p in args.params.split(",")]
        result = fit_brush(data.datasets, base, params, loss=args.loss, weight=args.weight,
                           Fz_ref=fz[0] if fz else None, reference=data.mf)  # fmt: skip
        from .scenario import dumps_scenario

        text = dumps_scenario(result.scenario, out.suffix.lower()[1:])
        summary_d = result.summary(str(out))
        payload = json.dumps(summary_d, indent=2, allow_nan=False)  # refuses NaN/inf before writing
        _write_atomic(out, text)
    except (ValueError, OSError, NotImplementedError) as e:
        return _fail(e)
    for note in (*data.notes, *result.warnings):
        print(f"patchviz: warning: {' '.join(str(note).split())}", file=sys.stderr)
    _print(payload if args.json else format_fit_table(result, data, str(out)))
    return EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    from pathlib import Path

    try:
        from .export.compare import compare_files, residual_table_md
        from .tyres.overlay import overlay
        from .tyres.sources import load_tyre_data

        formats = tuple(f.strip().lower() for f in args.formats.split(",") if f.strip())
        scn = _load(args.scenario)
        fz = args.fz if args.fz is not None else scn.tyre.Fz
        if not (math.isfinite(fz) and fz > 0):
            raise ValueError(f"--fz {args.fz}: valid range: > 0 N")
        is_tir = args.data.lower().endswith(".tir")
        channels = tuple(c.strip() for c in args.channels.split(",") if c.strip())
        data = load_tyre_data(
            args.data, convention=args.convention, fz=[fz] if is_tir else None, channels=channels
        )
        files = compare_files(scn, data, fz, formats=formats)
        out = _out_dir(args.out or f"compare-{Path(args.data).stem}")
        for name, blob in files.items():
            (out / name).write_bytes(blob)
        table = residual_table_md(overlay(scn, data, fz), scn)
    except (ValueError, OSError, NotImplementedError) as e:
        return _fail(e)
    _print(table + f"\nwrote {len(files)} file(s) to {out}")
    return EXIT_OK


def _cmd_default() -> int:
    return _cmd_serve(
        argparse.Namespace(host="127.0.0.1", port=8080, preset="default", processes=1, front="auto")
    )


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
