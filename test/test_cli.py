"""The umbrella CLI: every sub-command has --help; errors are clear and non-zero."""

from __future__ import annotations

import pytest

from affordance_predictor.cli.main import COMMANDS, main


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_help(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_scene_command_renders(tmp_path, capsys):
    out = tmp_path / "pf.png"
    assert main(["scene", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert "7 surfaces" in capsys.readouterr().out


def test_missing_scene_file_is_a_clear_error(tmp_path, capsys):
    assert main(["scene", "--scene", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "x.png")]) == 2
    assert "scene file not found" in capsys.readouterr().err


def test_body_write_and_inspect(tmp_path, capsys):
    urdf = tmp_path / "short.urdf"
    assert main(["body", "--write", str(urdf), "--height", "1.6"]) == 0
    assert main(["body", "--urdf", str(urdf)]) == 0
    assert "66 moving joints" in capsys.readouterr().out


@pytest.mark.parametrize("what", ["place", "grasp"])
def test_evaluate_without_checkpoints_is_a_clear_error(what, tmp_path, capsys):
    """An empty or missing --models folder says so instead of writing empty tables."""
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["evaluate", what, "--models", str(empty), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"none of the {what} checkpoints" in err and f"train {what}" in err
    assert main(["evaluate", what, "--models", str(tmp_path / "missing"), "--out", str(tmp_path / "out")]) == 2
    assert "models folder not found" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_view_bag_draws_the_viewer_topics_of_a_conditioned_placement(tmp_path, capsys):
    from pathlib import Path

    bag = Path(__file__).resolve().parents[1] / "bags" / "p4_table_and_shelves"
    out = tmp_path / "viewer.png"
    assert main(["view-bag", str(bag), "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert out.stat().st_size > 50_000
    assert "conditioned True" in said and "goal place" in said and "links 30" in said
    assert main(["view-bag", str(bag), "--out", str(out), "--at", "1e6"]) == 2      # beyond the bag
    assert "give --at SECONDS" in capsys.readouterr().err
