"""The public layer of bssrdf-bench: the concepts every stage and every plug-in shares.

It imports nothing else of the project. Its pieces:

- `bssrdf_api.errors`   — `InputError(field, problem)`, the one error for bad input;
- `bssrdf_api.scene`    — the scene model and its TOML schema (SPEC §5), the built-in scenes;
- `bssrdf_api.camera`   — the orthographic camera's pixel-centre rays;
- `bssrdf_api.rng`      — reproducible random streams from a job's identity;
- `bssrdf_api.results`  — `PointEstimate` and `RenderResult`, what an implementation returns;
- `bssrdf_api.exr`      — the OpenEXR layout of an image result;
- `bssrdf_api.batches`  — which samples form which batch (the bias test's replicas);
- `bssrdf_api.tail`     — the largest samples relative to their pixel mean (the variance verdict);
- `bssrdf_api.files`    — atomic writes of output files.

`API_VERSION` is bumped on any change a plug-in could notice (docs/plugins.md).
"""

API_VERSION = "1.5"  # 1.1: batch means, tail and min_denominator in RenderResult and the EXR; 1.2: m3;
# 1.3: the stored image's optional `flip` channel (bssrdf_api.exr); 1.4: InputError pickles (field and problem);
# 1.5: a scene's object may be a MeshObject (bssrdf_api.mesh), an implementation may take parameters
# (`check_params`, `render(..., **params)`), profiles may be cycles-burley nodes
