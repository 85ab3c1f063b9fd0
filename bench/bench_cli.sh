#!/bin/sh
# bench_cli.sh FLEXID BENCH_PAIR: whole-process figures against their goals (README,
# "Performance"), each from paired runs (bench_pair: the two commands in alternation, medians):
# start-up against /bin/true, `freq --configs` on 20,000 rows against the numpy peer
# (bench/peer_numpy.py, checked first to agree with flexid to 1e-9), a 10^6-cell map.
# The machine's load goes first: figures from a busy machine are slower than its best.
set -e
bin=${1:-build/flexid}
pair=${2:-build/bench_pair}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
echo "machine: $(nproc) cores; load average $(cut -d' ' -f1-3 /proc/loadavg) (1, 5, 15 min)"

set -- $("$pair" 41 -- "$bin" --version -- /bin/true)
awk -v a="$1" -v b="$3" -v r="$5" 'BEGIN {
    printf "start-up (flexid --version): median %.2f ms, /bin/true %.2f ms: %.2fx   goal <= 1.3x\n", a * 1e3, b * 1e3, r }'

awk 'BEGIN { srand(7); print "config,theta1_deg,theta2_deg,theta3_deg";
             for (i = 1; i <= 20000; i++) printf "c%d,%.4f,%.4f,%.4f\n", i, 360*rand()-180, 180*rand(), 360*rand()-180 }' > "$dir/configs.csv"
"$bin" freq --configs "$dir/configs.csv" --format csv > "$dir/flexid.csv"
py=
for p in /usr/bin/python3 python3; do
    if "$p" -c 'import numpy' 2>/dev/null; then py=$p; break; fi
done
if [ -n "$py" ]; then
    "$py" bench/peer_numpy.py "$dir/configs.csv" --check "$dir/flexid.csv"
    set -- $("$pair" 7 -- "$bin" freq --configs "$dir/configs.csv" --format csv -- "$py" bench/peer_numpy.py "$dir/configs.csv")
    awk -v a="$1" -v ac="$2" -v b="$3" -v r="$5" 'BEGIN {
        printf "freq --configs, 20000 rows, CSV, whole process: median %.1f ms wall (%.1f ms CPU), %.2f us per configuration   goal <= 2.5 us\n", a * 1e3, ac * 1e3, a / 20000 * 1e6
        printf "  numpy peer (batched, same arm and rows, same CSV): median %.1f ms, %.1f us per configuration: flexid %.1fx faster   goal >= 10x\n", b * 1e3, b / 20000 * 1e6, 1 / r }'
else
    echo "numpy peer skipped: no python3 with numpy (Debian: python3-numpy)"
fi
for t in 1 2; do
    set -- $("$pair" 3 -- "$bin" map --th2 0:180:1000 --th3 -180:180:1000 --format csv --threads $t -- /bin/true)
    awk -v a="$1" -v ac="$2" -v t=$t 'BEGIN {
        printf "map, 1000 x 1000 cells, CSV, --threads %d: median %.2f s wall (%.2f s CPU)%s\n", t, a, ac, t == 2 ? "   goal <= 1.5 s on 2 cores" : "" }'
done
set -- $("$pair" 5 -- "$bin" design --free k,kt,m,jtip --params-in fits/table3.params.csv --count 4 \
    --grid th2=-180:180:50,th3=-180:180:50 --lock 2,3 --family t -- /bin/true)
awk -v a="$1" -v ac="$2" 'BEGIN {
    printf "design, 4 of a 50 x 50 grid (k kt m jtip, joints 2 and 3 braked): median %.0f ms wall (%.0f ms CPU)   goal <= 2 s\n", a * 1e3, ac * 1e3 }'
set -- $("$pair" 3 -- "$bin" fit --campaign datasets/campaign-demo/manifest.csv --free k,kt,m,jtip,omega --quiet -- /bin/true)
awk -v a="$1" -v ac="$2" 'BEGIN {
    printf "default fit of the demo campaign (16 sweeps read, peaks estimated, 5 parameters): median %.2f s wall (%.2f s CPU)\n", a, ac }'
