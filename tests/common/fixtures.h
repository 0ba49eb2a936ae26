#pragma once
// Tests that need a fixture from a Debian package (mricron-data, python3-segyio) skip
// without it on a developer's machine, but FAIL where the set-up installed them:
// scripts/test.sh (the README's test command, used by CI) sets SURFWRAP_REQUIRE_FIXTURES=1,
// so an acceptance check can never pass as "skipped" there.
#include <cstdlib>

#include <gtest/gtest.h>

#define SURFWRAP_SKIP_WITHOUT_FIXTURE(why)                                                  \
  do {                                                                                     \
    if (std::getenv("SURFWRAP_REQUIRE_FIXTURES") != nullptr)                               \
      FAIL() << why << " (fixtures are required: SURFWRAP_REQUIRE_FIXTURES is set)";        \
    GTEST_SKIP() << why;                                                                   \
  } while (0)
