#pragma once
// Test harness for the service: a temporary directory, the real pileflowd process on a
// free loopback port, the real pileflow client, and raw requests over ZeroMQ.
#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pileflow.pb.h"

namespace pileflow::testing {

using namespace std::chrono_literals;

class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out, err;
  nlohmann::json json() const;  // stdout parsed; fails the test if it is not JSON
};

// Runs a program to completion with stdout and stderr captured.
CommandResult run_program(const std::string& program, const std::vector<std::string>& args,
                          const std::map<std::string, std::string>& env = {});

// A program started now and collected later.
class Background {
 public:
  Background(const std::string& program, const std::vector<std::string>& args,
             const std::map<std::string, std::string>& env = {});
  ~Background();
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;
  CommandResult finish(std::chrono::seconds timeout = 300s);
  void signal(int signal_number);
  pid_t pid() const { return pid_; }

 private:
  std::unique_ptr<TempDir> capture_;
  pid_t pid_ = -1;
};

std::string build_path(const std::string& name);
int free_loopback_port();

// `pileflow keygen --out dir/NAME` for each name (a test failure if one fails), and the
// public key of one of them as the users file lists it.
void make_keys(const TempDir& dir, const std::vector<std::string>& names);
std::string public_key(const TempDir& dir, const std::string& name);

// A short real job (a 3 mm disk, 0.1 s), so that a stored result is one the core computed.
proto::JobSpec tiny_spec();

class Daemon {
 public:
  // Starts build/pileflowd on a free loopback port with a store in dir and waits until it
  // answers a ping (or, with CURVE, until its port is bound).
  explicit Daemon(const TempDir& dir, std::vector<std::string> extra_args = {}, bool curve = false);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  const std::string& endpoint() const { return endpoint_; }
  const std::filesystem::path& database() const { return database_; }
  pid_t pid() const { return pid_; }
  bool alive();
  void kill9();
  // SIGTERM; returns the exit status (or -1 if it did not exit within the timeout).
  int terminate(std::chrono::seconds timeout = 120s);
  // Starts it again on the same port and store.
  void restart();

  // The pileflow client against this daemon; env adds variables (e.g. PILEFLOW_USER).
  CommandResult client(std::vector<std::string> args, std::map<std::string, std::string> env = {}) const;
  nlohmann::json client_json(std::vector<std::string> args, std::map<std::string, std::string> env = {}) const;

 private:
  void start();
  void wait_ready();

  std::filesystem::path database_;
  std::filesystem::path log_;
  std::string endpoint_;
  std::vector<std::string> extra_args_;
  bool curve_;
  pid_t pid_ = -1;
};

// Sends bytes on a REQ socket and returns the reply bytes, or nullopt on timeout.
std::optional<std::string> raw_request(const std::string& endpoint, const std::string& bytes,
                                       std::chrono::milliseconds timeout = 5000ms);

// PRAGMA integrity_check of a store file ("ok" when intact).
std::string integrity_check(const std::filesystem::path& database);

// Polls `pileflow show ID --json` until the job reaches a terminal state.
nlohmann::json wait_for_job(const Daemon& daemon, std::int64_t id, std::chrono::seconds timeout = 300s,
                            const std::map<std::string, std::string>& env = {});
// Polls until the job has an event of this kind (and message containing text).
void wait_for_event(const Daemon& daemon, std::int64_t id, const std::string& kind, const std::string& text,
                    std::chrono::seconds timeout = 300s);

}  // namespace pileflow::testing
