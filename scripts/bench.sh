#!/usr/bin/env bash
# Per-replan QP time of every solver on the same QP sequences, and the whole controller tick;
# see benches/qp_replan.rs. Informative only: timing never gates CI.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
exec cargo bench --bench qp_replan "$@"
