"""The runtime estimator over the generated kernels (never imports derive/ or CasADi)."""

from .estimator import Estimator, Result, Status

__all__ = ["Estimator", "Result", "Status"]
