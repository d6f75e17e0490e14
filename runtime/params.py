"""The estimator's parameters by name: the generated `Params` (derive/parameters.py, docs/parameters.md)
built from keyword arguments, each value converted to its parameter's type or refused with its name."""
from sepahrs.generated.python.model import CHOICES, PARAMETERS, PRESETS, SCHEMES_OF_FORM, Params, params_problem

__all__ = ["ATTITUDES", "PAPER_MODE", "PRESETS", "Params", "SCHEMES", "SCHEMES_OF_FORM", "checked_params", "coerced"]

ATTITUDES, SCHEMES = CHOICES["attitude"], CHOICES["scheme"]
PAPER_MODE = PRESETS["paper_mode"]

TRUE_WORDS, FALSE_WORDS = ("true", "yes", "on", "1"), ("false", "no", "off", "0")


def coerced(name, value):
    """value as the type of parameter `name`: a choice by its name, a boolean strictly (True/False, 0/1,
    "true"/"false", "yes"/"no", "on"/"off"), a real as float; ValueError naming the parameter otherwise."""
    kind = PARAMETERS[name][0]
    if kind in CHOICES:
        if value not in CHOICES[kind]:
            raise ValueError(f"{name} must be one of {', '.join(CHOICES[kind])}, not {value!r}")
        return value
    if kind == "bool":
        if isinstance(value, str) and value.strip().lower() in TRUE_WORDS + FALSE_WORDS:
            return value.strip().lower() in TRUE_WORDS
        if isinstance(value, (bool, int)) and value in (0, 1):
            return bool(value)
        raise ValueError(f"{name} is a boolean (true/false, yes/no, on/off, 1/0), not {value!r}")
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ValueError(f"{name} is a real number, not {value!r}")
    try:
        return float(value)
    except ValueError:
        raise ValueError(f"{name} is a real number, not {value!r}") from None


def checked_params(**arguments):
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

