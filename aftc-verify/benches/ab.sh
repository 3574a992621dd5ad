#!/usr/bin/env bash
# Side-by-side A/B of this tree against a baseline commit, both built in this run:
#
#   aftc-verify/benches/ab.sh [BASE]      # BASE defaults to af51c97
#
# The baseline is checked out in a git worktree under target/ab/base. Measured, the two
# builds interleaved round by round (ROUNDS, default 5) so that the load of a shared
# machine falls on both alike, medians reported:
#   - instructions per follower evaluation through the simulator (Callgrind, counting
#     only inside `simulate_with`: the difference of a 2-s and a 1-s reference run over
#     the 16,000 follower evaluations of the extra second);
#   - the 100-s reference run's integration (criterion group `reference_run`, rk4_1ms);
#   - `aftc simulate`, the whole process (trace, summary and figures included);
#   - `aftc campaign --runs CAMPAIGN_RUNS` (default 20) on one core: runs per second;
#   - `aftc verify` (the verifier differs between the commits: a ratio of its times says
#     nothing about this tree's changes);
# and this tree's simulator with the robots in SIMD lanes (`--lanes`, criterion method
# rk4_1ms_lanes) against the same baseline.
set -euo pipefail
BASE=${1:-af51c97}
ROUNDS=${ROUNDS:-5}
CAMPAIGN_RUNS=${CAMPAIGN_RUNS:-20}
ROOT=$(git rev-parse --show-toplevel)
WORK=$ROOT/target/ab
mkdir -p "$WORK"
if [ ! -e "$WORK/base/.git" ]; then
  git -C "$ROOT" worktree add --detach "$WORK/base" "$BASE" >/dev/null
fi
git -C "$WORK/base" checkout -q --detach "$BASE"

# The baseline is built as it was then, for the x86-64 baseline (an empty RUSTFLAGS
# replaces the x86-64-v3 flags of this tree's .cargo/config.toml, which it would inherit
# from under target/); this tree is built with its own configuration.
build() { # tree, then the environment to build it in
  local tree=$1
  shift
  echo "building $(git -C "$tree" rev-parse --short HEAD) in $tree" >&2
  (cd "$tree" && env "$@" cargo build -q --release --bin aftc &&
    env "$@" cargo bench -q -p aftc-verify --bench reference_run --no-run 2>/dev/null)
}
build "$WORK/base" RUSTFLAGS=
build "$ROOT"
A=$WORK/base/target/release/aftc
B=$ROOT/target/release/aftc
OUT=$WORK/out
mkdir -p "$OUT"

median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
seconds() { # wall and user seconds of a command (whatever its exit status)
  /usr/bin/time -f "%e %U" -o "$OUT/time" "$@" >/dev/null 2>&1 || true
  tail -1 "$OUT/time"
}
instructions() { # instructions inside simulate_with for a run of $2 seconds (flags: $3)
  valgrind --tool=callgrind --callgrind-out-file="$OUT/cg" --toggle-collect='*simulate_with*' \
    "$1" simulate ${3:-} --t-end "$2" --out "$OUT/cg-run" 2>&1 >/dev/null | awk '/Collected/ {print $4}'
}
integration() { # median seconds per 100-s run of the criterion group's method $2 (tree $1, env $3)
  (cd "$1" && env ${3:-} cargo bench -q -p aftc-verify --bench reference_run -- "$2" 2>&1) |
    awk -v m="$2" '$1 == m ":" {print $2}'
}

# A: the baseline; B: this tree; L: this tree with the robots in SIMD lanes (--lanes).
declare -A sim_wall sim_user camp verify integ
for name in A B L; do sim_wall[$name]=""; sim_user[$name]=""; camp[$name]=""; verify[$name]=""; integ[$name]=""; done
for round in $(seq "$ROUNDS"); do
  echo "round $round of $ROUNDS" >&2
  for name in A B L; do
    bin=$B flags=""
    [ "$name" = A ] && bin=$A
    [ "$name" = L ] && flags=--lanes
    read -r w u < <(seconds "$bin" simulate $flags --out "$OUT/sim-$name")
    sim_wall[$name]+="$w "; sim_user[$name]+="$u "
    read -r w _ < <(seconds env RAYON_NUM_THREADS=1 "$bin" campaign $flags --runs "$CAMPAIGN_RUNS" --seed 2023 --out "$OUT/camp-$name")
    camp[$name]+="$(echo "$CAMPAIGN_RUNS / $w" | bc -l) "
    if [ "$name" != L ]; then
      read -r w _ < <(seconds "$bin" verify)
      verify[$name]+="$w "
    fi
  done
done
for round in 1 2; do
  integ[A]+="$(integration "$WORK/base" rk4_1ms RUSTFLAGS=) "
  integ[B]+="$(integration "$ROOT" rk4_1ms) "
  integ[L]+="$(integration "$ROOT" rk4_1ms_lanes) "
done
per_follower() { echo "($(instructions "$1" 2 "${2:-}") - $(instructions "$1" 1 "${2:-}")) / 16000" | bc; }
ia=$(per_follower "$A")
ib=$(per_follower "$B")
il=$(per_follower "$B" --lanes)

row() { # name, unit, A values, B values
  local a b
  a=$(echo "$3" | tr ' ' '\n' | grep . | median)
  b=$(echo "$4" | tr ' ' '\n' | grep . | median)
  printf '| %s | %.4g %s | %.4g %s | %.3f |\n' "$1" "$a" "$2" "$b" "$2" "$(echo "$b / $a" | bc -l)"
}
echo
echo "| what | $BASE | $(git -C "$ROOT" rev-parse --short HEAD) | ratio |"
echo "| --- | --- | --- | --- |"
row "instructions per follower evaluation through the simulator" "" "$ia" "$ib"
row "the same, --lanes" "" "$ia" "$il"
row "integration of the 100-s reference run (criterion median)" "s" "${integ[A]}" "${integ[B]}"
row "the same, lanes" "s" "${integ[A]}" "${integ[L]}"
row "\`aftc simulate\`, whole process, wall" "s" "${sim_wall[A]}" "${sim_wall[B]}"
row "the same, --lanes" "s" "${sim_wall[A]}" "${sim_wall[L]}"
row "\`aftc simulate\`, whole process, CPU (user)" "s" "${sim_user[A]}" "${sim_user[B]}"
row "\`aftc campaign --runs $CAMPAIGN_RUNS\`, one core" "runs/s" "${camp[A]}" "${camp[B]}"
row "the same, --lanes" "runs/s" "${camp[A]}" "${camp[L]}"
row "\`aftc verify\`, wall" "s" "${verify[A]}" "${verify[B]}"
