#!/bin/sh
# run.sh TEST... [-- SCRIPT...]: runs each cmocka test program and each shell test script, sums
# their counts, and ends with the line "N passed, N failed" (docs/cli.md). A script prints its
# own "N passed, N failed" as its last such line. Exit status 1 if any test failed or a program
# crashed.
passed=0
failed=0
scripts=0
for t in "$@"; do
    if [ "$t" = "--" ]; then scripts=1; continue; fi
    if [ $scripts -eq 1 ]; then out=$(sh "$t" 2>&1); else out=$("$t" 2>&1); fi
    rc=$?
    printf '%s\n' "$out"
    if [ $scripts -eq 1 ]; then
        line=$(printf '%s\n' "$out" | grep -E '^[0-9]+ passed, [0-9]+ failed' | tail -1)
        p=$(printf '%s\n' "$line" | sed -n 's/^\([0-9]*\) passed.*/\1/p')
        f=$(printf '%s\n' "$line" | sed -n 's/.* \([0-9]*\) failed.*/\1/p')
        if [ -z "$line" ] || { [ "$rc" -ne 0 ] && [ "${f:-0}" -eq 0 ]; }; then
            echo "$t: did not finish (exit status $rc): counted as one failure"
            p=${p:-0}; f=$((${f:-0} + 1))
        fi
    else
        p=$(printf '%s\n' "$out" | sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' | tail -1)
        f=$(printf '%s\n' "$out" | sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' | tail -1)
        total=$(printf "%s\n" "$out" | sed -n "s/^\[==========\] \([0-9]*\) test(s) run\..*/\1/p" | tail -1)
        p=${p:-0}; f=${f:-0}
        if [ -z "$total" ] || [ $((p + f)) -ne "$total" ] || { [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; }; then
            echo "$t: did not finish (exit status $rc): counted as one failure"
            f=$((f + 1))
        fi
    fi
    passed=$((passed + p))
    failed=$((failed + f))
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
