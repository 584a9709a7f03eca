"""Built-in meshes made in code (nothing downloaded), one shape per module, each a function
``(triangles) -> (vertices (V, 3) mm, faces (F, 3))`` that is deterministic: a scene names one
with ``generator = "NAME"`` (and optionally ``triangles = N``) and it is made again on load.
"""

from bssrdf_api.meshes.bumpy import bumpy
from bssrdf_api.meshes.crease import crease
from bssrdf_api.meshes.fin import fin
from bssrdf_api.meshes.pleat import pleat

GENERATORS = {"fin": fin, "crease": crease, "pleat": pleat, "bumpy": bumpy}
MAX_TRIANGLES = 4_000_000
