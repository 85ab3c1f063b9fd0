#!/bin/sh
# install.sh: `make install` into a staging directory (DESTDIR), then what a user of the
# installed library does: build examples/controller.c against the staged pkg-config file, run
# it and compare its frequencies with `flexid freq`; link it statically too; look at what the
# shared library exports (the public API alone), at its soname and at what the program loads at
# start-up; `make uninstall` removes every file. Uses $BUILD, $CC and $CFLAGS of the make that
# runs it. Ends "N passed, N failed".
set -u
cd "$(dirname "$0")/.." || exit 1
build=${BUILD:-build}
cc=${CC:-cc}
make=${MAKE:-make}
stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
passed=0; failed=0
check() { if [ "$1" -eq 0 ]; then passed=$((passed + 1)); echo "ok: $2"; else failed=$((failed + 1)); echo "FAILED: $2"; fi; }

$make -s install BUILD="$build" CFLAGS="${CFLAGS:--O2 -g}" DESTDIR="$stage" PREFIX=/usr/local > "$stage.log" 2>&1
rc=$?
check $rc "make install DESTDIR=... PREFIX=/usr/local (exit $rc)"
[ $rc -eq 0 ] || cat "$stage.log"
rm -f "$stage.log"
root=$stage/usr/local
version=$(sed -n 's/^#define FLEX_VERSION "\(.*\)"/\1/p' model/include/flex.h)
missing=""
for f in bin/flexid lib/libflexid.so.$version lib/libflexid.so.0 lib/libflexid.so lib/libflexid.a \
         include/flexid/flex.h include/flexid/ident.h include/flexid/fio.h lib/pkgconfig/flexid.pc \
         share/man/man1/flexid.1 share/man/man3/libflexid.3 lib/python3/dist-packages/flexid.py; do
    [ -e "$root/$f" ] || missing="$missing $f"
done
[ -z "$missing" ]
check $? "installed: program, shared and static library, headers, pkg-config file, man pages, Python module${missing:+ (missing:$missing)}"

soname=$(readelf -d "$root/lib/libflexid.so.$version" | sed -n 's/.*SONAME.*\[\(.*\)\].*/\1/p')
[ "$soname" = "libflexid.so.0" ]
check $? "soname libflexid.so.0 (found: $soname)"
others=$(nm -D --defined-only "$root/lib/libflexid.so.$version" | awk '{ print $3 }' | grep -v '^\(flex\|ident\|fio\)_' | head -3)
[ -z "$others" ]
check $? "the shared library exports the public API alone${others:+ (also: $others)}"

export PKG_CONFIG_SYSROOT_DIR="$stage" PKG_CONFIG_LIBDIR="$root/lib/pkgconfig"
flags=$(pkg-config --cflags --libs flexid 2>&1)
check $? "pkg-config --cflags --libs flexid: $flags"
$cc ${CFLAGS:-} examples/controller.c $flags -o "$stage/controller" 2> "$stage/cc.err"
rc=$?
check $rc "examples/controller.c builds against the staged install"
[ $rc -eq 0 ] || cat "$stage/cc.err"
printf '0 60 60\n0 90 0\n10 45 90\n-20 30 120\n' > "$stage/angles"
LD_LIBRARY_PATH="$root/lib" "$stage/controller" < "$stage/angles" > "$stage/controller.out"
rc=$?
# the same frequencies from the program: flexible ones, in Hz, with families
printf 'config,theta1_deg,theta2_deg,theta3_deg\na,0,60,60\nb,0,90,0\nc,10,45,90\nd,-20,30,120\n' > "$stage/configs.csv"
"$root/bin/flexid" freq --configs "$stage/configs.csv" --unit hz --format csv |
    awk -F, 'NR > 1 && $7 > 0 { line[$1] = line[$1] " " $7 $6 }
             END { print "0 60 60:" line["a"]; print "0 90 0:" line["b"]; print "10 45 90:" line["c"]; print "-20 30 120:" line["d"] }' \
    > "$stage/flexid.out"
[ $rc -eq 0 ] && cmp -s "$stage/controller.out" "$stage/flexid.out"
check $? "the controller's frequencies are flexid freq's (exit $rc)"
[ $rc -eq 0 ] || { cat "$stage/controller.out"; cat "$stage/flexid.out"; }

static=$(pkg-config --static --libs flexid | sed 's/-lflexid/-l:libflexid.a/')
$cc ${CFLAGS:-} examples/controller.c $(pkg-config --cflags flexid) $static -o "$stage/controller-static" 2> "$stage/cc.err"
rc=$?
[ $rc -eq 0 ] && ! readelf -d "$stage/controller-static" | grep -q 'libflexid' &&
    "$stage/controller-static" < "$stage/angles" | cmp -s - "$stage/flexid.out"
check $? "linked statically (pkg-config --static) it gives the same frequencies"
[ $rc -eq 0 ] || cat "$stage/cc.err"

# what the program loads at start-up (its lean start-up, flexid(1) PERFORMANCE): no PLplot (it
# is opened on the first picture), no Fortran runtime, no GSL or libcsv shared library (LAPACK
# too is linked in with LAPACK=static, the default; LAPACK=pkg-config links the system's)
needed=$(readelf -d "$root/bin/flexid" | sed -n 's/.*NEEDED.*\[\(.*\)\].*/\1/p' | tr '\n' ' ')
heavy=$(echo "$needed" | tr ' ' '\n' | grep -E 'plplot|gfortran|quadmath|gsl|csv' | tr '\n' ' ')
[ -n "$needed" ] && [ -z "$heavy" ]
check $? "the installed program loads only ${needed:-nothing?} at start-up${heavy:+ (also: $heavy)}"

$make -s uninstall BUILD="$build" DESTDIR="$stage" PREFIX=/usr/local > /dev/null 2>&1
left=$(find "$stage/usr" -type f 2>/dev/null | head -3)
[ -z "$left" ]
check $? "make uninstall removes every installed file${left:+ (left: $left)}"
echo "$passed passed, $failed failed"
[ $failed -eq 0 ]
