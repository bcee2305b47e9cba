#!/usr/bin/env bash
# Regenerates docs/schema/: the JSON Schema of every job kind and of a model file, from the
# types the coordinator reads them into (`coordinator --schema KIND`). A test
# (coordinator/tests/cli.rs) fails when the shipped files differ from the generated ones.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p lvcal-coordinator
for kind in cantilever calibrate simulate land2015 synthesize diagnose import subject model; do
    target/release/coordinator --schema "$kind" > "docs/schema/$kind.schema.json"
done
echo "wrote docs/schema/ ($(ls docs/schema | wc -l) files)"
