#!/bin/sh
# report.sh: the HTML reports of `fit`, `compare` and `design --report` through the real binary
# ($FLEXID), each checked by tests/html_check.py (well-formed, self-contained, pictures with a
# size); configuration ids and provenance that try to break out of the HTML stay text; the same
# run makes the same bytes; a report that cannot be written fails early and leaves nothing; the
# text report on stdout does not change with --report. The checker itself must refuse a set of
# broken pages (a checker that passes everything would prove nothing). Skipped with a message
# where python3 is absent. Ends with "N passed, N failed".
cd "$(dirname "$0")/.." || exit 1
flexid=${FLEXID:-build/flexid}
py=$(command -v python3 || true)
if [ -z "$py" ]; then echo "skipped: the report checks (no python3)"; echo "0 passed, 0 failed"; exit 0; fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passed=0; failed=0
check() { if [ "$1" -eq 0 ]; then passed=$((passed + 1)); echo "ok: $2"; else failed=$((failed + 1)); echo "FAILED: $2"; fi; }
valid() { "$py" tests/html_check.py "$1" > "$tmp/check.out" 2>&1; r=$?; [ $r -eq 0 ] || cat "$tmp/check.out"; return $r; }

# -- the reports of the three commands
"$flexid" fit fits/table3.fit --cv --report "$tmp/fit.html" > "$tmp/fit.txt" 2> "$tmp/err"
check $? "fit --cv --report exits 0"
valid "$tmp/fit.html"; check $? "fit report: well-formed and self-contained"
n=$(grep -c '<svg ' "$tmp/fit.html")
check $([ "$n" -eq 3 ]; echo $?) "fit report: 3 pictures (residuals, correlations, singular values), found $n"
for s in fitted parameters residuals minima cv identifiability; do
    grep -q "<section id=\"$s\">" "$tmp/fit.html"; check $? "fit report: section $s"
done
grep -q "fit fits/table3.fit --cv --report" "$tmp/fit.html"; check $? "fit report: the footer gives the command as typed"

"$flexid" fit fits/table3.fit --cv > "$tmp/plain.txt" 2> /dev/null
cmp -s "$tmp/plain.txt" "$tmp/fit.txt"; check $? "the text report is the same with --report"

cp "$tmp/fit.html" "$tmp/first.html"
"$flexid" fit fits/table3.fit --cv --report "$tmp/fit.html" > /dev/null 2>&1
cmp -s "$tmp/fit.html" "$tmp/first.html"; check $? "the same run makes the same report, byte for byte"

"$flexid" fit fits/table3.fit --evaluate --report "$tmp/eval.html" > /dev/null 2>&1
check $? "fit --evaluate --report exits 0"
valid "$tmp/eval.html"; check $? "evaluation report: well-formed"

"$flexid" compare datasets/table3.csv --model two:k,kt --model four:k,kt,m,jtip --bound jtip=0:0.1 --starts 4 \
    --report "$tmp/compare.html" > /dev/null 2>&1
check $? "compare --report exits 0"
valid "$tmp/compare.html"; check $? "compare report: well-formed and self-contained"

"$flexid" design --free k,kt,m,jtip --set jtip=0.02 --count 3 --grid th2=20:160:5,th3=-150:150:7 --lock 2,3 \
    --family t --against examples/configs.csv --report "$tmp/design.html" > /dev/null 2>&1
check $? "design --report exits 0"
valid "$tmp/design.html"; check $? "design report: well-formed, the map inlined"

# -- ids and provenance that try to break out: they stay text
cat > "$tmp/hostile.csv" << 'EOF'
# provenance with <b>markup</b> & a link <a href="http://example.org/">here</a> and </pre></body>
config,theta1_deg,theta2_deg,theta3_deg,family,freq,lock
"<script>alert(1)</script>",0,56.27,62.2,t,2.22,2 3
"<script>alert(1)</script>",0,56.27,62.2,t,13.6,2 3
"x"" onmouseover=""alert(2)",0,111.82,36.23,t,1.98,2 3
"x"" onmouseover=""alert(2)",0,111.82,36.23,t,15.4,2 3
javascript:alert(3),0,77.64,25.95,t,2.96,2 3
javascript:alert(3),0,77.64,25.95,t,14.3,2 3
&amp;#1;</td>,0,90,0,t,3.29,2 3
&amp;#1;</td>,0,90,0,t,14.4,2 3
EOF
"$flexid" fit "$tmp/hostile.csv" --free k,kt --starts 4 --report "$tmp/hostile.html" > /dev/null 2>&1
check $? "a fit of hostile ids exits 0"
valid "$tmp/hostile.html"; check $? "hostile ids: the report is still well-formed"
! grep -q '<script>alert' "$tmp/hostile.html" && grep -q '&lt;script&gt;alert(1)&lt;/script&gt;' "$tmp/hostile.html"
check $? "hostile ids: <script> is text"
! grep -q 'onmouseover="alert' "$tmp/hostile.html" && ! grep -q '<b>markup' "$tmp/hostile.html"
check $? "hostile ids and provenance: no attribute or markup of theirs"

