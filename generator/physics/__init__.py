"""The bearing physics: defect excitation (Eqs. 1-18), the RK4 kernels, static equilibrium.

``paper``: the paper's 2-DOF outer-race model (Eqs. 21-26), fast; ``general``: every fault class, a housing,
slip, speed profiles and the machine's forces; ``rotor``, ``structure``, ``phasor``, ``excitation``,
``static``: what they share.

Nothing here imports storage, sweeps, ML, plots or the CLI.
"""
