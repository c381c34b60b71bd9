#!/bin/sh
# Stop the private SLURM under ROOT (default /tmp/talkinghead-slurm): cancels its jobs, kills
# its daemons by PID, removes pid files and the /run/slurm/conf link. Safe to run repeatedly.
set -e
here=$(dirname "$0")
exec python3 "$here/harness.py" stop "${1:-/tmp/talkinghead-slurm}"
