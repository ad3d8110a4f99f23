// The golden journal (made by tests/regression/make_golden.sh) must still be readable and must be
// reproduced bit for bit by the current build, role by role.
#include <gtest/gtest.h>

#include "quicksand/journal.hpp"
#include "run_helpers.hpp"

namespace qs::test {
namespace {

const std::string kGolden = source("tests/regression/oscillators-implicit.qsj");

TEST(GoldenRegression, JournalIsReadable) {
  const auto j = journal::read(kGolden);
  EXPECT_TRUE(j.finished);
  EXPECT_EQ(j.status, "ok");
  EXPECT_FALSE(j.truncated);
  EXPECT_GT(j.records.size(), 100u);
}

TEST(GoldenRegression, EachRoleReproducesTheGoldenRun) {
  for (const char* role : {"dem", "cfd"}) {
    TempDir dir;
    const auto r = run_command(bin("coordinator") + " replay " + kGolden + " --role " + role + " --out " +
                               (dir / "out"));
    EXPECT_EQ(r.exit_code, 0) << role << "\n" << r.output;
    EXPECT_NE(r.output.find("reproduced"), std::string::npos) << r.output;
  }
}

}  // namespace
}  // namespace qs::test
