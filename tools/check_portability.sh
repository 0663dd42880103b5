#!/usr/bin/env bash
# Runs the learning tests (ctest label `learning`: tests that train a learner
# and check what it learned against a tolerance) under several OpenBLAS and
# ATen kernel paths, each for several train seeds, and prints a pass/fail
# table. Other BLAS kernels sum in another order, so training follows another
# trajectory; the tolerances are set from the spread over these rows.
#
#   tools/check_portability.sh [--build DIR] [--seeds N] [--jobs J]
#                              [--rows "ROW ..."]
#
# A row is CORETYPE[/aten=CAPABILITY]: OPENBLAS_CORETYPE=CORETYPE (or
# `native`, OpenBLAS's own choice for this CPU) and, if given,
# ATEN_CPU_CAPABILITY=CAPABILITY (default, avx2, avx512), libtorch's own
# vectorised kernels. A row this CPU cannot execute (its kernels need
# instructions the CPU lacks) or this OpenBLAS does not know is skipped with
# the reason. Seeds are the train-seed offsets 0 .. N-1 (DSF_TEST_SEED_OFFSET,
# agents/test_util.h). Exits non-zero if any test failed in any row.
#
# The default rows: OpenBLAS's AVX2 (Haswell; Zen loads the same kernels),
# AVX-512 (SkylakeX), AVX (Sandybridge) and SSE4.2 (Nehalem) kernels, and
# ATen's default (pre-AVX) kernels. Needs a configured and built tree (tools/setup.sh);
# a row takes about 3 minutes of one idle core per seed.
set -u -o pipefail

build_dir=build
seeds=1
jobs=1
rows="Haswell Zen SkylakeX Sandybridge Nehalem Haswell/aten=default"
while (($#)); do
  case "$1" in
    --build) build_dir="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --rows) rows="$2"; shift 2 ;;
    -h | --help) sed -n '2,23p' "$0"; exit 0 ;;
    *) echo "check_portability: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

if ! count=$(ctest --test-dir "$build_dir" -N -L learning 2>/dev/null |
             sed -n 's/^Total Tests: //p') || [ -z "$count" ] || [ "$count" -eq 0 ]; then
  echo "check_portability: no tests labelled 'learning' in $build_dir" \
       "(configure and build it first: tools/setup.sh)" >&2
  exit 2
fi
# any binary linked with OpenBLAS reports the core type it loads
probe="$build_dir/src/dsf/agents/dsf_dsfdqn_test"
if [ ! -x "$probe" ]; then
  echo "check_portability: $probe is not built" >&2
  exit 2
fi

cpu_flags=" $(grep -m1 '^flags' /proc/cpuinfo | cut -d: -f2) "
# The instructions each kernel set executes (OpenBLAS 0.3.21 KERNEL.* files,
# ATen's CPU_CAPABILITY builds), as /proc/cpuinfo names them.
required_flags() {
  case "$1" in
    SkylakeX) echo "avx512f avx512cd avx512bw avx512dq avx512vl" ;;
    Cooperlake) echo "avx512f avx512bw avx512dq avx512vl avx512_bf16" ;;
    Haswell | Zen | avx2) echo "avx avx2 fma" ;;
    avx512) echo "avx512f avx512bw avx512dq avx512vl" ;;
    Sandybridge) echo "avx" ;;
    Bulldozer | Piledriver | Steamroller | Excavator) echo "avx fma4" ;;
    Nehalem) echo "sse4_2" ;;
    Core2 | Penryn | Dunnington) echo "ssse3" ;;
    Prescott | Atom | Barcelona) echo "pni" ;;
    *) echo "" ;;
  esac
}
missing_flags() {
  local missing=""
  for flag in $(required_flags "$1"); do
    [[ "$cpu_flags" == *" $flag "* ]] || missing+=" $flag"
  done
  echo "${missing# }"
}

log_dir=$(mktemp -d "${TMPDIR:-/tmp}/dsf_portability.XXXXXX")
declare -a table
failed=0
echo "check_portability: $count learning tests, seeds 0..$((seeds - 1)), rows: $rows"
echo "check_portability: logs in $log_dir"
for row in $rows; do
  core="${row%%/*}"
  aten=""
  [[ "$row" == */aten=* ]] && aten="${row#*/aten=}"
  env_row=()
  [ "$core" != native ] && env_row+=("OPENBLAS_CORETYPE=$core")
  [ -n "$aten" ] && env_row+=("ATEN_CPU_CAPABILITY=$aten")

  # skip what this CPU cannot execute or this OpenBLAS does not know
  reason=""
  for kernels in "$core" "$aten"; do
    [ -z "$kernels" ] || [ "$kernels" = native ] && continue
    missing=$(missing_flags "$kernels")
    [ -n "$missing" ] && reason="this CPU lacks $missing (for $kernels)"
  done
  loaded=$(env "${env_row[@]}" OPENBLAS_VERBOSE=2 "$probe" --gtest_list_tests 2>&1 |
           sed -n 's/^Core: //p' | head -1)
  if [ -z "$reason" ] && [ "$core" != native ] && [ "$loaded" != "$core" ]; then
    reason="OpenBLAS has no '$core' kernels (it loads '${loaded:-?}')"
  fi
  if [ -n "$reason" ]; then
    table+=("$(printf '%-24s %-12s %s' "$row" "-" "skipped: $reason")")
    continue
  fi

  for ((seed = 0; seed < seeds; ++seed)); do
    log="$log_dir/${row//\//_}_seed$seed.log"
    start=$SECONDS
    env "${env_row[@]}" DSF_TEST_SEED_OFFSET=$seed \
      ctest --test-dir "$build_dir" -L learning -j "$jobs" -V >"$log" 2>&1
    took=$((SECONDS - start))
    failures=$(sed -n 's/^[[:space:]]*[0-9]* - \(.*\) (Failed).*/\1/p' "$log" |
               tr '\n' ' ')
    summary=$(grep -E 'tests passed' "$log" | tail -1)
    if [ -z "$summary" ]; then
      failed=1
      result="ERROR (no ctest summary, see $log)"
    elif [ -n "$failures" ] || ! grep -q ' 0 tests failed' <<<"$summary"; then
      failed=1
      result="FAIL: ${failures:-$summary}"
    else
      result="pass ($count/$count, ${took} s)"
    fi
    table+=("$(printf '%-24s %-12s %s' "$row" "seed $seed" "$result")")
    # the statistics the tests print (measured spread for the comments)
    grep -E '^[0-9]+: .*(range|error|predicted)' "$log" |
      sed "s|^[0-9]*: |  [$row seed $seed] |"
  done
done

echo
printf '%-24s %-12s %s\n' "row" "seed" "learning tests"
for line in "${table[@]}"; do echo "$line"; done
exit $failed
