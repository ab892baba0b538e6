"""Outputs appear whole or not at all (``atomic.written``)."""

from __future__ import annotations

import pytest

from affordance_predictor.atomic import written


def test_a_failed_write_leaves_the_old_output_and_no_debris(tmp_path):
    out = tmp_path / "table.csv"
    out.write_text("old")
    with pytest.raises(RuntimeError):
        with written(out) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


def test_files_and_folders_replace_the_old_ones(tmp_path):
    with written(tmp_path / "a.md") as tmp:
        tmp.write_text("new")
    assert (tmp_path / "a.md").read_text() == "new"
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "old.mcap").write_text("x")
    with written(bag) as tmp:
        tmp.mkdir()
        (tmp / "bag_0.mcap").write_text("y")
    assert sorted(p.name for p in bag.iterdir()) == ["bag_0.mcap"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.md", "bag"]
