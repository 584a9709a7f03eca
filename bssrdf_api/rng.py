"""Reproducible random streams: one `numpy.random.Generator` per job identity.

A (scene, profile, strategy, pixel tile, seed) always yields the same numbers,
whatever the executor or the number of workers (SPEC §3).
"""

from __future__ import annotations

import hashlib

import numpy as np


def _word(part) -> int:
    if isinstance(part, (int, np.integer)) and part >= 0:
        return int(part)
    digest = hashlib.sha256(str(part).encode()).digest()
    return int.from_bytes(digest[:8], "little")


def rng_for(seed: int, *key) -> np.random.Generator:
    """A PCG64 generator seeded by ``SeedSequence(seed, spawn_key=key)``; key parts may be str or int."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=tuple(_word(k) for k in key))))
