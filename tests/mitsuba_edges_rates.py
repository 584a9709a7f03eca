"""Measured false-positive rates of tests/test_mitsuba_edges.py: its statistics on many seeds of the null.

    python -m tests.mitsuba_edges_rates --seeds 50 [--only a=0.99,plane]

For each check, the family-wise p-value of every seed (Šidák over the pixels:
``1 - (1 - p_min)^n``; the chi^2 survival function for the plane) and a
Kolmogorov-Smirnov test of their uniformity: p-values that are uniform under
the null make the stated rate (1e-3) the real one. Prints one line per check.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy import stats

from metrics.sidak import sidak_p
from tests import test_mitsuba_edges as edges


def family_p(z: float, n: int) -> float:
    """Šidák p-value of the largest |z| of n two-sided z tests."""
    return sidak_p(2.0 * stats.norm.sf(z), n)


def chandrasekhar(albedo):
    def check(seed):
        z_pixel, z_mean, n = edges.chandrasekhar_z(albedo, seed=seed)
        return {"pixels": family_p(z_pixel, n), "image mean": family_p(z_mean, 1)}
    return check


CHECKS = {
    "chandrasekhar a=0.3": chandrasekhar(0.3),
    "chandrasekhar a=0.9": chandrasekhar(0.9),
    "chandrasekhar a=0.99": chandrasekhar(0.99),
    "cube edge column": lambda seed: {"pixels": family_p(*edges.edge_column_z(seed=seed))},
    "plane rows": lambda seed: {"chi2": float(stats.chi2.sf(*edges.plane_row_chi2(seed=seed)))},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--only", default="", help="comma-separated words: run the checks whose name has one")
    args = parser.parse_args()
    words = [w for w in args.only.split(",") if w]
    for name, check in CHECKS.items():
        if words and not any(w in name for w in words):
            continue
        runs = [check(seed) for seed in range(100, 100 + args.seeds)]
        for part in runs[0]:
            p = np.array([run[part] for run in runs])
            print(f"{name}, {part}: {args.seeds} seeds, min p {p.min():.3g}, below 1e-3: {(p < 1e-3).sum()}, "
                  f"below 0.05: {(p < 0.05).sum()}, KS uniformity p {stats.kstest(p, 'uniform').pvalue:.3g}",
                  flush=True)


if __name__ == "__main__":
    main()
