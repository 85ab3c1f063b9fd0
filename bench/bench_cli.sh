#!/bin/sh
# bench_cli.sh FLEXID: throughput of `flexid freq --configs` on a 20,000-row file.
set -e
bin=${1:-build/flexid}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
awk 'BEGIN { srand(7); print "config,theta1_deg,theta2_deg,theta3_deg";
             for (i = 1; i <= 20000; i++) printf "c%d,%.4f,%.4f,%.4f\n", i, 360*rand()-180, 180*rand(), 360*rand()-180 }' > "$dir/configs.csv"
start=$(date +%s.%N)
"$bin" freq --configs "$dir/configs.csv" --format csv > "$dir/out.csv"
end=$(date +%s.%N)
rows=$(($(wc -l < "$dir/out.csv") - 1))
awk -v s="$start" -v e="$end" -v r="$rows" 'BEGIN {
    t = e - s; printf "flexid freq --configs, 20000 configurations (%d output rows): %.3f s, %.0f configurations/s, %.1f us each\n", r, t, 20000 / t, t / 20000 * 1e6 }'

