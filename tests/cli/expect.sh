#!/usr/bin/env bash
# expect.sh CODE PATTERN CMD...: runs CMD, passes when it exits with CODE and its output
# (stdout + stderr) matches the extended regular expression PATTERN.
set -u
want=$1; pattern=$2; shift 2
out=$("$@" 2>&1); rc=$?
echo "$out"
if [ "$rc" -ne "$want" ]; then echo "expect.sh: exit status $rc, expected $want"; exit 1; fi
if ! grep -Eq -- "$pattern" <<<"$out"; then echo "expect.sh: output does not match /$pattern/"; exit 1; fi
