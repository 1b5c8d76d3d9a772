"""Run ``crackscale`` commands in the test process, as a subprocess would see them.

A fresh Python process costs seconds (numba, scikit-image and matplotlib imports), so
the command-line tests call :func:`compare.cli.main` directly, with stdout and stderr
captured and ``SystemExit`` (argparse's usage errors) turned into the exit status. The
console-script entry point itself keeps its own subprocess tests (``test_cli.py``,
``test_install.py``).
"""

from __future__ import annotations

import contextlib
import io
import subprocess


def run_cli(*args) -> subprocess.CompletedProcess:
    """``crackscale *args`` in this process; returns what :func:`subprocess.run` would.

    Parameters
    ----------
    *args
        Command-line words (converted with ``str``), e.g. ``("analyze", path, "--json")``.

    Returns
    -------
    subprocess.CompletedProcess
        ``returncode``, and ``stdout`` and ``stderr`` as text.
    """
    from compare.cli import main

    argv = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: --help (0) and usage errors (2)
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return subprocess.CompletedProcess(["crackscale", *argv], int(code or 0),
                                       out.getvalue(), err.getvalue())
