"""Command line: ``patchviz solve SCENARIO``, ``patchviz serve``, ``patchviz --version``.

``patchviz solve SCENARIO [--json] [--set section.key=value ...]`` solves one scenario file
(``.toml`` / ``.json``, or the word ``default`` for the embedded one) and prints an aligned
table with units, or one JSON object with ``--json``. Bad input exits with status 2 and one line
on stderr.

``patchviz serve [--host 127.0.0.1] [--port 8080] [--preset SCENARIO]`` starts the browser
explorer (:mod:`patchviz.explorer`); ``patchviz`` without arguments is ``patchviz serve`` on the
embedded default scenario.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
import textwrap
from collections.abc import Sequence
from typing import Any, NoReturn, TextIO

from . import __version__
from .scenario import Scenario, load_scenario

EXIT_OK = 0
EXIT_USAGE = 2
EXPLORER_MODULE = "patchviz.explorer"
_DROP_KEYS = ("edges", "fields")  # big arrays left out of the --json summary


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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="patchviz",
        description="Brush-tyre contact-patch mechanics after L. Romano, Advanced Brush Tyre Modelling "
        "(Springer 2022). Without a command: open the explorer on the default scenario.",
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
    s.set_defaults(func=_cmd_serve)
    return parser


# ------------------------------------------------------------------------------------ helpers
def _fail(err: BaseException | str) -> int:
    msg = " ".join(str(err).split()) or type(err).__name__
    print(f"patchviz: error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def _load(source: str, overrides: Sequence[str] = ()) -> Scenario:
    scn = load_scenario(source)
    return scn.with_overrides(list(overrides)) if overrides else scn


def summary(scn: Scenario, result: Any) -> dict[str, Any]:
    """The ``--json`` object: ``result.to_dict()`` without big arrays, plus "scenario" (title) and
    "grid". Raises ValueError when a number is not finite; σcr and ϕcr of a tyre with μ = inf
    (vanishing sliding) are infinite by definition and given as the string "inf"."""
    d = {k: v for k, v in result.to_dict().items() if k not in _DROP_KEYS}
    d = {
        k: v
        for k, v in d.items()
        if not (isinstance(v, list) and any(isinstance(x, (list, dict)) for x in v))
    }
    d["scenario"] = scn.title
    d["grid"] = list(scn.solve.grid)
    vanishing = math.isinf(scn.tyre.mu)

    def check(key: str, v: Any) -> Any:
        if isinstance(v, bool) or v is None or isinstance(v, str):
            return v
        if isinstance(v, (int, float)):
            x = float(v)
            if math.isfinite(x):
                return v
            if vanishing and key in ("sigma_cr", "phi_cr") and x > 0:
                return "inf"
            raise ValueError(f"the result {key} = {x!r} is not finite; check the scenario inputs")
        if isinstance(v, list):
            return [check(key, x) for x in v]
        if isinstance(v, dict):
            return {k: check(f"{key}.{k}", x) for k, x in v.items()}
        return v

    return {k: check(k, v) for k, v in d.items()}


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
    lines.append(
        f"  slip   {s.definition}: {given}" + ("" if s.definition == "theoretical" else f"  ->  {slip}")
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
def transient_summary(scn: Scenario, run: Any) -> dict[str, Any]:
    """The ``--json`` object of a transient scenario: "s" (m) and "models": {name: {"Fx", "Fy",
    "Mz"}} on the same s, plus "sigma_prime" and "delta" (m) of the full contact patch when it
    ran. Raises ValueError when a number is not finite."""
    d = run.to_dict()
    for name, out in d["models"].items():
        for k, v in out.items():
            if not all(math.isfinite(x) for x in v):
                raise ValueError(f"the {name} model gave a non-finite {k}; check the scenario inputs")
    d["scenario"] = scn.title
    d["grid"] = list(scn.solve.grid)
    return d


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
        return int(_explorer().serve(scn, host=args.host, port=args.port) or 0)
    except OSError as e:  # e.g. the address is not available
        return _fail(f"cannot serve on {args.host}:{args.port}: {e}")


def _cmd_default() -> int:
    return _cmd_serve(argparse.Namespace(host="127.0.0.1", port=8080, preset="default"))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``patchviz`` console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as e:  # --help, --version, usage errors
        return e.code if isinstance(e.code, int) else (EXIT_OK if e.code is None else EXIT_USAGE)
    if args.command is None:
        return _cmd_default()
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
