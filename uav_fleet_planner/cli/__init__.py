"""``uav-fleet``: the command-line interface, built on the same API as the nodes.

The argparse code lives here, beside the model: one module per sub-command (``plan``,
``compare``, ``bench``, ``campaign``), each with a ``register(subparsers)`` that sets ``func`` on its parser.
"""

from __future__ import annotations

import argparse
import sys

from . import bench as cli_bench, campaign as cli_campaign, compare as cli_compare, plan as cli_plan


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``uav-fleet`` with every sub-command registered."""
    parser = argparse.ArgumentParser(prog="uav-fleet", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for module in (cli_plan, cli_compare, cli_bench, cli_campaign):
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``uav-fleet``; returns the process exit code."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BaseException as exc:  # Ctrl-C: one line, the shell's 128 + SIGINT, no traceback
        if not _interrupted(exc):
            raise
        print(f"uav-fleet {args.command}: interrupted", file=sys.stderr)
        return 130


def _interrupted(exc: BaseException | None) -> bool:
    """True if ``exc`` is a KeyboardInterrupt or was raised while one was handled (numba's
    compiled search turns one raised in its clock callback into a SystemError)."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


if __name__ == "__main__":
    sys.exit(main())
