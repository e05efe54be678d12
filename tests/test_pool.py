"""``patchviz serve --processes N``: one address, N explorer processes, tabs sent round robin."""

from __future__ import annotations

import http.client
import re

import pytest

from patchviz.app.pool import ServerPool, _url_host
from patchviz.cli import main


def _get(port: int, host_header: str | None = None) -> tuple[int, str | None, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        headers = {"Host": host_header} if host_header else {}
        conn.request("GET", "/", headers=headers)
        r = conn.getresponse()
        return r.status, r.getheader("Location"), r.read()
    finally:
        conn.close()


def test_front_redirects_each_tab_to_the_next_process_and_stops_them(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("PATCHVIZ_HOME", str(tmp_path))
    pool = ServerPool("default", host="127.0.0.1", port=0, processes=2, timeout=180)
    try:
        assert len(set(pool.ports)) == 2 and pool.port not in pool.ports
        seen = []
        for _ in range(4):
            status, loc, _ = _get(pool.port)
            assert status == 302
            m = re.fullmatch(r"http://127\.0\.0\.1:(\d+)/", loc or "")
            assert m, loc
            seen.append(int(m.group(1)))
        assert seen[:2] != seen[2:3] * 2 and set(seen) == set(pool.ports)  # round robin over both
        assert seen[0] == seen[2] and seen[1] == seen[3]
        for p in pool.ports:  # each process serves the explorer page itself
            status, _, body = _get(p)
            assert status == 200 and b"<html" in body.lower()
        # the redirect keeps the name the browser used, and ignores a forged one
        assert _get(pool.port, "lecture-room.example:8080")[1].startswith("http://lecture-room.example:")
        assert _get(pool.port, "evil.example/<script>")[1].startswith("http://127.0.0.1:")
        # a dead process is skipped
        pool.children[0].terminate()
        pool.children[0].wait(30)
        assert {int(re.search(r":(\d+)/", _get(pool.port)[1]).group(1)) for _ in range(3)} == {pool.ports[1]}
    finally:
        pool.stop()
    assert all(c.poll() is not None for c in pool.children)


def test_url_host() -> None:
    assert _url_host("10.0.0.5:8080", "x") == "10.0.0.5"
    assert _url_host("[::1]:8080", "x") == "[::1]"
    assert _url_host("a b", "fallback") == "fallback"
    assert _url_host(None, "fallback") == "fallback"


@pytest.mark.parametrize("value", ["0", "65", "two"])
def test_processes_out_of_range_is_exit_2(value, capsys) -> None:
    assert main(["serve", "--processes", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--processes" in err[0] and "valid range: 1..64" in err[0]


def test_pool_rejects_a_bad_count() -> None:
    with pytest.raises(ValueError, match=r"processes = 0 is out of range; valid range: integer in \[1, 64\]"):
        ServerPool("default", port=0, processes=0)
