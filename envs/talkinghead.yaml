# The one software environment every rule runs in (`--use-conda` builds it; `make setup`
# builds the same set into .venv). Exact pins live in requirements.txt.
name: talkinghead
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.txt
