#!/usr/bin/env bash
# Time `make nightly` on issue 15's 934-job set (docs/measured/nightly-934.toml) exactly as the
# nightly runs it: the suite (--no-report), the benchmarks, the report against the previous run of
# the suite. Every output line is stamped with the seconds since the start, so the stages' times read
# off the log. Writes docs/measured/nightly-934-<commit>.log from the repository root:
#
#     bash docs/measured/nightly-934.sh
#
# Run it twice on a fresh store: the first run fills the reference cache (the six 4096-spp ground
# truths, ~10-17 min) and gives the second a baseline; the second is the figure.
set -euo pipefail
cd "$(dirname "$0")/../.."
commit=$(git rev-parse --short HEAD)
log=docs/measured/nightly-934-$commit.log
{
    echo "# make nightly NIGHTLY_SUITE=docs/measured/nightly-934.toml NIGHTLY_NAME=nightly-934"
    echo "commit: $commit$(git diff --quiet HEAD || echo ' (dirty)')"
    echo "started: $(date -u +%FT%TZ), load before: $(cut -d' ' -f1-3 /proc/loadavg)"
} > "$log"
t0=$SECONDS
set +e
make nightly NIGHTLY_SUITE=docs/measured/nightly-934.toml NIGHTLY_NAME=nightly-934 2>&1 \
    | while IFS= read -r line; do printf '[%5d s] %s\n' $((SECONDS - t0)) "$line"; done >> "$log"
status=${PIPESTATUS[0]}
set -e
echo "exit: $status, wall: $((SECONDS - t0)) s, load after: $(cut -d' ' -f1-3 /proc/loadavg)" >> "$log"
exit "$status"
