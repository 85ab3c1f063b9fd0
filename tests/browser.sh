#!/bin/sh
# browser.sh: the HTML reports in a real browser, headless Chromium (Debian's `chromium`, from
# `make deps-ci`): no console message and no error, every picture drawn with a size above zero,
# no request made, and a screenshot. Skipped with a message where Chromium is absent, so that
# `make test` passes with `make deps` alone. Ends with "N passed, N failed".
#
# How: Chromium runs the page with --dump-dom, which prints the document once it has loaded. A
# copy of each report gets a small probe script at the top of <head> (the report has none of its
# own): it listens for errors (uncaught ones, and resources that fail to load, caught on the way
# down), wraps console.error, and on `load` writes into a <pre id="flexid-probe"> the rendered
# size of every <svg> (getBoundingClientRect), every resource the page requested (Resource
# Timing lists failed requests too) and the errors. --enable-logging=stderr prints each console
# message the page makes as a "CONSOLE" line, which catches what the probe cannot (messages of
# other scripts). Name resolution is disabled (--host-resolver-rules), so nothing could be
# fetched anyway; the probe says whether anything was asked for. A planted copy (an image from
# the web, a console.error, an uncaught exception) must be caught by every one of these, or the
# test fails: a probe that sees nothing proves nothing.
cd "$(dirname "$0")/.." || exit 1
flexid=${FLEXID:-build/flexid}
browser=""
for b in chromium chromium-browser google-chrome; do
    if command -v "$b" > /dev/null 2>&1; then browser=$b; break; fi
done
if [ -z "$browser" ]; then
    echo "skipped: the browser test (no chromium; Debian: apt-get install chromium, or make deps-ci)"
    echo "0 passed, 0 failed"
    exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passed=0; failed=0
check() { if [ "$1" -eq 0 ]; then passed=$((passed + 1)); echo "ok: $2"; else failed=$((failed + 1)); echo "FAILED: $2"; fi; }

# run PAGE OUT: the DOM after load into OUT.dom, the browser's log into OUT.log
run() {
    HOME=$tmp timeout 120 "$browser" --headless --no-sandbox --disable-gpu --no-first-run --no-default-browser-check \
        --disable-extensions --disable-background-networking --disable-component-update --disable-sync \
        --host-resolver-rules="MAP * ~NOTFOUND" --user-data-dir="$tmp/profile" --window-size=1200,900 \
        --enable-logging=stderr --v=0 --virtual-time-budget=5000 --dump-dom "file://$1" > "$2.dom" 2> "$2.log"
}

cat > "$tmp/probe.js" << 'EOF'
(function () {
  var errors = [], failed = [];
  window.addEventListener('error', function (e) {
    var t = e.target;
    if (t && t !== window && t.nodeType === 1) failed.push(String(t.currentSrc || t.src || t.href || t.tagName));
    else errors.push('uncaught ' + (e.message || e.type));
  }, true);
  var original = console.error;
  console.error = function () {
    errors.push('console.error ' + Array.prototype.join.call(arguments, ' '));
    return original.apply(console, arguments);
  };
  window.addEventListener('load', function () {
    var out = [];
    document.querySelectorAll('svg').forEach(function (s, i) {
      var r = s.getBoundingClientRect();
      out.push('svg ' + i + ' ' + r.width.toFixed(1) + ' ' + r.height.toFixed(1));
    });
    performance.getEntriesByType('resource').forEach(function (r) { out.push('request ' + r.name); });
    failed.forEach(function (f) { out.push('request-failed ' + f); });
    errors.forEach(function (e) { out.push('error ' + e); });
    var pre = document.createElement('pre');
    pre.id = 'flexid-probe';
    pre.textContent = '\nprobe\n' + out.join('\n') + '\nend\n';
    document.body.appendChild(pre);
  });
})();
EOF
# instrument REPORT COPY [PLANTED]: the report with the probe first in <head> (and planted trouble)
instrument() {
    { sed -n '1,/<meta charset/p' "$1"; echo "<script>"; cat "$tmp/probe.js"; echo "</script>"
      sed '1,/<meta charset/d' "$1" | if [ -n "$3" ]; then sed "s|</body>|$3</body>|"; else cat; fi; } > "$2"
}
# the probe's lines of a run
probe() { sed -n '/^probe$/,/^end$/p' "$1.dom" | sed '1d;$d'; }

