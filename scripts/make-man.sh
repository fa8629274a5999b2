#!/bin/sh
# Generate the man pages of pucker from one source, the tool's own help text: pucker(1) from
# `pucker --help` and pucker-<command>(1) from `pucker <command> --help` (each command's option
# table writes that text), with the --help of any subcommands listed under "subcommands:".
#   sh scripts/make-man.sh ./pucker OUTDIR
# Writes OUTDIR/pucker.1 and OUTDIR/pucker-<command>.1; exits non-zero if any --help fails.
set -eu
if [ $# -ne 2 ]; then
    echo "usage: sh scripts/make-man.sh PUCKER_BINARY OUTDIR" >&2
    exit 2
fi
bin=$1
out=$2
mkdir -p "$out"
version=$("$bin" --version | sed 's/^pucker //')
tmp=$(mktemp)
trap 'rm -f "$tmp"' EXIT

# roff-escape text shown verbatim: backslashes, and a leading '.' or "'" (control characters)
escape() {
    sed -e 's/\\/\\e/g' -e "s/^\\([.']\\)/\\\\\\&\\1/"
}

# The indented "name  summary" lines of a section ("commands:" or "subcommands:") of help text.
section_names() {
    sed -n "/^$1:\$/,/^\$/p" | awk 'NR > 1 && NF > 1 { print $1 }'
}

# header NAME SUMMARY: .TH and the NAME section
header() {
    upper=$(printf '%s' "$1" | tr 'a-z' 'A-Z')
    printf '.TH "%s" "1" "" "pucker %s" "pucker manual"\n' "$upper" "$version"
    printf '.SH NAME\n%s \\- %s\n' "$(printf '%s' "$1" | sed 's/-/\\-/g')" \
        "$(printf '%s' "$2" | escape)"
}

# body FILE: the usage line as SYNOPSIS, the rest verbatim as DESCRIPTION
body() {
    printf '.SH SYNOPSIS\n.nf\n'
    sed -n '1s/^usage: //p' "$1" | escape
    printf '.fi\n.SH DESCRIPTION\n.nf\n'
    sed '1d' "$1" | sed '/./,$!d' | escape
    printf '.fi\n'
}

# -- pucker(1) --
"$bin" --help > "$tmp"
commands=$(section_names commands < "$tmp")
[ -n "$commands" ] || { echo "make-man.sh: no commands in '$bin --help'" >&2; exit 1; }
{
    header pucker "membranes with periodic arrays of dilational impurities"
    body "$tmp"
    printf '.SH SEE ALSO\n'
    sep=""
    for c in $commands; do
        printf '%s\\fBpucker\\-%s\\fR(1)' "$sep" "$c"
        sep=",
"
    done
    printf '\n'
} > "$out/pucker.1"

# -- pucker-<command>(1) --
for c in $commands; do
    summary=$("$bin" --help | awk -v c="$c" '$1 == c { $1 = ""; sub(/^ +/, ""); print; exit }')
    "$bin" "$c" --help > "$tmp"
    subs=$(section_names subcommands < "$tmp")
    {
        header "pucker-$c" "$summary"
        body "$tmp"
        for s in $subs; do
            printf '.SS "%s %s"\n.nf\n' "$c" "$s"
            "$bin" "$c" "$s" --help | escape
            printf '.fi\n'
        done
        printf '.SH SEE ALSO\n\\fBpucker\\fR(1)\n'
    } > "$out/pucker-$c.1"
done
