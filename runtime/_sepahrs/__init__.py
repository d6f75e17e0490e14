"""sepahrs: separated-channel AHRS.

Layers (data flows one way): `sepahrs.derive` (CasADi models) ->
`sepahrs.generated` (emitted C and NumPy kernels) -> `sepahrs.runtime`
(the estimator). This top-level package only re-exports the runtime and
hosts the command line; it is the one place that sees all three.
"""
__version__ = "0.1.0"

from .runtime import Estimator, Result, Status

__all__ = ["Estimator", "Result", "Status", "__version__"]
