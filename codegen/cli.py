"""The ``codegen`` command line.

Every sub-command validates its whole input first. A bad design file or a bad
option value prints one line per problem on stderr (field path, value, what was
expected) and exits with status 2, having written nothing; argparse's usage errors
(an unknown choice, a value that is not a number, a missing option) are the same one
line (:class:`_Parser`). Library errors name design fields and function arguments; the
problems about arguments are shown under this command line's flag names. File-system
faults (read-only, permission, not a folder, name too long, ...) are one line and exit 2 too.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import warnings

from codegen.version import __version__
from codegen.errors import BuildError, DesignError, ToolchainError, VerdictError
from codegen.fsfaults import fs_problem

__all__ = ["main", "build_parser"]

EXIT_OK = 0
EXIT_FAIL = 1       # the command ran and its verdict is negative (mismatches, stale files)
EXIT_BAD_INPUT = 2  # bad design file, option or value: nothing was written


def _add_design_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="FILE", default=None,
                   help="design file (TOML); default: the built-in paper design (builtin:pendulum)")


class _Parser(argparse.ArgumentParser):
    """argparse, with its usage errors as the one ``field: got VALUE, expected WHAT`` line of every other error.

    ``codegen build --target q7`` says ``codegen build: --target: got 'q7', expected one of float32,
    float64, q31, q15`` and exits 2, instead of a usage block; ``--help`` still prints the usage.
    """

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {_usage_line(message)}\n")


_CHOICE = re.compile(r"^argument (?P<opt>[^:]+): invalid choice: (?P<got>.+?) \(choose from (?P<choices>.*)\)$")
_TYPE = re.compile(r"^argument (?P<opt>[^:]+): invalid (?P<type>\w+) value: (?P<got>.+)$")
_EXPECTED = {"float": "a number", "int": "a whole number"}


def _usage_line(message: str) -> str:
    m = _CHOICE.match(message)
    if m:
        choices = ", ".join(c.strip().strip("'") for c in m["choices"].split(","))
        return f"{m['opt'].split('/')[-1]}: got {m['got']}, expected one of {choices}"
    m = _TYPE.match(message)
    if m:
        return f"{m['opt'].split('/')[-1]}: got {m['got']}, expected {_EXPECTED.get(m['type'], 'a ' + m['type'])}"
    if message.startswith("the following arguments are required: "):
        names = message.split(": ", 1)[1]
        return f"{names}: missing, expected a value (see --help)"
    if message.startswith("unrecognized arguments: "):
        return f"{message.split(': ', 1)[1]}: got an unknown option, expected one of the options in --help"
    m = re.match(r"^argument (?P<opt>[^:]+): expected one argument$", message)
    if m:
        return f"{m['opt'].split('/')[-1]}: missing, expected a value after it"
    return message


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="codegen",
        description="Design a robust controller, prefilter and input shaper for an uncertain plant, "
                    "and emit C proved bit for bit against a Python reference.")
    parser.add_argument("--version", action="version", version=f"codegen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    from codegen.commands import REGISTRY

    for name, command in REGISTRY.items():
        p = sub.add_parser(name, help=command.HELP, description=command.HELP)
        _add_design_arg(p)
        command.add_arguments(p)
        p.set_defaults(_run=command.run, _options=_option_names(p, getattr(command, "OPTION_FIELDS", {})))
    return parser


def _option_names(p: argparse.ArgumentParser, extra: dict[str, str]) -> dict[str, str]:
    """{library argument name: command-line flag} of one sub-command.

    The library's errors name function arguments and design fields (``target: got 'q7', ...``);
    the command line shows its own spelling of the arguments it passed (``--target: got ...``).
    """
    names = {a.dest: a.option_strings[-1] for a in p._actions if a.option_strings and a.dest != "help"}
    return {**names, **extra}


def _cli_lines(exc: DesignError | BuildError, options: dict[str, str]) -> list[str]:
    """The error's lines, its argument problems under the command line's names for them."""
    from dataclasses import replace

    if not isinstance(exc, DesignError):
        return exc.lines()
    return [replace(p, path=options[p.path]).line() if p.argument and p.path in options else p.line()
            for p in exc.problems]


def _print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, sort_keys=True, allow_nan=False)
    sys.stdout.write("\n")


def _run_command(args) -> int:
    """Run the sub-command with Python warnings kept off the terminal.

    The warnings the engines' numerics used to raise are fixed where they arise
    (``np.errstate`` around computations that legitimately meet inf or nan,
    normalized coefficients into scipy). Whatever is left is recorded here rather
    than printed beside the one-line messages; the test suite runs every command on
    the shipped designs with ``PYTHONWARNINGS=error``, so a new warning fails there.
    A user who asks for warnings (``python -W ...`` or ``PYTHONWARNINGS``) gets
    Python's own handling, unchanged.
    """
    if sys.warnoptions:
        return int(args._run(args, out=_print_json) or EXIT_OK)
    with warnings.catch_warnings(record=True):    # the default filters: one record per source line
        return int(args._run(args, out=_print_json) or EXIT_OK)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return _run_command(args)
    except (DesignError, BuildError) as exc:
        for line in _cli_lines(exc, args._options):
            print(f"codegen {args.command}: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (ToolchainError, VerdictError) as exc:
        print(f"codegen {args.command}: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except BrokenPipeError:  # `codegen design --json | head`
        return EXIT_OK
    except OSError as exc:  # last line of defence: file-system faults are handled where they happen
        where = exc.filename if exc.filename is not None else "file system"
        line = fs_problem(where, exc, "a file-system operation that succeeds").line()
        print(f"codegen {args.command}: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
