"""Suite files: named grids of jobs, in TOML, validated with errors that name the field.

A suite is a list of groups; each group is a grid scene × implementation ×
strategy (or medium) × spp × seed::

    name = "smoke"
    description = "every scene, every implementation, low spp"
    seeds = [0]                      # default for every group
    resolution = [16, 16]            # optional: overrides every scene camera's resolution

    [[groups]]
    name = "bssrdf"
    scenes = ["plane", "sphere"]     # built-in names or scene files (relative to the suite file)
    implementations = ["reference", "embree"]
    profiles = ["gaussian:v=0.01", "skin"]
    strategies = ["mis-uniform/mis/all", "uniform-disk"]
    spp = [64]                       # or: convergence = { max_spp = 1024 } for spp 1, 2, 4, ..., 1024
    compare = "exact"                # exact (default) | converged | none
    # converged: against a render by a trusted unbiased strategy at a multiple of the job's spp,
    # computed once and cached, its variance carried into the bias test (for meshes: no exact value)
    # converged_strategy = "mis-uniform/mis/all"   # (default) on implementation converged_impl = "embree"
    # converged_factor = 16                        # (default) its spp = factor x the job's spp

    [[groups]]
    name = "ground-truth"
    scenes = ["plane"]
    implementations = ["mitsuba"]
    media = ["sigma_t=20,albedo=0.99"]
    spp = [16]
    compare = "ground-truth"         # none (default) | ground-truth: against a cached render at reference_spp
    reference_spp = 1024
    # reference_stderr = 0.01        # or: render the reference until its median relative stderr per pixel
                                     # is 1% (reference_spp, if given, caps it)

    [[groups]]
    name = "point-cloud"
    scenes = ["plane"]
    implementations = ["point-cloud"]  # an implementation with parameters (its module's check_params)
    profiles = ["gaussian:v=0.01"]
    strategies = ["point-cloud"]
    spp = [1]
    params = { spacing = [0.02, 0.01], epsilon = [0, 0.05] }   # a grid over the lists, part of the job key

Group keys `seeds` and `resolution` override the suite's.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from reference.profile import parse_profile
from reference.strategy import NODE_PEERS, POINT_CLOUD, Strategy
from bssrdf_api.errors import InputError
from bssrdf_api.mesh import MeshObject
from bssrdf_api.registry import GROUND_TRUTH, implementation, implementation_names
from suites.jobs import OWN_SAMPLER, Job
from bssrdf_api.scene import BUILTIN_SCENES, load_scene

BUILTIN_SUITES = ("smoke", "nightly", "stability", "perf", "claims", "calibration", "point-clouds", "cycles", "meshes")
MAX_RESOLUTION = 8192

_SUITE_KEYS = {"name", "description", "seeds", "resolution", "groups"}
_GROUP_KEYS = {"name", "scenes", "implementations", "profiles", "media", "strategies", "spp", "convergence",
               "seeds", "resolution", "compare", "reference_spp",
               "reference_stderr", "params", "converged_strategy", "converged_impl", "converged_factor"}
CONVERGED_KEYS = ("converged_strategy", "converged_impl", "converged_factor")
CONVERGED_STRATEGY, CONVERGED_IMPL, CONVERGED_FACTOR = "mis-uniform/mis/all", "embree", 16


@dataclass(frozen=True)
class Suite:
    """A validated suite: its name, where it came from, and its jobs in order (no duplicates)."""

    name: str
    description: str
    source: str
    jobs: tuple[Job, ...]
    not_applicable: tuple[str, ...] = ()  # "impl × profile: why", for cells no job can render

    @property
    def digest(self) -> str:
        """SHA-256 of the suite's name, job keys and the contents of the files they name
        (scenes and the meshes they name, profiles, media): a resumed run must match it, so an edited scene file
        cannot be mixed into a run started with the old one."""
        files = sorted({src for job in self.jobs for src in (job.scene_src, job.profile_src, job.medium_src)
                        if src and Path(src).is_file()})
        contents = [[f, hashlib.sha256(Path(f).read_bytes()).hexdigest()] for f in files]
        scenes = sorted({job.scene_src for job in self.jobs if job.scene_src and Path(job.scene_src).is_file()})
        contents += [[f, load_scene(f).digest] for f in scenes]  # a mesh file's content, beside its scene's
        text = json.dumps([self.name, [job.key for job in self.jobs], contents])
        return hashlib.sha256(text.encode()).hexdigest()


def load_suite(name_or_path: str | Path) -> Suite:
    """Load a built-in suite (``smoke``, ``nightly``, ``stability``, ``perf``) or a suite file."""
    name = str(name_or_path)
    if name in BUILTIN_SUITES:
        package = resources.files("suites")
        text, source, base = package.joinpath(f"{name}.toml").read_text(), name, Path(str(package))
    else:
        path = Path(name)
        if not path.is_file():
            raise InputError("SUITE", f"{name!r} is neither a built-in suite ({', '.join(BUILTIN_SUITES)}) nor a file")
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"suite {path}", f"cannot be read ({exc})") from None
        source, base = str(path), path.resolve().parent
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"suite {source}", f"not valid TOML ({exc})") from None
    return parse_suite(data, source=source, base=base)


def parse_suite(data: dict, source: str = "<dict>", base: Path | None = None) -> Suite:
    """Validate a suite dictionary (parsed TOML) and expand it into its jobs.

    Files named in the suite (scenes, profiles, media) are resolved relative
    to ``base``; job keys keep the names as written.
    """
    f = _Fields(source, base)
    f.only(data, "", _SUITE_KEYS)
    name = f.string(data, "name")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise f.error("description", "must be a string")
    seeds = f.int_list(data, "seeds", minimum=0) if "seeds" in data else [0]
    resolution = f.resolution(data, "resolution") if "resolution" in data else None
    groups = data.get("groups")
    if not isinstance(groups, list) or not groups:
        raise f.error("groups", "needs at least one [[groups]] table")
    jobs: dict[str, Job] = {}
    for i, group in enumerate(groups):
        if not isinstance(group, dict):
            raise f.error(f"groups[{i}]", "must be a table")
        for job in _expand_group(f, group, f"groups[{i}].", seeds, resolution):
            jobs.setdefault(job.key, job)
    cells = list(jobs.values())
    return Suite(name=name, description=description, source=source,
                 jobs=tuple(job for job in cells if _not_applicable(f, job) is None),
                 not_applicable=tuple(dict.fromkeys(r for job in cells if (r := _not_applicable(f, job)))))


def _not_applicable(f: "_Fields", job: Job) -> str | None:
    """Why the job's implementation (Cycles) or strategy (our model of Cycles) cannot take its profile
    (None: it can)."""
    if job.impl not in OWN_SAMPLER and job.strategy not in NODE_PEERS:
        return None
    if getattr(parse_profile(f.located(job.profile)), "cycles", None) is None:
        who = job.impl if job.impl in OWN_SAMPLER else job.strategy
        return f"{who} × {job.profile}: not a Cycles Subsurface Scattering node (cycles-burley:...)"
    return None


def _expand_group(f: "_Fields", g: dict, at: str, seeds, resolution) -> list[Job]:
    f.only(g, at, _GROUP_KEYS)
    if "name" in g:
        f.string(g, "name", at)
    impls = f.str_list(g, "implementations", at)
    for j, impl in enumerate(impls):
        if impl not in implementation_names() + GROUND_TRUTH:
            known = ", ".join(implementation_names() + GROUND_TRUTH)
            raise f.error(f"{at}implementations[{j}]", f"must be one of {known}, got {impl!r}")
    ground_truth = impls[0] in GROUND_TRUTH
    if any((impl in GROUND_TRUTH) != ground_truth for impl in impls):
        raise f.error(f"{at}implementations", "mixes BSSRDF implementations with mitsuba: use two groups")
    scenes = [f.scene(s, f"{at}scenes[{j}]") for j, s in enumerate(f.str_list(g, "scenes", at))]
    seeds = f.int_list(g, "seeds", at, minimum=0) if "seeds" in g else seeds
    resolution = f.resolution(g, "resolution", at) if "resolution" in g else resolution
    spp = _spp_list(f, g, at)
    if ground_truth:
        for key in ("profiles", "strategies"):
            if key in g:
                raise f.error(f"{at}{key}", "does not apply to mitsuba (it renders a medium)")
        if min(spp) < 2:
            raise f.error(f"{at}spp", "mitsuba needs at least 2 spp (its variance comes from the samples)")
        media = [f.medium(m, f"{at}media[{j}]") for j, m in enumerate(f.str_list(g, "media", at))]
        compare = f.choice(g, "compare", at, ("none", "ground-truth"), "none")
        reference_spp = reference_stderr = None
        if compare == "ground-truth":
            if "reference_spp" not in g and "reference_stderr" not in g:
                raise f.error(f"{at}reference_spp", "or reference_stderr is required with compare = \"ground-truth\"")
            if "reference_spp" in g:
                reference_spp = f.integer(g, "reference_spp", at, minimum=2)
            if "reference_stderr" in g:
                reference_stderr = f.fraction(g, "reference_stderr", at)
        else:
            for key in ("reference_spp", "reference_stderr"):
                if key in g:
                    raise f.error(f"{at}{key}", "applies only to compare = \"ground-truth\"")
        return [Job(impl=impl, scene=s, resolution=resolution, medium=m, spp=n, seed=seed, compare=compare,
                    reference_spp=reference_spp, reference_stderr=reference_stderr, scene_src=f.located(s),
                    medium_src=f.located(m))
                for s in scenes for impl in impls for m in media for n in spp for seed in seeds]
    for key in ("media", "reference_spp", "reference_stderr"):
        if key in g:
            raise f.error(f"{at}{key}", "applies only to mitsuba")
    profiles = [f.profile(p, f"{at}profiles[{j}]") for j, p in enumerate(f.str_list(g, "profiles", at))]
    strategies = [f.strategy(s, f"{at}strategies[{j}]") for j, s in enumerate(f.str_list(g, "strategies", at))]
    for impl in impls:
        for j, st in enumerate(strategies):
            renderer = Strategy.parse(st).renderer
            if (renderer is not None or impl == POINT_CLOUD) and renderer != impl:
                raise f.error(f"{at}strategies[{j}]", f"{st!r} does not run on implementation {impl!r}")
    grid = _param_grid(f, g, at, impls)
    compare = f.choice(g, "compare", at, ("exact", "converged", "none"), "exact")
    converged = _converged(f, g, at, compare)
    meshes = [s for s in scenes if isinstance(load_scene(f.located(s)).object, MeshObject)]
    if meshes and (compare == "exact" or "reference" in impls):
        what = "compare = \"exact\"" if compare == "exact" else "implementation reference"
        raise f.error(f"{at}scenes", f"{meshes[0]!r} is a mesh: {what} is not applicable (analytic shapes only); "
                                     "use compare = \"converged\" and the embree implementation")
    return [Job(impl=impl, scene=s, resolution=resolution, profile=p, strategy=OWN_SAMPLER.get(impl, st), spp=n,
                seed=seed, compare=compare, impl_params=params, scene_src=f.located(s), profile_src=f.located(p),
                **({} if converged is None else {"reference_spp": converged[2] * n, "reference_strategy": converged[0],
                                                 "reference_impl": converged[1]}))
            for s in scenes for p in profiles for impl in impls for st in strategies for params in grid
            for n in spp for seed in seeds]


def _loaded(impl: str, at: str):
    """The implementation's module for its parameter check, or None when it cannot be loaded: a plug-in
    that does not import fails its own jobs with the reason, not the suite (docs/plugins.md)."""
    try:
        return implementation(impl, field=f"{at}implementations")
    except InputError:
        return None


def _param_grid(f: "_Fields", g: dict, at: str, impls) -> list[tuple[tuple[str, float], ...]]:
    """The implementation parameters' grid (``params = { name = [values] }``), each checked by every
    implementation's ``check_params``; [()] without parameters."""
    table = g.get("params", {})
    loaded = {impl: _loaded(impl, at) for impl in impls}
    if "params" not in g:
        for impl in impls:  # an implementation with required parameters refuses a group without them
            check = getattr(loaded[impl], "check_params", None)
            if check is not None:
                try:
                    check({})
                except InputError as exc:
                    raise f.error(f"{at}params.{exc.field}", exc.problem) from None
        return [()]
    if not isinstance(table, dict) or not table:
        raise f.error(f"{at}params", "must be a table of parameter = [values]")
    names, lists = sorted(table), []
    for name in names:
        values = table[name] if isinstance(table[name], list) else [table[name]]
        if not values or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
            raise f.error(f"{at}params.{name}", f"must be a number or a non-empty list of numbers, got {table[name]!r}")
        lists.append([float(v) for v in values])
    grid = [tuple(zip(names, combo)) for combo in itertools.product(*lists)]
    for impl in (i for i in impls if loaded[i] is not None):
        check = getattr(loaded[impl], "check_params", None)
        if check is None:
            raise f.error(f"{at}params", f"implementation {impl!r} takes no parameters")
        for combo in grid:
            try:
                check(dict(combo))
            except InputError as exc:
                raise f.error(f"{at}params.{exc.field}", exc.problem) from None
    return grid


