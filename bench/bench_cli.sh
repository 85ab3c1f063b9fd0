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


# The same through the command line (start-up, printing and the picture included).
time_cmd() {
    s=$(date +%s%N); "$@" > /dev/null; e=$(date +%s%N)
    echo $(( (e - s) / 1000 ))
}
echo "flexid bode, 1000 points, CSV: $(time_cmd "$bin" bode --at 0,60,60 --input tau1 --output th1 --points 1000 --format csv) us"
echo "flexid map, 100 x 100, CSV: $(time_cmd "$bin" map --th2 0:180:100 --th3 -180:180:100 --format csv) us;" \
     "with a PNG: $(time_cmd "$bin" map --th2 0:180:100 --th3 -180:180:100 --format csv --plot "$dir/map.png") us"
