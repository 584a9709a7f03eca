"""Deliberate defects of the reference estimator (issue 11), applied with pytest's monkeypatch.

Each mutant wraps the real function and changes one thing, so the statistical
tests can show that they catch it (tests/test_estimator.py). Like
`tests.conftest.wrong_pdf` for the embree implementation.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

import reference.estimator as estimator


def _wrap_pdf(monkeypatch, change):
    right = estimator._pdf_per_lobe
    monkeypatch.setattr(estimator, "_pdf_per_lobe", lambda *args: right(*change(*args)))


def drop_cosine(monkeypatch):
    """|a . n(x)| dropped from the density: the density sees a normal n = N + T + B, for which a . n = 1
    on every axis of the frame."""
    _wrap_pdf(monkeypatch, lambda profile, pmf, frame, p, hits, normals:
              (profile, pmf, frame, p, hits, np.broadcast_to(frame.sum(axis=0), normals.shape)))


def axis_weight_one_third(monkeypatch):
    """The axis MIS weight at 1/3 per axis instead of the strategy's pmf."""
    _wrap_pdf(monkeypatch, lambda profile, pmf, *rest: (profile, np.where(np.asarray(pmf) > 0, 1 / 3, 0.0), *rest))


def _profile_with(profile, **changes):
    return SimpleNamespace(**{"lobes": profile.lobes, "lobe_pmf": profile.lobe_pmf, "rm": profile.rm, **changes})


def no_rm_cut(monkeypatch):
    """The 1[|x - P| < Rm_k] factor missing from the density (pbrt-v3's and Cycles' slip)."""
    _wrap_pdf(monkeypatch, lambda profile, *rest: (_profile_with(profile, rm=np.full_like(profile.rm, np.inf)), *rest))


def lobe_pmf_off(monkeypatch):
    """The first lobe's probability 2% too large in the density (not in the sampling)."""
    def change(profile, *rest):
        pmf = profile.lobe_pmf.copy()
        pmf[0] *= 1.02
        return (_profile_with(profile, lobe_pmf=pmf), *rest)
    _wrap_pdf(monkeypatch, change)


def hit_counted_twice(monkeypatch):
    """The first crossing of a segment with two counted twice (entry and exit taken as one hit, twice)."""
    right = estimator.select_hits

    def mutant(per_hit, valid, mode, keys):
        doubled = per_hit.copy()
        doubled[:, 0] *= np.where(valid[:, 1], 2.0, 1.0)[:, None]
        return right(doubled, valid, mode, keys)
    monkeypatch.setattr(estimator, "select_hits", mutant)


MUTANTS = {f.__name__: f for f in (drop_cosine, axis_weight_one_third, no_rm_cut, lobe_pmf_off, hit_counted_twice)}
