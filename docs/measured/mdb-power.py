"""Power of the bias verdicts at their two MDBs, on synthetic biased jobs (docs/statistics.md, issue 30).

    .venv/bin/python docs/measured/mdb-power.py [--trials 200] [--jobs 1000] [--spp 16 256]

Each trial renders one synthetic 16 x 16 image (exponential samples of mean 1 in every channel,
the channels correlated, batch means below 256 spp and the pooled covariance from there, as
metrics/bias.py), scaled by (1 + delta), and places its p-value in a run of `--jobs` jobs whose
other p-values are uniform (the null the calibration measured), Holm over the run
(suites.store.run_verdicts). delta is the job's `bias_mdb` (level 0.01) or its `bias_mdb_run`
(the Holm level the run applied to it), both the median over 25 unbiased images of the same size
(one image's MDB at 16 spp rests on a 15-dof covariance estimate, itself noisy). Prints the
share detected by the job's own test at 1% and by the run-level verdict, with binomial 95% intervals.
"""

import argparse

import numpy as np
import pandas as pd
from scipy import stats

from bssrdf_api.batches import BATCHES, batch_means
from bssrdf_api.results import RenderResult
from metrics.job import bias_metrics
from suites.store import run_verdicts


def image(rng, spp, scale=1.0, n=256):
    base = rng.exponential(1.0, (n, spp, 1))
    samples = (base + 0.3 * rng.exponential(1.0, (n, spp, 3))) * scale
    batches = samples.reshape(n, BATCHES, spp // BATCHES, 3).mean(axis=2) if spp % BATCHES == 0 \
        else batch_means(samples, np.arange(n), spp)
    dev = samples - samples.mean(axis=1, keepdims=True)
    cov = np.stack([(dev[..., i] * dev[..., j]).sum(axis=1) for i, j in ((0, 1), (0, 2), (1, 2))], -1) / (spp - 1) / spp
    shape = (16, 16)
    return RenderResult(mean=samples.mean(axis=1).reshape(shape + (3,)),
                        var=(samples.var(axis=1, ddof=1) / spp).reshape(shape + (3,)), mask=np.ones(shape, bool),
                        spp=spp, seconds=1.0, probe_rays=0, cov=cov.reshape(shape + (3,)),
                        batches=batches.reshape(shape + (BATCHES, 3)))


def in_run(m: dict, rng, jobs: int) -> pd.Series:
    """The job's metrics after Holm over a run of `jobs` jobs, the others uniform nulls."""
    others = pd.DataFrame({"bias_p_sidak": rng.random(jobs - 1), "variance_finite": 1.0})
    family = pd.concat([pd.DataFrame([m]), others], ignore_index=True)
    return run_verdicts(family).iloc[0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--jobs", type=int, default=1000)
    parser.add_argument("--spp", type=int, nargs="+", default=[16, 256])
    args = parser.parse_args()
    truth = np.full((16, 16, 3), 1.3)
    for spp in args.spp:
        rng = np.random.default_rng(spp)
        mask = np.ones((16, 16), bool)
        nulls = pd.DataFrame([in_run(bias_metrics(image(rng, spp), truth, mask), rng, args.jobs) for _ in range(25)])
        for name in ("bias_mdb", "bias_mdb_run"):
            delta = float(nulls[name].median())
            job = run = 0
            for _ in range(args.trials):
                m = bias_metrics(image(rng, spp, 1 + delta), truth, mask)
                job += m["bias_p_sidak"] < 0.01
                run += in_run(m, rng, args.jobs)["bias_detected"] == 1
            ci = [stats.binomtest(k, args.trials).proportion_ci(0.95) for k in (job, run)]
            print(f"{spp:5d} spp  bias = {name:12s} = {delta:.4f}:  job test at 1% {job / args.trials:6.1%} "
                  f"({ci[0].low:.0%}-{ci[0].high:.0%}),  run level ({args.jobs} jobs) {run / args.trials:6.1%} "
                  f"({ci[1].low:.0%}-{ci[1].high:.0%})")


if __name__ == "__main__":
    main()
