#!/usr/bin/env bash
# Replay throughput, end to end: `collisense replay` of a 300 s recording (300 001 joint states
# of the LWR-like 7-dof arm, the demo scenario with every effect, every monitor's channel in
# the file) through the momentum observer, reading and decoding included. Writes the
# recordings once (JSON and CDR joint states), then replays each three times.
#   benches/replay_throughput.sh [duration_s]
set -euo pipefail
cd "$(dirname "$0")/.."
duration="${1:-300}"
cargo build --release -q -p collisense-cli
bin=target/release/collisense
dir=target/replay-throughput
mkdir -p "$dir"
sed -e "s/^duration = .*/duration = $duration/" \
    -e "s#\"../robots/lwr4.urdf\"#\"$PWD/assets/robots/lwr4.urdf\"#" \
    assets/scenarios/demo.toml > "$dir/long.toml"
# The first monitor of the demo: the momentum observer on tau_J.
awk '/^\[\[monitor\]\]/{c++} c==1' assets/scenarios/demo.toml > "$dir/momentum_observer.toml"
for enc in json cdr; do
    f="$dir/long_$enc.mcap"
    if [ ! -s "$f" ] || [ "$dir/long.toml" -nt "$f" ]; then
        echo "recording $f ($duration s, --joint-states $enc)"
        "$bin" simulate --scenario "$dir/long.toml" --out "$f" --joint-states "$enc"
    fi
    ls -l "$f" | awk '{printf "%s: %.0f MB\n", $9, $5 / 1e6}'
    for _ in 1 2 3; do
        "$bin" replay "$f" --monitors "$dir/momentum_observer.toml" | sed -n 1p
    done
done
