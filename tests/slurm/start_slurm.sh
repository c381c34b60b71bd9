#!/bin/sh
# Start a private single-node SLURM under ROOT (default /tmp/talkinghead-slurm); needs root.
# Usage: eval "$(tests/slurm/start_slurm.sh [ROOT])"   -> exports SLURM_CONF for this shell.
# Exit status 3 (with the reason on stderr) when this machine cannot install or start SLURM.
set -e
here=$(dirname "$0")
exec python3 "$here/harness.py" start "${1:-/tmp/talkinghead-slurm}"
