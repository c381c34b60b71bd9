#!/usr/bin/env bash
# Idempotent set-up: Debian packages, a virtual environment, the pinned requirements and the
# package in editable mode. Skips whatever is already there. Usage: tools/setup.sh [extra apt lists]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
PYTHON=${PYTHON:-python3}

apt_lists=(envs/apt.txt "$@")
missing=()
for list in "${apt_lists[@]}"; do
  while read -r pkg; do
    [[ -z "$pkg" || "$pkg" == \#* ]] && continue
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done < "$list"
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if [[ ! -x "$VENV/bin/python" ]]; then
  echo "setup: creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi
stamp="$VENV/.requirements.sha"
want=$(cat envs/requirements.txt envs/requirements-nodeps.txt pyproject.toml | sha1sum | cut -d' ' -f1)
if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
  echo "setup: installing pinned requirements into $VENV (about 2 minutes the first time)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r envs/requirements.txt
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps -r envs/requirements-nodeps.txt
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
  echo "$want" > "$stamp"
fi
echo "setup: ready ($VENV)"
