"""The runtime estimator over the generated kernels (never imports derive/ or CasADi)."""
