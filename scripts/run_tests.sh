#!/usr/bin/env bash
# `make test`: the whole pytest suite on loopback only (see scripts/loopback.sh).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
exec scripts/loopback.sh python -m pytest -ra --durations=20 "$@"
