#!/usr/bin/env bash
# The Python perception client of docs/serve.md (examples/clients/perception.py, Debian's
# python3-websockets) against a real `vantage serve` on an ephemeral loopback port.
set -euo pipefail
vantage=$1
root=$2
python=/usr/bin/python3
"$python" -c 'import websockets' 2>/dev/null || { echo "python3-websockets is not installed"; exit 77; }
work=$(mktemp -d)
trap 'kill $server 2>/dev/null || true; rm -rf "$work"' EXIT
cd "$root"
"$vantage" serve --scenario examples/tabletop.yaml --port 0 > "$work/out" 2> "$work/err" &
server=$!
port=""
for _ in $(seq 100); do
  port=$(sed -n 's|.*listening on ws://127.0.0.1:\([0-9]*\)/.*|\1|p' "$work/out")
  [[ -n $port ]] && break
  sleep 0.1
done
[[ -n $port ]] || { echo "the server did not start:"; cat "$work/err"; exit 1; }
timeout 60 "$python" examples/clients/perception.py --url "ws://127.0.0.1:$port/" --ticks 4 | tee "$work/client"
grep -q "on the table for ACHILE: \['BOOK', 'BOWL', 'CRATE', 'CUP'\]" "$work/client"
grep -q "subscription 1: remove {'x': 'CUP'}" "$work/client"
grep -q -- "- \[ACHILE\] CUP isOn TABLE" "$work/client"
grep -q "CUP isOn: nothing" "$work/client"
kill -TERM $server
for _ in $(seq 100); do kill -0 $server 2>/dev/null || break; sleep 0.1; done
wait $server
echo "the server stopped cleanly on SIGTERM"
