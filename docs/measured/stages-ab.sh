#!/usr/bin/env bash
# Same-session A/B of the sphere's stage costs: `python -m tools.stage_costs` (8192 samples per call)
# and `--samples 16 --repeats 3000` (a batch's fixed cost), in the order old new new old.
#
#     bash docs/measured/stages-ab.sh ../old > docs/measured/stages-OLD-NEW.txt
#
# OLD is a worktree of the older commit (git worktree add ../old REV).
set -euo pipefail
cd "$(dirname "$0")/../.."
old=$(cd "$1" && pwd)
main=$PWD
for args in "" "--samples 16 --repeats 3000"; do
    for side in old new new old; do
        echo "== $side $args"
        if [ "$side" = old ]; then
            (cd "$old" && PYTHONPATH=$old "$main/.venv/bin/python" "$main/tools/stage_costs.py" $args)
        else
            .venv/bin/python -m tools.stage_costs $args
        fi
    done
done
