#!/usr/bin/env bash
# Seeds fuzz/corpus/<target>/ for cargo-fuzz from every .fsa file we have:
# examples/ (with pr2/), stdlib/ and tests/data/ (about 165 files, 180 KB a
# target). The corpus is derived, so it is not committed (fuzz/.gitignore).
set -euo pipefail
cd "$(dirname "$0")/.."
for target in parse_format check run_trial fmt_check; do
    dir="fuzz/corpus/$target"
    mkdir -p "$dir"
    find examples stdlib tests/data -name '*.fsa' -print0 |
        while IFS= read -r -d '' f; do
            # One flat folder: the path, with / as __, names each seed.
            cp "$f" "$dir/$(echo "$f" | sed 's|/|__|g')"
        done
done
echo "seeded $(ls fuzz/corpus/parse_format | wc -l) files into fuzz/corpus/{parse_format,check,run_trial,fmt_check}"
