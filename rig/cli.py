"""The ``rig`` command: one entry point with subcommands, each in its own module under ``rig.commands``.

Subcommand modules define ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``; heavy
imports live inside ``run`` so that ``rig --help`` stays quick.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys

from models.errors import RigError
from rig import __version__

#: Subcommand name -> module. Order is the order shown in ``rig --help``.
COMMANDS = {
    "run": "rig.commands.run",
    "emulate": "rig.commands.emulate",
    "log": "rig.commands.log",
    "recover": "rig.commands.recover",
    "replay": "rig.commands.replay",
    "plot": "rig.commands.plot",
    "fit": "rig.commands.fit",
    "diagnose": "rig.commands.diagnose",
    "simulate": "rig.commands.simulate",
    "experiment": "rig.commands.experiment",
}

EPILOG = """examples:
  rig run --backend sim                    # drop test with a current step, in virtual time
  rig run --backend serial --emulate       # the same over the serial protocol to an emulated rig
  rig emulate --serial                     # an emulated rig on a pseudo-terminal, for another terminal
  rig experiment drop -o logs/figures      # the paper's drop test at 0 A and 1 A, with a PNG
  rig experiment resonance --json          # resonance sweep numbers as one JSON object
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rig", description="Controller and modelling toolkit for the INTECO SAS rig with a rotary MR damper.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP, epilog=module.EXAMPLES,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``rig`` command line; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    from control.loop import Terminated

    def on_term(signum, frame):  # before and after the loop (the loop installs its own while it runs)
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        return int(args._run(args))
    except Terminated:
        print(f"rig {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return 143
    except RigError as exc:
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"rig {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the output went to `head` or a closed pager: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
