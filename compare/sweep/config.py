"""Sweep configurations: a TOML file (or mapping) to a validated list of ``dem.Params``.

A configuration has a ``[sweep]`` table whose keys are ``dem.Params`` fields, each a
non-empty list of values (the runs are their Cartesian product, in the order the keys
are written, the last key varying fastest), and an optional ``[fixed]`` table of single
values::

    [sweep]
    phi = [2.0, 4.0, 8.5]
    seed = [0, 1]

    [fixed]
    delta_hat = 0.1
    friction = 0.05
    disk_radius = 13

Everything is checked, and every ``dem.Params`` built, before any run starts; an error
names the table and key at fault.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import re
import tomllib
from pathlib import Path

_TABLES = ("sweep", "fixed")
_SCALARS = (bool, int, float, str)


def _param_fields() -> tuple[str, ...]:
    import dem

    return tuple(f.name for f in dataclasses.fields(dem.Params))


def _bool_fields() -> set[str]:
    import dem

    return {f.name for f in dataclasses.fields(dem.Params) if "bool" in str(f.type)}


def read_config(path) -> dict:
    """Parse the TOML file ``path``.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not valid TOML (the parser's message, with the file name).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no sweep configuration at {path}")
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path.name} is not valid TOML: {exc}") from None


def _unknown_key_message(table: str, key: str, names) -> str:
    close = difflib.get_close_matches(key, names, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else f"; known keys: {', '.join(names)}"
    return f"[{table}] {key}: unknown parameter{hint}"


def _check_scalar(table: str, key: str, value) -> None:
    if not isinstance(value, _SCALARS):
        raise ValueError(f"[{table}] {key}: expected a number, string or boolean, "
                         f"got {type(value).__name__} {value!r}")


def _check_tables(config: dict) -> tuple[dict, dict]:
    if not isinstance(config, dict):
        raise ValueError(f"a sweep configuration is a table, got {type(config).__name__}")
    extra = [k for k in config if k not in _TABLES]
    if extra:
        raise ValueError(f"unknown top-level key {extra[0]!r} in the sweep configuration; "
                         f"expected the tables [sweep] and [fixed]")
    if "sweep" not in config:
        raise ValueError("the sweep configuration has no [sweep] table")
    sweep, fixed = config["sweep"], config.get("fixed", {})
    for name, table in (("sweep", sweep), ("fixed", fixed)):
        if not isinstance(table, dict):
            raise ValueError(f"[{name}] must be a table of parameters, got {table!r}")
    names = _param_fields()
    for name, table in (("sweep", sweep), ("fixed", fixed)):
        for key in table:
            if key not in names:
                raise ValueError(_unknown_key_message(name, key, names))
    for key, values in sweep.items():
        if not isinstance(values, list):
            raise ValueError(f"[sweep] {key}: expected a list of values, got {values!r} "
                             f"(put single values in [fixed])")
        if not values:
            raise ValueError(f"[sweep] {key}: empty list (a sweep needs at least one value)")
        for v in values:
            _check_scalar("sweep", key, v)
        seen = set()
        for v in values:
            if (type(v) is bool, v) in seen:
                raise ValueError(f"[sweep] {key}: value {v!r} is listed twice")
            seen.add((type(v) is bool, v))
    for key, value in fixed.items():
        if isinstance(value, list):
            raise ValueError(f"[fixed] {key}: expected a single value, got a list "
                             f"(swept values go in [sweep])")
        _check_scalar("fixed", key, value)
    # TOML true/false would pass as 1/0 for a numeric field: say so instead.
    flags = _bool_fields()
    for name, table in (("sweep", sweep), ("fixed", fixed)):
        for key, value in table.items():
            values = value if isinstance(value, list) else [value]
            if key not in flags and any(isinstance(v, bool) for v in values):
                raise ValueError(f"[{name}] {key}: expected a number or string, got a boolean")
            if key in flags and not all(isinstance(v, bool) for v in values):
                raise ValueError(f"[{name}] {key}: expected true or false, got {value!r}")
    both = sorted(set(sweep) & set(fixed))
    if both:
        raise ValueError(f"{both[0]} is in both [sweep] and [fixed]")
    keys = set(sweep) | set(fixed)
    if {"disk_radius", "beads"} <= keys:
        raise ValueError("give one of disk_radius and beads, not both")
    if not {"disk_radius", "beads"} & keys:
        raise ValueError("the sweep configuration sets neither disk_radius nor beads")
    return sweep, fixed


def _blame(message: str, run: dict, sweep: dict) -> str:
    """Prefix a Params error with the key (and value) it is about, when that is clear."""
    named = [k for k in run if re.search(rf"(?<![\w]){re.escape(k)}(?![\w])", message)]
    if len(named) == 1:
        key = named[0]
        table = "sweep" if key in sweep else "fixed"
        return f"[{table}] {key} = {run[key]!r}: {message}"
    listing = ", ".join(f"{k}={v!r}" for k, v in run.items())
    return f"invalid run ({listing}): {message}"


def expand_config(config: dict) -> list:
    """Validate a parsed configuration and return the ``dem.Params`` of every run.

    Parameters
    ----------
    config : dict
        ``{"sweep": {key: [values...]}, "fixed": {key: value}}``.

    Returns
    -------
    list of dem.Params
        The Cartesian product of the ``[sweep]`` lists, ``[fixed]`` values added.

    Raises
    ------
    ValueError
        Unknown key, wrong type, empty list, a value ``dem.Params`` rejects, ...; the
        message names the table and key.
    """
    import dem

    sweep, fixed = _check_tables(config)
    keys = list(sweep)
    runs = []
    for combo in itertools.product(*(sweep[k] for k in keys)):
        run = {**fixed, **dict(zip(keys, combo))}
        try:
            runs.append(dem.Params(**run))
        except (ValueError, TypeError) as exc:
            raise ValueError(_blame(" ".join(str(exc).split()), run, sweep)) from None
    return runs


def load_config(path) -> list:
    """Read and validate the sweep configuration file ``path``; see :func:`expand_config`."""
    path = Path(path)
    try:
        return expand_config(read_config(path))
    except ValueError as exc:
        raise ValueError(f"{path.name}: {exc}") from None
