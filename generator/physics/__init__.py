"""The bearing physics: defect excitation (Eqs. 1-18), the RK4 kernel (Eqs. 21-26), static equilibrium.

Nothing here imports storage, sweeps, ML, plots or the CLI.
"""
