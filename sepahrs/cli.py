"""The `sepahrs` command line: one subcommand per module, each with add_arguments(parser) and main(args).

Only the chosen subcommand's module is imported, so `sepahrs demo` never loads
CasADi; `generate` is the one command that needs derive/, and without CasADi or SymPy
it exits 2 saying what to install (so `generate --check` tells "cannot check", 2, from
"stale", 1).
"""
import argparse
import importlib
import sys

COMMANDS = {
    "generate": ("sepahrs.derive.generate", "write generated/ and the generated docs from the model in derive/"),
    "analyze": ("sepahrs.tools.analyze", "sensitivity of tilt and heading to sensor errors, per scheme (17)"),
    "demo": ("sepahrs.tools.demo", "simulate a recording with a magnetic disturbance and compare the schemes"),
    "run": ("sepahrs.tools.csv_io", "run the estimator on a CSV recording"),
    "evaluate": ("sepahrs.tools.evaluate", "evaluate on BROAD trials with the dataset's metric"),
}


def build_parser(chosen=None):
    """The parser; only `chosen`'s module is imported to add its arguments."""
    from sepahrs import __version__

    parser = argparse.ArgumentParser(prog="sepahrs", description="Separated-channel AHRS.")
    parser.add_argument("--version", action="version", version=f"sepahrs {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_text) in COMMANDS.items():
        command = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            importlib.import_module(module).add_arguments(command)
    return parser


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    chosen = next((a for a in argv if not a.startswith("-")), None)
    try:
        parser = build_parser(chosen)
    except ModuleNotFoundError as error:
        if error.name not in ("casadi", "sympy"):
            raise
        print(f"sepahrs {chosen}: needs {error.name}, the model's: pip install 'sepahrs[derive]'", file=sys.stderr)
        sys.exit(2)
    args = parser.parse_args(argv)
    sys.exit(importlib.import_module(COMMANDS[args.command][0]).main(args))
