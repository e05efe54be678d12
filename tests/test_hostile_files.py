"""Hostile scenario files: malformed, oversized, wrongly typed, binary, deeply nested, huge arrays,
wrong schema versions, unknown keys. Each gives one clear one-line ValueError naming the file,
quickly and within a bounded amount of memory, and the file on disk is left untouched."""

from __future__ import annotations

import hashlib
import json
import os
import resource
import time

import pytest

from patchviz.presets import PresetEntry, load_preset
from patchviz.scenario import (
    MAX_FILE_BYTES,
    MAX_KEY_DEPTH,
    default_scenario,
    dumps_scenario,
    dumps_toml,
    load_scenario,
    read_scenario_dict,
)

GOOD_TOML = dumps_scenario(default_scenario(), "toml")
GOOD_JSON = dumps_scenario(default_scenario(), "json")
M = MAX_FILE_BYTES


def _json_with(**changes) -> str:
    d = json.loads(GOOD_JSON)
    for path, v in changes.items():
        *head, last = path.split("__")
        t = d
        for k in head:
            t = t.setdefault(k, {})
        if v is _DROP:
            t.pop(last, None)
        else:
            t[last] = v
    return json.dumps(d)


_DROP = object()


def _toml_with(**changes) -> str:
    return dumps_toml(json.loads(_json_with(**changes)))


