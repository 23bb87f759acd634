#!/usr/bin/env bash
# Per-replan QP time of the Clarabel path, reused solver vs cold; see benches/clarabel_replan.rs.
# Informative only: timing never gates CI.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
exec cargo bench --bench clarabel_replan "$@"
