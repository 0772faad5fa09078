"""The chain of masses shared by the benchmarks (not a benchmark itself).

``nmass`` masses in a row, spring ``i`` between masses ``i-1`` and ``i``
(mass 0 tied to the wall) with the hardening force ``k (d + d^3)``, written
in SDC form as ``k(d) d`` with ``k(d) = k (1 + d^2)``.
"""

import numpy as np


def chain_A(x, nmass, stiffness=1.0, damping=0.05):
    """SDC ``A(x)`` of the chain; ``x = [positions, velocities]``."""
    q = x[:nmass]
    d = np.diff(np.concatenate([[0.0], q]))
    k = stiffness * (1.0 + d ** 2)
    L = np.zeros((nmass, nmass))
    for i in range(nmass):
        L[i, i] -= k[i]
        if i > 0:
            L[i, i - 1] += k[i]
        if i + 1 < nmass:
            L[i, i] -= k[i + 1]
            L[i, i + 1] += k[i + 1]
    A = np.zeros((2 * nmass, 2 * nmass))
    A[:nmass, nmass:] = np.eye(nmass)
    A[nmass:, :nmass] = L
    A[nmass:, nmass:] = -damping * np.eye(nmass)
    return A