CASES = [
    # malformed syntax
    ("trunc.toml", GOOD_TOML[: len(GOOD_TOML) // 2] + "[tyre\n", ["malformed TOML"]),
    ("trunc.json", GOOD_JSON[: len(GOOD_JSON) // 2], ["malformed JSON"]),
    ("dup.toml", "schema_version = 1\n" + GOOD_TOML, ["malformed TOML", "overwrite"]),
    (
        "dup.json",
        GOOD_JSON.replace('"schema_version": 1', '"schema_version": 1, "schema_version": 1'),
        ["malformed JSON", "duplicate key 'schema_version'"],
    ),  # fmt: skip
    ("trailing.json", GOOD_JSON + "}", ["malformed JSON"]),
    ("empty.toml", "", ["schema_version is missing"]),
    ("empty.json", "", ["malformed JSON"]),
    ("top_list.json", "[1, 2, 3]", ["top level must be a JSON object", "list"]),
    ("top_str.json", '"schema_version"', ["top level must be a JSON object", "str"]),
    ("null.json", "null", ["top level must be a JSON object", "NoneType"]),
    # binary junk
    ("junk.toml", bytes(range(256)) * 8, ["not"]),
    ("junk.json", b"\x89PNG\r\n\x1a\n" + os.urandom(512), ["not"]),
    ("nul.toml", GOOD_TOML.encode() + b"\x00", ["NUL"]),
    ("utf16.json", GOOD_JSON.encode("utf-16"), ["UTF-8"]),
    ("latin1.toml", GOOD_TOML.replace("Table", "T\u00e4ble").encode("latin-1", "replace"), ["UTF-8"]),
    # oversized
    ("big.toml", GOOD_TOML + "#" + "x" * M, ["too large", "1 MB"]),
    ("big.json", " " * (M + 1) + "{}", ["too large", "1 MB"]),
    # deeply nested
    ("deep.json", "[" * 100_000 + "]" * 100_000, ["malformed JSON", "nesting too deep"]),
    ("deep_obj.json", '{"a":' * 50_000 + "1" + "}" * 50_000, ["malformed JSON", "nesting too deep"]),
    ("deep.toml", "a = " + "[" * 100_000 + "]" * 100_000, ["malformed TOML", "nesting too deep"]),
    (
        "deep_inline.toml",
        "a = " + "{b=" * 50_000 + "1" + "}" * 50_000,
        ["malformed TOML", "nesting too deep"],
    ),
    (
        "deep_key.toml",
        "a." * 200_000 + "b = 1\n",
        ["malformed TOML", "dotted key", f"at most {MAX_KEY_DEPTH}"],
    ),
    ("deep_key_q.toml", '"a".' * 100_000 + "b = 1\n", ["malformed TOML", "dotted key"]),
    ("deep_key_eq.toml", '"x=y".' * 60_000 + "b = 1\n", ["malformed TOML", "dotted key"]),
    ("deep_inline_key.toml", "x = {" + "a." * 100_000 + "b = 1}\n", ["malformed TOML", "dotted key"]),
    ("deep_array_table.toml", "[[" + "a." * 100_000 + "b]]\n", ["malformed TOML", "dotted key"]),
    # a multi-line string may end in one or two extra quotes: the key after it is still seen
    (
        "quote_trick.toml",
        't = {a = """x"""", ' + "b." * 50_000 + 'c = "v"}\n',
        ["malformed TOML", "dotted key"],
    ),
    ("quote_trick2.toml", "t = {a = '''x'''', " + "b." * 50_000 + 'c = "v"}\n', ["malformed TOML", "dotted"]),
    (
        "deep_section.toml",
        "schema_version = 1\n[" + "t." * 100_000 + "x]\n",
        ["malformed TOML", "dotted key"],
    ),
    # huge numbers and arrays
    ("bigint.toml", "schema_version = " + "9" * 5000 + "\n", ["malformed TOML", "4300 digits"]),
    ("bigint.json", '{"schema_version": ' + "9" * 5000 + "}", ["malformed JSON", "4300 digits"]),
    ("bigfloat.toml", GOOD_TOML.replace("Fz = 3000.0", "Fz = 1e999"), ["tyre.Fz", "inf", "> 0 and finite"]),
    ("huge_array.json", _json_with(solve__grid=list(range(100_000))), ["solve.grid", "two entries"]),
    (
        "huge_input.json",
        _json_with(
            transient={"distance": 0.3, "input": {"s": list(range(20_000)), "sigma_y": [0.1] * 20_000}}
        ),
        ["transient.input.s", "20000 entries", "2..10000"],
    ),  # fmt: skip
    (
        "huge_grid.toml",
        GOOD_TOML.replace("grid = [100, 40]", "grid = [100000, 100000]"),
        ["solve.grid", "at most"],
    ),  # fmt: skip
    # wrong types
    ("type_mu.toml", GOOD_TOML.replace("mu = 1.0", 'mu = "high"'), ["tyre.mu", "'high'", "not a number"]),
    ("type_bool.json", _json_with(tyre__Fz=True), ["tyre.Fz", "True", "not a number"]),
    ("type_list.json", _json_with(tyre__a=[0.075]), ["tyre.a", "[0.075]", "not a number"]),
    ("type_table.toml", GOOD_TOML.replace("mu = 1.0", "mu = {value = 1.0}"), ["tyre.mu", "not a number"]),
    ("type_section.json", _json_with(tyre=[1, 2]), ["tyre", "not a table"]),
    ("type_slip.toml", _toml_with(slip="fast"), ["slip = 'fast' is not a table"]),
    ("type_slip.json", _json_with(slip=3), ["slip = 3 is not a table"]),
    ("nan.json", GOOD_JSON.replace('"Fz": 3000.0', '"Fz": NaN'), ["tyre.Fz", "nan"]),
    ("date.toml", GOOD_TOML.replace("Fz = 3000.0", "Fz = 1979-05-27"), ["tyre.Fz", "not a number"]),
    # schema versions
    ("v0.toml", GOOD_TOML.replace("schema_version = 1", "schema_version = 0"), ["schema_version = 0", "1"]),
    ("v2.json", _json_with(schema_version=2), ["schema_version = 2", "supported version: 1"]),
    ("v_str.json", _json_with(schema_version="1"), ["schema_version = '1'", "supported version: 1"]),
    (
        "v_float.toml",
        GOOD_TOML.replace("schema_version = 1", "schema_version = 1.0"),
        ["schema_version = 1.0"],
    ),
    ("v_none.json", _json_with(schema_version=_DROP), ["schema_version is missing"]),
    # unknown keys
    ("unknown_top.toml", GOOD_TOML + "\n[extras]\nx = 1\n", ["extras is not a known section"]),
    ("unknown_tyre.json", _json_with(tyre__stiffness=1e5), ["tyre.stiffness is not a known key"]),
    ("unknown_case.json", _json_with(tyre__MU=1.0), ["tyre.MU is not a known key"]),
    (
        "unknown_slip.toml",
        GOOD_TOML.replace("[slip]", "[slip]\nsigma_z = 0.1"),
        ["slip.sigma_z is not a known"],
    ),
]


def _digest(p) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.mark.parametrize("name, content, expected", CASES, ids=[c[0] for c in CASES])
def test_hostile_file_gives_one_clear_error(tmp_path, name, content, expected):
    p = tmp_path / name
    p.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
    before, mtime = _digest(p), p.stat().st_mtime_ns
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as ei:
        load_scenario(p)
    dt = time.perf_counter() - t0
    msg = str(ei.value)
    assert "\n" not in msg and len(msg) < 600, msg[:300]
    assert msg.startswith(str(p)), msg[:200]
    for part in expected:
        assert part in msg, f"{part!r} not in {msg[:300]!r}"
    assert dt < 3.0, f"{name}: {dt:.2f} s"
    assert _digest(p) == before and p.stat().st_mtime_ns == mtime  # untouched
    # a preset read from the same file fails the same way
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        load_preset(PresetEntry(name, p, user=True))


def test_reading_a_hostile_file_needs_bounded_memory(tmp_path):
    """A 400 kB dotted key would make the TOML parser allocate tens of GB; it is refused first."""
    p = tmp_path / "bomb.toml"
    p.write_text("a." * 200_000 + "b = 1\n", encoding="utf-8")
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(ValueError, match="dotted key"):
        load_scenario(p)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 200_000  # kB


def test_long_strings_and_dots_in_strings_are_fine(tmp_path):
    note = "see p. 3. " * 20_000  # many dots inside a string are not a dotted key
    scn = default_scenario().with_meta(note=note)
    for fmt in ("toml", "json"):
        p = tmp_path / f"long.{fmt}"
        p.write_text(dumps_scenario(scn, fmt), encoding="utf-8")
        assert load_scenario(p).meta["note"] == note


@pytest.mark.parametrize("special", ["fifo", "dir", "missing", "nul"])
def test_special_paths(tmp_path, special):
    p = tmp_path / "s.toml"
    if special == "fifo":
        os.mkfifo(p)  # opening it would block forever
    elif special == "dir":
        p.mkdir()
    elif special == "nul":
        p = tmp_path / "s\x00.toml"
    with pytest.raises(ValueError, match="cannot read scenario file"):
        load_scenario(p)


def test_a_file_at_the_limit_is_read_and_one_byte_more_is_not(tmp_path):
    pad = M - len(GOOD_TOML.encode()) - 2
    p = tmp_path / "limit.toml"
    p.write_text(GOOD_TOML + "#" + "x" * pad + "\n", encoding="utf-8")
    assert p.stat().st_size == M
    assert load_scenario(p) == default_scenario()
    p.write_text(GOOD_TOML + "#" + "x" * (pad + 1) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"too large \(1000001 bytes\); valid: at most 1 MB"):
        read_scenario_dict(p)


def test_error_messages_stay_short_for_huge_values(tmp_path):
    for name, content in (
        ("long_str.json", _json_with(tyre__mu="x" * 500_000)),
        ("long_key.json", _json_with(tyre__stiffness=1.0).replace("stiffness", "k" * 300_000)),
        ("long_list.toml", _toml_with(solve__grid=list(range(50_000)))),
        ("long_models.json", _json_with(transient={"distance": 0.3, "models": ["scp"] * 50_000})),
    ):
        p = tmp_path / name
        p.write_text(content, encoding="utf-8")
        with pytest.raises(ValueError) as ei:
            load_scenario(p)
        assert len(str(ei.value)) < 400, (name, str(ei.value)[:200])
