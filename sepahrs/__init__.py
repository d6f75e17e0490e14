"""sepahrs: separated-channel AHRS.

Layers (data flows one way): `sepahrs.derive` (the CasADi model) -> `sepahrs.generated` (the C and
Python kernels emitted from it) -> `sepahrs.runtime` (the estimator); `sepahrs.tools` (simulator,
recordings, evaluation, demo, CSV runner, analysis) use the estimator. This package re-exports the
estimator and holds the command line (`sepahrs.cli`), the one place that sees every layer.
"""
from importlib.metadata import PackageNotFoundError, version

from .runtime import PRESETS, Estimator, Params, Result, Status, UnitWarning

try:
    __version__ = version("sepahrs")
except PackageNotFoundError:  # a source tree used without installing it
    __version__ = "0+unknown"

__all__ = ["Estimator", "PRESETS", "Params", "Result", "Status", "UnitWarning", "__version__"]
