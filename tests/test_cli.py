"""The command-line frame: help, usage errors, exit status 2 on bad input."""

import subprocess
import sys

from compare.cli import main


def test_top_level_help_lists_subcommands(capsys):
    try:
        main(["--help"])
    except SystemExit as exc:
        assert exc.code == 0
    out = capsys.readouterr().out
    assert "crackscale" in out


def test_unknown_subcommand_is_a_one_line_usage_error():
    proc = subprocess.run([sys.executable, "-m", "compare", "no-such-command"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")


def test_no_subcommand_exits_2(capsys):
    assert main([]) == 2
