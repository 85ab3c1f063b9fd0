#!/bin/sh
# limits.sh FLEXID: resource limits (issue: hardening). A 1,000,000-row configurations file
# streams through `freq --configs` under a 256 MB address-space limit; a fit on about 10,000
# peaks completes; Ctrl-C stops a long search with a report. Ends with "N passed, N failed".
set -u
bin=${1:-build/flexid}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
passed=0; failed=0
check() { if [ "$1" -eq 0 ]; then passed=$((passed + 1)); echo "ok: $2"; else failed=$((failed + 1)); echo "FAILED: $2"; fi; }

awk 'BEGIN { print "config,theta1_deg,theta2_deg,theta3_deg"; srand(3);
             for (i = 1; i <= 1000000; i++) printf "c%d,%.3f,%.3f,%.3f\n", i, 360*rand()-180, 180*rand(), 360*rand()-180 }' > "$dir/big.csv"
( ulimit -v 262144; "$bin" freq --configs "$dir/big.csv" --format csv > "$dir/big.out" ); rc=$?
rows=$(wc -l < "$dir/big.out")
[ $rc -eq 0 ] && [ "$rows" -eq 7000001 ] && ! grep -qi nan "$dir/big.out"
check $? "1,000,000 configurations streamed in 256 MB (exit $rc, $rows lines)"

"$bin" simulate --configs 2600 --seed 9 --noise 0.005 --set k=0.8 --set m=0.35 --out "$dir/many.csv"; rc=$?
peaks=$(grep -vc '^#' "$dir/many.csv")
"$bin" fit "$dir/many.csv" --free k,m --quiet --params-out "$dir/p.csv" --residuals-out "$dir/r.csv"; rc2=$?
unpaired=$(awk -F, 'NR > 1 && $8 == "" { n++ } END { print n + 0 }' "$dir/r.csv")
[ $rc -eq 0 ] && [ $rc2 -eq 0 ] && [ "$unpaired" -eq 0 ] && [ "$peaks" -gt 10000 ]
check $? "fit on $((peaks - 1)) peaks completes (exit $rc2, $unpaired unpaired)"

# Ctrl-C during a long multi-start search: the best point so far is reported, exit 0.
"$bin" fit datasets/table3.csv --starts 100000 > "$dir/int.txt" 2> "$dir/int.err" &
pid=$!
sleep 1
kill -INT $pid
wait $pid; rc=$?
[ $rc -eq 0 ] && grep -q "^- interrupted" "$dir/int.txt" && grep -q "^after: RMS" "$dir/int.txt" && ! grep -qi nan "$dir/int.txt"
check $? "SIGINT stops a 100000-start fit and reports the best point (exit $rc)"

echo "$passed passed, $failed failed"
[ $failed -eq 0 ]
