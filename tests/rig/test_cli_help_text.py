"""Every help text of the rig command line renders as written: argparse %-formats help strings, so a
literal % (rig compare's "fit %") printed a dict of the parser's internals in ``rig --help``."""

from __future__ import annotations

import argparse
import importlib
import re

from sas_rig.rig.cli import COMMANDS, build_parser


def _subparsers(parser):
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))


def test_the_command_list_gives_each_commands_help_as_written():
    parser = build_parser()
    text = " ".join(parser.format_help().split())
    for name, module_name in COMMANDS.items():
        help_text = " ".join(importlib.import_module(module_name).HELP.split())
        assert help_text in text, f"rig --help does not show {name}'s help as written: {help_text!r}"
    assert "option_strings" not in text


def test_every_option_help_expands_without_a_format_leak():
    for name, sub in _subparsers(build_parser()).choices.items():
        formatter = sub._get_formatter()
        for action in sub._actions:
            if not action.help or action.help == argparse.SUPPRESS:
                continue
            expanded = formatter._expand_help(action)  # raises on a stray % conversion
            assert "option_strings" not in expanded, f"rig {name} {action.option_strings}: {expanded[:80]}"
            # a literal % in an option's help is written %% in the source: what renders has no %( left
            assert not re.search(r"%\(\w+\)", expanded), f"rig {name} {action.option_strings}: {expanded[:80]}"
