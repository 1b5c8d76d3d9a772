"""The ``crackscale`` command line: argparse subcommands over the library functions.

Each subcommand lives in its own module ``compare/cli/<name>.py`` (an older-style
``compare/_cmd_<name>.py`` is found too) that defines

- ``HELP``: one line for the subcommand list,
- ``DESCRIPTION``: the longer ``--help`` text,
- ``add_arguments(parser)``: its options,
- ``run(args) -> int``: parse-free work; it calls library functions and returns the
  exit status.

Modules import the heavy libraries inside ``run`` so that ``--help`` stays fast. No
physics or image logic lives here. Errors a user can fix (bad parameters, unreadable
files) are raised by the libraries as ``ValueError`` or ``OSError``; they are printed
as one ``error: ...`` line on stderr with exit status 2, or as a traceback with
``--debug``.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from compare.law import LAW_TEXT

# Order is the order shown in ``crackscale --help``; subcommand modules found beyond
# these follow in alphabetical order.
SUBCOMMANDS = ("analyze", "simulate", "render", "collapse", "sweep", "reproduce")
_OLD_PREFIX = "_cmd_"  # compare/_cmd_<name>.py, the layout before compare/cli/

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse parser whose usage errors are one line and exit with status 2."""

    def error(self, message: str):  # noqa: D102 - argparse API
        self.exit(EXIT_USAGE, f"error: {message} (see '{self.prog} --help')\n")


def _command_names() -> dict[str, str]:
    """``subcommand -> module name``: every ``compare/cli/<name>.py`` without a leading
    underscore and every ``compare/_cmd_<name>.py``, in ``--help`` order."""
    import compare

    found = {m.name: f"{__name__}.{m.name}" for m in pkgutil.iter_modules(__path__)
             if not m.name.startswith("_")}
    for m in pkgutil.iter_modules(compare.__path__):
        if m.name.startswith(_OLD_PREFIX):
            found.setdefault(m.name[len(_OLD_PREFIX):], f"compare.{m.name}")
    order = [n for n in SUBCOMMANDS if n in found] + sorted(set(found) - set(SUBCOMMANDS))
    return {name: found[name] for name in order}


def _command_modules():
    for name, module_name in _command_names().items():
        yield name, importlib.import_module(module_name)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="crackscale",
        description=(
            "Crack networks in drying shrinkable granular packings (Cho & Datta, "
            "PRL 2019): analyse micrographs, simulate drying, collapse both on the "
            f"scaling law N = C * {LAW_TEXT}."
        ),
    )
    parser.add_argument("--debug", action="store_true", help="show full tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module in _command_modules():
        p = sub.add_parser(
            name,
            help=module.HELP,
            description=module.DESCRIPTION,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show full tracebacks on errors")
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``crackscale`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    from crackvision._memory import reuse_freed_memory

    reuse_freed_memory()  # a process that runs analyses: about a fifth faster (see there)
    try:
        return int(args._run(args) or EXIT_OK)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except ImportError as exc:
        if args.debug:
            raise
        if _is_internal(exc):
            return _internal_error(exc)
        # An optional extra that is not installed (gsd, distributed, pyarrow).
        text = _one_line(exc)
        if "pip install" not in text:
            text += "; install the matching extra, e.g. pip install 'crackscale[all]'"
        print(f"error: {text}", file=sys.stderr)
        return EXIT_USAGE
    except (ValueError, OSError) as exc:
        if args.debug:
            raise
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except Exception as exc:  # a bug, not bad input: say so, still on one line
        if args.debug:
            raise
        return _internal_error(exc)


def _internal_error(exc: BaseException) -> int:
    print(f"error: internal {type(exc).__name__}: {_one_line(exc)} (rerun with --debug)",
          file=sys.stderr)
    return EXIT_FAILURE


_OWN_PACKAGES = ("compare", "dem", "crackvision")


def _is_internal(exc: ImportError) -> bool:
    """True for an ImportError inside crackscale itself (a bug: a module or name of
    ours that is not there); False for a missing optional package."""
    return (exc.name or "").split(".")[0] in _OWN_PACKAGES


def _one_line(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in text:
        text = f"{text}: {exc.filename}"
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
