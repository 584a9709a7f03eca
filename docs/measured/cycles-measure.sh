#!/usr/bin/env bash
# docs/cycles.md "Measured": real Cycles (bpy 5.0.1) against the exact value and our model of it.
nice -n 10 .venv/bin/python -m tools.cycles_measure --spp 1024 --model-spp 1024 > docs/measured/cycles-measure.md
