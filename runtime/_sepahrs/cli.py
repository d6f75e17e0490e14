"""The `sepahrs` command line."""
import argparse
import sys


def _generate(args):
    from .derive.generate import main

    return main(args)


def build_parser():
    parser = argparse.ArgumentParser(prog="sepahrs", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    gen = sub.add_parser("generate", help="write generated/ and docs/derivation.md from derive/")
    gen.add_argument("--check", action="store_true", help="fail with a diff if generated/ is stale")
    gen.add_argument("--stats", action="store_true", help="print instruction and flop counts per kernel")
    gen.set_defaults(run=_generate)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    sys.exit(args.run(args))
