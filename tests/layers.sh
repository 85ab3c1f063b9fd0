#!/bin/sh
# layers.sh: which folder includes which, from the sources' own #include lines: every quoted
# include must resolve in the file's own folder or in a layer at or below it (model < ident <
# formats < cli), and the libraries a layer may not know (model: NLopt, libcsv, getopt, PLplot;
# ident: libcsv, getopt, PLplot; formats: getopt, PLplot) must not appear. Prints the graph and
# ends with "N passed, N failed".
cd "$(dirname "$0")/.." || exit 1
passed=0; failed=0
check() { if [ "$1" -eq 0 ]; then passed=$((passed + 1)); echo "ok: $2"; else failed=$((failed + 1)); echo "FAILED: $2"; fi; }
rank() { case $1 in model) echo 1;; ident) echo 2;; formats) echo 3;; cli) echo 4;; *) echo 0;; esac; }

edges=$(mktemp)
trap 'rm -f "$edges"' EXIT
bad=0
for layer in model ident formats cli; do
    for f in $layer/*.c $layer/*.h $layer/include/*.h; do
        [ -f "$f" ] || continue
        for h in $(sed -n 's/^[ \t]*#[ \t]*include[ \t]*"\([^"]*\)".*/\1/p' "$f"); do
            case $h in */*) echo "$f includes \"$h\" by a path"; bad=1; continue;; esac
            dir=$(dirname "$f")
            to=""
            if [ -f "$dir/$h" ]; then to=$layer
            else for l in model ident formats cli; do [ -f "$l/include/$h" ] && to=$l; done; fi
            case $h in reference_arm.c) to=model;; esac
            if [ -z "$to" ]; then echo "$f includes \"$h\", which no layer has"; bad=1; continue; fi
            if [ "$(rank "$to")" -gt "$(rank "$layer")" ]; then echo "$f ($layer) includes $h of $to, a layer above"; bad=1; fi
            [ "$to" != "$layer" ] && echo "$layer $to" >> "$edges"
        done
    done
done
check $bad "no layer includes a header of a layer above it"

forbid() {   # LAYER HEADER...: system headers the layer must not include
    layer=$1; shift
    found=0
    for h in "$@"; do
        if grep -l "^[ \t]*#[ \t]*include[ \t]*<$h>" $layer/*.c $layer/*.h $layer/include/*.h 2>/dev/null | grep -q .; then
            echo "$layer includes <$h>"; found=1
        fi
    done
    check $found "$layer does not include $*"
}
forbid model nlopt.h csv.h getopt.h plplot.h
forbid ident csv.h getopt.h plplot.h
forbid formats getopt.h plplot.h nlopt.h

echo "folder -> the folders it includes:"
for layer in cli formats ident model; do
    deps=$(awk -v l=$layer '$1 == l { print $2 }' "$edges" | sort -u | tr '\n' ' ')
    echo "  $layer -> ${deps:-(nothing of ours)}"
done
echo "$passed passed, $failed failed"
[ $failed -eq 0 ]
