#!/usr/bin/env bash
# Run the pytest suite with the venv's interpreter, isolated from the network where possible.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="${VENV:-$ROOT/.venv}/bin/python"
cd "$ROOT"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$(mktemp -d -t sts_ros_log.XXXXXX)}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export MPLBACKEND=Agg
# One BLAS thread per process: on 2 cores with DDS peers running, threaded OpenBLAS made the
# basin code ~30x slower (issue 3 note). Results do not depend on it.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
# Without arguments (make test): the tests that do not start nodes on two processes (pytest-xdist,
# one file per worker), then the DDS tests (marker `dds`, test/conftest.py) one at a time, so that
# real-time node runs do not compete with CPU-bound tests for the 2 cores. With arguments: as given.
if [ "$#" -eq 0 ] && "$PY" -c "import xdist" 2>/dev/null; then
  WORKERS="${STS_TEST_WORKERS:-2}"
  RUN='"$0" -m pytest -n '"$WORKERS"' --dist loadfile -m "not dds"; a=$?; "$0" -m pytest -p no:xdist -m dds; b=$?; '
  RUN+='[ $a -eq 0 ] && [ $b -eq 0 ]'
else
  RUN='"$0" -m pytest "$@"'
fi
if [ "$(id -u)" = "0" ] && command -v unshare >/dev/null 2>&1 && command -v ip >/dev/null 2>&1 \
   && unshare -n true 2>/dev/null; then
  echo "tests: running in a private network namespace (loopback only)"
  exec unshare -n bash -c "ip link set lo up && $RUN" "$PY" "$@"
fi
echo "tests: no network namespace available; relying on unique ROS_DOMAIN_IDs and LOCALHOST discovery"
exec bash -c "$RUN" "$PY" "$@"
