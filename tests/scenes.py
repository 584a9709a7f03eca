"""Hand-written scene files for tests: a unit sphere, or a mesh file, under one directional light."""

from __future__ import annotations


def scene_toml(object_lines: str, name: str, direction=(0.0, 0.0, 1.0), height: float = 5.0,
               width: float = 2.4, resolution: int = 8) -> str:
    """A scene of the ``[object]`` table's lines under one directional light, seen from +z."""
    return f'''
name = "{name}"
[object]
{object_lines}
[[lights]]
type = "directional"
direction = [{", ".join(repr(float(x)) for x in direction)}]
irradiance = [1.0, 1.0, 1.0]
[camera]
type = "orthographic"
origin = [0.0, 0.0, {height!r}]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
width = {width!r}
resolution = [{resolution}, {resolution}]
'''


def sphere_toml(resolution: int = 8, direction=(0.0, 0.0, 1.0), name: str = "hand-written") -> str:
    return scene_toml('shape = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0', name, direction,
                      resolution=resolution)


def mesh_toml(path: str, name: str = "user", extra: str = "", height: float = 5.0, width: float = 2.4,
              resolution: int = 16) -> str:
    """A mesh object read from `path` (``extra``: more ``[object]`` keys), lit and seen from +z."""
    return scene_toml(f'shape = "mesh"\npath = "{path}"\n{extra}', name, height=height, width=width,
                      resolution=resolution)


def builtin_at_resolution(folder, name: str, pixels: int):
    """A scene file in `folder`: the built-in scene `name` at `pixels` x `pixels` (an outside program's view)."""
    from importlib import resources

    path = folder / f"{name}{pixels}.toml"
    text = resources.files("bssrdf_api").joinpath(f"scenes/{name}.toml").read_text()
    path.write_text(text.replace("resolution = [64, 64]", f"resolution = [{pixels}, {pixels}]"))
    return path

