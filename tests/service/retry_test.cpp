// Retries never duplicate: the real client talks to the real daemon through a proxy that
// drops replies on purpose. A retried `submit --force` or `sweep --force` whose first reply
// was lost returns the first answer (its request id is remembered), and the jobs are queued
// once.
#include <atomic>
#include <thread>

#include <gtest/gtest.h>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "server/sqlite.h"
#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

// ROUTER in front, DEALER to the daemon; forwards every request, and of the replies to
// submits drops the first `drop` (the daemon has answered, the client never hears it).
class LossyProxy {
 public:
  LossyProxy(const std::string& daemon_endpoint, int drop) : drop_(drop) {
    front_.set(zmq::sockopt::linger, 0);
    back_.set(zmq::sockopt::linger, 0);
    port_ = free_loopback_port();
    front_.bind("tcp://127.0.0.1:" + std::to_string(port_));
    back_.connect(daemon_endpoint);
    thread_ = std::thread([this] { loop(); });
  }
  ~LossyProxy() {
    stop_ = true;
    thread_.join();
  }
  std::string endpoint() const { return "tcp://127.0.0.1:" + std::to_string(port_); }
  int dropped() const { return dropped_; }
  int forwarded_requests() const { return requests_; }

 private:
  void loop() {
    std::vector<zmq::pollitem_t> items = {{front_.handle(), 0, ZMQ_POLLIN, 0}, {back_.handle(), 0, ZMQ_POLLIN, 0}};
    while (!stop_) {
      zmq::poll(items, std::chrono::milliseconds(50));
      // One client at a time, in lock step (REQ): the proxy passes [empty][body] on to the
      // daemon as a REQ would, and routes the reply to the identity of the latest request.
      if (items[0].revents & ZMQ_POLLIN) {
        std::vector<zmq::message_t> frames;
        (void)zmq::recv_multipart(front_, std::back_inserter(frames));
        if (frames.size() != 3) continue;
        client_ = frames[0].to_string();
        ++requests_;
        std::vector<zmq::message_t> out;
        out.emplace_back();
        out.push_back(std::move(frames[2]));
        zmq::send_multipart(back_, out);
      }
      if (items[1].revents & ZMQ_POLLIN) {
        std::vector<zmq::message_t> frames;
        (void)zmq::recv_multipart(back_, std::back_inserter(frames));
        if (dropped_ < drop_) {
          ++dropped_;
          continue;
        }
        std::vector<zmq::message_t> out;
        out.emplace_back(client_.data(), client_.size());
        out.emplace_back();
        out.push_back(std::move(frames.back()));
        zmq::send_multipart(front_, out);
      }
    }
  }

  zmq::context_t context_;
  zmq::socket_t front_{context_, zmq::socket_type::router};
  zmq::socket_t back_{context_, zmq::socket_type::dealer};
  int port_ = 0;
  int drop_;
  std::string client_;
  std::atomic<int> dropped_{0}, requests_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

std::int64_t job_count(const std::filesystem::path& database) {
  server::Database db(database.string());
  auto statement = db.prepare("SELECT count(*) FROM jobs");
  statement.step();
  return statement.column_int(0);
}

TEST(Retry, ForcedSubmitWhoseRepliesWereLostQueuesOnce) {
  TempDir dir;
  Daemon daemon(dir, {"--workers", "1"});
  // A reference job: --force is what would duplicate it.
  const std::vector<std::string> spec = {"--preset", "small-2d", "--set", "duration_s=0.1"};
  std::vector<std::string> args = {"submit"};
  args.insert(args.end(), spec.begin(), spec.end());
  const std::int64_t first = daemon.client_json(args)["id"];
  ASSERT_EQ(job_count(daemon.database()), 1);

  // The proxy drops the first two replies: the client times out twice, tries a third time.
  LossyProxy proxy(daemon.endpoint(), 2);
  std::vector<std::string> forced = args;
  for (const char* a : {"--force", "--timeout", "1", "--retries", "4", "--json", "--endpoint"}) forced.emplace_back(a);
  forced.push_back(proxy.endpoint());
  const auto r = run_program(build_path("pileflow"), forced);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(proxy.dropped(), 2);
  EXPECT_EQ(proxy.forwarded_requests(), 3);  // the daemon saw the same submit three times
  const std::int64_t second = r.json()["id"];
  EXPECT_NE(second, first);
  EXPECT_EQ(r.json()["existed"], false);  // the first answer, unchanged
  EXPECT_EQ(job_count(daemon.database()), 2) << "a retried submit --force queued its job again";

  // A sweep of three forced jobs, its first reply lost: queued once, the first answer back.
  LossyProxy sweep_proxy(daemon.endpoint(), 1);
  const std::vector<std::string> sweep = {"sweep",   "--preset", "small-2d", "--set", "seed=1,2,3", "--set",
                                          "duration_s=0.1", "--force", "--timeout", "1", "--retries", "3",
                                          "--json", "--endpoint", sweep_proxy.endpoint()};
  const auto s = run_program(build_path("pileflow"), sweep);
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_EQ(sweep_proxy.dropped(), 1);
  EXPECT_EQ(s.json()["count"], 3);
  EXPECT_EQ(job_count(daemon.database()), 5);

  // Two separate submits are two requests: the id belongs to one submit, not to a spec.
  const auto again = daemon.client_json({"submit", "--preset", "small-2d", "--set", "duration_s=0.1", "--force"});
  EXPECT_EQ(job_count(daemon.database()), 6);
  EXPECT_NE(again["id"], second);
  EXPECT_EQ(daemon.terminate(), 0);
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
}

}  // namespace
}  // namespace pileflow::testing
