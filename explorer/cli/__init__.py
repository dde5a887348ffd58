"""The `dlac` command line: one module per subcommand under explorer/cli/commands/.

Building the parser imports every command module, so those keep their module level to the
standard library and explorer's light modules (model.errors, cli.options):
numpy, scipy, Warp, PyOpenCL, moderngl, pyarrow, PIL, ezdxf and dask load inside run(), where a
command needs them, and `dlac --help` or `dlac COMMAND --help` loads none of them
(tests/test_startup.py).  The version is read only when --version asks for it.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import re
import sys

from ..model.errors import DLACError, InputError

COMMANDS = ("solve", "backends", "sweep", "render", "view", "regress", "bench", "flow", "export", "spline")


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports usage errors on one line, exit 2."""

    def error(self, message):
        raise InputError(message)


LONG_WORD = re.compile(r"\S{161,}")
MAX_MESSAGE = 500


def one_line(message: str) -> str:
    """An error message as one line, every run of more than 160 non-blank characters (a value
    or a path quoted whole: a 10 MB flag, a 5000-character file name) cut to 80 of them."""
    text = " ".join(str(message).split())
    text = LONG_WORD.sub(lambda m: f"{m[0][:60]}...{m[0][-17:]} ({len(m[0]):,} characters)", text)
    if len(text) > MAX_MESSAGE:                 # a long list quoted whole: its head and its end
        text = f"{text[:MAX_MESSAGE - 120]} ... {text[-100:]}"
    return text


VALUE_FLAGS = {"--start", "--end", "--alpha", "--theta0", "--theta1", "--x0", "--y0", "--x1", "--y1"}


def _fix_negative_pairs(argv: list[str]) -> list[str]:
    """Let `--start -1,0` and `--alpha -2/3` through: argparse would take them for options."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in VALUE_FLAGS and i + 1 < len(argv) and argv[i + 1][:1] == "-" and argv[i + 1][1:2].isdigit():
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


class VersionAction(argparse.Action):
    """--version: prints the package version (read only here, not on every start)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings=option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from .. import __version__
        sys.stdout.write(f"dlac-explorer {__version__}\n")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="dlac", description="G1 Hermite interpolation with discrete "
                           "log-aesthetic curves (Inoguchi et al.): solve, render, export, sweep, view, flow, bench.")
    parser.add_argument("--version", action=VersionAction, help="show the version and exit")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="diagnostics on stderr: the OpenCL build logs (as DLAC_DEBUG=1, which also shows tracebacks)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in COMMANDS:
        if importlib.util.find_spec(f"explorer.cli.commands.{name}") is None:
            continue
        mod = importlib.import_module(f"explorer.cli.commands.{name}")
        p = sub.add_parser(name, help=mod.__doc__.strip().splitlines()[0], description=mod.__doc__)
        mod.add_arguments(p)
        p.set_defaults(run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = _fix_negative_pairs(list(sys.argv[1:] if argv is None else argv))
    try:
        args = build_parser().parse_args(argv)
        if args.verbose:
            os.environ["DLAC_VERBOSE"] = "1"          # read by kernels/opencl/backend.py
        return int(args.run(args) or 0)
    except DLACError as e:
        print(f"dlac: error: {one_line(e)}", file=sys.stderr)
        return 2
    except BrokenPipeError:                       # `dlac ... | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("dlac: interrupted", file=sys.stderr)
        return 130
    except Exception as e:      # the last line of defence: one line, not a traceback (re-raised as one)
        if os.environ.get("DLAC_DEBUG"):
            raise
        print(f"dlac: internal error: {type(e).__name__}: {one_line(e)} (set DLAC_DEBUG=1 for a traceback)",
              file=sys.stderr)
        return 1
