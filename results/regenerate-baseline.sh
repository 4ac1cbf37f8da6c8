#!/bin/sh
# Regenerates results/baseline/, the reference run of the nightly regression (results/README.md),
# with the release build, then checks it: a fresh run of the same sweep must compare to it
# exactly (`differences: 0`). Run from anywhere: `sh results/regenerate-baseline.sh`.
set -eu
cd "$(dirname "$0")/.."
cargo build --release --locked
fogcal=./target/release/fogcal
"$fogcal" run sweeps/nightly.toml --out results/baseline --force --quiet
# Only what compare, summary, plot and report read is committed.
rm -rf results/baseline/checkpoints results/baseline/runs.parquet
check="${TMPDIR:-/tmp}/fogcal-baseline-check"
"$fogcal" run sweeps/nightly.toml --out "$check" --force --quiet
"$fogcal" compare results/baseline "$check"
rm -rf "$check"
