#!/usr/bin/env bash
# The safety gate: src/safety must have 100 % line and branch coverage from its own tests
# (tests/unit/safety). Builds the coverage preset, runs unit_safety, reports with gcovr, and fails
# below 100 %. Throw branches and branches gcov marks unreachable are excluded (the supervisor
# does not throw; those are the compiler's, not the code's).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset coverage > /dev/null
find build/coverage -name '*.gcda' -delete
cmake --build --preset coverage -j "$(nproc)"
build/coverage/tests/unit/safety/unit_safety --gtest_brief=1
gcovr --root . --object-directory build/coverage --filter 'src/safety/' \
      --exclude-throw-branches --exclude-unreachable-branches \
      --print-summary --txt - \
      --fail-under-line 100 --fail-under-branch 100
