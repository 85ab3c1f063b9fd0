#!/bin/sh
# python.sh: the Python module's test (tests/test_python.py) with Debian's python3 and numpy,
# on the shared library of this build; skipped with a message where numpy is absent, or in a
# sanitizer build (an instrumented library cannot be loaded into an uninstrumented python).
cd "$(dirname "$0")/.." || exit 1
build=${BUILD:-build}
py=""
for p in /usr/bin/python3 python3; do
    if command -v "$p" > /dev/null 2>&1 && "$p" -c 'import numpy' 2> /dev/null; then py=$p; break; fi
done
case "${CFLAGS:-}" in *-fsanitize*) echo "skipped: the Python test (a sanitizer build)"; echo "0 passed, 0 failed"; exit 0;; esac
if [ -z "$py" ]; then echo "skipped: the Python test (no python3 with numpy; Debian: python3-numpy)"; echo "0 passed, 0 failed"; exit 0; fi
FLEXID_LIB="$PWD/$build/libflexid.so.0" FLEXID="$build/flexid" "$py" tests/test_python.py
