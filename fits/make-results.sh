#!/bin/sh
# Regenerates the committed results of fits/ (run from the repository root after `make`): each
# specification's report, parameters and residuals, with the command the README shows. The
# pictures and HTML reports: docs/img/make-pictures.sh.
set -e
for f in table3 synthetic; do
    build/flexid fit fits/$f.fit --cv --params-out fits/$f.params.csv --residuals-out fits/$f.residuals.csv \
        --configs-out fits/$f.configs.csv --arm-out fits/$f.arm > fits/$f.report.txt
done
