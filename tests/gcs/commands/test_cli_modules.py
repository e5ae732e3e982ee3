"""``gcs`` imports only the module of the subcommand it runs (``gcs.cli.COMMAND_MODULES``):
the table names exactly the subcommands each module adds, and a ``gcs token`` start leaves
the planner and the service unimported."""

from __future__ import annotations

import argparse
import importlib
import subprocess
import sys

import pytest

from gcs.cli import COMMAND_MODULES, build_parser


def _added_by(module: str) -> tuple[str, ...]:
    sub = argparse.ArgumentParser().add_subparsers()
    importlib.import_module(module).register(sub)
    return tuple(sub.choices)


@pytest.mark.parametrize("module", list(COMMAND_MODULES))
def test_the_table_names_what_each_module_adds(module):
    assert _added_by(module) == COMMAND_MODULES[module]


def test_a_subcommand_gets_its_module_only_and_no_word_gets_all():
    every = [c for commands in COMMAND_MODULES.values() for c in commands]
    for command in every:
        parser = build_parser([command, "--help"])
        (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        owner = next(m for m, cs in COMMAND_MODULES.items() if command in cs)
        assert tuple(sub.choices) == COMMAND_MODULES[owner]
    for argv in (None, [], ["--help"], ["--version"], ["no-such-command"]):
        parser = build_parser(argv)
        (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        assert list(sub.choices) == every


def test_gcs_token_does_not_import_the_planner_or_the_service():
    code = (
        "import sys; from gcs.cli import build_parser; "
        "build_parser(['token', 'list']).parse_args(['token', 'list']); "
        "print(sorted(m for m in ('gcs.service', 'gcs.planning.planner', 'scipy', 'httpx') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_an_unknown_subcommand_is_refused_with_the_list_of_all():
    out = subprocess.run(
        [sys.executable, "-m", "gcs", "no-such-command"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 2
    assert "invalid choice" in out.stderr and "'signing'" in out.stderr and "'plan'" in out.stderr
