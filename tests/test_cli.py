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
    import compare.cli.simulate as cmd

    def run_without_gsd(args):
        raise ModuleNotFoundError("No module named 'gsd'", name="gsd")

    monkeypatch.setattr(cmd, "run", run_without_gsd)
    status = main(["simulate", "--phi", "2", "--delta-hat", "0.1", "--friction", "0.05",
                   "--disk-radius", "5"])
    assert status == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "gsd" in err[0]


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:"), err
    return err[0]


def test_missing_gsd_through_the_real_trajectory_writer_exits_2(tmp_path, monkeypatch,
                                                                 capsys):
    # dem.trajectory raises a plain ImportError (not ModuleNotFoundError) with the hint.
    monkeypatch.setitem(sys.modules, "gsd", None)
    monkeypatch.setitem(sys.modules, "gsd.hoomd", None)
    status = main(["simulate", "--phi", "2", "--delta-hat", "0.1", "--friction", "0.05",
                   "--disk-radius", "2", "--trajectory", str(tmp_path / "x.gsd")])
    assert status == 2
    line = _one_error_line(capsys)
    assert "gsd" in line and "pip install" in line and "internal" not in line


def test_missing_distributed_through_the_real_executor_exits_2(tmp_path, monkeypatch,
                                                               capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)
    config = tmp_path / "s.toml"
    config.write_text('[sweep]\nphi = [2.0]\n[fixed]\ndelta_hat = 0.1\nfriction = 0.05\n'
                      'disk_radius = 2\n')
    status = main(["sweep", str(config), "--out", str(tmp_path / "out"),
                   "--scheduler", "tcp://127.0.0.1:1", "--no-progress"])
    assert status == 2
    line = _one_error_line(capsys)
    assert "distributed" in line and "pip install" in line and "internal" not in line


def test_an_import_error_inside_crackscale_is_a_bug_not_a_usage_error(monkeypatch, capsys):
    import compare.cli.simulate as cmd

    def broken(args):
        raise ImportError("cannot import name 'nothing' from 'dem.params'", name="dem.params")

    monkeypatch.setattr(cmd, "run", broken)
    status = main(["simulate", "--phi", "2", "--delta-hat", "0.1", "--friction", "0.05",
                   "--disk-radius", "5"])
    assert status == 1 and "internal ImportError" in _one_error_line(capsys)


_SUBCOMMAND = '''
HELP = "a test subcommand"
DESCRIPTION = "A subcommand added by a test."


def add_arguments(p):
    p.add_argument("--value", type=int, default=0)


def run(args):
    return args.value
'''


def test_subcommand_modules_are_found_in_both_layouts(tmp_path, monkeypatch, capsys):
    import compare
    import compare.cli

    old, new = tmp_path / "old", tmp_path / "new"
    old.mkdir()
    new.mkdir()
    (old / "_cmd_hello_old.py").write_text(_SUBCOMMAND)  # compare/_cmd_<name>.py
    (new / "hello_new.py").write_text(_SUBCOMMAND)       # compare/cli/<name>.py
    (new / "_helper.py").write_text("x = 1\n")           # not a subcommand
    monkeypatch.setattr(compare, "__path__", [*compare.__path__, str(old)])
    monkeypatch.setattr(compare.cli, "__path__", [*compare.cli.__path__, str(new)])
    names = list(compare.cli._command_names())
    known = len(compare.cli.SUBCOMMANDS)
    assert names[:known] == list(compare.cli.SUBCOMMANDS)  # --help order first
    assert {"hello_new", "hello_old"} <= set(names[known:]) and "_helper" not in names
    assert main(["hello_old", "--value", "3"]) == 3
    assert main(["hello_new", "--value", "4"]) == 4
