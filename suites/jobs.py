"""A job's identity: what it renders, its stable key, and the seed derived from it.

The key is the job's identity written out (``impl=embree|scene=plane|...``);
it names the job in the store, in exports and in resumed runs. The seed an
implementation receives is drawn from ``SeedSequence(seed, spawn_key=hash(key))``
(`bssrdf_api.rng`), so a job gets the same random numbers on any executor,
any worker, in any order.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
from pathlib import Path
from dataclasses import dataclass, field
from importlib import metadata

from bssrdf_api.rng import rng_for
from bssrdf_api.scene import Scene, load_scene

# Implementations that run their own sampler (Blender Cycles): one job per grid cell whatever the
# group's strategies, stored under this strategy name, and only for the profiles they can express
# (suites.suite lists the others as not applicable).
OWN_SAMPLER = {"cycles": "cycles-disk"}
SEED_BOUND = 2**31  # derived seeds fit a signed 32-bit int (Mitsuba takes uint32)


def _number(value: float) -> str:
    """A parameter's value in a key: short (``0.01``, ``134217728``) and exact."""
    text = str(int(value)) if float(value).is_integer() else f"{value:g}"
    return text if float(text) == value else repr(float(value))


def derive_seed(seed: int, identity: str) -> int:
    """The implementation's seed for a job: SeedSequence(seed, spawn_key=hash(identity))."""
    return int(rng_for(seed, "job", identity).integers(SEED_BOUND))


REFERENCE_CODE = ("reference", "impl_mitsuba")  # what computes the exact images and the ground truths
CONVERGED_CODE = ("bssrdf_api", "reference", "impl_numpy")  # what computes a converged render on embree


@functools.cache
def _code_version(packages: tuple[str, ...] = REFERENCE_CODE) -> str:
    """The package version and a hash of the code that computes reference images (`packages`): a
    change to it makes every cached reference it computed stale."""
    try:
        version = metadata.version("bssrdf-bench")
    except metadata.PackageNotFoundError:
        version = "unknown"
    digest = hashlib.sha256()
    for package in packages:
        root = Path(importlib.util.find_spec(package).origin).parent
        for path in sorted(root.rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode() + path.read_bytes())
    return f"{version}+{digest.hexdigest()[:16]}"


