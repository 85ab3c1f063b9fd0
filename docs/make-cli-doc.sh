#!/bin/sh
# make-cli-doc.sh [FLEXID] [OUT]: docs/cli.md from docs/cli.md.in, each "@HELP command@" line
# replaced by that command's --help text (run from the repository root after `make`), so the
# page says what the program says. tests/docs.sh checks that the committed page is current.
bin=${1:-build/flexid}
out=${2:-docs/cli.md}
tmp=$out.tmp$$
trap 'rm -f "$tmp"' EXIT
{
    echo "<!-- made by docs/make-cli-doc.sh from docs/cli.md.in: edit that, then run it -->"
    while IFS= read -r line; do
        case $line in
        @HELP*@)
            cmd=${line#@HELP }
            cmd=${cmd%@}
            echo "### flexid $cmd"
            echo
            echo '```'
            "$bin" "$cmd" --help || exit 1
            echo '```'
            ;;
        *) printf '%s\n' "$line" ;;
        esac
    done < docs/cli.md.in
} > "$tmp" && mv "$tmp" "$out"
