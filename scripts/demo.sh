#!/usr/bin/env bash
# `make demo`: calibrate the emulated camera over its pty, flash, read back,
# measure on the work plane, print the summary. No prompts.
set -euo pipefail
cd "$(dirname "$0")/.."
exec .venv/bin/python scripts/demo.py "$@"