def _converged(f: "_Fields", g: dict, at: str, compare: str):
    """``(strategy, implementation, factor)`` of a group's converged reference, or None."""
    if compare != "converged":
        for key in CONVERGED_KEYS:
            if key in g:
                raise f.error(f"{at}{key}", "applies only to compare = \"converged\"")
        return None
    strategy = f.strategy(g.get("converged_strategy", CONVERGED_STRATEGY), f"{at}converged_strategy")
    trusted = Strategy.parse(strategy)
    if trusted.biased_by_construction or trusted.baseline or trusted.axis == "normal":
        raise f.error(f"{at}converged_strategy", f"must be an unbiased strategy (axis MIS), got {strategy!r}")
    impl = g.get("converged_impl", CONVERGED_IMPL)
    if impl not in implementation_names():
        raise f.error(f"{at}converged_impl", f"must be one of {', '.join(implementation_names())}, got {impl!r}")
    factor = f.integer(g, "converged_factor", at, minimum=2) if "converged_factor" in g else CONVERGED_FACTOR
    return strategy, impl, factor


def _spp_list(f: "_Fields", g: dict, at: str) -> list[int]:
    if ("spp" in g) == ("convergence" in g):
        raise f.error(f"{at}spp", "give exactly one of spp = [...] and convergence = { max_spp = N }")
    if "spp" in g:
        return f.int_list(g, "spp", at, minimum=1)
    conv = g["convergence"]
    if not isinstance(conv, dict):
        raise f.error(f"{at}convergence", "must be a table like { max_spp = 1024 }")
    f.only(conv, f"{at}convergence.", {"min_spp", "max_spp"})
    lo = f.integer(conv, "min_spp", f"{at}convergence.", minimum=1) if "min_spp" in conv else 1
    hi = f.integer(conv, "max_spp", f"{at}convergence.", minimum=lo)
    if lo & (lo - 1) or hi & (hi - 1):
        raise f.error(f"{at}convergence", f"min_spp and max_spp must be powers of two, got {lo} and {hi}")
    return [1 << k for k in range(lo.bit_length() - 1, hi.bit_length())]


