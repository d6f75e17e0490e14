"""The `sepahrs` command line: one subcommand per module, each with add_arguments(parser) and main(args).

Only the chosen subcommand's module is imported, so `sepahrs demo` never loads
CasADi; `generate` is the one command that needs derive/.
"""
import argparse
import importlib
import sys

COMMANDS = {
    "generate": ("sepahrs.derive.generate", "write generated/ and docs/derivation.md from derive/"),
    "analyze": ("sepahrs.runtime.analyze", "sensitivity of tilt and heading to sensor errors, per scheme (17)"),
    "demo": ("sepahrs.runtime.demo", "simulate a recording with a magnetic disturbance and compare the schemes"),
    "run": ("sepahrs.runtime.csv_io", "run the estimator on a CSV recording"),
    "evaluate": ("sepahrs.runtime.evaluate", "evaluate on BROAD trials with the dataset's metric"),
}


def build_parser(chosen=None):
    """The parser; only `chosen`'s module is imported to add its arguments."""
    parser = argparse.ArgumentParser(prog="sepahrs", description="Separated-channel AHRS.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_text) in COMMANDS.items():
        command = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            importlib.import_module(module).add_arguments(command)
    return parser


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    chosen = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(chosen).parse_args(argv)
    sys.exit(importlib.import_module(COMMANDS[args.command][0]).main(args))
