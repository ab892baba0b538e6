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
