"""Fixtures shared by several test modules."""

from __future__ import annotations

import pytest


@pytest.fixture
def wrong_pdf(monkeypatch):
    """Every density of impl_numpy scaled by 1.02 (a plausible normalisation slip): the
    statistical cross-checks must catch it."""
    from impl_numpy import density

    for name in ("mis_terms", "single_terms"):
        right = getattr(density, name)
        monkeypatch.setattr(density, name, lambda *a, _f=right: (lambda f, p: (f, 1.02 * p))(*_f(*a)))
    right_disk = density.uniform_disk_pdf
    monkeypatch.setattr(density, "uniform_disk_pdf", lambda *a: 1.02 * right_disk(*a))
