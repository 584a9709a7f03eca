"""A vectorised, bracketed Newton solver for inverting monotone CDFs.

Every element keeps a bracket [lo, hi] with F(lo) <= y <= F(hi). A Newton
step that leaves the bracket, or that does not halve it, is replaced by
bisection, so convergence is guaranteed; iteration stops when every root is
pinned to a few ulps. This is the "bracketed Newton or bisection fallback"
that SPEC §2 asks for.
"""

from __future__ import annotations

import numpy as np

MAX_ITERATIONS = 2200  # bisection alone resolves [0, 1] to the smallest subnormal in ~1075 steps


def solve_monotone(f, df, y, lo, hi, x0):
    """Solve ``f(x) = y`` element-wise for an increasing ``f`` on [lo, hi].

    Parameters
    ----------
    f, df : callable
        The function and its derivative, vectorised over arrays.
    y : ndarray
        Targets with ``f(lo) <= y <= f(hi)``.
    lo, hi : float
        The bracket, shared by all elements.
    x0 : ndarray
        Initial guesses inside the bracket.

    Returns
    -------
    ndarray
        The roots, float64, each within a few ulps of the true root.
    """
    shape = np.shape(y)
    y = np.atleast_1d(np.asarray(y, dtype=np.float64))
    lo = np.array(np.broadcast_to(lo, y.shape), dtype=np.float64)
    hi = np.array(np.broadcast_to(hi, y.shape), dtype=np.float64)
    x = np.clip(np.broadcast_to(np.asarray(x0, dtype=np.float64), y.shape), lo, hi)
    active = np.ones(y.shape, dtype=bool)
    for _ in range(MAX_ITERATIONS):
        idx = np.nonzero(active)
        if idx[0].size == 0:
            return x.reshape(shape)
        xa, ya, la, ha = x[idx], y[idx], lo[idx], hi[idx]
        residual = f(xa) - ya
        la = np.where(residual <= 0, xa, la)
        ha = np.where(residual >= 0, xa, ha)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = xa - residual / df(xa)
        width = ha - la
        ok = np.isfinite(newton) & (newton > la) & (newton < ha) & (np.abs(newton - xa) < 0.5 * width)
        x_new = np.where(ok, newton, 0.5 * (la + ha))
        x_new = np.where(residual == 0, xa, x_new)
        done = (residual == 0) | (np.abs(x_new - xa) <= 4 * np.spacing(np.maximum(np.abs(x_new), np.abs(xa)))) \
            | (width <= 4 * np.spacing(ha))
        x[idx], lo[idx], hi[idx] = x_new, la, ha
        active[idx] = ~done
    raise RuntimeError("solve_monotone did not converge; this is a bug in the bracket")
