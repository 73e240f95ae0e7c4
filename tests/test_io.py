"""Atomic writes of the project's outputs."""

import csv
import json
from pathlib import Path

import pytest

from agents.evaluation import write_csv
from rover_gym.files import atomic_write, write_json


def test_write_json_never_leaves_a_partial_file(tmp_path, monkeypatch):
    target = tmp_path / "out.json"
    write_json(target, {"a": [1.0, 2.5]})
    assert json.loads(target.read_text()) == {"a": [1.0, 2.5]}
    assert target.stat().st_mode & 0o777 == 0o644
    with pytest.raises(TypeError):  # serialised in full first: nothing is written at all
        write_json(target, {"a": 1.0, "b": object()})
    assert json.loads(target.read_text()) == {"a": [1.0, 2.5]}
    # a failure while the file is being written (half of it on disk): the old file stays
    # and no temporary is left
    real_write = Path.write_text

    def half_then_fail(self, text, *args, **kwargs):
        real_write(self, text[: len(text) // 2])
        raise OSError("disk full")

    monkeypatch.setattr(Path, "write_text", half_then_fail)
    with pytest.raises(OSError, match="disk full"):
        write_json(target, {"a": [3.0], "b": 4})
    monkeypatch.undo()
    assert json.loads(target.read_text()) == {"a": [1.0, 2.5]}
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_a_write_that_fails_midway_keeps_the_old_file(tmp_path):
    target = tmp_path / "sub" / "table.csv"
    write_csv(target, [{"a": 1, "b": 2}])  # makes the folder

    def half_then_fail(tmp):
        with open(tmp, "w") as fh:
            fh.write("a,b\n9,")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(target, half_then_fail)
    assert target.read_text().splitlines() == ["a,b", "1,2"]
    assert [p.name for p in target.parent.iterdir()] == ["table.csv"]


def test_write_csv_takes_columns_and_leaves_missing_keys_empty(tmp_path):
    target = tmp_path / "t.csv"
    write_csv(target, [{"a": 1}, {"a": 2, "b": "x"}], columns=["a", "b"])
    with open(target, newline="") as fh:
        assert list(csv.DictReader(fh)) == [{"a": "1", "b": ""}, {"a": "2", "b": "x"}]
