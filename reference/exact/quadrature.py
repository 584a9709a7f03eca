"""A graded composite Gauss-Legendre rule on [0, 1] for integrands with end singularities.

Every exact integral (SPEC §4) is split at the points where its integrand is
not smooth (edge and vertex distances, the terminator), so on each sub-interval
the integrand is analytic inside and has at worst a square-root-type branch
point at or just beyond an end: ``acos(d / rho)`` behaves like
``sqrt(rho - d)`` (polygon edges), the ring integral like ``(a + b)^(3/2)``
(the terminator). The rule handles both:

- *grading*: [0, 1] is cut geometrically towards the singular end(s),
  ``[0, 2^-L], [2^-L, 2^-L+1], ..., [1/2, 1]`` (or to 1/2 and mirrored), so a
  piece is at least its own length away from the graded end, and a branch
  point at or beyond that end slows convergence only on the end piece, of
  length 2^-L (the geometric mesh of hp quadrature: Schwab, *p- and
  hp-Finite Element Methods*, 1998);
- *smoothstep substitution*: inside the end piece ``x = 3u^2 - 2u^3`` so that
  ``sqrt(x)`` at an end becomes ``u sqrt(3 - 2u)``, analytic (a polynomial
  change of variables: Davis & Rabinowitz, *Methods of Numerical
  Integration*, 2nd ed., 1984, ch. 2).

The rule is fixed: integrating over ``[lo, lo + L]`` is
``L * sum(w * f(lo + L * x))``, which vectorises over any number of
sub-intervals and shading points at once.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


@lru_cache(maxsize=None)
def graded_rule(order: int, levels: int, both_ends: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of the graded rule on [0, 1].

    Parameters
    ----------
    order : int
        Gauss-Legendre points per piece.
    levels : int
        Geometric pieces towards each graded end; the end piece has length ``2^-levels``.
    both_ends : bool
        Grade towards 1 as well as towards 0 (the mirror image).

    Returns
    -------
    x, w : ndarray
        Nodes strictly inside (0, 1) and positive weights summing to 1;
        ``order * (levels + 1)`` of them, twice as many with `both_ends`.
    """
    g, gw = np.polynomial.legendre.leggauss(order)
    u, uw = (g + 1.0) / 2.0, gw / 2.0
    top = 0.5 if both_ends else 1.0
    edges = np.concatenate([[0.0], top * 0.5 ** np.arange(levels, -1, -1)])
    lo, length = edges[:-1, None], np.diff(edges)[:, None]
    # Plain Gauss-Legendre on inner pieces; smoothstep 3u^2 - 2u^3 on the end piece.
    s = np.where(lo == 0.0, u * u * (3.0 - 2.0 * u), u)
    ds = np.where(lo == 0.0, 6.0 * u * (1.0 - u), 1.0)
    x, w = (lo + length * s).ravel(), (length * ds * uw).ravel()
    if both_ends:
        x, w = np.concatenate([x, 1.0 - x[::-1]]), np.concatenate([w, w[::-1]])
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


def integrate_intervals(f, breaks: np.ndarray, rule) -> np.ndarray:
    """Sum of the integrals of `f` over consecutive intervals of `breaks`.

    Parameters
    ----------
    f : callable
        ``f(t)`` for ``t`` of shape ``(N, J, n)``, returning the same shape.
    breaks : ndarray, shape (N, J + 1)
        Sorted break points per row; empty intervals contribute nothing.
    rule : (x, w)
        A rule on [0, 1], e.g. `graded_rule`.

    Returns
    -------
    ndarray, shape (N,)
    """
    x, w = rule
    lo, length = breaks[:, :-1, None], np.diff(breaks, axis=1)[..., None]
    # Empty intervals are evaluated at the row's last break (never a singular end) with weight 0.
    t = np.where(length > 0, lo + length * x, breaks[:, -1:, None])
    return np.sum(f(t) * (length * w), axis=(1, 2))
