"""`bssrdf-bench fit-profile`: a sum-of-Gaussians profile fitted to a medium's edge-spread function."""

from __future__ import annotations

import logging

import numpy as np

from bssrdf_bench.commands.ground_truth import add_ground_truth_options, cache_dir_from
from impl_mitsuba.fit import fit_medium, profile_toml
from impl_mitsuba.medium import parse_medium
from reference.profile import parse_profile
from bssrdf_api.files import output_file, write_text_atomic

HELP = "fit a sum-of-Gaussians profile to a medium's volpath edge-spread function (profile TOML)"


def add_arguments(parser) -> None:
    parser.add_argument("--medium", required=True,
                        help="sigma_t=S[:S:S],albedo=A[:A:A][,g=G] (1/mm), or a medium TOML file")
    parser.add_argument("--out", required=True, help="output profile TOML (accepted by --profile)")
    parser.add_argument("--spp", type=int, default=4096, help="ground-truth samples per pixel (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    parser.add_argument("--columns", type=int, default=256, help="pixels across the edge (default: %(default)s)")
    parser.add_argument("--rows", type=int, default=4, help="rows' worth of samples in the ESF: the one row rendered takes rows x spp samples per pixel "
                             "(default: %(default)s)")
    add_ground_truth_options(parser)


def run(args) -> int:
    logging.basicConfig(level=logging.WARNING)
    output_file(args.out)  # refuse a bad path before rendering
    medium = parse_medium(args.medium)
    fit, scene, result = fit_medium(medium, args.spp, args.seed, cache_dir_from(args), args.columns, args.rows,
                                    args.roulette, progress=True)
    comments = ["fitted by bssrdf-bench fit-profile to the volpath edge-spread function of the plane scene",
                f"medium {medium.spec}; {args.columns} px over {scene.camera.width:.6g} mm, "
                f"{args.rows} x {args.spp} spp, seed {args.seed}, variant {result.extra.get('variant')}",
                f"chi2/dof (R, G, B) {np.round(fit.chi2_per_dof, 3).tolist()}; "
                f"rms residual {[float(f'{r:.4g}') for r in fit.rms_residual]} "
                f"vs rms noise {[float(f'{r:.4g}') for r in fit.rms_noise]}",
                "weights reproduce L = pi x the ground-truth radiance (SPEC §1)"]
    text = profile_toml(fit, f"fit:{medium.name or medium.spec}", comments)
    write_text_atomic(args.out, text)
    profile = parse_profile(args.out)
    print(f"wrote {args.out}: {len(profile.lobes)} Gaussian lobes fitted to {medium.spec} "
          f"({args.spp} spp, cache {result.extra['cache']})")
    for c, name in enumerate("RGB"):
        print(f"  {name}: total weight {profile.weights[:, c].sum():.6g}, chi2/dof {fit.chi2_per_dof[c]:.3f}, "
              f"rms residual {fit.rms_residual[c]:.3g} vs noise {fit.rms_noise[c]:.3g}")
    return 0
