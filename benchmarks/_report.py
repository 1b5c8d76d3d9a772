"""Tiny helpers shared by the dem benchmark scripts: markdown tables on stdout and disk."""

from __future__ import annotations

import argparse
import multiprocessing
import os
import platform
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def table(header, rows):
    """Markdown table from a header tuple and rows of values."""
    def fmt(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def param_overrides(items):
    """``--param FIELD=VALUE`` arguments as a dict of ``dem.Params`` fields; a value is
    read as true/false, an int, a float, or else kept as the string."""
    out = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            print(f"error: --param wants FIELD=VALUE, got {item!r}", file=sys.stderr)
            raise SystemExit(2)
        out[name] = _value(text)
    return out


def _value(text):
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def machine():
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, "
            f"Python {platform.python_version()}, load average {load:.2f} at start, "
            f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")


def write(name, title, body):
    """Print ``body`` and write it to ``benchmarks/results/<name>.md``."""
    text = f"# {title}\n\nMachine: {machine()}\n\n{body}\n"
    print(text)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{name}.md").write_text(text, encoding="utf-8")


def _workers(text):
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def add_workers(parser, default=2):
    """Add ``--workers`` (processes, one task each at a time) to ``parser``."""
    parser.add_argument("--workers", type=_workers, default=default,
                        help=f"processes, one state each at a time (default {default}; "
                             "the rows do not depend on it)")


def spawn_map(function, tasks, workers):
    """``[function(t) for t in tasks]`` in ``workers`` spawned processes (fresh
    interpreters: no state leaks from one study into the next), in the tasks' order."""
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        return pool.map(function, tasks, chunksize=1)
