#!/usr/bin/env bash
# Checks systemd/forkliftd.service with systemd-analyze (no running systemd needed): the unit
# verifies cleanly, and its exposure score stays at or below 2.0 (issue 12; docs/operations.md
# says why each setting left open is open).
# Usage: systemd_verify.sh SOURCE_DIR FORKLIFTD_BINARY
set -euo pipefail
src=$1
bin=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# verify insists that ExecStart's binary exists: point it at the one just built.
sed "s|^ExecStart=/usr/bin/forkliftd|ExecStart=$bin|" "$src/systemd/forkliftd.service" \
  > "$work/forkliftd.service"
out=$(systemd-analyze verify "$work/forkliftd.service" 2>&1 || true)
# Lines about the missing user or network target are about this build machine, not the unit.
problems=$(printf '%s\n' "$out" | grep -v -e '^$' -e 'network-online.target' -e "User" || true)
if [[ -n $problems ]]; then
  echo "systemd-analyze verify:"; echo "$problems"; exit 1
fi
score=$(systemd-analyze security --offline=yes "$work/forkliftd.service" 2>/dev/null \
        | sed -n 's/.*Overall exposure level for .*: \([0-9.]*\).*/\1/p')
echo "exposure score: $score"
[[ -n $score ]] || { echo "no exposure score"; exit 1; }
awk -v s="$score" 'BEGIN { exit !(s <= 2.0) }' || { echo "exposure $score > 2.0"; exit 1; }
