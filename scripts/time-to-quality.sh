#!/usr/bin/env bash
# Time to quality (issue 12, item 4): for each seed, the wall time of
# `fsac evolve examples/explore.fsa --target 93%` on 2 threads until the
# run's answer re-tests at or above the target on 5,000 held-out worlds, the
# generation it stopped at and that figure; then two `fsac eval`s of the
# written automaton: seed 1 (the re-test's own worlds: must print the same
# rate, or the script fails) and seed 2 (an independent check, see below).
# Prints a markdown table, the median wall time and the machine load.
#
# One command: scripts/time-to-quality.sh
# Environment: SEEDS (default "1 2 3 4 5"), THREADS (2), TARGET (93%),
# RETEST_EVERY (5), TRIALS (5000), CHECK_SEED (2), GENERATIONS (the budget;
# default: the spec's 300), EVOLVE_ARGS (more `fsac evolve` options, split on
# spaces, e.g. "--set islands=2"), FSAC (a built binary;
# default: cargo build --release, then target/release/fsac).
#
# Why seed-2 worlds are fresh: the search draws its worlds from streams
# tagged TRIAL and VALIDATE (src/evolve/search.rs `tag`), never TEST; the
# re-tests that decide when to stop use TEST streams of seed 1. Stopping at
# the first re-test that passes selects on those worlds a little, so the
# independent figure uses TEST streams of seed 2, which neither the search
# nor the stopping rule ever saw.
set -euo pipefail
cd "$(dirname "$0")/.."

seeds=${SEEDS:-1 2 3 4 5}
threads=${THREADS:-2}
target=${TARGET:-93%}
every=${RETEST_EVERY:-5}
trials=${TRIALS:-5000}
check_seed=${CHECK_SEED:-2}
if [ -z "${FSAC:-}" ]; then
    cargo build --release --quiet --bin fsac
    FSAC=$PWD/target/release/fsac
fi

# A copy of examples/, so the evolved files `use` the skills beside them and
# the shipped examples stay untouched.
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r examples/. "$work/"

load_before=$(uptime)
rows=()
walls=()
cpus=()
for seed in $seeds; do
    out="$work/ttq-$seed.fsa"
    log="$work/ttq-$seed.log"
    start=$(date +%s.%N)
    status=0
    # CPU time too (user + system, all threads): less sensitive to other load than wall time.
    timing=()
    if [ -x /usr/bin/time ]; then timing=(/usr/bin/time -f "%U %S" -o "$work/cpu-$seed"); fi
    ${timing[@]+"${timing[@]}"} "$FSAC" evolve "$work/explore.fsa" -q --seed "$seed" --threads "$threads" \
        --target "$target" --retest-every "$every" --retest-trials "$trials" \
        ${GENERATIONS:+--generations "$GENERATIONS"} ${EVOLVE_ARGS:-} -o "$out" 2>"$log" || status=$?
    end=$(date +%s.%N)
    wall=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')
    cpu=n/a
    if [ -s "$work/cpu-$seed" ]; then cpu=$(awk 'END { printf "%.1f", $1 + $2 }' "$work/cpu-$seed"); fi
    line=$(grep -E '^target .* (reached at|not reached by) generation' "$log" || true)
    if [ -z "$line" ] || [ "$status" -gt 1 ]; then
        cat "$log" >&2
        echo "seed $seed: fsac evolve failed (status $status)" >&2
        exit 2
    fi
    generation=$(sed -E 's/.*generation ([0-9]+).*/\1/' <<<"$line")
    retest=$(sed -E 's/.* ([0-9.]+%) on [0-9,]+ held-out worlds.*/\1/' <<<"$line")
    # The generations alone (`N trials in S s`): the rest is start-up, re-tests and writes.
    search=$(sed -nE 's/^[0-9]+ trials in ([0-9.]+) s$/\1/p' "$log")
    if [ "$status" -eq 0 ]; then reached=yes; else reached="no (budget)"; fi
    same=$("$FSAC" eval "$out" --trials "$trials" --threads "$threads" | sed -nE 's/^success rate +([0-9.]+%).*/\1/p')
    if [ "$same" != "$retest" ]; then
        echo "seed $seed: evolve re-tested $retest but fsac eval (seed 1) says $same" >&2
        exit 2
    fi
    fresh=$("$FSAC" eval "$out" --trials "$trials" --threads "$threads" --seed "$check_seed" |
        sed -nE 's/^success rate +([0-9.]+%  \(95% interval [0-9.]+% to [0-9.]+%\)).*/\1/p')
    rows+=("| $seed | $wall | $search | $cpu | $generation | $retest | $fresh | $reached |")
    # A seed that never reached the target counts as slower than any that did.
    if [ "$status" -eq 0 ]; then walls+=("$wall"); cpus+=("$cpu"); else walls+=(1e9); cpus+=(1e9); fi
done
load_after=$(uptime)

echo "| seed | wall time (s) | of which generations (s) | CPU time (s) | generation | re-test (seed 1, $trials worlds) | fsac eval --seed $check_seed ($trials fresh worlds) | target $target reached |"
echo "|---|---|---|---|---|---|---|---|"
printf '%s\n' "${rows[@]}"
median() {
    printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 }
        END { m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
              if (m >= 1e9) print "not reached (half of the seeds or more never reached the target)"
              else if (m == "n/a") print m
              else printf "%.1f s\n", m }'
}
echo
echo "median wall time: $(median "${walls[@]}") ($(wc -w <<<"$seeds") seeds, --threads $threads, --retest-every $every; commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown))"
echo "median CPU time: $(median "${cpus[@]}")"
echo "load before: $load_before"
echo "load after:  $load_after"
