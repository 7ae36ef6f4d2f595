#!/usr/bin/env bash
# Makes the Python virtual environment and installs the host tool's needs.
# The host package itself is installed by `make native` (it needs a build).
set -euo pipefail
venv=${1:-.venv}
python=${PYTHON:-python3}
if [ ! -x "$venv/bin/python" ]; then
  "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --upgrade pip
# Build-time needs first: the host package is built without isolation.
"$venv/bin/python" -m pip install --quiet pybind11 scikit-build-core
# Runtime and test needs come from the package's own metadata.
deps=$("$venv/bin/python" - <<'PY'
import tomllib
with open("host/pyproject.toml", "rb") as f:
    project = tomllib.load(f)["project"]
print(" ".join(project["dependencies"] + project["optional-dependencies"]["test"]))
PY
)
# shellcheck disable=SC2086
"$venv/bin/python" -m pip install --quiet $deps
