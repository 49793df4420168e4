"""Bounded, located YAML: alias bombs, huge files, values a tag cannot read, control
characters and integers past any float are refused at their position, fast."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from robline.cell.fields import plain_problems, quantity
from robline.cell.yamlio import MAX_BYTES, MAX_NODES, load_marked, load_marked_file
from robline.errors import CellFileError, SourceMark, excerpt
from robline.geometry.units import to_si

#: a refusal this fast or faster [s] (the bomb's expansion would take minutes and GB)
FAST_S = 1.0


def bomb(depth: int, width: int = 9) -> str:
    """A YAML alias bomb: `width` ** `depth` values from a few hundred bytes."""
    out = ["l0: &l0 [" + ", ".join(["x"] * width) + "]"]
    for i in range(1, depth + 1):
        out.append(f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * width) + "]")
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("depth", [6, 9])
def test_an_alias_bomb_is_refused_before_it_expands(depth) -> None:
    t0 = time.perf_counter()
    with pytest.raises(CellFileError, match=f"expands to over {MAX_NODES} values") as info:
        load_marked(bomb(depth), "b.yaml")
    assert time.perf_counter() - t0 < FAST_S
    assert str(info.value).startswith("b.yaml:") and "\n" not in str(info.value)


def test_aliases_within_the_limit_still_work() -> None:
    doc = load_marked("a: &x {b: 1}\nc: *x\n" + bomb(3), "f.yaml")
    assert doc["c"] == {"b": 1} and len(doc["l3"]) == 9


def test_a_huge_file_is_refused_unread(tmp_path) -> None:
    p = tmp_path / "big.yaml"
    p.write_text("a: " + "x" * (MAX_BYTES + 10) + "\n")
    with pytest.raises(CellFileError, match="robline reads cell and task files of at most"):
        load_marked_file(p)


@pytest.mark.parametrize(
    "text, where, phrase",
    [
        ("a: 1\nb: !!float abc\n", (2, 4), "'abc' cannot be read as !!float"),
        ("a: !!int 1.5\n", (1, 4), "cannot be read as !!int"),
        ("a: " + "9" * 5000 + "\n", (1, 4), "too many digits"),
        ("a: 1\nb: x\x01y\n", (2, 5), r"U\+0001 is not allowed"),
    ],
)
def test_a_value_its_tag_cannot_read_is_located(text, where, phrase) -> None:
    with pytest.raises(CellFileError, match=phrase) as info:
        load_marked(text, "f.yaml")
    err = info.value
    assert (err.mark.line, err.mark.col) == where
    assert "\n" not in str(err) and len(str(err)) < 200


def test_dates_are_kept_as_their_text() -> None:
    assert load_marked("d: 2002-12-14\ne: !!timestamp abc\n") == {"d": "2002-12-14", "e": "abc"}


def test_integers_past_any_float_and_negative_magnitudes_are_refused() -> None:
    mark = SourceMark("c.yaml", 3, 5)
    with pytest.raises(CellFileError, match="too large for any"):
        quantity(10**400, mark, "length", "radius", 1e-5, 20.0)
    with pytest.raises(CellFileError, match="radius = -8 mm is negative: it is a magnitude"):
        quantity(-8, mark, "length", "radius", 1e-5, 20.0)
    assert quantity(-8, mark, "length", "x", hi=50.0) == pytest.approx(-8e-3)  # an offset
    assert to_si("2 in", "length") == pytest.approx(0.0508)


def test_a_stages_options_must_be_plain_data() -> None:
    doc = load_marked("o:\n  a: .nan\n  b: [1, .inf]\n  c: {d: !!binary aGk=}\n  e: ok\n", "t.yaml")
    problems = plain_problems(doc["o"], doc.value_marks["o"], "calibrate")
    assert [(m.line, msg.split(":")[0]) for m, msg in problems] == [
        (2, "calibrate.a"),
        (3, "calibrate.b[1]"),
        (4, "calibrate.c.d"),
    ]


def test_an_excerpt_is_short() -> None:
    assert len(excerpt("x" * 10_000)) < 100 and "10000 characters" in excerpt("x" * 10_000)
    assert excerpt(10**5000) == f"an integer of {(10**5000).bit_length()} bits"


def test_a_device_a_pipe_or_binary_is_refused_unread(tmp_path) -> None:
    """Only a regular UTF-8 file is read: /dev/zero or a pipe would never end."""
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    for path, phrase in ((Path("/dev/zero"), "not a regular file"), (fifo, "not a regular file")):
        with pytest.raises(CellFileError, match=phrase):
            load_marked_file(path)
    binary = tmp_path / "b.yaml"
    binary.write_bytes(bytes(range(128, 256)) * 4)
    with pytest.raises(CellFileError, match="not UTF-8 text"):
        load_marked_file(binary)
    with pytest.raises(CellFileError, match="no such file"):
        load_marked_file(tmp_path / "none.yaml")


@pytest.mark.parametrize("char", ["\x85", "\u2028", "\u2029"])
def test_a_line_break_only_yaml_sees_is_refused_where_it_stands(char) -> None:
    """NEL, LS and PS break a YAML line but not an editor's: every later position would be
    off, so they are refused at their own."""
    with pytest.raises(CellFileError, match="YAML reads it as a line break") as info:
        load_marked(f"a: 1\nb: [1, 2{char}, 3]\nc: 3\n", "f.yaml")
    assert (info.value.mark.line, info.value.mark.col) == (2, 9)
