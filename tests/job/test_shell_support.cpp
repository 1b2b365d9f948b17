// The test helper that runs the real binaries: a command killed by a signal fails the test
// (a crash must never read as "exited non-zero, as expected").
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include "tests/support/shell.h"

namespace {

using pileflow::testing::shell;

TEST(ShellSupport, ExitStatusIsPassedThrough) {
  const auto r = shell("echo hi; exit 3");
  EXPECT_EQ(r.status, 3);
  EXPECT_EQ(r.signal, 0);
  EXPECT_EQ(r.out, "hi\n");
}

TEST(ShellSupport, CommandKilledBySignalFailsTheTest) {
  // The child is a separate process that kills itself (the shell reports 128 + SIGSEGV).
  EXPECT_NONFATAL_FAILURE(shell("sh -c 'kill -SEGV $$'"), "killed by signal 11");
  // The shell itself killed by the signal (WIFSIGNALED on the shell's own status).
  EXPECT_NONFATAL_FAILURE(shell("kill -ABRT $$"), "killed by signal 6");
}

TEST(ShellSupport, WaitStatusDecoding) {
  // Wait statuses as the kernel encodes them (wait(2)): exit code in bits 8..15, signal in 0..6.
  EXPECT_EQ(pileflow::testing::decode_wait_status(2 << 8, "").status, 2);
  EXPECT_EQ(pileflow::testing::decode_wait_status(SIGKILL, "").signal, SIGKILL);
  EXPECT_EQ(pileflow::testing::decode_wait_status((128 + SIGSEGV) << 8, "").signal, SIGSEGV);
}

}  // namespace
