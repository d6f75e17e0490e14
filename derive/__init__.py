"""Symbolic models of the separated-channel AHRS (CasADi SX), the single source of truth.

Each module holds one part of the paper (`docs/paper.md`); every
function returns one symbolic quantity and cites its equation number.
`kernels.py` is the flat list of what `sepahrs generate` emits.
"""