"$flexid" fit fits/table3.fit --cv --report "$tmp/fit.html" > /dev/null 2>&1
check $? "the fit report is made"
"$flexid" design --free k,kt,m,jtip --set jtip=0.02 --count 4 --grid th2=20:160:8,th3=-150:150:11 --lock 2,3 --family t \
    --against examples/configs.csv --report "$tmp/design.html" > /dev/null 2>&1
check $? "the design report is made"

for r in fit design; do
    want=$(grep -c '<svg ' "$tmp/$r.html")
    instrument "$tmp/$r.html" "$tmp/$r-probe.html" ""
    run "$tmp/$r-probe.html" "$tmp/$r"
    check $? "$r report: Chromium ran ($browser)"
    probe "$tmp/$r" > "$tmp/$r.probe"
    n=$(grep -c '^svg ' "$tmp/$r.probe")
    check $([ "$n" -eq "$want" ] && [ "$n" -gt 0 ]; echo $?) "$r report: the probe saw all $want pictures ($n)"
    zero=$(awk '$1 == "svg" && !($3 > 0 && $4 > 0)' "$tmp/$r.probe" | wc -l)
    check $([ "$zero" -eq 0 ]; echo $?) "$r report: every picture has a size above zero ($zero without)"
    grep '^request' "$tmp/$r.probe"
    check $([ "$(grep -c '^request' "$tmp/$r.probe")" -eq 0 ]; echo $?) "$r report: no request made"
    grep '^error' "$tmp/$r.probe"
    check $([ "$(grep -c '^error' "$tmp/$r.probe")" -eq 0 ]; echo $?) "$r report: no error"
    grep 'CONSOLE' "$tmp/$r.log"
    check $([ "$(grep -c 'CONSOLE' "$tmp/$r.log")" -eq 0 ]; echo $?) "$r report: no console message"
done

# the negative control: each kind of trouble must be seen
instrument "$tmp/fit.html" "$tmp/planted.html" \
    '<img src="http://example.invalid/x.png"><script>console.error("planted error"); undefined_function();</script>'
run "$tmp/planted.html" "$tmp/planted"
probe "$tmp/planted" > "$tmp/planted.probe"
grep -q '^request.*example.invalid' "$tmp/planted.probe"; check $? "planted: the image from the web is seen as a request"
grep -q '^error console.error planted error' "$tmp/planted.probe"; check $? "planted: the console error is seen"
grep -q '^error uncaught' "$tmp/planted.probe"; check $? "planted: the uncaught exception is seen"
grep -q 'CONSOLE.*planted error' "$tmp/planted.log"; check $? "planted: the browser's log shows the console message"

# a screenshot of the report as it opens
HOME=$tmp timeout 120 "$browser" --headless --no-sandbox --disable-gpu --no-first-run --disable-extensions \
    --host-resolver-rules="MAP * ~NOTFOUND" --user-data-dir="$tmp/profile" --hide-scrollbars --window-size=1200,1600 \
    --screenshot="$tmp/shot.png" "file://$tmp/fit.html" > /dev/null 2>&1
check $? "a screenshot is taken"
size=$(wc -c < "$tmp/shot.png" 2> /dev/null || echo 0)
dims=$(od -An -tu1 -j16 -N8 "$tmp/shot.png" 2> /dev/null | awk '{ print $1*16777216 + $2*65536 + $3*256 + $4, $5*16777216 + $6*65536 + $7*256 + $8 }')
check $([ "$(head -c 8 "$tmp/shot.png" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ] && [ "$dims" = "1200 1600" ] \
    && [ "$size" -gt 50000 ]; echo $?) "the screenshot is a 1200 x 1600 PNG with content ($dims, $size bytes)"

echo "$passed passed, $failed failed"
[ $failed -eq 0 ]
