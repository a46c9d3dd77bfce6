#!/usr/bin/env bash
# Runs both fuzz targets one after the other on one core, each for $1 seconds (default 600),
# on the stable toolchain (cargo-fuzz with --sanitizer none needs no nightly flags).
# Corpora grow in fuzz/corpus/<target>; crashes land in fuzz/artifacts/<target>; logs in fuzz/logs.
set -euo pipefail
cd "$(dirname "$0")"
secs="${1:-600}"
mkdir -p corpus/trj_parse corpus/robot_model logs
# The seed program's own output files are part of the trajectory seed corpus (truncated to -max_len).
cp ../tests/data/seed/full_path4_100.trj corpus/trj_parse/seed_full_path4_100
cp ../tests/data/seed/full_path4_1000.trj corpus/trj_parse/seed_full_path4_1000
for target in trj_parse robot_model; do
    cargo fuzz run --sanitizer none -O "$target" "corpus/$target" "seeds/$target" -- \
        -jobs=1 -workers=1 -max_len=8192 -max_total_time="$secs" -print_final_stats=1 \
        2>&1 | tee "logs/$target.log"
done
