"""Tools that use the estimator (never derive/ or CasADi): the simulator, recording loaders, the BROAD
metric and evaluation, the demo, the CSV runner and the sensitivity analysis, and what their commands share
(console.py)."""
