"""The short classroom run: 5 clients dragging sliders for 5 s on one in-process server.

Each client has its own μ and σy values, so every readout it receives tells whose state it shows:
the test asserts isolation (no client ever shows another client's state, and every session holds
only its own inputs) and that every client ends in its own correct final state (readout, controls
and the session's result equal to patchviz.api.solve of the scenario it asked for).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import classroom  # noqa: E402

from patchviz import api  # noqa: E402

CLIENTS = 5
DURATION = 5.0
RATE = 10.0


@pytest.fixture()
def server(tmp_path, monkeypatch):
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path / "home"))
    srv = classroom.LocalServer(0)
    yield srv
    srv.close()


class _Remember(dict):
    """``app.sessions`` that also remembers every session after its client left."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: dict[int, object] = {}

    def __setitem__(self, key, value) -> None:
        self.seen[key] = value
        super().__setitem__(key, value)


def test_five_clients_are_isolated_and_end_in_their_own_state(server):
    app = server.app
    app.sessions = _Remember()
    res = classroom.run_classroom(
        server.port, server.pid, CLIENTS, DURATION, RATE, quiet=0.5, settle=(0.2, 0.5)
    )
    students = res["students"]
    assert res["moves"] == CLIENTS * (int(DURATION * RATE) + 2)
    assert res["foreign"] == 0, res["foreign_examples"]  # no client ever showed another's state
    assert res["unshown_moves"] == 0
    assert res["latency"]["n"] == res["moves"]
    assert res["verdicts"]["correct"] == CLIENTS, res["errors"]  # readout and controls
    # every session ended with its own client's last request, and with nothing of the others
    sessions = list(app.sessions.seen.values())
    assert len(sessions) == CLIENTS
    finals = {s.final for s in students}
    assert len(finals) == CLIENTS  # distinct final states: a mix-up could not go unnoticed
    by_final = {(s.scenario.tyre.mu, s.scenario.slip.sigma_y): s for s in sessions}
    assert set(by_final) == finals
    expected = classroom.Expected()
    for (mu, sy), session in by_final.items():
        want = api.solve(expected.scenario(mu, sy))
        got = session.last_result
        assert (got.grid.n_xi, got.grid.n_eta) == (want.grid.n_xi, want.grid.n_eta)  # the full frame
        for key in ("Fx", "Fy", "Mz", "adhesion_fraction"):
            assert float(getattr(got, key)) == pytest.approx(float(getattr(want, key)), rel=1e-9, abs=1e-9)
    # all clients left: no session is kept and every worker thread has ended
    deadline = time.monotonic() + 10.0
    while app.sessions and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not app.sessions
    for session in sessions:
        session.worker._thread.join(5.0)
        assert not session.worker._thread.is_alive()
