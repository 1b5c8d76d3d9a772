"""Small helpers shared by the subcommand modules: JSON output and file writing."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np


def to_jsonable(value):
    """Convert numpy scalars/arrays and paths to plain JSON types; NaN/inf become None."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def print_json(obj, *, stream=None) -> None:
    """Print one JSON object on one line (``--json`` output: one object per input)."""
    stream = stream or sys.stdout
    stream.write(json.dumps(to_jsonable(obj), sort_keys=False) + "\n")
    stream.flush()


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (temporary sibling, then rename)."""
    from dem._fileio import atomic_output

    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
