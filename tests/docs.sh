#!/bin/sh
# docs.sh: the committed docs/cli.md is what docs/make-cli-doc.sh makes from docs/cli.md.in and
# the program's --help texts (the page never lags the program). Ends "N passed, N failed".
cd "$(dirname "$0")/.." || exit 1
bin=${FLEXID:-build/flexid}
tmp=$(mktemp)
trap 'rm -f "$tmp"' EXIT
if sh docs/make-cli-doc.sh "$bin" "$tmp" && cmp -s "$tmp" docs/cli.md; then
    echo "ok: docs/cli.md is current"
    echo "1 passed, 0 failed"
else
    echo "FAILED: docs/cli.md differs from what docs/make-cli-doc.sh makes (run it and commit):"
    diff docs/cli.md "$tmp" | head -20
    echo "0 passed, 1 failed"
    exit 1
fi
