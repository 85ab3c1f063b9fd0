#!/bin/sh
# table.sh: the README's "Performance" table from the output of `make bench` on standard input
# (make bench | sh bench/table.sh): one row per figure that has a goal, the figure's own line
# split at its goal. Nothing is typed in by hand.
awk '
    /^model evaluation, reference arm/ { ctx = "model evaluation, reference arm: " ; next }
    /^fit, single start/ { fctx = "fit, single start, 4 parameters, 8 configurations, " }
    /goal/ {
        line = $0
        i = index(line, "   goal")
        what = substr(line, 1, i - 1); goal = substr(line, i + 3)
        sub(/^ +/, "", what)
        if (what ~ /^(frequencies|with mode shapes)/) what = ctx what
        if (what ~ /^numpy peer/) what = "freq --configs against the " what
        if (what ~ /^whole process \(flexid fit/) what = fctx what
        gsub(/  +/, " ", what)
        gsub(/\|/, "/", what)
        printf "| %s | %s |\n", what, goal
    }
    /^machine:/ { machine = $0 }
    END { if (machine != "") printf "\n%s\n", machine }
' | { echo "| figure (median) | goal |"; echo "|---|---|"; cat; }
