#include "tests/service/harness.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <zmq.hpp>

#include "core/job/spec.h"
#include "pileflow.pb.h"
#include "proto/protocol.h"
#include "server/sqlite.h"

extern char** environ;

namespace pileflow::testing {
namespace {

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

pid_t spawn(const std::string& program, const std::vector<std::string>& args,
            const std::map<std::string, std::string>& env, const std::filesystem::path& out,
            const std::filesystem::path& err) {
  std::vector<std::string> argv_text = {program};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_text;
  for (char** e = environ; *e; ++e) {
    const std::string entry = *e;
    const auto name = entry.substr(0, entry.find('='));
    if (!env.count(name)) env_text.push_back(entry);
  }
  for (const auto& [name, value] : env) env_text.push_back(name + "=" + value);
  std::vector<char*> envp;
  for (auto& e : env_text) envp.push_back(e.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + program);
  return pid;
}

}  // namespace

TempDir::TempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "pileflow-service-XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ignored;
  if (!std::getenv("PILEFLOW_KEEP_TEST_DIRS")) std::filesystem::remove_all(path_, ignored);
}

nlohmann::json CommandResult::json() const {
  try {
    return nlohmann::json::parse(out);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not JSON (exit " << exit_code << "): " << out << "\nstderr: " << err;
    return nullptr;
  }
}

CommandResult run_program(const std::string& program, const std::vector<std::string>& args,
                          const std::map<std::string, std::string>& env) {
  TempDir capture;
  const pid_t pid = spawn(program, args, env, capture / "out", capture / "err");
  int status = 0;
  ::waitpid(pid, &status, 0);
  CommandResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.out = read_file(capture / "out");
  result.err = read_file(capture / "err");
  return result;
}

Background::Background(const std::string& program, const std::vector<std::string>& args,
                       const std::map<std::string, std::string>& env)
    : capture_(std::make_unique<TempDir>()) {
  pid_ = spawn(program, args, env, *capture_ / "out", *capture_ / "err");
}

Background::~Background() {
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

void Background::signal(int signal_number) {
  if (pid_ > 0) ::kill(pid_, signal_number);
}

CommandResult Background::finish(std::chrono::seconds timeout) {
  CommandResult result;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (::waitpid(pid_, &status, WNOHANG) != pid_) {
    if (std::chrono::steady_clock::now() > deadline) {
      ADD_FAILURE() << "still running after " << timeout.count() << " s";
      return result;
    }
    std::this_thread::sleep_for(20ms);
  }
  pid_ = -1;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.out = read_file(*capture_ / "out");
  result.err = read_file(*capture_ / "err");
  return result;
}

std::string build_path(const std::string& name) { return std::string(PILEFLOW_BUILD_DIR) + "/" + name; }

void make_keys(const TempDir& dir, const std::vector<std::string>& names) {
  for (const std::string& name : names) {
    const auto made = run_program(build_path("pileflow"), {"keygen", "--out", (dir / name).string(), "--json"});
    EXPECT_EQ(made.exit_code, 0) << made.err;
  }
}

std::string public_key(const TempDir& dir, const std::string& name) {
  std::ifstream in(dir / (name + ".public"));
  std::string key;
  in >> key;
  return key;
}

proto::JobSpec tiny_spec() {
  proto::JobSpec s = job::preset("small-2d");
  s.set_disk_radius_mm(3.0);
  s.set_slope_half_window_mm(1.0);
  s.set_column_width_mm(0.5);
  s.set_duration_s(0.1);
  s.set_settle_max_s(0.2);
  return s;
}

int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address);
  socklen_t size = sizeof address;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &size);
  ::close(fd);
  return ntohs(address.sin_port);
}

Daemon::Daemon(const TempDir& dir, std::vector<std::string> extra_args, bool curve)
    : database_(dir / "pileflow.sqlite"),
      log_(dir / "pileflowd.log"),
      endpoint_("tcp://127.0.0.1:" + std::to_string(free_loopback_port())),
      extra_args_(std::move(extra_args)),
      curve_(curve) {
  start();
}

