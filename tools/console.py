"""What the subcommands share on the command line: estimator parameters by name (--param K=V), the progress
line on standard error, and tables (markdown, aligned for the terminal)."""
import sys

from sepahrs.generated.python.model import PARAMETERS
from sepahrs.runtime.params import ATTITUDES, SCHEMES, Params, coerced


def add_form_arguments(parser):
    """--scheme and --attitude: the correction scheme and the attitude form, the defaults' unless given; in any case
    (--scheme ORTHOGONAL is orthogonal, as runtime.params.coerced takes a choice)."""
    parser.add_argument("--scheme", type=str.lower, choices=SCHEMES, default=Params.scheme,
                        help=f"correction scheme (default {Params.scheme}; columns needs --attitude dcm, unseparated "
                             "--attitude dcm or quaternion)")
    parser.add_argument("--attitude", type=str.lower, choices=ATTITUDES, default=Params.attitude,
                        help=f"attitude form integrated by the estimator (default {Params.attitude})")


def add_param_argument(parser):
    """--param K=V, repeatable: any estimator parameter by name (parsed_params converts them)."""
    parser.add_argument("--param", action="append", default=[], metavar="K=V",
                        help="an estimator parameter (docs/parameters.md), e.g. tau_acc=3, or estimate_field=false"
                             " with field_horizontal=18.9 and field_up=-46.9, or use_raw_gains=true with gain_acc=0.01"
                             " and gain_mag=0.01; booleans true/false, yes/no, on/off or 1/0; repeatable")


def parsed_params(pairs):
    """{"tau_acc": 3.0, "estimate_field": False, ...} from ["tau_acc=3", "estimate_field=false", ...]: each value
    converted to its parameter's type (runtime.params.coerced); ValueError naming the pair and the parameter
    for a malformed pair, an unknown name or a value not of its parameter's type."""
    params = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValueError(f"--param {pair!r}: expected K=V, e.g. tau_acc=3")
        if name not in PARAMETERS:
            raise ValueError(f"--param {pair!r}: unknown estimator parameter {name!r}; known: {', '.join(PARAMETERS)}")
        try:
            params[name] = coerced(name, text.strip())
        except ValueError as error:
            raise ValueError(f"--param {pair!r}: {error}") from None
    return params


def progress(done, total, label, stream=None, width=30):
    """Draw `[#####.....] done/total label` on one line of `stream` (default stderr); a newline when done == total."""
    stream = stream or sys.stderr
    filled = width * done // max(total, 1)
    end = "\n" if done >= total else ""
    stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label[:40]:<40}{end}")
    stream.flush()


def markdown_table(headings, rows):
    """A markdown table of `headings` and rows of cells (str), each column padded to its widest cell: the first
    left-aligned (labels), the others right-aligned (numbers)."""
    widths = [max(map(len, column)) for column in zip(headings, *rows)]

    def line(cells):
        padded = [cell.ljust(w) if k == 0 else cell.rjust(w) for k, (cell, w) in enumerate(zip(cells, widths))]
        return "| " + " | ".join(padded) + " |"

    rule = "|" + "|".join("-" * (w + 2) if k == 0 else "-" * (w + 1) + ":" for k, w in enumerate(widths)) + "|"
    return "\n".join([line(headings), rule] + [line(cells) for cells in rows])
