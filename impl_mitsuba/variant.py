"""Which Mitsuba 3 variant renders the ground truth, and why.

Order: ``cuda_ad_rgb`` where a CUDA driver works, else ``llvm_ad_rgb`` where a
libLLVM works, else ``scalar_rgb`` (always available, one ray per Python call,
slow). Each JIT variant is tried in a *subprocess* first: a wrong libLLVM
(Debian's LLVM 15) aborts the whole process at the first kernel
(``LLVM ERROR: Cannot select ... fmaximum``), and that abort cannot be caught.
Dr.Jit reads ``DRJIT_LIBLLVM_PATH`` when its LLVM backend starts, so the path
that passed the probe is put into the environment before the variant is set.

``BSSRDF_MITSUBA_VARIANT`` forces a variant (it is still probed).
"""

from __future__ import annotations

import ctypes.util
import glob
import logging
import os
import subprocess
import sys

log = logging.getLogger("impl_mitsuba")

FORCE_ENV = "BSSRDF_MITSUBA_VARIANT"
LIBLLVM_ENV = "DRJIT_LIBLLVM_PATH"
JIT_VARIANTS = ("cuda_ad_rgb", "llvm_ad_rgb")
FALLBACK = "scalar_rgb"
PROBE_TIMEOUT_S = 120

# libLLVM 19 first (the version Dr.Jit 1.5 works with here); 14 leaves the
# backend inactive and 15 aborts, so they are not searched for.
LIBLLVM_PATTERNS = tuple(
    pattern
    for version in (19, 20, 18, 17, 16)
    for pattern in (f"/usr/lib/x86_64-linux-gnu/libLLVM-{version}.so",
                    f"/usr/lib/x86_64-linux-gnu/libLLVM.so.{version}*",
                    f"/usr/lib/llvm-{version}/lib/libLLVM.so",
                    f"/usr/lib/llvm-{version}/lib/libLLVM-{version}.so",
                    f"/usr/lib64/libLLVM-{version}.so",
                    f"/usr/lib64/libLLVM.so.{version}*",
                    f"/opt/homebrew/opt/llvm@{version}/lib/libLLVM.dylib",
                    f"/usr/local/opt/llvm@{version}/lib/libLLVM.dylib")
)

# A real kernel: a volumetric path trace of a tiny scene (a broken backend
# fails here, not at import).
_PROBE = """
import sys
import mitsuba as mi
mi.set_variant(sys.argv[1])
scene = mi.load_dict({
    "type": "scene", "integrator": {"type": "volpath", "max_depth": 4},
    "sensor": {"type": "orthographic", "film": {"type": "hdrfilm", "width": 4, "height": 4}},
    "shape": {"type": "sphere", "bsdf": {"type": "null"},
              "interior": {"type": "homogeneous", "sigma_t": 1.0, "albedo": 0.5}},
    "light": {"type": "directional", "direction": [0, 0, 1]},
})
import numpy as np
image = np.array(mi.render(scene, spp=4))
assert np.all(np.isfinite(image)), "non-finite image"
print("ok")
"""

_chosen: tuple[str, str] | None = None


def libllvm_candidates() -> list[str | None]:
    """``DRJIT_LIBLLVM_PATH`` if set, then the libLLVM files found on the usual paths.

    ``None`` (Dr.Jit's own search) is the last resort when nothing is found.
    """
    found = []
    if os.environ.get(LIBLLVM_ENV):
        found.append(os.environ[LIBLLVM_ENV])
    for pattern in LIBLLVM_PATTERNS:
        for path in sorted(glob.glob(pattern)):
            if os.path.realpath(path) not in {os.path.realpath(p) for p in found}:
                found.append(path)
    return found or [None]


def probe_variant(variant: str, libllvm: str | None = None) -> tuple[bool, str]:
    """Render a tiny volumetric scene with `variant` in a subprocess.

    Returns
    -------
    ok : bool
        True when the subprocess printed ``ok``.
    detail : str
        Why it failed (the last line of its output, or its signal), else ``""``.
    """
    env = dict(os.environ)
    env.pop(LIBLLVM_ENV, None)
    if libllvm is not None:
        env[LIBLLVM_ENV] = libllvm
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE, variant], env=env, capture_output=True,
                              text=True, timeout=PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return False, f"probe timed out after {PROBE_TIMEOUT_S} s"
    if proc.returncode == 0 and proc.stdout.strip().endswith("ok"):
        return True, ""
    lines = [line.strip() for line in (proc.stderr + proc.stdout).splitlines() if line.strip()]
    errors = [line for line in lines if "error" in line.lower()]
    status = f"signal {-proc.returncode}" if proc.returncode < 0 else f"exit {proc.returncode}"
    return False, f"{status}: {(errors or lines or ['no output'])[-1]}"


def select_variant(candidates=JIT_VARIANTS, libllvm_paths=None) -> tuple[str, str, str | None]:
    """Probe `candidates` in order; the first that works wins, else ``scalar_rgb``.

    Parameters
    ----------
    candidates : sequence of str
        JIT variants to try, in order.
    libllvm_paths : list of (str or None), optional
        libLLVM files to try for LLVM variants; default `libllvm_candidates()`.

    Returns
    -------
    variant, reason, libllvm : str, str, str or None
        The variant, a one-line reason, and the libLLVM path it needs.
    """
    failures = []
    for variant in candidates:
        if variant == FALLBACK:
            break
        if variant.startswith("cuda"):
            if ctypes.util.find_library("cuda") is None:
                failures.append(f"{variant}: no CUDA driver (libcuda) found")
                continue
            paths = [None]
        elif variant.startswith("llvm"):
            paths = libllvm_candidates() if libllvm_paths is None else list(libllvm_paths)
        else:
            failures.append(f"{variant}: not a known variant")
            continue
        for path in paths:
            ok, detail = probe_variant(variant, path)
            where = f" with {LIBLLVM_ENV}={path}" if path else ""
            if ok:
                prior = f" (after: {'; '.join(failures)})" if failures else ""
                return variant, f"{variant} probe passed{where}{prior}", path
            failures.append(f"{variant}{where}: {detail}")
    return FALLBACK, f"fallback to {FALLBACK}: " + ("; ".join(failures) or "no JIT variant requested"), None


def choose_variant() -> tuple[str, str]:
    """The variant for this process, chosen once, set in Mitsuba, and logged.

    Returns
    -------
    variant, reason : str, str
    """
    global _chosen
    if _chosen is None:
        forced = os.environ.get(FORCE_ENV)
        candidates = (forced,) if forced else JIT_VARIANTS
        variant, reason, libllvm = select_variant(candidates)
        if forced:
            reason = f"{FORCE_ENV}={forced}: {reason}"
        if libllvm is not None:
            os.environ[LIBLLVM_ENV] = libllvm
        import mitsuba as mi
        mi.set_variant(variant)
        log.info("mitsuba variant %s (%s)", variant, reason)
        _chosen = (variant, reason)
    return _chosen