Daemon::~Daemon() {
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
  if (::testing::Test::HasFailure()) std::cerr << "pileflowd log:\n" << read_file(log_) << "\n";
}

void Daemon::start() {
  std::vector<std::string> args = {"--db", database_.string(), "--endpoint", endpoint_};
  args.insert(args.end(), extra_args_.begin(), extra_args_.end());
  pid_ = spawn(build_path("pileflowd"), args, {}, log_.string() + ".out", log_);
  wait_ready();
}

void Daemon::wait_ready() {
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!alive()) throw std::runtime_error("pileflowd exited at start: " + read_file(log_));
    if (curve_) {
      if (read_file(log_).find("listening on") != std::string::npos) return;
    } else {
      proto::Request ping;
      ping.set_protocol_version(protocol::kVersion);
      ping.mutable_ping();
      if (raw_request(endpoint_, ping.SerializeAsString(), 200ms)) return;
    }
    std::this_thread::sleep_for(50ms);
  }
  throw std::runtime_error("pileflowd did not answer within 30 s");
}

bool Daemon::alive() {
  if (pid_ <= 0) return false;
  int status = 0;
  if (::waitpid(pid_, &status, WNOHANG) == pid_) {
    pid_ = -1;
    return false;
  }
  return true;
}

void Daemon::kill9() {
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
}

int Daemon::terminate(std::chrono::seconds timeout) {
  ::kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(20ms);
  }
  return -1;
}

void Daemon::restart() {
  if (pid_ > 0) kill9();
  start();
}

CommandResult Daemon::client(std::vector<std::string> args, std::map<std::string, std::string> env) const {
  env.emplace("PILEFLOW_ENDPOINT", endpoint_);
  env.emplace("PILEFLOW_USER", "tester");
  return run_program(build_path("pileflow"), args, env);
}

nlohmann::json Daemon::client_json(std::vector<std::string> args, std::map<std::string, std::string> env) const {
  args.push_back("--json");
  const auto result = client(args, env);
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return result.json();
}

std::optional<std::string> raw_request(const std::string& endpoint, const std::string& bytes,
                                       std::chrono::milliseconds timeout) {
  zmq::context_t context;
  zmq::socket_t socket(context, zmq::socket_type::req);
  socket.set(zmq::sockopt::linger, 0);
  socket.connect(endpoint);
  socket.send(zmq::buffer(bytes), zmq::send_flags::none);
  std::vector<zmq::pollitem_t> items = {{socket.handle(), 0, ZMQ_POLLIN, 0}};
  zmq::poll(items, timeout);
  if (!(items[0].revents & ZMQ_POLLIN)) return std::nullopt;
  zmq::message_t reply;
  (void)socket.recv(reply, zmq::recv_flags::none);
  return reply.to_string();
}

std::string integrity_check(const std::filesystem::path& database) {
  server::Database db(database.string());
  auto check = db.prepare("PRAGMA integrity_check");
  std::string report;
  while (check.step()) report += check.column_text(0);
  auto keys = db.prepare("PRAGMA foreign_key_check");
  while (keys.step()) report += " foreign key violation in " + keys.column_text(0);
  return report;
}

nlohmann::json wait_for_job(const Daemon& daemon, std::int64_t id, std::chrono::seconds timeout,
                            const std::map<std::string, std::string>& env) {
  const auto result =
      daemon.client({"wait", std::to_string(id), "--json", "--max-wait", std::to_string(timeout.count())}, env);
  EXPECT_NE(result.exit_code, 1) << result.err;
  return daemon.client_json({"show", std::to_string(id)}, env);
}

void wait_for_event(const Daemon& daemon, std::int64_t id, const std::string& kind, const std::string& text,
                    std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    for (const auto& event : daemon.client_json({"events", std::to_string(id)})) {
      if (event["kind"] == kind && event["message"].get<std::string>().find(text) != std::string::npos) return;
    }
    std::this_thread::sleep_for(100ms);
  }
  FAIL() << "job " << id << " had no " << kind << " event with '" << text << "' within " << timeout.count() << " s";
}

}  // namespace pileflow::testing
