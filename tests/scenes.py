"""Hand-written scene files for tests: a unit sphere under one directional light."""

from __future__ import annotations


def sphere_toml(resolution: int = 8, direction=(0.0, 0.0, 1.0), name: str = "hand-written") -> str:
    return f'''
name = "{name}"
[object]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
[[lights]]
type = "directional"
direction = [{", ".join(repr(float(x)) for x in direction)}]
irradiance = [1.0, 1.0, 1.0]
[camera]
type = "orthographic"
origin = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
width = 2.4
resolution = [{resolution}, {resolution}]
'''


def builtin_at_resolution(folder, name: str, pixels: int):
    """A scene file in `folder`: the built-in scene `name` at `pixels` x `pixels` (an outside program's view)."""
    from importlib import resources

    path = folder / f"{name}{pixels}.toml"
    text = resources.files("bssrdf_api").joinpath(f"scenes/{name}.toml").read_text()
    path.write_text(text.replace("resolution = [64, 64]", f"resolution = [{pixels}, {pixels}]"))
    return path
