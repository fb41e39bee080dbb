#!/usr/bin/env bash
# Instructions per call of each algorithm (callgrind: stable on a noisy machine, unlike time).
# usage: [DATA=smooth|random|collision] benches/instructions.sh [robot] [algorithm...]
# DATA is the stream a momentum_observer step sees (the step-cost rows of benches/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
robot=${1:-panda}
shift || true
algs=${*:-fk rnea gravity crba momentum observer_terms coriolis_matrix aba jacobian momentum_observer}
data=${DATA:-smooth}
cargo build --release -q -p collisense-benches --example instructions
exe=target/release/examples/instructions
count() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$exe" "$1" "$2" "$robot" "$data" 2>&1 | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'; }
printf '%-18s %12s\n' "$robot" "instr/call"
for a in $algs; do
    lo=$(count "$a" 100); hi=$(count "$a" 1100)
    printf '%-18s %12d\n' "$a" $(( (hi - lo) / 1000 ))
done
