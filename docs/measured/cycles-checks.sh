#!/usr/bin/env bash
# docs/cycles.md: the mapping, the camera rays' spread, the plane against samples per render.
for what in mapping filter plane; do
  nice -n 10 .venv/bin/python -m tools.cycles_checks $what > docs/measured/cycles-$what.md
done
