#!/bin/sh
# run.sh BUILD SECONDS TARGET...: runs each libFuzzer target for SECONDS from its seed corpus
# and regressions (copied, so the repository's corpus is not rewritten), with its dictionary
# tests/fuzz/TARGET.dict when there is one; reports executions, fails on a finding (a crash, a
# sanitizer report, a finding of the target's own checks, an input slower than 10 s).
# A finding's input is kept as BUILD/crash-*; copy it to tests/fuzz/regressions/TARGET/.
set -u
build=$1; secs=$2; shift 2
status=0
for t in "$@"; do
    work="$build/corpus/$t"
    mkdir -p "$work"
    cp tests/fuzz/corpus/"$t"/* "$work"/ 2>/dev/null
    cp tests/fuzz/regressions/"$t"/* "$work"/ 2>/dev/null
    log="$build/fuzz_$t.log"
    dict=""
    [ -f tests/fuzz/"$t".dict ] && dict="-dict=tests/fuzz/$t.dict"   # words the target understands
    "$build/fuzz_$t" "$work" $dict -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -max_len=8192 \
        -close_fd_mask=3 -print_final_stats=1 -artifact_prefix="$build/crash-$t-" > "$log" 2>&1
    rc=$?
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    echo "fuzz $t: ${runs:-?} executions in ${secs} s, exit status $rc"
    if [ $rc -ne 0 ]; then
        status=1
        grep -E "ERROR|SUMMARY|crash-|timeout" "$log" | head -20
    fi
done
exit $status
