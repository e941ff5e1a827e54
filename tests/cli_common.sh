# Sourced by the shell tests of the command line (tests/*/*_cli_test.sh), which are run as
# `bash SCRIPT DEEPLSD SOURCE_DIR`: sets BIN and SRC, a temporary folder T removed on exit (made
# writable first, for the tests that lock folders), fail=0, and two helpers:
#   bad MESSAGE                      report a failure and remember it in fail
#   expect CODE NEEDLE -- command... the command exits CODE and prints NEEDLE
set -u
BIN=$1
SRC=$2
T=$(mktemp -d)
trap 'chmod -R u+w "$T" 2>/dev/null; rm -rf "$T"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }
expect() {
  local code=$1 needle=$2
  shift 3
  local out rc
  out=$("$@" 2>&1)
  rc=$?
  if [ "$rc" != "$code" ] || ! grep -qF -- "$needle" <<<"$out"; then
    bad "'$*' gave $rc (want $code and '$needle'), output: $out"
  else
    echo "ok: exit $rc: $needle"
  fi
}
