// Remote workers (`pileflow worker`) without Slurm, on loopback: pull workers share a
// sweep with the daemon's own executor and every job runs once; a worker given up on
// (no heartbeat) is refused, its job resumes elsewhere to the uninterrupted state_hash;
// under CURVE only keys listed with the worker role take jobs.
#include <signal.h>

#include <fstream>
#include <map>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <zmq.hpp>

#include "pileflow.pb.h"
#include "proto/protocol.h"
#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

int count_events(const Daemon& daemon, std::int64_t id, const std::string& kind, const std::string& text) {
  int count = 0;
  for (const auto& e : daemon.client_json({"events", std::to_string(id)})) {
    if (e["kind"] == kind && e["message"].get<std::string>().find(text) != std::string::npos) ++count;
  }
  return count;
}

// The state_hash of the same spec run in process by `pileflow run` (no daemon): the
// reference an uninterrupted run gives.
std::string local_state_hash(const std::vector<std::string>& sets) {
  std::vector<std::string> args = {"run", "--preset", "small-2d", "--json"};
  for (const auto& set : sets) args.insert(args.end(), {"--set", set});
  const auto run = run_program(build_path("pileflow"), args);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  return run.json()["state_hash"].get<std::string>();
}

TEST(Workers, TwoPullWorkersShareASweepWithTheDaemonAndEachJobRunsOnce) {
  TempDir dir;
  Daemon daemon(dir, {"--workers", "1"});
  const std::map<std::string, std::string> env = {{"PILEFLOW_ENDPOINT", daemon.endpoint()}, {"PILEFLOW_USER", "tester"}};
  Background first(build_path("pileflow"), {"worker", "--pull"}, env);
  Background second(build_path("pileflow"), {"worker", "--pull"}, env);
  const auto sweep = daemon.client_json(
      {"sweep", "--preset", "small-2d", "--set", "duration_s=0.2", "--set", "seed=1,2,3,4,5,6"});
  ASSERT_EQ(sweep["count"], 6);
  std::map<std::string, int> runs_by;  // worker ("" = the daemon's own executor) -> jobs
  std::int64_t remote_job = 0;
  std::string remote_seed;
  for (const auto& id_json : sweep["ids"]) {
    const std::int64_t id = id_json.get<std::int64_t>();
    const auto job = wait_for_job(daemon, id, std::chrono::seconds(300));
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    EXPECT_EQ(job["attempts"], 1) << job.dump();
    // One start, one result: the job ran once.
    EXPECT_EQ(count_events(daemon, id, "state", "running"), 1);
    EXPECT_EQ(count_events(daemon, id, "state", "succeeded"), 1);
    const std::string worker = job.value("worker", "");
    ++runs_by[worker];
    if (!worker.empty() && remote_job == 0) {
      remote_job = id;
      remote_seed = job["spec"]["seed"].get<std::string>();  // uint64 is a JSON string
    }
  }
  std::string summary;
  for (const auto& [worker, count] : runs_by) summary += (worker.empty() ? "daemon" : worker) + "=" + std::to_string(count) + " ";
  EXPECT_GE(runs_by[""], 1) << summary;
  EXPECT_GE(static_cast<int>(runs_by.size()) - 1, 1) << "no job ran on a pull worker: " << summary;
  // A job a worker ran ends as the same spec run in process does.
  ASSERT_NE(remote_job, 0);
  const auto remote = daemon.client_json({"show", std::to_string(remote_job)});
  EXPECT_EQ(remote["state_hash"], local_state_hash({"duration_s=0.2", "seed=" + remote_seed}));
  // Told to stop, idle pull workers exit 0.
  first.signal(SIGTERM);
  second.signal(SIGTERM);
  const auto first_done = first.finish(std::chrono::seconds(30));
  const auto second_done = second.finish(std::chrono::seconds(30));
  EXPECT_EQ(first_done.exit_code, 0) << first_done.err;
  EXPECT_EQ(second_done.exit_code, 0) << second_done.err;
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
}

