#!/usr/bin/env bash
# Cancel jobs, then stop the daemons by their pid files (never by name).
set -u
timeout 10 scancel --user=root 2>/dev/null || true
for f in /run/slurmd.pid /run/slurmctld.pid; do
  [ -s "$f" ] && kill "$(cat "$f")" 2>/dev/null || true
done
exit 0
