"""``gcs`` command line. Each subcommand lives in a module of ``gcs.commands`` that exposes
``register(subparsers)``; errors of the :mod:`gcs.errors` hierarchy print one line, never a
traceback (exit 2 for bad input, 1 otherwise)."""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from gcs import __version__
from gcs.errors import GCSError

# Modules that add subcommands, with the subcommands each adds; add yours here. Only the
# module of the subcommand asked for is imported (a `gcs token` need not import the planner,
# scipy and the service: a second less at every start); `gcs`, `gcs --help` or an unknown
# word import them all, to list them.
COMMAND_MODULES = {
    "gcs.commands.plan": ("plan", "demo"),
    "gcs.commands.bench": ("bench",),
    "gcs.commands.comms": ("upload", "fly", "monitor"),
    "gcs.commands.up": ("up",),
    "gcs.commands.serve": ("serve",),
    "gcs.commands.report": ("report",),
    "gcs.commands.token": ("token",),
    "gcs.commands.signing": ("signing",),
}


def _modules_for(argv: list[str] | None) -> list[str]:
    """The command modules needed to parse ``argv``: the one of its first word when that
    names a subcommand, else all."""
    first = argv[0] if argv else None  # `gcs` has no option that takes a value
    for name, commands in COMMAND_MODULES.items():
        if first in commands:
            return [name]
    return list(COMMAND_MODULES)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The whole parser, or (given ``argv``) the one that parses it, with the subcommand
    module it needs only."""
    parser = argparse.ArgumentParser(
        prog="gcs",
        description="Ground station for multi-UAV PV plant inspection: plan, upload, fly, monitor.",
    )
    parser.add_argument("--version", action="version", version=f"gcs {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _modules_for(argv):
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GCSError as exc:
        print(f"gcs {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"gcs {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line for the user, the traceback on request
        if os.environ.get("GCS_DEBUG"):
            raise
        print(
            f"gcs {args.command}: internal error: {type(exc).__name__}: {exc} "
            "(set GCS_DEBUG=1 for the traceback, and please report it)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