// SIGTERM that lands while a pull worker waits for the daemon's answer to a take (the
// idle worker asks twice a second, so a stop often comes then) interrupts the wait, and
// the worker still stops cleanly once the answer comes. The daemon here is a REP socket
// of the test's, so that the signal is sure to come while the request is unanswered.
TEST(Workers, SigtermWhileAPullWorkerWaitsForAnAnswerStopsItCleanly) {
  zmq::context_t context;
  zmq::socket_t daemon(context, zmq::socket_type::rep);
  daemon.set(zmq::sockopt::linger, 0);
  const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(free_loopback_port());
  daemon.bind(endpoint);
  Background worker(build_path("pileflow"), {"worker", "--pull", "--timeout", "20"},
                    {{"PILEFLOW_ENDPOINT", endpoint}, {"PILEFLOW_USER", "tester"}});
  daemon.set(zmq::sockopt::rcvtimeo, 30000);
  zmq::message_t message;
  ASSERT_TRUE(daemon.recv(message, zmq::recv_flags::none)) << "the worker sent no take in 30 s";
  proto::Request request;
  ASSERT_TRUE(request.ParseFromArray(message.data(), static_cast<int>(message.size())));
  ASSERT_TRUE(request.has_worker_take()) << request.DebugString();
  worker.signal(SIGTERM);  // the worker is now waiting for this reply
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  proto::Reply nothing_queued;  // OK without a task
  nothing_queued.set_code(proto::OK);
  nothing_queued.set_protocol_version(protocol::kVersion);
  daemon.send(zmq::buffer(nothing_queued.SerializeAsString()), zmq::send_flags::none);
  const auto done = worker.finish(std::chrono::seconds(30));
  EXPECT_EQ(done.exit_code, 0) << done.err;
  EXPECT_NE(done.err.find("pileflow worker: stopped"), std::string::npos) << done.err;
}

TEST(Workers, AWorkerGivenUpIsRefusedAndItsJobResumesElsewhere) {
  // Long enough that the worker is still stepping when it is stopped after its first
  // checkpoint: the event is polled every 100 ms, and a whole job of 0.8 s took 0.64 s of
  // wall time here, so it could end before the stop came.
  const std::vector<std::string> sets = {"duration_s=5", "checkpoint_every_s=0.3"};
  const std::string reference = local_state_hash(sets);
  TempDir dir;
  // No local executor: only remote workers run jobs; a worker unheard for 3 s is given up.
  Daemon daemon(dir, {"--workers", "0", "--worker-timeout", "3"});
  const std::map<std::string, std::string> env = {{"PILEFLOW_ENDPOINT", daemon.endpoint()}, {"PILEFLOW_USER", "tester"}};
  const std::int64_t id =
      daemon.client_json({"submit", "--preset", "small-2d", "--set", sets[0], "--set", sets[1]})["id"];
  Background stalled(build_path("pileflow"), {"worker", "--job", std::to_string(id)}, env);
  wait_for_event(daemon, id, "checkpoint", "received");
  stalled.signal(SIGSTOP);  // alive but silent, like a hung node
  wait_for_event(daemon, id, "state", "sent no heartbeat", std::chrono::seconds(60));
  EXPECT_EQ(daemon.client_json({"show", std::to_string(id)})["state"], "queued");

  // The first attempt's result, handed in late, is refused.
  proto::Request late;
  late.set_protocol_version(protocol::kVersion);
  late.mutable_worker_finish()->set_job_id(id);
  late.mutable_worker_finish()->set_attempt(1);
  late.mutable_worker_finish()->set_outcome("failed");
  late.mutable_worker_finish()->set_error("a late report");
  const auto bytes = raw_request(daemon.endpoint(), late.SerializeAsString());
  ASSERT_TRUE(bytes.has_value());
  proto::Reply refused;
  ASSERT_TRUE(refused.ParseFromString(*bytes));
  EXPECT_EQ(refused.code(), proto::CONFLICT) << refused.message();
  EXPECT_NE(refused.message().find("not leased"), std::string::npos) << refused.message();

  // Another worker takes the job and resumes from the checkpoint the daemon received.
  Background rescuer(build_path("pileflow"), {"worker", "--pull"}, env);
  const auto done = wait_for_job(daemon, id, std::chrono::seconds(300));
  EXPECT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["attempts"], 2);
  EXPECT_EQ(done["state_hash"], reference);
  EXPECT_GE(count_events(daemon, id, "resumed", "checkpoint"), 1);
  // The rescuer's outcome sent again (as after a lost reply) is answered, and changes nothing.
  proto::Request retry;
  retry.set_protocol_version(protocol::kVersion);
  retry.mutable_worker_finish()->set_job_id(id);
  retry.mutable_worker_finish()->set_attempt(2);
  retry.mutable_worker_finish()->set_outcome("failed");
  proto::Reply answered;
  ASSERT_TRUE(answered.ParseFromString(raw_request(daemon.endpoint(), retry.SerializeAsString()).value_or("")));
  EXPECT_EQ(answered.code(), proto::OK) << answered.message();
  EXPECT_NE(answered.message().find("recorded already"), std::string::npos) << answered.message();
  EXPECT_EQ(daemon.client_json({"show", std::to_string(id)})["state"], "succeeded");
  // The stalled worker wakes up: its reports are refused and it stops without a result.
  stalled.signal(SIGCONT);
  const auto woke = stalled.finish(std::chrono::seconds(120));
  EXPECT_EQ(woke.exit_code, 5) << woke.err;  // refused (README.md, "Exit statuses")
  EXPECT_NE(woke.err.find("gave this attempt up"), std::string::npos) << woke.err;
  EXPECT_EQ(daemon.client_json({"show", std::to_string(id)})["state_hash"], reference);
  rescuer.signal(SIGTERM);
  EXPECT_EQ(rescuer.finish(std::chrono::seconds(30)).exit_code, 0);
}