@dataclass(frozen=True)
class Job:
    """One cell of a suite's grid: an implementation rendering one scene at one spp and seed.

    BSSRDF implementations (`bssrdf_api.registry`) take a profile and a strategy;
    the ground truth (`bssrdf_api.registry.GROUND_TRUTH`) takes a medium. ``compare`` says
    what the metrics compare against: ``exact``, ``ground-truth`` (a cached
    render at ``reference_spp``) or ``none``. The ``*_src`` fields say where
    a name that is a file is loaded from; they are not part of the identity.
    """

    impl: str
    scene: str
    spp: int
    seed: int
    resolution: tuple[int, int] | None = None
    profile: str | None = None
    strategy: str | None = None
    medium: str | None = None
    compare: str = "exact"
    reference_spp: int | None = None
    reference_stderr: float | None = None
    impl_params: tuple[tuple[str, float], ...] = ()  # the implementation's parameters (the point cloud's spacing)
    reference_strategy: str | None = None  # compare = "converged": the trusted strategy and implementation
    reference_impl: str | None = None
    scene_src: str | None = field(default=None, compare=False)
    profile_src: str | None = field(default=None, compare=False)
    medium_src: str | None = field(default=None, compare=False)

    @property
    def image_identity(self) -> str:
        """Everything that determines the image (the key without the comparison)."""
        parts = [f"impl={self.impl}", f"scene={self.scene}"]
        if self.resolution is not None:
            parts.append(f"res={self.resolution[0]}x{self.resolution[1]}")
        if self.medium is not None:
            parts.append(f"medium={self.medium}")
        else:
            parts += [f"profile={self.profile}", f"strategy={self.strategy}"]
        parts += [f"{name}={_number(value)}" for name, value in self.impl_params]
        return "|".join(parts + [f"spp={self.spp}", f"seed={self.seed}"])

    @property
    def key(self) -> str:
        """The stable job key: the image identity and what it is compared with."""
        compare = self.compare
        if self.reference_strategy is not None:
            compare += f"@{self.reference_impl}:{self.reference_strategy}"
        if self.reference_spp is not None:
            compare += f"@{self.reference_spp}"
        if self.reference_stderr is not None:
            compare += f"@stderr={self.reference_stderr:g}"
        return f"{self.image_identity}|compare={compare}"

    @property
    def derived_seed(self) -> int:
        """Drawn from the identity without the implementation's parameters: jobs that differ only in
        them (the point cloud's ε) see the same random numbers, so the difference is the parameter's."""
        plain = self.image_identity if not self.impl_params else Job(
            self.impl, self.scene, self.spp, self.seed, self.resolution, self.profile, self.strategy,
            self.medium).image_identity
        return derive_seed(self.seed, plain)

    @property
    def params(self) -> dict:
        """What the store keeps in the job's ``params`` column (the implementation's parameters by name)."""
        return {"resolution": list(self.resolution) if self.resolution else None, "compare": self.compare,
                "reference_spp": self.reference_spp, "reference_stderr": self.reference_stderr,
                "reference_strategy": self.reference_strategy, "reference_impl": self.reference_impl,
                "derived_seed": self.derived_seed, **dict(self.impl_params)}

    def load_scene(self) -> Scene:
        return load_scene(self.scene_src or self.scene).with_resolution(self.resolution)

    @property
    def reference(self) -> "Reference | None":
        """The reference image this job's metrics need, or None."""
        if self.compare == "exact":
            return Reference("exact", self.scene, self.resolution, profile=self.profile, scene_src=self.scene_src,
                             profile_src=self.profile_src)
        if self.compare == "ground-truth":
            return Reference("ground-truth", self.scene, self.resolution, medium=self.medium,
                             spp=self.reference_spp, target_stderr=self.reference_stderr, scene_src=self.scene_src,
                             medium_src=self.medium_src)
        if self.compare == "converged":
            return Reference("converged", self.scene, self.resolution, profile=self.profile, spp=self.reference_spp,
                             strategy=self.reference_strategy, impl=self.reference_impl, scene_src=self.scene_src,
                             profile_src=self.profile_src)
        return None


@dataclass(frozen=True)
class Reference:
    """A reference image shared by many jobs: the exact image of (scene, profile), a ground truth, or a
    converged render of (scene, profile) by a trusted strategy."""

    kind: str  # "exact" | "ground-truth" | "converged"
    scene: str
    resolution: tuple[int, int] | None
    profile: str | None = None
    medium: str | None = None
    spp: int | None = None  # a ground truth's samples per pixel (with target_stderr: the cap, or None)
    target_stderr: float | None = None  # a ground truth rendered to this median relative stderr
    seed: int = 0
    strategy: str | None = None  # a converged render's strategy and implementation
    impl: str | None = None
    scene_src: str | None = field(default=None, compare=False)
    profile_src: str | None = field(default=None, compare=False)
    medium_src: str | None = field(default=None, compare=False)

    @property
    def identity(self) -> str:
        if self.kind == "exact":
            what = f"profile={self.profile}"
        elif self.kind == "converged":
            what = f"profile={self.profile}|impl={self.impl}|strategy={self.strategy}|spp={self.spp}"
        else:
            what = f"medium={self.medium}|spp={self.spp}"
        if self.target_stderr is not None:
            what += f"|stderr={self.target_stderr:g}"
        res = "" if self.resolution is None else f"|res={self.resolution[0]}x{self.resolution[1]}"
        return f"{self.kind}|scene={self.scene}{res}|{what}|seed={self.seed}"

    @property
    def derived_seed(self) -> int:
        return derive_seed(self.seed, self.identity)

    def cache_name(self, content: str) -> str:
        """File name in the reference cache: a hash of the content (scene digest, profile or
        medium, spp, seed, code version), so a stale reference is never reused."""
        text = json.dumps([self.kind, content, self.spp, self.target_stderr, self.derived_seed,
                           _code_version(CONVERGED_CODE if self.kind == "converged" else REFERENCE_CODE)])
        return f"{self.kind}/{hashlib.sha256(text.encode()).hexdigest()[:32]}.exr"
