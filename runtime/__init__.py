"""The estimator over the generated kernels: the C runtime (runtime/c) and its Python twin, behind one
`Estimator`. Never imports derive/ or CasADi."""

from .estimator import Estimator, Result, Status, UnitWarning
from .params import PRESETS, Params

__all__ = ["Estimator", "PRESETS", "Params", "Result", "Status", "UnitWarning"]
