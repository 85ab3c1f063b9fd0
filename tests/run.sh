#!/bin/sh
# run.sh TEST...: runs each cmocka test program, sums their counts, and ends with the line
# "N passed, N failed" (interface.md). Exit status 1 if any test failed or a program crashed.
passed=0
failed=0
for t in "$@"; do
    out=$("$t" 2>&1)
    rc=$?
    printf '%s\n' "$out"
    p=$(printf '%s\n' "$out" | sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' | tail -1)
    f=$(printf '%s\n' "$out" | sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' | tail -1)
    total=$(printf "%s\n" "$out" | sed -n "s/^\[==========\] \([0-9]*\) test(s) run\..*/\1/p" | tail -1)
    p=${p:-0}; f=${f:-0}
    if [ -z "$total" ] || [ $((p + f)) -ne "$total" ] || { [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; }; then
        echo "$t: did not finish (exit status $rc): counted as one failure"
        f=$((f + 1))
    fi
    passed=$((passed + p))
    failed=$((failed + f))
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
