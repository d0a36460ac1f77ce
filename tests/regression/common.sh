# Shared helpers for the regression tests: $SPH (the executable), $ROOT (source tree), a fresh
# work directory $W, mpirun wrapper and the checker.
set -euo pipefail
SPH=${SPH:?SPH must point at the sph executable}
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
W=$(mktemp -d "${TMPDIR:-/tmp}/sphtest.XXXXXX")
trap 'rm -rf "$W"' EXIT
CHECK="/usr/bin/python3 $ROOT/tests/regression/check.py"
mpirun_n() { local n=$1; shift; mpiexec --allow-run-as-root --oversubscribe -n "$n" "$@"; }
quiet() { "$@" > "$W/last.log" 2>&1 || { cat "$W/last.log"; return 1; }; }
