"""The ``skidder`` command line.

Each group of subcommands lives in a module with ``register(subparsers)``; each
subcommand sets ``func(args) -> int``. Errors of our own (ValueError subclasses
from analytic/, bridge/, viz/) become one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = (
    "bridge._cmd_analysis",
    "bridge._cmd_design",
    "bridge._reproduce",
    "bridge._cmd_records",
    "bridge._cmd_engine_models",
    "bridge._cmd_rollout",
    "bridge._cmd_view",
    "bridge._cmd_explore",
)

DESCRIPTION = """\
Ride dynamics of a forestry skidder with a rear-axle torsio-elastic suspension:
the linear 3-DOF / 13-DOF reference models and their MuJoCo twin.

Units: SI throughout (m, s, kg, rad); speeds on the command line in km/h;
frequencies in Hz; accelerations in m/s^2 (translations) and rad/s^2 (rotations);
PSDs one-sided per Hz; terrain PSDs G(n) = alpha n^-beta in m^3 with n in cycles/m.
"""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("skidder")
    except PackageNotFoundError:
        return "(not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="skidder", description=DESCRIPTION,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"skidder {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _ours(exc: BaseException) -> bool:
    mod = type(exc).__module__.split(".")[0]
    return mod in ("analytic", "bridge", "viz")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:
        if not _ours(exc):
            raise
        print(f"skidder {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"skidder {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
