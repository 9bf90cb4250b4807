#!/usr/bin/env bash
# Runs each Catch2 test binary given, then prints one closing line "tests: N passed, M failed"
# (test cases, all binaries together). Exit status is non-zero if any test failed.
set -uo pipefail
passed=0; failed=0; status=0
for t in "$@"; do
  echo "=== $t"
  t0=$SECONDS
  out=$("$t" 2>&1); rc=$?
  echo "$out" | tail -n 40
  echo "=== $t: $((SECONDS - t0)) s"
  line=$(echo "$out" | grep -E '^(All tests passed|test cases:)' | tail -n1)
  if [[ $line =~ All\ tests\ passed.*\ ([0-9]+)\ test\ case ]]; then
    passed=$((passed + BASH_REMATCH[1]))
  elif [[ $line =~ test\ cases:\ +([0-9]+)\ \|\ +([0-9]+)\ passed\ \|\ +([0-9]+)\ failed ]]; then
    passed=$((passed + BASH_REMATCH[2])); failed=$((failed + BASH_REMATCH[3]))
  elif [[ $line =~ test\ cases:\ +([0-9]+)\ \|\ +([0-9]+)\ failed ]]; then
    failed=$((failed + BASH_REMATCH[2]))
  else
    failed=$((failed + 1)); echo "$t: no Catch2 summary (crashed?)"
  fi
  [ $rc -eq 0 ] || status=1
done
echo "tests: $passed passed, $failed failed"
exit $status