class _Fields:
    """Typed access to suite fields; every error names the field and the suite."""

    def __init__(self, source: str, base: Path | None):
        self.source = source
        self.base = base
        self._files: dict[str, str] = {}  # name as written -> resolved path, for names that are files
        self._checked: set[tuple[str, str]] = set()

    def located(self, name: str) -> str:
        """Where a scene, profile or medium named in the suite is loaded from."""
        return self._files.get(name, name)

    def error(self, field: str, problem: str) -> InputError:
        return InputError(f"suite {self.source}: {field}", problem)

    def only(self, data: dict, at: str, allowed: set[str]):
        for key in data:
            if key not in allowed:
                raise self.error(f"{at}{key}", f"unknown key (allowed: {', '.join(sorted(allowed))})")

    def string(self, data: dict, key: str, at: str = "") -> str:
        value = data.get(key)
        if not isinstance(value, str) or not value:
            raise self.error(f"{at}{key}", "must be a non-empty string")
        return value

    def choice(self, data: dict, key: str, at: str, allowed: tuple[str, ...], default: str) -> str:
        value = data.get(key, default)
        if value not in allowed:
            raise self.error(f"{at}{key}", f"must be one of {', '.join(allowed)}, got {value!r}")
        return value

    def str_list(self, data: dict, key: str, at: str = "") -> list[str]:
        value = data.get(key)
        if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
            raise self.error(f"{at}{key}", "must be a non-empty list of strings")
        if len(set(value)) != len(value):
            raise self.error(f"{at}{key}", "lists an entry twice")
        return value

    def integer(self, data: dict, key: str, at: str = "", minimum: int = 0) -> int:
        value = data.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(f"{at}{key}", f"must be an integer >= {minimum}, got {value!r}")
        return value

    def fraction(self, data: dict, key: str, at: str = "") -> float:
        value = data.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < 1:
            raise self.error(f"{at}{key}", f"must be a number in (0, 1), got {value!r}")
        return float(value)

    def int_list(self, data: dict, key: str, at: str = "", minimum: int = 0) -> list[int]:
        value = data.get(key)
        if not isinstance(value, list) or not value:
            raise self.error(f"{at}{key}", "must be a non-empty list of integers")
        for v in value:
            if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
                raise self.error(f"{at}{key}", f"must hold integers >= {minimum}, got {v!r}")
        return value

    def resolution(self, data: dict, key: str, at: str = "") -> tuple[int, int]:
        value = data.get(key)
        if (not isinstance(value, list) or len(value) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= MAX_RESOLUTION
                           for v in value)):
            raise self.error(f"{at}{key}", f"must be [width, height] in pixels, 1 to {MAX_RESOLUTION}")
        return tuple(value)

    def _file(self, name: str) -> str:
        """A name that is a file relative to the suite's directory resolves to it; others stay as written."""
        if self.base is not None and (self.base / name).is_file():
            self._files[name] = str(self.base / name)
        return self.located(name)

    def _check(self, kind: str, name: str, field: str, parse):
        if (kind, name) in self._checked:
            return
        try:
            parse(self._file(name))
        except InputError as exc:
            raise self.error(field, str(exc)) from None
        self._checked.add((kind, name))

    def scene(self, name: str, field: str) -> str:
        if name not in BUILTIN_SCENES:
            self._check("scene", name, field, load_scene)
        return name

    def profile(self, spec: str, field: str) -> str:
        self._check("profile", spec, field, parse_profile)
        return spec

    def strategy(self, name: str, field: str) -> str:
        try:
            return Strategy.parse(name).name
        except InputError as exc:
            raise self.error(field, str(exc)) from None

    def medium(self, spec: str, field: str) -> str:
        try:  # the ground-truth package may be absent; its jobs then fail when they run
            from impl_mitsuba.medium import parse_medium
        except ImportError:
            self._file(spec)
            return spec
        self._check("medium", spec, field, parse_medium)
        return spec
