#!/usr/bin/env bash
# The README's screenshots of the view: an urban run replayed, paused at two instants, taken by
# headless Chromium. Needs `apt-get install -y chromium` and a release build.
set -euo pipefail
cd "$(dirname "$0")/.."
run=${1:-runs/screenshots-urban}
cargo build --release --bins
./target/release/launcher --uavs 5 configs/urban.toml --out "$run" >/dev/null
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
for at in 38 112; do
  ./target/release/launcher replay "$run" --at "$at" --paused --view "127.0.0.1:$port" 2>/dev/null &
  pid=$!
  until (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; do sleep 0.1; done
  chromium --headless=new --no-sandbox --disable-gpu --hide-scrollbars --window-size=1400,900 \
    --virtual-time-budget=3000 --screenshot="docs/view-urban-$at.png" "http://127.0.0.1:$port/" 2>/dev/null
  kill "$pid"; wait "$pid" 2>/dev/null || true
done
echo "docs/view-urban-38.png docs/view-urban-112.png"
