#!/bin/sh
# A mistyped subcommand gets the nearest one suggested (exit 2); `finhil help` points to --help; a positional
# argument is never taken for a subcommand.
#   cli_typos_test.sh FINHIL
set -u
F=$1
fail=0
check() {  # check EXPECTED_RC EXPECTED_TEXT ARGS...
  rc_want=$1; text=$2; shift 2
  out=$("$F" "$@" 2>&1); rc=$?
  if [ "$rc" != "$rc_want" ]; then echo "FAIL: finhil $*: exit $rc, expected $rc_want"; fail=1; fi
  case "$out" in *"$text"*) ;; *) echo "FAIL: finhil $*: no '$text' in: $out"; fail=1 ;; esac
}
check 2 "did you mean 'finhil bench run'?" bench runn scenarios/paper.yaml
check 2 "did you mean 'finhil scenario check'?" scenario chek scenarios/paper.yaml
check 2 "did you mean 'finhil bench'?" benh run
check 2 "did you mean 'finhil --help'" help
check 2 "'finhil --help' lists them" frobnicate
check 2 "was not expected: --bogus-flag" report dif a b --bogus-flag   # dif may be a run directory: no guess
[ $fail = 0 ] && echo "ok: typo suggestions"
exit $fail
