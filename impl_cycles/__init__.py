"""Blender Cycles as an implementation: our scenes built in Cycles through bpy and rendered by Cycles
itself, its Subsurface Scattering node (method BURLEY) judged like every other sampler (docs/cycles.md)."""
