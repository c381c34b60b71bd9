#!/usr/bin/env bash
# Optional environment for automatic landmarks (talkinghead annotate, landmarks.source: automatic):
# a virtual environment of its own, .venv-annotate, with the pins of envs/requirements-annotate.txt
# (mediapipe's face mesh, models inside the wheel). Idempotent. A few minutes the first time
# (about 410 MB, mostly downloads; 3 minutes measured here).
# Usage: tools/setup-annotate.sh   (or: make annotate-env)
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${ANNOTATE_VENV:-.venv-annotate}
PYTHON=${PYTHON:-python3}
req=envs/requirements-annotate.txt

if [[ ! -x "$VENV/bin/python" ]]; then
  echo "setup-annotate: creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi
stamp="$VENV/.requirements.sha"
want=$(cat "$req" | sha1sum | cut -d' ' -f1)
if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
  echo "setup-annotate: installing $req into $VENV (a few minutes the first time)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$req"
  "$VENV/bin/python" -c "import mediapipe, os; m = os.path.dirname(mediapipe.__file__); \
assert os.path.exists(os.path.join(m, 'modules/face_landmark/face_landmark.tflite')), 'no face-mesh model in the wheel'"
  echo "$want" > "$stamp"
fi
echo "setup-annotate: ready ($VENV)"
