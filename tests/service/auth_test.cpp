// Who may do what: CURVE keys through the ZAP handler, the owner/admin cancel rule, and
// the refusal to listen beyond loopback without authentication.
#include <fstream>

#include <gtest/gtest.h>

#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

const std::vector<std::string> kLongJob = {"submit", "--preset", "small-2d", "--set", "duration_s=10"};

TEST(Service, OnlyTheOwnerOrAnAdminMayCancel) {
  TempDir dir;
  Daemon daemon(dir, {"--workers", "1"});
  const std::map<std::string, std::string> alice = {{"PILEFLOW_USER", "alice"}};
  const std::map<std::string, std::string> bob = {{"PILEFLOW_USER", "bob"}};
  const std::int64_t running = daemon.client_json(kLongJob, alice)["id"];
  auto queued_args = kLongJob;
  queued_args.insert(queued_args.end(), {"--set", "seed=2"});
  const std::int64_t queued = daemon.client_json(queued_args, alice)["id"];
  wait_for_event(daemon, running, "state", "running");

  const auto refused = daemon.client({"cancel", std::to_string(running)}, bob);
  EXPECT_EQ(refused.exit_code, 5);  // refused (README.md, "Exit statuses")
  EXPECT_NE(refused.err.find("PERMISSION_DENIED"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("belongs to alice"), std::string::npos) << refused.err;

  EXPECT_EQ(daemon.client({"cancel", std::to_string(queued)}, alice).exit_code, 0);
  EXPECT_EQ(daemon.client_json({"show", std::to_string(queued)})["state"], "cancelled");
  EXPECT_EQ(daemon.client({"cancel", std::to_string(running)}, alice).exit_code, 0);
  const auto stopped = wait_for_job(daemon, running, std::chrono::seconds(60));
  EXPECT_EQ(stopped["state"], "cancelled");
  const auto again = daemon.client({"cancel", std::to_string(running)}, alice);
  EXPECT_EQ(again.exit_code, 5);
  EXPECT_NE(again.err.find("CONFLICT"), std::string::npos) << again.err;
  EXPECT_EQ(daemon.client({"cancel", "4242"}, alice).exit_code, 4);  // not found
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(Service, CurveKeysDecideWhoConnectsAndWhoCancels) {
  TempDir dir;
  make_keys(dir, {"server", "alice", "bob", "carol", "mallory"});
  ASSERT_FALSE(::testing::Test::HasFailure()) << "keygen failed";
  const auto public_key = [&](const std::string& name) { return pileflow::testing::public_key(dir, name); };
  {
    std::ofstream users(dir / "users");
    users << "# name public-key [admin]\n"
          << "alice " << public_key("alice") << "\n"
          << "bob " << public_key("bob") << "\n"
          << "carol " << public_key("carol") << " admin\n";
  }
  Daemon daemon(dir, {"--users", (dir / "users").string(), "--server-key", (dir / "server").string(), "--workers", "1"},
                true);
  auto as = [&](const std::string& name) {
    return std::map<std::string, std::string>{{"PILEFLOW_KEY", (dir / name).string()},
                                              {"PILEFLOW_SERVER_KEY", (dir / "server.public").string()},
                                              {"PILEFLOW_USER", "carol"}};  // a claimed name counts for nothing
  };
  const auto ping = daemon.client_json({"ping"}, as("alice"));
  EXPECT_EQ(ping["user"], "alice");

  // Not on the list, or no key at all: no answer, a clear message, a bounded wait.
  const auto stranger = daemon.client({"ping", "--timeout", "1", "--retries", "2"}, as("mallory"));
  EXPECT_EQ(stranger.exit_code, 6);  // no daemon would answer
  EXPECT_NE(stranger.err.find("refused our CURVE key"), std::string::npos) << stranger.err;
  const auto keyless = daemon.client({"ping", "--timeout", "0.5", "--retries", "2"});
  EXPECT_EQ(keyless.exit_code, 6);
  EXPECT_NE(keyless.err.find("no reply from pileflowd"), std::string::npos) << keyless.err;

  const std::int64_t id = daemon.client_json(kLongJob, as("alice"))["id"];
  EXPECT_EQ(daemon.client_json({"show", std::to_string(id)}, as("bob"))["owner"], "alice");
  const auto refused = daemon.client({"cancel", std::to_string(id)}, as("bob"));
  EXPECT_EQ(refused.exit_code, 5);
  EXPECT_NE(refused.err.find("PERMISSION_DENIED"), std::string::npos) << refused.err;
  EXPECT_EQ(daemon.client({"cancel", std::to_string(id)}, as("carol")).exit_code, 0) << "an admin may cancel";
  EXPECT_EQ(wait_for_job(daemon, id, std::chrono::seconds(60), as("alice"))["state"], "cancelled");
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(Service, RefusesNonLoopbackWithoutUsers) {
  TempDir dir;
  const auto result = run_program(build_path("pileflowd"), {"--db", (dir / "s.sqlite").string(), "--endpoint",
                                                            "tcp://0.0.0.0:" + std::to_string(free_loopback_port())});
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.err.find("refusing to bind"), std::string::npos) << result.err;
  // A second daemon on a store in use is refused, and leaves the first one's jobs alone.
  {
    Daemon first(dir);
    const auto second = run_program(build_path("pileflowd"), {"--db", first.database().string(), "--endpoint",
                                                              "tcp://127.0.0.1:" + std::to_string(free_loopback_port())});
    EXPECT_EQ(second.exit_code, 1);
    EXPECT_NE(second.err.find("another pileflowd"), std::string::npos) << second.err;
    EXPECT_TRUE(first.alive());
  }
  const auto no_key = run_program(build_path("pileflowd"), {"--db", (dir / "s.sqlite").string(), "--users",
                                                            (dir / "missing").string()});
  EXPECT_EQ(no_key.exit_code, 1);
  EXPECT_NE(no_key.err.find("cannot read the users file"), std::string::npos) << no_key.err;
}

TEST(Service, ClientSaysSoWhenNoDaemonRuns) {
  const auto started = std::chrono::steady_clock::now();
  const auto result = run_program(build_path("pileflow"), {"ls", "--endpoint",
                                                           "tcp://127.0.0.1:" + std::to_string(free_loopback_port()),
                                                           "--timeout", "0.3", "--retries", "3"});
  EXPECT_EQ(result.exit_code, 6);
  EXPECT_NE(result.err.find("is it running?"), std::string::npos) << result.err;
  EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::seconds(5));
}

}  // namespace
}  // namespace pileflow::testing
