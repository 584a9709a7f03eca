"""Example strategy plug-ins for bssrdf-bench (docs/plugins.md): `plugin_sampler.disk`."""
