#!/usr/bin/env bash
# Issue 22: library code (src/) reports through the log callback of dlsd/log.hpp, never writes to
# a standard stream itself; takes its test seams as parameters, never from DLSD_TEST_*
# environment variables; and names no CLI flag in a message (the CLI translates field names,
# apps/cli/main.cpp with_flag_names).
set -uo pipefail
cd "$(dirname "$0")/../.."
bad=0
check() {  # check DESCRIPTION REGEX
  if grep -rnE "$2" src/; then
    echo "library_hygiene: FAIL: $1" >&2
    bad=1
  fi
}
check "writes to a standard stream (use dlsd::log_message)" 'std::(cerr|cout|clog)|[^nv]printf\(|[^a-z_]f?puts\('
check "reads a test hook from the environment (inject it)" 'getenv\("DLSD_TEST'
check "names a CLI flag in a string" '"([^"]* )?--[a-z][a-z-]*[^"]*"'
exit $bad
