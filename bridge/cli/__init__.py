"""The ``skidder`` command line.

Each group of subcommands lives in a module with ``register(subparsers)``; each
subcommand sets ``func(args) -> int``. Errors of our own (`SkidderError`, from
any layer) become one line on stderr and exit code 2. Nothing imports this package.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import signal
import sys
import threading

# each registers its subcommands; all are imported at start-up, so none imports
# mujoco at module level (`skidder modes` must not pay for the engine)
COMMAND_MODULES = (
    "skidder.bridge.cli._analysis",
    "skidder.bridge.cli._design",
    "skidder.bridge.cli._reproduce",
    "skidder.bridge.cli._records",
    "skidder.bridge.cli._mjcf",
    "skidder.bridge.cli._rollout",
    "skidder.bridge.cli._view",
    "skidder.bridge.cli._explore",
    "skidder.bridge.cli._campaign",
    "skidder.bridge.cli._seat",
    "skidder.bridge.cli._terrain",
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
        from skidder.analytic import cut_message    # argparse echoes a bad value whole
        self.exit(2, f"{self.prog}: error: {cut_message(message)}\n")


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


class _CtrlC:
    """Ctrl-C as our own SIGINT handler sees it. Libraries that catch the
    KeyboardInterrupt of an interrupted import turn it into something else (mujoco's
    pybind11 module: ImportError; trimesh's optional imports: a TypeError later); the
    flag still says what happened, so the command ends as interrupted either way."""

    def __init__(self):
        self.seen = False
        self._old = None

    def _handler(self, signum, frame):
        self.seen = True
        raise KeyboardInterrupt

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def main(argv=None) -> int:
    words = [a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")]
    with _CtrlC() as ctrl_c:
        try:
            return _main(argv, ctrl_c)
        except BaseException as exc:
            if not (ctrl_c.seen or _interrupted(exc)) or isinstance(exc, SystemExit):
                raise
            print(f"skidder{' ' + words[0] if words else ''}: interrupted", file=sys.stderr)
            return 130


def run() -> None:
    """The ``skidder`` command (and ``python -m skidder.bridge.cli``): `main` on the
    process's own arguments, then the process ends. Its objects are frozen out of the
    garbage collector first: interpreter shutdown's collections over what a rollout
    imported and made (scipy, matplotlib, trimesh, meshcat, the runs) took 0.5-0.8 s,
    measured, between the last line and the prompt, and after a Ctrl-C more than the
    second it is allowed (tests/test_bad_input.py); frozen, ~0.07 s. atexit handlers run
    as before."""
    rc = main()
    gc.freeze()
    sys.exit(rc)


def _main(argv, ctrl_c) -> int:
    # everything heavy is imported here, under the handler: Ctrl-C at any moment is clean
    from skidder.analytic import SkidderError, cut_message

    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:
        # reported by the subcommand's parser, so that the message names it
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        sub.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    from skidder.bridge.io import record_outputs
    rc = None
    try:
        rc = int(args.func(args) or 0)
        for line in getattr(args, "deprecations", ()):
            print(f"skidder {args.command}: warning: {line}", file=sys.stderr)
        return rc
    except SkidderError as exc:
        if ctrl_c.seen:
            raise
        print(f"skidder {args.command}: error: {cut_message(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        if ctrl_c.seen:
            raise
        # the file system refused what the up-front checks could not foresee (a disk
        # filled, a folder removed meanwhile): one line, as for bad input
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"skidder {args.command}: error: {cut_message(where + str(exc.strerror or exc))}",
              file=sys.stderr)
        return 2
    finally:
        # what this command wrote counts as skidder's (it may replace it next time)
        record_outputs(succeeded=rc == 0)


def _interrupted(exc: BaseException) -> bool:
    """A KeyboardInterrupt, or an exception caused by one (a C extension interrupted
    in its initialisation re-raises Ctrl-C as an ImportError)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
