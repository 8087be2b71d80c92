"""The ``fivelink`` command line: ``main(argv) -> int``, one module per command group
(``data``, ``solve``, ``plot``, ``view``) and the shared parsing in ``args``. Errors are one
line on stderr and exit code 1. cvxpy, scipy.optimize, matplotlib and meshcat are imported only
by the commands that need them.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys
from collections.abc import Sequence

#: OpenBLAS's idle worker threads busy-wait 2**THREAD_TIMEOUT cycles before they sleep; the
#: default, 28 (~0.1 s), keeps the second core spinning through most of a cold command
#: (measured: 90 ms of CPU in a 0.2 s ``fivelink solve``; 50 ms of its wall time when another
#: program holds the other core). 20 (~0.4 ms of spinning) keeps the threads and how work is
#: split among them, so every number is the same; only an idle thread sleeps sooner. Set
#: before numpy starts OpenBLAS (in a process that has not imported numpy yet); a value the
#: user set is kept.
OPENBLAS_THREAD_TIMEOUT = "20"
if "numpy" not in sys.modules:
    os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", OPENBLAS_THREAD_TIMEOUT)

from ..exceptions import FivelinkError  # noqa: E402  (after the OpenBLAS setting)
from ..version import __version__  # noqa: E402
from .args import Parser, parse_angles, parse_load, parse_without  # noqa: E402

#: Command groups (modules of this package), in the order of ``fivelink --help``, with the
#: commands each registers (``tests/test_cli.py`` holds this table to what they register).
GROUPS: dict[str, tuple[str, ...]] = {
    "data": ("postures", "muscles", "moment-arms"),
    "solve": ("solve", "report", "compare-paper"),
    "criteria": ("compare-criteria",),
    "capacity": ("strength", "force-set"),
    "sensitivity": ("sensitivity",),
    "study": ("study",),
    "plot": ("plot",),
    "view": ("view",),
    "export": ("export",),
    "cmc": ("cmc",),
    "carpus": ("carpus",),
}


def _group(name: str):
    return importlib.import_module(f".{name}", __name__)


def __getattr__(name: str):
    if name == "COMMANDS":  # the command-group modules, imported on use
        return tuple(_group(g) for g in GROUPS)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _CommandParser(Parser):
    """The top-level parser. Registering every command's options costs more than a solve,
    so it registers only the command on the command line (its group's, when the group does
    not register its commands one by one: a ``COMMANDS`` table of the group's module); every
    group for ``--help``, no command or an unknown one, so that the help and the error list
    them all."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.add_argument("--version", action="version", version=f"fivelink {__version__}")
        self._sub = self.add_subparsers(dest="command", required=True, parser_class=Parser)
        self._registered: set[str] = set()  # commands

    def add_groups(self, groups, command: str | None = None) -> _CommandParser:
        """Register the commands of ``groups`` (only ``command`` where the group allows)."""
        for g in groups:
            one_by_one = getattr(_group(g), "COMMANDS", None)
            if one_by_one is None:
                if not self._registered.issuperset(GROUPS[g]):
                    _group(g).register(self._sub)
                    self._registered.update(GROUPS[g])
                continue
            for name, add in one_by_one.items():
                if name not in self._registered and command in (None, name):
                    add(self._sub)
                    self._registered.add(name)
        return self

    def _command_for(self, argv: Sequence[str]) -> tuple[str, str] | None:
        """(group, command) of the command line, or None (help, no command, an unknown one)."""
        first = next((a for a in argv if not a.startswith("-")), None)
        if first is not None and not any(a in ("-h", "--help") for a in argv[: argv.index(first)]):
            for g, commands in GROUPS.items():
                if first in commands:
                    return g, first
        return None

    def parse_known_args(self, args=None, namespace=None):
        argv = list(sys.argv[1:] if args is None else args)
        if all(a.startswith("-") for a in argv) and not {"-h", "--help", "--version"} & set(argv):
            commands = ", ".join(c for cs in GROUPS.values() for c in cs)
            self.error(f"give a command: {commands} (fivelink --help says what each does)")
        found = self._command_for(argv)
        if found is None:
            self.add_groups(GROUPS)
        else:
            self.add_groups((found[0],), command=found[1])
        return super().parse_known_args(argv, namespace)

    def format_help(self) -> str:
        return self.add_groups(GROUPS).format_help_only()

    def format_help_only(self) -> str:
        return super().format_help()


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (each group's options are registered when a command line
    needs them; ``build_parser().add_groups(GROUPS)`` registers them all at once)."""
    return _CommandParser(
        prog="fivelink",
        description="Static musculoskeletal optimization of the thumb (virtual five-link model).",
        allow_abbrev=False,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code."""
    from ..schemas import COMMAND

    parser = build_parser()
    COMMAND.set(tuple(sys.argv[1:] if argv is None else argv))
    try:
        args = parser.parse_args(argv)
        code = int(args.func(args))
        sys.stdout.flush()
        return code
    except FivelinkError as exc:
        sys.stderr.write(f"fivelink: error: {exc}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("fivelink: interrupted\n")
        return 130
    except BrokenPipeError:
        # the reader went away (e.g. `| head -1`): nothing more to say, and nothing went wrong
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as exc:  # a file the system refuses (name too long, no space, ...)
        where = f": {exc.filename}" if exc.filename else ""
        sys.stderr.write(f"fivelink: error: {exc.strerror or exc}{where}\n")
        return 1


def entry() -> None:
    """Console-script entry point (and ``python -m fivelink``)."""
    code = main()
    # The interpreter's exit would run a last garbage collection over every object the
    # command made (measured: 14 ms of a 0.2 s ``fivelink solve``). Frozen, they are left to
    # the process's end; the exit still flushes stdout and stderr and runs atexit handlers.
    gc.freeze()
    raise SystemExit(code)


__all__ = [
    "GROUPS",
    "build_parser",
    "entry",
    "main",
    "parse_angles",
    "parse_load",
    "parse_without",
]
