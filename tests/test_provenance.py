"""One provenance module: plain CSVs with their provenance in a JSON file beside them."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from twinsat_gym import provenance


def test_write_csv_is_plain_and_its_provenance_is_beside_it(tmp_path):
    rec = provenance.record({"config": {"C": 1e4}}, command="twinsat test")
    path, side = provenance.write_csv(tmp_path / "t.csv", ["name", "x", "ok"],
                                      [["a,b", 0.1, True], {"name": "c", "x": np.float64(2.5)}], rec)
    assert side == tmp_path / "t.provenance.json" == provenance.provenance_path(path)
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows == [{"name": "a,b", "x": "0.1", "ok": "True"}, {"name": "c", "x": "2.5", "ok": ""}]
    num, _ = provenance.write_columns(tmp_path / "n.csv", {"theta": np.arange(3.0), "l": [5.0, 5.1, 5.2]}, rec)
    arr = np.genfromtxt(num, delimiter=",", names=True)
    assert arr.dtype.names == ("theta", "l")
    np.testing.assert_array_equal(arr["l"], [5.0, 5.1, 5.2])
    js = json.loads(side.read_text())
    assert js["file"] == "t.csv" and js["columns"] == ["name", "x", "ok"] and js["rows"] == 2
    assert js["provenance"]["command"] == "twinsat test" and js["provenance"]["config"] == {"C": 1e4}
    assert set(js["provenance"]) >= {"created_utc", "versions", "git_commit", "machine"}


def test_write_csv_rejects_bad_rows(tmp_path):
    with pytest.raises(ValueError, match="2 cells for 3 columns"):
        provenance.write_csv(tmp_path / "t.csv", ["a", "b", "c"], [[1, 2]], {})
    with pytest.raises(ValueError, match=r"row keys \['d'\]"):
        provenance.write_csv(tmp_path / "t.csv", ["a"], [{"d": 1}], {})
    with pytest.raises(ValueError, match="duplicate column"):
        provenance.write_csv(tmp_path / "t.csv", ["a", "a"], [], {})
    with pytest.raises(ValueError, match="unequal length"):
        provenance.write_columns(tmp_path / "t.csv", {"a": [1], "b": [1, 2]}, {})


def test_git_commit_is_one_string_or_none():
    c = provenance.git_commit()
    assert c is None or (isinstance(c, str) and len(c.removesuffix("-dirty")) == 40)


def test_machine_names_the_cpu_model(tmp_path, monkeypatch):
    import builtins
    import os

    real_open = builtins.open
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nvendor_id\t: Vendor\nmodel name\t: Test CPU 9000\n")

    def fake_open(path, *a, **k):
        return real_open(info if path == "/proc/cpuinfo" else path, *a, **k)

    monkeypatch.setattr(builtins, "open", fake_open)
    assert provenance.cpu_model() == "Test CPU 9000"
    assert provenance.machine().endswith(f"(Test CPU 9000, {os.cpu_count()} logical CPUs)")
    info.write_text("processor\t: 0\n")  # no model line: the platform's word, else "cpu"
    monkeypatch.setattr(provenance.platform, "processor", lambda: "")
    assert provenance.cpu_model() == "cpu"
