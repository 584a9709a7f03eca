#!/usr/bin/env bash
# Same-session A/B of the sphere's ray time share: `python -m tools.ray_share sphere gaussian:v=0.01`
# (median of nine renders, bench's settings) in the order old new new old, ROUNDS times.
#
#     bash docs/measured/share-ab.sh ../old 3 > docs/measured/share-OLD-NEW.txt
#
# OLD is a worktree of the older commit (git worktree add ../old REV); one line per run.
set -euo pipefail
cd "$(dirname "$0")/../.."
old=$(cd "$1" && pwd)
main=$PWD
for round in $(seq "${2:-3}"); do
    for side in old new new old; do
        if [ "$side" = old ]; then
            (cd "$old" && PYTHONPATH=$old "$main/.venv/bin/python" "$main/tools/ray_share.py" sphere gaussian:v=0.01)
        else
            .venv/bin/python -m tools.ray_share sphere gaussian:v=0.01
        fi | sed "s/^/$side /"
    done
done
