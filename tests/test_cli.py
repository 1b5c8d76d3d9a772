"""The command-line frame: help, usage errors, exit status 2 on bad input."""

import subprocess
import sys

import pytest

from compare.cli import main


def test_top_level_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: crackscale")
    for command in ("analyze", "simulate", "render", "collapse", "sweep", "reproduce"):
        assert f"    {command}" in out, command


def test_unknown_subcommand_is_a_one_line_usage_error():
    proc = subprocess.run([sys.executable, "-m", "compare", "no-such-command"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")


def test_no_subcommand_exits_2(capsys):
    assert main([]) == 2


def test_atomic_output_gives_ordinary_permissions(tmp_path):
    import os
    import stat

    from dem._fileio import atomic_output

    umask = os.umask(0o022)
    try:
        with atomic_output(tmp_path / "x.txt") as tmp:
            tmp.write_text("hello")
    finally:
        os.umask(umask)
    mode = stat.S_IMODE((tmp_path / "x.txt").stat().st_mode)
    assert mode == 0o644
    assert (tmp_path / "x.txt").read_text() == "hello"
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]  # no temporary left behind


def test_missing_optional_package_is_a_usage_error(monkeypatch, capsys):
    import compare._cmd_simulate as cmd

    def run_without_gsd(args):
        raise ModuleNotFoundError("No module named 'gsd'", name="gsd")

    monkeypatch.setattr(cmd, "run", run_without_gsd)
    status = main(["simulate", "--phi", "2", "--delta-hat", "0.1", "--friction", "0.05",
                   "--disk-radius", "5"])
    assert status == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "gsd" in err[0]
