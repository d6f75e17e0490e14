"""What the command-line tests share: a minimal sensor CSV, running `sepahrs` in-process and the command line of a
`sepahrs` process."""
import sys

import numpy as np
import pytest

from sepahrs import cli

HEADER = "t,gx,gy,gz,ax,ay,az,mx,my,mz"
ROW = "0.00,0.01,0.02,0.03,0.1,0.2,9.8,1.0,18.0,-46.0"


def sepahrs(*argv):
    """Exit code of the command line `sepahrs argv...` (an uncaught exception fails the test)."""
    with pytest.raises(SystemExit) as exit_info:
        cli.main([str(a) for a in argv])
    return exit_info.value.code


def sepahrs_command(*argv, setup=""):
    """The command line of a `sepahrs argv...` process of this Python, the statements `setup` run first."""
    return [sys.executable, "-c", f"{setup}from sepahrs.cli import main; main()"] + [str(a) for a in argv]


def read_output(path):
    """(header, (N, len(OUTPUT_HEADER)) values) of an output CSV, read exactly."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
