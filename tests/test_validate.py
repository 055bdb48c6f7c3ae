"""core.validate: the one atomic writer and the shared input checks."""

from __future__ import annotations

import math

import pytest

from armbug.core.errors import InputError
from armbug.core.validate import (
    check_integer,
    check_number,
    check_output_dir,
    check_output_file,
    parse_number_text,
    write_atomic,
    write_text_atomic,
)


def test_write_atomic_replaces_whole_and_leaves_no_temporary_file(tmp_path):
    target = tmp_path / "sub" / "out.txt"
    write_text_atomic(target, "first")
    write_text_atomic(target, "second")
    assert target.read_text() == "second"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.txt"]


def test_write_atomic_keeps_the_old_file_when_the_writer_fails(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")

    def broken(path):
        path.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        write_atomic(target, broken)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_write_atomic_refuses_a_target_that_is_not_a_regular_file(tmp_path):
    (tmp_path / "folder").mkdir()
    with pytest.raises(InputError) as info:
        write_text_atomic(tmp_path / "folder", "x", "--md")
    assert info.value.field == "--md"
    assert (tmp_path / "folder").is_dir()


def test_output_path_checks(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError):
        check_output_dir(tmp_path / "file")
    with pytest.raises(InputError):
        check_output_file(tmp_path / "missing" / "out.html", "--html")
    assert check_output_file(tmp_path / "new.html", "--html") == tmp_path / "new.html"


@pytest.mark.parametrize(("value", "kwargs"), [(True, {}), ("1", {}), (math.nan, {}), (math.inf, {}),
                                               (-1.0, {"minimum": 0.0}), (0.0, {"minimum": 0.0, "strict": True})])
def test_check_number_rejects(value, kwargs):
    with pytest.raises(InputError) as info:
        check_number(value, "noise", unit="m", **kwargs)
    assert info.value.field == "noise"


def test_check_number_accepts_and_normalises():
    assert check_number(0, "x") == 0.0 and isinstance(check_number(0, "x"), float)
    assert check_number(math.inf, "x", allow_inf=True) == math.inf
    assert parse_number_text("inf", "x", allow_inf=True) == math.inf
    assert check_integer(3, "seed") == 3
    with pytest.raises(InputError):
        check_integer(2.0, "seed")
