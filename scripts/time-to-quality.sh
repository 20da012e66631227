#!/usr/bin/env bash
# Time to quality (issues 12 and 25): for each seed, `fsac evolve SPEC` as a
# user runs it (the spec's own settings: its portfolio `runs` and its
# `target`, which stops at the first run whose answer re-tests at the target
# on 5,000 held-out worlds), its wall and CPU time, the generation it
# stopped at and its re-test; then `fsac eval` of the written automaton on
# 5,000 worlds that neither the search nor its stopping rule saw (eval's
# default worlds: the search trains on TRIAL streams, picks on VALIDATE
# ones and stops on RETEST ones, src/evolve/search.rs `tag`). A seed counts
# as reaching the quality when that fresh figure is at least QUALITY.
# Prints a markdown table, P(fresh >= QUALITY), the median wall time to it,
# and the machine load.
#
# One command: scripts/time-to-quality.sh
# Environment: SPEC (default examples/explore.fsa), SEEDS (default
# "31 32 33 34 35 36 37 38 39 40": seeds no tuning used), QUALITY (93),
# THREADS (2), TRIALS (5000), EVOLVE_ARGS (more `fsac evolve` options, split
# on spaces, e.g. "--set runs=1 --target 93%"), FSAC (a built binary;
# default: cargo build --release, then target/release/fsac).
set -euo pipefail
cd "$(dirname "$0")/.."

spec=${SPEC:-examples/explore.fsa}
seeds=${SEEDS:-31 32 33 34 35 36 37 38 39 40}
quality=${QUALITY:-93}
threads=${THREADS:-2}
trials=${TRIALS:-5000}
if [ -z "${FSAC:-}" ]; then
    cargo build --release --quiet --bin fsac
    FSAC=$PWD/target/release/fsac
fi

# A copy of the spec's folder, so the evolved files `use` the skills beside
# them and the shipped examples stay untouched.
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$(dirname "$spec")"/. "$work/"
name=$(basename "$spec")

load_before=$(uptime)
rows=()
walls=()
good=0
for seed in $seeds; do
    out="$work/ttq-$seed.fsa"
    log="$work/ttq-$seed.log"
    start=$(date +%s.%N)
    status=0
    # CPU time too (user + system, all threads): less sensitive to other load than wall time.
    timing=()
    if [ -x /usr/bin/time ]; then timing=(/usr/bin/time -f "%U %S" -o "$work/cpu-$seed"); fi
    ${timing[@]+"${timing[@]}"} "$FSAC" evolve "$work/$name" -q --seed "$seed" --threads "$threads" \
        ${EVOLVE_ARGS:-} -o "$out" 2>"$log" || status=$?
    end=$(date +%s.%N)
    wall=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')
    cpu=n/a
    if [ -s "$work/cpu-$seed" ]; then cpu=$(awk 'END { printf "%.1f", $1 + $2 }' "$work/cpu-$seed"); fi
    if [ "$status" -gt 1 ] || [ ! -s "$out" ]; then
        cat "$log" >&2
        echo "seed $seed: fsac evolve failed (status $status)" >&2
        exit 2
    fi
    line=$(grep -E '^target .* (reached at|not reached by) generation' "$log" || true)
    stopped=$(sed -nE 's/^(finished|stopped at) generation ([0-9]+):.*/\2/p' "$log")
    retest=n/a
    if [ -n "$line" ]; then retest=$(sed -E 's/.* ([0-9.]+%) on [0-9,]+ held-out worlds.*/\1/' <<<"$line"); fi
    run=$(sed -nE 's/^the answer is run ([0-9]+) of ([0-9]+).*/\1 of \2/p' "$log")
    fresh=$("$FSAC" eval "$out" --trials "$trials" --threads "$threads" |
        sed -nE 's/^success rate +([0-9.]+%  \(95% interval [0-9.]+% to [0-9.]+%\)).*/\1/p')
    rate=$(sed -E 's/^([0-9.]+)%.*/\1/' <<<"$fresh")
    ok=$(awk -v r="$rate" -v q="$quality" 'BEGIN { print (r >= q) ? "yes" : "no" }')
    rows+=("| $seed | $wall | $cpu | ${stopped:-?} | ${run:-0 of 1} | $retest | $fresh | $ok |")
    echo "${rows[-1]}" >&2
    # A seed whose answer is short of the quality counts as slower than any that reached it.
    if [ "$ok" = yes ]; then walls+=("$wall"); good=$((good + 1)); else walls+=(1e9); fi
done
load_after=$(uptime)

echo "| seed | wall time (s) | CPU time (s) | generation | answer's run | re-test | fsac eval ($trials fresh worlds) | ≥ $quality% |"
echo "|---|---|---|---|---|---|---|---|"
printf '%s\n' "${rows[@]}"
median() {
    printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 }
        END { m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
              if (m >= 1e9) print "not reached (half of the seeds or more fell short)"
              else printf "%.1f s\n", m }'
}
echo
echo "P(fresh >= $quality%): $good of $(wc -w <<<"$seeds") seeds ($spec, --threads $threads${EVOLVE_ARGS:+, $EVOLVE_ARGS}; commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown))"
echo "median wall time to $quality%: $(median "${walls[@]}")"
echo "load before: $load_before"
echo "load after:  $load_after"
