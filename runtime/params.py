"""The estimator's parameters by name: the generated `Params` (derive/parameters.py, docs/parameters.md)
built from keyword arguments, each value converted to its parameter's type or refused with its name."""
import numbers
from typing import Any

import numpy as np

from sepahrs.generated.python.model import CHOICES, PARAMETERS, PRESETS, SCHEMES_OF_FORM, Params, params_problem

__all__ = ["ATTITUDES", "PAPER_MODE", "PRESETS", "Params", "SCHEMES", "SCHEMES_OF_FORM", "checked_params", "coerced",
           "number"]

ATTITUDES, SCHEMES = CHOICES["attitude"], CHOICES["scheme"]
PAPER_MODE = PRESETS["paper_mode"]

TRUE_WORDS, FALSE_WORDS = ("true", "yes", "on", "1"), ("false", "no", "off", "0")
BOOLEANS = (bool, np.bool_)


def number(text: str) -> float:
    """float(text) for the text of a decimal number, nan or inf (spaces around it allowed); ValueError for
    what else float() takes: underscores between digits ("9_0.81"), non-ASCII digits."""
    stripped = text.strip()
    if "_" in stripped or not stripped.isascii():
        raise ValueError(f"could not convert string to float: {text!r}")
    return float(stripped)


def coerced(name: str, value: object) -> str | bool | float:
    """value as the type of parameter `name`: a choice by its name in any case (lower-cased: "NED" is "ned"), a
    boolean strictly (True/False, 0/1, "true"/"false", "yes"/"no", "on"/"off"), a real as float; ValueError naming
    the parameter otherwise."""
    kind = PARAMETERS[name][0]
    if kind in CHOICES:
        choice: Any = value.strip().lower() if isinstance(value, str) else value  # one of CHOICES[kind] below
        if choice not in CHOICES[kind]:
            raise ValueError(f"{name} must be one of {', '.join(CHOICES[kind])}, not {value!r}")
        return choice
    if kind == "bool":
        return boolean(name, value)
    return real(name, value)


def boolean(name: str, value: object) -> bool:
    """value as a bool: True/False, 1/0, or one of their words in any case; ValueError naming `name` otherwise."""
    if isinstance(value, str) and value.strip().lower() in TRUE_WORDS + FALSE_WORDS:
        return value.strip().lower() in TRUE_WORDS
    if isinstance(value, BOOLEANS + (numbers.Integral,)) and value in (0, 1):
        return bool(value)
    raise ValueError(f"{name} is a boolean (true/false, yes/no, on/off, 1/0), not {value!r}")


def real(name: str, value: object) -> float:
    """value as a float: a real number (NumPy's too, not a bool) or its text (`number`); ValueError naming `name`
    otherwise."""
    if isinstance(value, str):
        try:
            return number(value)
        except ValueError:
            pass
    elif isinstance(value, numbers.Real) and not isinstance(value, BOOLEANS):
        return float(value)
    raise ValueError(f"{name} is a real number, not {value!r}")


def checked_params(**arguments: object) -> Params:
    """Params from keyword arguments: TypeError for an unknown name, ValueError naming the first value that is
    not of its parameter's type or range."""
    unknown = sorted(set(arguments) - set(PARAMETERS))
    if unknown:
        raise TypeError(f"unknown estimator parameter(s) {', '.join(unknown)}; known: {', '.join(PARAMETERS)}")
    params = Params(**{name: coerced(name, value) for name, value in arguments.items()})
    problem = params_problem(params)
    if problem:
        raise ValueError(problem)
    return params
