"""The ``rig`` command: one entry point with subcommands, each in its own module under ``sas_rig.rig.commands``.

Subcommand modules define ``HELP``, ``EXAMPLES``, ``add_arguments(parser)`` and ``run(args) -> int``; their
names are the keys of :data:`COMMANDS`. Heavy imports live inside ``run`` so that ``rig --help`` stays quick
(a test checks that no help loads numba, scipy, the drivers, rerun or matplotlib).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import re
import signal
import sys

from sas_rig.models.errors import RigError
from sas_rig.rig import __version__

#: Subcommand name -> module. Order is the order shown in ``rig --help``.
COMMANDS = {
    "run": "sas_rig.rig.commands.run",
    "emulate": "sas_rig.rig.commands.emulate",
    "log": "sas_rig.rig.commands.log",
    "recover": "sas_rig.rig.commands.recover",
    "replay": "sas_rig.rig.commands.replay",
    "plot": "sas_rig.rig.commands.plot",
    "fit": "sas_rig.rig.commands.fit",
    "diagnose": "sas_rig.rig.commands.diagnose",
    "compare": "sas_rig.rig.commands.compare",
    "params": "sas_rig.rig.commands.params",
    "simulate": "sas_rig.rig.commands.simulate",
    "experiment": "sas_rig.rig.commands.experiment",
    "sweep": "sas_rig.rig.commands.sweep",
}

EPILOG = """examples:
  rig run --backend sim                    # drop test with a current step, in virtual time
  rig run --backend serial --emulate       # the same over the serial protocol to an emulated rig
  rig emulate --serial                     # an emulated rig on a pseudo-terminal, for another terminal
  rig experiment drop --out-dir logs/figures     # the paper's drop test at 0 A and 1 A, with a PNG
  rig experiment resonance --json          # resonance sweep numbers as one JSON object
"""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors: ``rig run: error: ... (see rig run --help)``, exit 2."""

    def _get_value(self, action, arg_string):
        if action.type in (int, float) and "_" in arg_string:  # Python reads 0_5 as 0.5 and 1_0 as 10: refused
            raise argparse.ArgumentError(action, f"invalid {action.type.__name__} value: {arg_string!r}")
        return super()._get_value(action, arg_string)

    def error(self, message: str):
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:  # a mistyped subcommand or choice: the nearest one, as for a mistyped option
            message += _did_you_mean(m.group(1), re.findall(r"'([^']*)'", m.group(2)))
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _did_you_mean(word: str, known) -> str:
    import difflib

    near = difflib.get_close_matches(word, list(known), n=1, cutoff=0.6)
    return f"; did you mean {near[0]}?" if near else ""


def _chosen_parser(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The (sub)parser of the subcommand ``args`` chose: ``rig log info`` -> the ``info`` parser."""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        name = getattr(args, subs[0].dest, None) if subs else None
        if name is None or name not in subs[0].choices:
            return parser
        parser = subs[0].choices[name]


def _parse(parser: argparse.ArgumentParser, argv) -> argparse.Namespace:
    """parse_args, but an unknown option is reported by the subcommand it was given to, with the nearest
    option it has (argparse reports it at the top, ``rig: error: unrecognized arguments``, with no hint)."""
    args, extra = parser.parse_known_args(argv)
    if extra:
        target = _chosen_parser(parser, args)
        options = [o for a in target._actions for o in a.option_strings]
        first = next((x for x in extra if x.startswith("-")), extra[0])
        hint = _did_you_mean(first.split("=", 1)[0], options) if first.startswith("-") else ""
        target.error(f"unrecognized argument{'s' if len(extra) > 1 else ''}: {' '.join(extra)}{hint}")
    return args


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="rig", description="Controller and modelling toolkit for the INTECO SAS rig with a rotary MR damper.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        # argparse %-formats a help string (not a description): a literal % in HELP ("fit %") must be doubled
        p = sub.add_parser(name, help=module.HELP.replace("%", "%%"), description=module.HELP, epilog=module.EXAMPLES,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


@contextlib.contextmanager
def _warnings_as_lines(command: str):
    """The project's own warnings (an older file format converted as it was read) as one line each on stderr,
    ``rig fit: deprecated: ...``, instead of Python's two-line form with a source location."""
    import warnings

    from sas_rig.rig.params_upgrade import FormatDeprecation

    before = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, FormatDeprecation):
            print(f"rig {command}: deprecated: {message}", file=sys.stderr)
        else:
            before(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = before


def main(argv: list[str] | None = None) -> int:
    """Run the ``rig`` command line; returns the process exit code."""
    try:
        parser = build_parser()
    except RigError as exc:  # a backend of another package that cannot be registered: one line, not a traceback
        print(f"rig: error: {_one_line(exc)}", file=sys.stderr)
        return exc.exit_code
    try:
        args = _parse(parser, argv)
    except SystemExit as exc:  # a usage error (2, one line on stderr) or --help/--version (0)
        return exc.code if isinstance(exc.code, int) else 2
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    from sas_rig.control.loop import Terminated

    def on_term(signum, frame):  # before and after the loop (the loop installs its own while it runs)
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        with _warnings_as_lines(args.command):
            return int(args._run(args))
    except Terminated:
        print(f"rig {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return 143
    except RigError as exc:
        print(f"rig {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"rig {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the output went to `head` or a closed pager: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # a file system error nobody turned into a project error: still one line
        from sas_rig.rig.errors import StorageError, why

        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"rig {args.command}: error: {why(exc)}{where}", file=sys.stderr)
        return StorageError.exit_code
    except Exception as exc:  # a bug: one line, the traceback on request
        import os

        if os.environ.get("RIG_TRACEBACK"):
            raise
        print(f"rig {args.command}: internal error: {type(exc).__name__}: {_one_line(exc)} (set RIG_TRACEBACK=1 to see "
              f"where)", file=sys.stderr)
        return 1
    finally:
        if signal.getsignal(signal.SIGTERM) is on_term:  # not over a stopped run's hold (rig run: SIG_IGN)
            signal.signal(signal.SIGTERM, previous)


def _one_line(exc: BaseException) -> str:
    lines = [x.strip() for x in str(exc).splitlines() if x.strip()]
    return "; ".join(lines) if len(lines) <= 3 else "; ".join(lines[:3]) + " ..."


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