TEST(Workers, OnlyKeysWithTheWorkerRoleTakeJobs) {
  TempDir dir;
  make_keys(dir, {"server", "alice", "runner", "mallory"});
  ASSERT_FALSE(::testing::Test::HasFailure()) << "keygen failed";
  const auto public_key = [&](const std::string& name) { return pileflow::testing::public_key(dir, name); };
  {
    std::ofstream users(dir / "users");
    users << "alice " << public_key("alice") << "\n"
          << "runner " << public_key("runner") << " worker\n";
  }
  Daemon daemon(dir, {"--workers", "0", "--users", (dir / "users").string(), "--server-key", (dir / "server").string()},
                true);
  auto as = [&](const std::string& name) {
    return std::map<std::string, std::string>{{"PILEFLOW_KEY", (dir / name).string()},
                                              {"PILEFLOW_SERVER_KEY", (dir / "server.public").string()}};
  };
  const auto submitted = daemon.client({"submit", "--preset", "small-2d", "--set", "duration_s=0.2", "--json"}, as("alice"));
  ASSERT_EQ(submitted.exit_code, 0) << submitted.err;
  const std::int64_t id = submitted.json()["id"];

  // A key not on the list is refused at the handshake.
  const auto stranger = daemon.client({"worker", "--pull", "--retries", "1"}, as("mallory"));
  EXPECT_EQ(stranger.exit_code, 6) << stranger.err;  // unavailable: the key is refused
  EXPECT_NE(stranger.err.find("refused our CURVE key"), std::string::npos) << stranger.err;
  // A client key cannot act as a worker.
  const auto client_key = daemon.client({"worker", "--job", std::to_string(id)}, as("alice"));
  EXPECT_EQ(client_key.exit_code, 5) << client_key.err;
  EXPECT_NE(client_key.err.find("not listed with the worker role"), std::string::npos) << client_key.err;
  // A worker key cannot act as a client.
  const auto worker_submits = daemon.client({"submit", "--preset", "small-2d", "--set", "seed=9"}, as("runner"));
  EXPECT_EQ(worker_submits.exit_code, 5) << worker_submits.err;
  EXPECT_NE(worker_submits.err.find("worker key"), std::string::npos) << worker_submits.err;
  EXPECT_EQ(daemon.client_json({"show", std::to_string(id)}, as("alice"))["state"], "queued");

  // The worker key runs the job.
  const auto ran = daemon.client({"worker", "--job", std::to_string(id)}, as("runner"));
  EXPECT_EQ(ran.exit_code, 0) << ran.err;
  const auto job = daemon.client_json({"show", std::to_string(id)}, as("alice"));
  EXPECT_EQ(job["state"], "succeeded") << job.dump();
  EXPECT_FALSE(job.value("worker", "").empty()) << job.dump();
}

}  // namespace
}  // namespace pileflow::testing