# -- outputs whole or absent
"$flexid" fit fits/table3.fit --starts 2 --report "$tmp/nowhere/r.html" > /dev/null 2> "$tmp/err"
r=$?; check $([ $r -eq 2 ] && [ ! -e "$tmp/nowhere" ] && grep -q "nowhere/r.html" "$tmp/err"; echo $?) \
    "--report into a missing folder: exit 2 ($r) before the fit, naming it"
"$flexid" fit fits/table3.fit --starts 2 --report "$tmp/r.txt" > /dev/null 2>&1
r=$?; check $([ $r -eq 2 ] && [ ! -e "$tmp/r.txt" ]; echo $?) "--report without .html: exit 2 ($r)"
cp "$tmp/fit.html" "$tmp/kept.html"
printf 'config,theta1_deg,theta2_deg,theta3_deg,family,freq\nc1,0,0,0,t,-1\n' > "$tmp/bad.csv"
"$flexid" fit "$tmp/bad.csv" --report "$tmp/kept.html" > /dev/null 2>&1
r=$?; cmp -s "$tmp/fit.html" "$tmp/kept.html"
check $([ $? -eq 0 ] && [ $r -eq 2 ]; echo $?) "bad input: exit 2 ($r), an existing report kept as it was"
left=$(ls "$tmp" | grep -c 'tmp' || true)
check $([ "$left" -eq 0 ]; echo $?) "no temporary files left ($left)"

# -- the checker refuses broken pages (each must FAIL)
good='<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>t</title></head><body>'
end='</body></html>'
i=0
while IFS='|' read -r what body; do
    i=$((i + 1))
    printf '%s%s%s\n' "$good" "$body" "$end" > "$tmp/bad$i.html"
    "$py" tests/html_check.py "$tmp/bad$i.html" > /dev/null 2>&1
    check $([ $? -ne 0 ]; echo $?) "the checker refuses $what"
done << 'EOF'
an unclosed element|<div><p>text</p>
a wrongly nested element|<div><span></div></span>
an image from the web|<img src="http://example.org/x.png">
a protocol-relative image|<p style="background:url(//example.org/x.png)">x</p>
a link out of the page|<a href="https://example.org/">x</a>
a relative link|<a href="other.html">x</a>
a style sheet link|<link rel="stylesheet" href="x.css">
a script|<script>console.log(1)</script>
an event handler|<p onclick="x()">x</p>
an @import|<style>@import "x.css";</style>
a css url to a file|<style>p{background:url(x.png)}</style>
an svg without a size|<svg><rect/></svg>
an svg with an empty viewBox|<svg viewBox="0 0 0 100"><rect/></svg>
an svg image of a file|<svg viewBox="0 0 10 10"><image href="x.png"/></svg>
a duplicate id|<p id="a">x</p><p id="a">y</p>
a reference to a missing id|<svg viewBox="0 0 10 10"><g clip-path="url(#nope)"></g></svg>
a self-closed div|<div/>
EOF
printf '<html lang="en"><head><meta charset="utf-8"><title>t</title></head><body></body></html>\n' > "$tmp/nodoc.html"
"$py" tests/html_check.py "$tmp/nodoc.html" > /dev/null 2>&1
check $([ $? -ne 0 ]; echo $?) "the checker refuses a page without a doctype"
printf '%s<svg viewBox="0 0 10 10"><g clip-path="url(#c)"><clipPath id="c"><rect/></clipPath></g></svg><a href="#c">x</a>%s\n' \
    "$good" "$end" > "$tmp/fine.html"
"$py" tests/html_check.py "$tmp/fine.html" > /dev/null 2>&1
check $? "the checker accepts a small page with inline SVG and in-page references"

echo "$passed passed, $failed failed"
[ $failed -eq 0 ]
