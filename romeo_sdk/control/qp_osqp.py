"""The arm step as an explicit QP for qpsolvers/OSQP (used outside PlaCo: benchmarks, projections).

min_dq  1/2 |W (J dq - e)|^2 + reg/2 |dq|^2   s.t.  max(-v dt, lo - q) <= dq <= min(v dt, hi - q)

This is PlaCo's hand task and limits without its collision and CoM rows, so the
two solvers can be timed on the same problem.
"""

from __future__ import annotations

import numpy as np


def arm_step_qp(J: np.ndarray, e: np.ndarray, weights: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                reg: float = 1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """P, q, lb, ub of the step QP (dense)."""
    W2 = np.diag(weights**2)
    P = J.T @ W2 @ J + reg * np.eye(J.shape[1])
    q = -J.T @ W2 @ e
    return P, q, lower, upper


def solve_osqp(P: np.ndarray, q: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray | None:
    import scipy.sparse as sp
    from qpsolvers import solve_qp

    return solve_qp(sp.csc_matrix(P), q, lb=lb, ub=ub, solver="osqp", eps_abs=1e-7, eps_rel=1e-7,
                    polishing=False, verbose=False)


def project_to_box(v: np.ndarray, lower: np.ndarray, upper: np.ndarray, J: np.ndarray | None = None,
                   reg: float = 1e-4) -> np.ndarray:
    """The velocity closest to ``v`` within bounds; with a task Jacobian ``J``, closest in what
    the hand does (so a clipped joint is made up by the others) rather than joint by joint."""
    v = np.asarray(v, float)
    if J is None:
        return np.clip(v, lower, upper)  # the exact solution of the unweighted projection
    P = J.T @ J + reg * np.eye(len(v))
    x = solve_osqp(P, -P @ v, lower, upper)
    return np.clip(x, lower, upper) if x is not None else np.clip(v, lower, upper)
