#!/bin/sh
# One tool's command line: --help prints its options and exits 0; an unknown flag and a
# malformed number are refused with exit status 2 (usage) and a message naming them, and the
# tool does nothing else (no output files, no run).
# Usage: flags_test.sh TOOL NUMERIC_OPTION [ARGS THE TOOL REQUIRES...]
set -u
tool=$1
numeric=$2
shift 2
name=$(basename "$tool")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() {
  echo "FAIL $name: $1"
  echo "--- stdout"; cat "$tmp/out"
  echo "--- stderr"; cat "$tmp/err"
  exit 1
}

"$tool" --help >"$tmp/out" 2>"$tmp/err" </dev/null
rc=$?
[ "$rc" -eq 0 ] || fail "--help exited $rc"
grep -q -- "--help" "$tmp/out" || fail "--help does not list its options"
grep -q -- "$numeric" "$tmp/out" || fail "--help does not document $numeric"

timeout 20 "$tool" "$@" --no-such-flag >"$tmp/out" 2>"$tmp/err" </dev/null
rc=$?
[ "$rc" -ne 124 ] || fail "an unknown flag did not stop the tool (timed out)"
[ "$rc" -eq 2 ] || fail "an unknown flag exited $rc, not 2 (usage)"
grep -q -- "--no-such-flag" "$tmp/err" || fail "the unknown flag is not named on stderr"

timeout 20 "$tool" "$@" "$numeric" not-a-number >"$tmp/out" 2>"$tmp/err" </dev/null
rc=$?
[ "$rc" -ne 124 ] || fail "$numeric not-a-number did not stop the tool (timed out)"
[ "$rc" -eq 2 ] || fail "$numeric not-a-number exited $rc, not 2 (usage)"
grep -q -- "$numeric" "$tmp/err" || fail "the malformed option $numeric is not named on stderr"
grep -q -- "not-a-number" "$tmp/err" || fail "the malformed value is not quoted on stderr"
echo "ok $name: --help, unknown flag, $numeric not-a-number"
