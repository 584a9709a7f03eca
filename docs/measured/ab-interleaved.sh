#!/usr/bin/env bash
# Same-session A/B of two trees, job by job: each of tools.ab_renders' ten jobs in the order
# old new new old old new (the VM's drift within the run falls on both sides), 1024 spp, one thread.
#
#     bash docs/measured/ab-interleaved.sh ../old > docs/measured/ab-OLD-NEW.txt
#
# OLD is a worktree of the older commit (git worktree add ../old REV); each line is one render;
# compare the minimum of each job's three times.
set -euo pipefail
cd "$(dirname "$0")/../.."
old=$(cd "$1" && pwd)
main=$PWD
for job in 0 1 2 3 4 5 6 7 8 9; do
    for side in old new new old old new; do
        if [ "$side" = old ]; then
            (cd "$old" && PYTHONPATH=$old "$main/.venv/bin/python" "$main/tools/ab_renders.py" old 1024 --job "$job")
        else
            .venv/bin/python -m tools.ab_renders new 1024 --job "$job"
        fi | grep -v ' total '
    done
done
