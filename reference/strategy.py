"""Named sampling strategies (SPEC §3). The names are the interface: CLI flags and result columns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bssrdf_api.errors import InputError

# Probability of probing along N, T, B.
AXIS_PMFS = {
    "normal": (1.0, 0.0, 0.0),             # Equation 1 alone (talk, Figure 1a)
    "mis-uniform": (1 / 3, 1 / 3, 1 / 3),  # random axis with MIS (talk, Figure 1b)
    "mis-pbrt": (0.5, 0.25, 0.25),         # pbrt-v3/v4, Cycles, appleseed
}
LOBE_MODES = ("mis", "single")
HIT_MODES = ("all", "uniform-one", "reservoir-4")
UNIFORM_DISK = "uniform-disk"
# Published implementations reproduced as named strategies (issue 8; reference/peers.py).
PEERS = ("pbrt-v3", "cycles-2.8", "appleseed")
# The point-cloud method the talk replaced (Jensen and Buhler 2002): no probes, rendered by
# implementation point-cloud alone (impl_pointcloud/, docs/point-clouds.md).
POINT_CLOUD = "point-cloud"
# Cycles 5.0's disk sampling, for the profiles of its Subsurface Scattering node (cycles-burley) only:
# as shipped, with its radial densities replaced by area densities, and with the channel pdf's
# |x - P| < Rm cut besides (docs/cycles.md).
NODE_PEERS = ("cycles-5.0", "cycles-5.0-area", "cycles-5.0-area-cut")


@dataclass(frozen=True)
class Strategy:
    """One sampling strategy: axis choice, lobe weighting, hit selection, or the baseline."""

    axis: str = "mis-uniform"
    lobe: str = "mis"
    hits: str = "all"
    baseline: bool = False  # True for the uniform-disk baseline
    peer: str | None = None  # one of PEERS: a published renderer's estimator, as shipped
    point_cloud: bool = False  # the point cloud's sum over precomputed irradiance points (POINT_CLOUD)

    def __post_init__(self):
        if self.axis not in AXIS_PMFS:
            raise InputError("--axis", f"must be one of {', '.join(AXIS_PMFS)}, got {self.axis!r}")
        if self.lobe not in LOBE_MODES:
            raise InputError("--lobe", f"must be one of {', '.join(LOBE_MODES)}, got {self.lobe!r}")
        if self.hits not in HIT_MODES:
            raise InputError("--hits", f"must be one of {', '.join(HIT_MODES)}, got {self.hits!r}")
        if self.baseline and (self.axis, self.lobe, self.hits) != ("normal", "mis", "all"):
            raise InputError("--strategy", "uniform-disk fixes axis normal, lobe mis, hits all")
        if self.peer is not None and self.peer not in PEERS + NODE_PEERS:
            raise InputError("--strategy", f"unknown peer {self.peer!r} (known: {', '.join(PEERS + NODE_PEERS)})")
        if self.point_cloud and (self.baseline or self.peer is not None):
            raise InputError("--strategy", "point-cloud is neither the baseline nor a peer")

    @classmethod
    def uniform_disk(cls) -> "Strategy":
        return cls("normal", "mis", "all", baseline=True)

    @classmethod
    def peer_strategy(cls, peer: str) -> "Strategy":
        return cls("mis-pbrt", "mis", "all", peer=peer)

    @classmethod
    def parse(cls, name: str) -> "Strategy":
        """Inverse of `name`: ``uniform-disk``, a peer name, or ``AXIS/LOBE/HITS``."""
        if name == UNIFORM_DISK:
            return cls.uniform_disk()
        if name in PEERS + NODE_PEERS:
            return cls.peer_strategy(name)
        if name == POINT_CLOUD:
            return cls("normal", "mis", "all", point_cloud=True)
        parts = name.split("/")
        if len(parts) != 3:
            raise InputError("strategy", f"expected 'uniform-disk', one of {', '.join(PEERS)}, {POINT_CLOUD!r} or 'AXIS/LOBE/HITS', got {name!r}")
        return cls(*parts)

    @property
    def name(self) -> str:
        if self.peer is not None:
            return self.peer
        if self.point_cloud:
            return POINT_CLOUD
        return UNIFORM_DISK if self.baseline else f"{self.axis}/{self.lobe}/{self.hits}"

    @property
    def axis_pmf(self) -> np.ndarray:
        return np.array(AXIS_PMFS[self.axis])

    @property
    def renderer(self) -> str | None:
        """The one implementation that renders this strategy (the point cloud's), None for the probe estimators."""
        return POINT_CLOUD if self.point_cloud else None

    @property
    def biased_by_construction(self) -> bool:
        """Peers deviate from SPEC §3 by construction (docs/peers.md), and the point cloud replaces the
        integral by a sum over its points (docs/point-clouds.md). Axis `normal` is unbiased
        by construction but misses faces perpendicular to N, a bias of the scene, not the formula."""
        return self.peer is not None or self.point_cloud
