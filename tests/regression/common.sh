# Shared helpers for the regression tests: $SPH (the executable), $ROOT (source tree), a fresh
# work directory $W, mpirun wrapper and the checker.
set -euo pipefail
SPH=${SPH:?SPH must point at the sph executable}
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
W=$(mktemp -d "${TMPDIR:-/tmp}/sphtest.XXXXXX")
trap 'rm -rf "$W"' EXIT
CHECK="/usr/bin/python3 $ROOT/tests/regression/check.py"
# The checkout's Python reader (python/sphio), ahead of any installed one.
export PYTHONPATH="$ROOT/python${PYTHONPATH:+:$PYTHONPATH}"
# One node: Open MPI's shared-memory transport directly. Its default start probes the UCX and OFI
# network layers first, 0.2 s of every sph start (0.39 -> 0.18 s for a one-line input error), and the
# suite starts sph several hundred times. The results do not depend on the transport; a caller's own
# setting wins.
export OMPI_MCA_pml=${OMPI_MCA_pml:-ob1} OMPI_MCA_btl=${OMPI_MCA_btl:-self,vader}
mpirun_n() { local n=$1; shift; mpiexec --allow-run-as-root --oversubscribe -n "$n" "$@"; }
# Runs a command with its output in a log of its own (runs may go in parallel), shown on failure;
# the log of the last run to finish is also $W/last.log.
quiet() {
  local log rc=0
  log=$(mktemp "$W/log.XXXXXX")
  "$@" > "$log" 2>&1 || rc=$?
  cp "$log" "$W/last.log"
  if [ "$rc" -ne 0 ]; then cat "$log"; mark_failed "$*"; return 1; fi
}
# Records a failed run (what it was) for wait_all; a background run that fails outside quiet calls it.
mark_failed() { echo "$*" >> "$W/failed"; }
# wait_for PIDS waits for those background jobs (others keep running), wait_all for every job; each
# fails when a run failed (a plain `wait` returns 0 regardless, and `jobs -p` no longer lists a job
# that has already ended: a background run records its failure in $W/failed, checked here).
wait_for() {
  local p rc=0
  for p in "$@"; do wait "$p" || rc=$?; done
  if [ -s "$W/failed" ] || [ "$rc" -ne 0 ]; then
    echo "FAIL: a background run failed: $(head -n 1 "$W/failed" 2> /dev/null || echo "exit $rc")"
    exit 1
  fi
}
wait_all() {
  # shellcheck disable=SC2046
  wait_for $(jobs -p)
}
# Runs sph with a fresh output directory: sets $out and $rc, stderr in $W/stderr.
run_capture() {
  out="$W/run_$RANDOM"
  set +e
  "$SPH" -output_dir "$out" "$@" > "$W/stdout" 2> "$W/stderr"
  rc=$?
  set -e
  echo "sph $* -> exit $rc: $(cat "$W/stderr")"
}
# Fails unless the last run_capture exited non-zero with exactly one stderr line naming $1.
one_line_error() {
  local lines
  lines=$(grep -c . "$W/stderr" || true)
  [ "$rc" -ne 0 ] || { echo "FAIL: exit code 0"; exit 1; }
  [ "$lines" -eq 1 ] || { echo "FAIL: expected one line on stderr, got $lines"; cat "$W/stderr"; exit 1; }
  grep -q -- "$1" "$W/stderr" || { echo "FAIL: message does not name '$1'"; exit 1; }
}
# Bad input (pattern, then the sph arguments): one line, non-zero exit, no output directory.
expect_error() {
  local pattern=$1; shift
  run_capture "$@"
  one_line_error "$pattern"
  [ ! -e "$out" ] || { echo "FAIL: output directory was created"; exit 1; }
}
# In-run failure (pattern, then the sph arguments): one line, a diagnostic snapshot, no summary.
in_run_error() {
  local pattern=$1; shift
  run_capture "$@"
  one_line_error "$pattern"
  [ -s "$out/failure.h5" ] && [ ! -e "$out/summary.json" ] || { echo "FAIL: in-run error for $pattern"; exit 1; }
}
