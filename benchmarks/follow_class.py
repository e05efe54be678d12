"""A lecturer who leads: N headless student tabs follow one lecturer tab through P processes.

Starts a class: a :class:`~patchviz.app.pool.ServerPool` with a lecturer's token and a join
code (``--processes`` explorer processes behind one address, the follow relay between them),
connects one lecturer tab (the lecturer's cookie) and ``--followers`` student tabs (the join
code's cookie), all ``tests/support/viser_client.ViserTestClient`` websocket clients on
loopback, and lets the lecturer make ``--rounds`` rounds of moves: σy, μ (two sliders), a
lesson picked (its first step), the next step, the lesson left (untimed) and Reset.
Every timed move changes what a follower's readout shows.

Measured, per kind of move: the time from the lecturer's message to the first frame in which
each follower's readout shows the lecturer's new state (Fy and σcr as printed, from
``patchviz.api.solve`` of the expected scenario); p50, p95 and max over all followers and
rounds. Target (issue 12): every follower within 1 s.

Run:  python benchmarks/follow_class.py --followers 30 --processes 2 --rounds 5 [--front proxy]
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

import classroom  # noqa: E402

TIMEOUT = 60.0
LESSON = "ch3_adhesion_sliding_spin"


def readout_key(c: Any) -> tuple[str, str] | None:
    """(Fy, σcr) of the readout a client shows (None before the first readout)."""
    for g in c.gui_components():
        if g.kind == "html":
            k = classroom.readout_key(str(g.props.get("content", "")))
            if k:
                return k
    return None


def key_of(scn: Any) -> tuple[str, str]:
    """(Fy, σcr) as the readout prints them for ``scn``."""
    from patchviz import api
    from patchviz.app.session import _fmt

    r = api.solve(scn, fields=False)
    return (_fmt(float(r.Fy), "N"), _fmt(r.params.sigma_cr, "", 3))


class Follower:
    """A headless student tab that notes when its readout first shows ``target``."""

    def __init__(self, port: int, cookie: str) -> None:
        self.target: tuple[str, str] | None = None
        self.hit: float | None = None
        self.readout_uuid: str | None = None
        self.client = classroom.FrameClient(
            port, timeout=TIMEOUT, keep_payloads=False, on_frame=self._frame, headers={"Cookie": cookie}
        )

    def key(self) -> tuple[str, str] | None:
        c, u = self.client, self.readout_uuid
        if u is None:
            for g in c.gui_components():
                if g.kind == "html" and classroom.readout_key(str(g.props.get("content", ""))):
                    self.readout_uuid = g.uuid
                    return classroom.readout_key(str(g.props.get("content", "")))
            return None
        g = c.gui(u)
        return classroom.readout_key(str(g.props.get("content", ""))) if g is not None else None

    def state(self, since: float) -> str:
        """What a late follower's tab shows and has received (for a failure message): its
        banner, the frames since ``since`` (perf_counter), the age of its last frame, and the
        decoding errors and rejected updates of its client."""
        c = self.client
        banner = next(
            (str(g.props.get("content", "")) for g in c.gui_components()
             if g.kind == "html" and ("Following" in str(g.props.get("content", ""))
                                      or "Exploring" in str(g.props.get("content", "")))),
            "",
        )  # fmt: skip
        words = " ".join(re.sub(r"<[^>]+>", " ", banner).split())[:60]
        frames = sum(1 for fr in c.frames() if fr.t_recv >= since)
        last = c.last_receive_time
        age = f"{time.perf_counter() - last:.1f} s" if last is not None else "never"
        return (
            f"banner {words!r}, {frames} frames since the move, last frame {age} ago, "
            f"{len(c.errors)} errors {c.errors[:2]!r}, {len(c.warnings)} warnings {c.warnings[:2]!r}, "
            f"closed {c.closed}"
        )

    def expect(self, target: tuple[str, str]) -> None:
        self.hit = None
        self.target = target
        self._frame(time.perf_counter())  # already there

    def _frame(self, t_recv: float) -> None:
        if self.target is not None and self.hit is None and self.key() == self.target:
            self.hit = t_recv


def connect_followers(port: int, cookie: str, n: int) -> list[Follower]:
    with ThreadPoolExecutor(8) as ex:
        return list(ex.map(lambda _: Follower(port, cookie), range(n)))


def moves(lect: Any, mu: float, sigma_y: float) -> list[tuple[str, Callable[[], None], tuple[str, str]]]:
    """One round of lecturer moves, each with the readout key its followers must reach: σy, μ,
    the lesson picked (step 1), the next step (step 2), the lesson left again (untimed: the state
    stays) and Reset (the default scenario)."""
    from patchviz.lessons import load_lesson
    from patchviz.scenario import default_scenario

    expected = classroom.Expected()
    lesson = load_lesson(LESSON)

    def label(text: str) -> str:
        g = lect.gui_by_label(text)
        assert g is not None, text
        return g.uuid

    sy, mu_, lesson_box, nxt = (label(classroom.SIGMA_Y), label(classroom.MU), label("Lesson"),
                                label("Next step ▶"))  # fmt: skip
    reset = label("Reset")
    step1, step2 = key_of(lesson.step(1).scenario), key_of(lesson.step(2).scenario)
    return [
        ("slider σy", lambda: lect.set_gui_value(sy, sigma_y), expected.key(1.0, sigma_y)),
        ("slider μ", lambda: lect.set_gui_value(mu_, mu), expected.key(mu, sigma_y)),
        ("lesson step 1", lambda: lect.set_gui_value(lesson_box, lesson.title), step1),
        ("lesson step 2", lambda: lect.click_button(nxt), step2),
        ("lesson left", lambda: lect.set_gui_value(lesson_box, "(no lesson)"), step2),
        ("reset", lambda: lect.click_button(reset), key_of(default_scenario())),
    ]


def run_moves(
    followers: list[Follower], plan: list[tuple[str, Callable[[], None], tuple[str, str]]], pause: float = 0.5
) -> dict[str, list[float]]:
    """Each move, then wait until every follower shows its key (at most 10 s): the latencies
    by move (s; a move that leaves the key as it was is made but not timed); a follower that
    never shows it raises AssertionError naming the move."""
    out: dict[str, list[float]] = {}
    before = followers[0].key() if followers else None
    for name, act, target in plan:
        timed = target != before
        before = target
        for f in followers:
            f.expect(target)
        t0 = time.perf_counter()
        act()
        end = time.monotonic() + 10.0
        while time.monotonic() < end and any(f.hit is None for f in followers):
            time.sleep(0.01)
        late = [f for f in followers if f.hit is None]
        assert not late, (
            f"{name}: {len(late)} followers never showed {target}: {[f.key() for f in late[:3]]}; "
            f"{'; '.join(f.state(t0) for f in late[:3])}"
        )
        if timed:
            out[name] = [max(0.0, f.hit - t0) for f in followers if f.hit is not None]
        time.sleep(pause)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--followers", type=classroom._bounded(int, 1, 200), default=30)
    ap.add_argument("--processes", type=classroom._bounded(int, 1, 64), default=2)
    ap.add_argument("--rounds", type=classroom._bounded(int, 1, 100), default=5)
    ap.add_argument("--front", choices=("auto", "shared", "proxy"), default="auto")
    args = ap.parse_args(argv)
    from patchviz.app.follow import JOIN_COOKIE, LEAD_COOKIE, ClassAccess, new_token
    from patchviz.app.pool import ServerPool

    token, code = new_token(), "bench"
    with tempfile.TemporaryDirectory() as home:
        os.environ.setdefault("PATCHVIZ_HOME", home)
        pool = ServerPool(
            "default", port=0, processes=args.processes, front=args.front, access=ClassAccess(token, code)
        )
        clients: list[Any] = []
        try:
            lect = classroom.FrameClient(
                pool.port, timeout=TIMEOUT, headers={"Cookie": f"{LEAD_COOKIE}={token}"}
            )
            clients.append(lect)
            assert lect.wait_for(lambda: lect.gui_by_label("Lead the class") is not None, timeout=TIMEOUT)
            t0 = time.perf_counter()
            followers = connect_followers(pool.port, f"{JOIN_COOKIE}={code}", args.followers)
            clients += [f.client for f in followers]
            for f in followers:
                assert f.client.wait_for(lambda f=f: f.key() is not None, timeout=TIMEOUT)
            connected = time.perf_counter() - t0
            time.sleep(1.0)
            lat: dict[str, list[float]] = {}
            for r in range(args.rounds):
                plan = moves(lect, mu=0.7 + 0.02 * r, sigma_y=0.15 + 0.01 * r)
                for k, v in run_moves(followers, plan).items():
                    lat.setdefault(k, []).extend(v)
        finally:
            for c in clients:
                c.close()
            pool.stop()
    print(f"command: python benchmarks/follow_class.py {' '.join(sys.argv[1:] if argv is None else argv)}")
    print(classroom.machine())
    print(f"{args.followers} followers, {args.processes} processes (front {pool.front}), connected in "
          f"{connected:.1f} s; {args.rounds} rounds")  # fmt: skip
    worst = 0.0
    for k, v in lat.items():
        p = classroom.percentiles(v)
        worst = max(worst, p["max"])
        print(f"  {k:14s} n {p['n']:4d}  p50 {p['p50'] * 1e3:6.0f}  p95 {p['p95'] * 1e3:6.0f}  "
              f"max {p['max'] * 1e3:6.0f} ms")  # fmt: skip
    print(f"target (every follower within 1 s): {'met' if worst < 1.0 else 'MISSED'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
