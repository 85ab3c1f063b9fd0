#!/bin/sh
# Regenerates the README's pictures, the committed fit picture and report, and the report's
# screenshot (run from the repository root after `make`; the screenshot needs chromium, from
# `make deps-ci`). Each command is the one the README shows.
set -e
b=build/flexid
$b bode --at 0,60,60 --input tau1 --output th1,vy2,vy3 --plot docs/img/bode-tangential.png > /dev/null
$b simulate --sweep --at 0,60,60 --lock 2,3 --input tau1 --output elbow.at --zeta 0.02 --noise 0.03 --seed 8 --out docs/img/elbow-sweep.csv
$b bode --at 0,60,60 --lock 2,3 --input tau1 --output elbow.at --zeta 0.02 --measured docs/img/elbow-sweep.csv --plot docs/img/bode-measured.png > /dev/null
$b sweep --from 0,90,0 --to 0,15,150 --steps 61 --plot docs/img/sweep-table2.png > /dev/null
$b map --th2 0:180:100 --th3 -180:180:100 --plot docs/img/map-lowest.png > /dev/null
$b fit fits/table3.fit --plot fits/table3.png > /dev/null
$b fit fits/table3.fit --cv --profile --bootstrap 100 --report fits/table3.html > /dev/null
$b fit --campaign datasets/campaign-demo/manifest.csv --free k,kt,m,jtip,omega \
    --report datasets/campaign-demo/report.html > /dev/null
# the reports as they open in a browser (1100 pixels wide, shown at 0.7): Table 3 from the
# verdict down to the residuals; the campaign's section of test panels (cut out of the page)
shot() {   # shot PAGE.html PICTURE.png HEIGHT
    case $1 in /*) page=$1 ;; *) page=$PWD/$1 ;; esac
    profile=$(mktemp -d)
    HOME=$profile chromium --headless --no-sandbox --disable-gpu --no-first-run --disable-extensions \
        --host-resolver-rules="MAP * ~NOTFOUND" --user-data-dir="$profile" --hide-scrollbars --window-size=1100,$3 \
        --force-device-scale-factor=0.7 --screenshot="$2" "file://$page" > /dev/null 2>&1
    rm -rf "$profile"
}
if command -v chromium > /dev/null 2>&1; then
    shot fits/table3.html docs/img/report-table3.png 2900
    tests=$(mktemp -d)/tests.html
    python3 - datasets/campaign-demo/report.html "$tests" <<'PY'
import sys
page = open(sys.argv[1], encoding='utf-8').read()
start = page.index('<section id="tests"')
end = page.index('</section>', start) + len('</section>')
head = page[:page.index('<body')]
open(sys.argv[2], 'w', encoding='utf-8').write(head + '<body>' + page[start:end] + '</body></html>')
PY
    shot "$tests" docs/img/report-campaign.png 2200
    rm -rf "$(dirname "$tests")"
else
    echo "make-pictures.sh: no chromium, the report screenshots not remade" >&2
fi
