#!/usr/bin/env bash
# ur_rtde 1.6.5 (PyPI) against our simulator: RTDEReceiveInterface + RTDEControlInterface.
# Run from the repository root by .ci/run; $COPAINT_PYTHON is a venv python with
# .ci/requirements.txt installed. ur_rtde's control interface needs the fixed ports 30004,
# 29999 and 30003 on the host, so this script must not run concurrently with another simulator
# on 127.0.0.1.
set -euo pipefail
PY="${COPAINT_PYTHON:-python3}"
HOST=127.0.0.1
cargo build --quiet -p ur-rtde --bin ur-rtde-sim
BIN="$(cargo metadata --format-version 1 --no-deps | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/debug/ur-rtde-sim"
"$BIN" --host "$HOST" --duration 120 &
SIM=$!
trap 'kill "$SIM" 2>/dev/null || true; wait "$SIM" 2>/dev/null || true' EXIT
for port in 30004 29999 30003; do
  for _ in $(seq 1 100); do
    if "$PY" -c "import socket,sys; s=socket.create_connection(('$HOST', $port), 0.2); s.close()" 2>/dev/null; then
      break
    fi
    if ! kill -0 "$SIM" 2>/dev/null; then
      echo "simulator exited before listening on $port"; exit 1
    fi
    sleep 0.1
  done
done
"$PY" ur-rtde/interop/ur_rtde_interop.py "$HOST"
