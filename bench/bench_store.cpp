// The store and the endpoint as a lab's history grows: fills a fresh store with N
// finished jobs (fits, measurements, files), starts the real pileflowd on it, and times
// ls (one page), show and table over ZeroMQ; then C clients issue R requests each.
//
//   build/bench_store [--jobs 10000] [--clients 20] [--requests 500] [--running-jobs 0|2]
//
// With --running-jobs 2 the daemon runs two real DEM jobs (demo-2d, one thread each) once
// with no requests and once (the same specs again, --force) under the load, the clients
// going on past their R requests until both jobs end; it reports the jobs' stepping rate
// (grain_steps_per_s) in both rounds. --clients-nice N runs the client threads at nice N,
// so that on a small machine they stand for clients elsewhere and take only spare CPU.
// --request-nice N is passed to pileflowd (its request loop's nice increment; default:
// the daemon's own default). --job-duration S sets the running jobs' duration_s (lab
// seconds; default the preset's 1.5), so that they outlast the requests.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <zmq.hpp>

#include "core/job/spec.h"
#include "proto/protocol.h"
#include "server/store.h"
#include "server/table.h"

extern char** environ;

namespace {

using namespace pileflow;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using Milliseconds = std::chrono::duration<double, std::milli>;

job::Output synthetic_output(std::mt19937& random) {
  std::uniform_real_distribution<double> noise(0.9, 1.1);
  job::Output output;
  output.result.set_state_hash("0123456789abcdef");
  output.result.set_repose_slope(0.45 * noise(random));
  output.result.set_grains_initial(5000);
  output.result.set_wall_s(300);
  const std::vector<std::pair<std::string, std::vector<std::string>>> fits = {
      {"ndt_bulk", {"c", "mu"}}, {"ndt_bulk_mu_fixed", {"c"}}, {"ndt_surface", {"c0"}}, {"layer", {"a"}}};
  for (const auto& [name, parameters] : fits) {
    auto* fit = output.result.add_fits();
    fit->set_name(name);
    fit->set_points_used(40);
    for (const auto& p : parameters) {
      auto* parameter = fit->add_parameters();
      parameter->set_name(p);
      parameter->set_value(0.1 * noise(random));
      parameter->set_std_error(0.01);
    }
  }
  // 3 radii x 12 times, as a 5 s run at the reference analysis positions gives.
  std::string csv = "t_s,r_mm,h_mm,slope,q_mm2_s,v_bar_mm_s,v_t0_mm_s,h_s_mm\n";
  for (int t = 0; t < 12; ++t) {
    for (int r = 1; r <= 3; ++r) {
      char row[160];
      std::snprintf(row, sizeof row, "%.4f,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", 0.1 * std::pow(1.414, t), 10 * r,
                    10.0 * noise(random), 0.4 * noise(random), 5 * noise(random), 0.5 * noise(random),
                    2 * noise(random), 1.5 * noise(random));
      csv += row;
    }
  }
  output.files["measurements.csv"] = csv;
  output.files["profiles.csv"] = std::string(4000, '1');
  output.files["velocity_profiles.csv"] = std::string(2000, '2');
  output.files["fits.json"] = std::string(1500, '3');
  return output;
}

int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address);
  socklen_t size = sizeof address;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &size);
  ::close(fd);
  return ntohs(address.sin_port);
}

struct Client {
  zmq::context_t context;
  zmq::socket_t socket{context, zmq::socket_type::req};
  explicit Client(const std::string& endpoint) {
    socket.set(zmq::sockopt::linger, 0);
    socket.connect(endpoint);
  }
  // One request; false if no reply came within the timeout.
  bool call(const proto::Request& request, proto::Reply& reply, std::chrono::milliseconds timeout = 10000ms) {
    const std::string bytes = request.SerializeAsString();
    socket.send(zmq::buffer(bytes), zmq::send_flags::none);
    std::vector<zmq::pollitem_t> items = {{socket.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, timeout);
    if (!(items[0].revents & ZMQ_POLLIN)) return false;
    zmq::message_t message;
    (void)socket.recv(message, zmq::recv_flags::none);
    return reply.ParseFromArray(message.data(), static_cast<int>(message.size())) && reply.code() == proto::OK;
  }
};

proto::Request versioned() {
  proto::Request request;
  request.set_protocol_version(protocol::kVersion);
  request.set_claimed_user("bench");
  return request;
}

void time_request(Client& client, const std::string& label, const std::function<proto::Request()>& make, int repeats) {
  std::vector<double> ms;
  std::size_t bytes = 0;
  for (int i = 0; i < repeats; ++i) {
    proto::Reply reply;
    const auto start = Clock::now();
    if (!client.call(make(), reply)) {
      std::cerr << label << ": no reply or an error: " << reply.message() << "\n";
      std::exit(1);
    }
    ms.push_back(Milliseconds(Clock::now() - start).count());
    bytes = reply.ByteSizeLong();
  }
  std::sort(ms.begin(), ms.end());
  std::printf("| %-44s | %8.2f | %8.2f | %9zu |\n", label.c_str(), ms[ms.size() / 2], ms.back(), bytes);
}

double percentile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  return values[static_cast<std::size_t>(p * static_cast<double>(values.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  int jobs = 10000, clients = 20, requests = 500, running_jobs = 0, clients_nice = 0, request_nice = -1;
  double job_duration_s = 0.0;  // 0: the preset's
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--job-duration") {
      job_duration_s = std::stod(argv[i + 1]);
      continue;
    }
    const int value = std::stoi(argv[i + 1]);
    if (flag == "--jobs") jobs = value;
    else if (flag == "--clients") clients = value;
    else if (flag == "--requests") requests = value;
    else if (flag == "--running-jobs") running_jobs = value;
    else if (flag == "--clients-nice") clients_nice = value;
    else if (flag == "--request-nice") request_nice = value;
    else {
      std::cerr << "usage: bench_store [--jobs N] [--clients C] [--requests R] [--running-jobs 0|2] [--clients-nice 0..19] "
                   "[--request-nice 0..19] [--job-duration S]\n";
      return 2;
    }
  }
  const auto dir = std::filesystem::temp_directory_path() / ("pileflow-bench-store-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto database = dir / "pileflow.sqlite";

  // Fill: sweeps of 3 restitutions x 5 amplitudes x replicates, in batches.
  const auto fill_start = Clock::now();
  {
    server::Store store(database);
    std::mt19937 random(7);
    const double restitutions[] = {0.7, 0.8, 0.9};
    const double amplitudes[] = {0.02, 0.03, 0.04, 0.05, 0.06};
    const char* owners[] = {"alice", "bob", "carol", "dan"};
    int made = 0;
    while (made < jobs) {
      std::vector<proto::JobSpec> batch;
      for (int k = 0; k < 500 && made + k < jobs; ++k) {
        const int n = made + k;
        auto spec = job::preset("paper-2d");
        spec.set_restitution(restitutions[n % 3]);
        spec.set_amplitude_mm(amplitudes[(n / 3) % 5]);
        spec.set_seed(static_cast<std::uint64_t>(n / 15 + 1));
        batch.push_back(spec);
      }
      const auto outcomes = store.submit(batch, owners[(made / 500) % 4], false);
      for (const auto& outcome : outcomes) {
        store.start(outcome.id);
        store.finish_succeeded(outcome.id, synthetic_output(random));
      }
      made += static_cast<int>(batch.size());
    }
  }
  const double fill_s = std::chrono::duration<double>(Clock::now() - fill_start).count();
  std::printf("store: %d succeeded jobs (4 fits, 36 measurement rows, 4 files each), filled in %.1f s, %.1f MB\n\n",
              jobs, fill_s, static_cast<double>(std::filesystem::file_size(database)) / 1e6);

  // The table query's two halves in process, to see where its time goes.
  {
    server::Store store(database);
    for (int round = 0; round < 3; ++round) {
      const auto t0 = Clock::now();
      const auto rows = store.fit_rows("");
      const auto t1 = Clock::now();
      const auto table = server::fit_table(rows, {"restitution", "amplitude_mm"});
      const auto t2 = Clock::now();
      const auto text = table.dump();
      const auto t3 = Clock::now();
      std::printf("in process: fit_rows %.1f ms, fit_table %.1f ms, JSON text %.1f ms (%zu rows)\n",
                  Milliseconds(t1 - t0).count(), Milliseconds(t2 - t1).count(), Milliseconds(t3 - t2).count(),
                  rows.size());
    }
    std::printf("\n");
  }

  // The real daemon on that store.
  const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(free_port());
  const std::string daemon = (std::filesystem::path(argv[0]).parent_path() / "pileflowd").string();
  std::vector<std::string> args = {daemon, "--db", database.string(), "--endpoint", endpoint, "--workers",
                                   std::to_string(std::max(1, running_jobs))};
  if (request_nice >= 0) {
    args.push_back("--request-nice");
    args.push_back(std::to_string(request_nice));
  }
  std::vector<char*> argv_daemon;
  for (auto& a : args) argv_daemon.push_back(a.data());
  argv_daemon.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, daemon.c_str(), nullptr, nullptr, argv_daemon.data(), environ) != 0) {
    std::cerr << "cannot start " << daemon << "\n";
    return 1;
  }
  Client client(endpoint);
  {
    proto::Reply reply;
    auto ping = versioned();
    ping.mutable_ping();
    if (!client.call(ping, reply, 30000ms)) {
      std::cerr << "pileflowd did not answer\n";
      ::kill(pid, SIGKILL);
      return 1;
    }
  }
  std::mt19937 random(11);
  std::uniform_int_distribution<std::int64_t> any_job(1, jobs);
  const int repeats = 30;
  std::printf("| %-44s | %8s | %8s | %9s |\n", "request (over ZeroMQ, real pileflowd)", "median ms", "max ms", "reply B");
  std::printf("|%s|%s|%s|%s|\n", std::string(46, '-').c_str(), std::string(10, '-').c_str(),
              std::string(10, '-').c_str(), std::string(11, '-').c_str());
  time_request(client, "ls (newest page of 50)", [] {
    auto r = versioned();
    r.mutable_list()->set_limit(50);
    return r;
  }, repeats);
  time_request(client, "ls --owner bob --state succeeded (page of 50)", [] {
    auto r = versioned();
    r.mutable_list()->set_limit(50);
    r.mutable_list()->set_owner("bob");
    r.mutable_list()->set_state("succeeded");
    return r;
  }, repeats);
  time_request(client, "ls --before 5000 (an older page)", [] {
    auto r = versioned();
    r.mutable_list()->set_limit(50);
    r.mutable_list()->set_before_id(5000);
    return r;
  }, repeats);
  time_request(client, "show ID (random job, with result and fits)", [&] {
    auto r = versioned();
    r.mutable_show()->set_id(any_job(random));
    return r;
  }, repeats);
  time_request(client, "events ID", [&] {
    auto r = versioned();
    r.mutable_events()->set_job_id(any_job(random));
    return r;
  }, repeats);
  time_request(client, "table --by restitution,amplitude_mm (all jobs)", [] {
    auto r = versioned();
    r.mutable_table()->add_by("restitution");
    r.mutable_table()->add_by("amplitude_mm");
    return r;
  }, 10);

  // Jobs on the daemon: submit (force: the same work every round), then their rates.
  auto submit_jobs = [&](int n) {
    auto request = versioned();
    for (int k = 0; k < n; ++k) {
      auto spec = job::preset("demo-2d");
      spec.set_seed(static_cast<std::uint64_t>(k + 1));
      if (job_duration_s > 0.0) spec.set_duration_s(job_duration_s);
      *request.mutable_submit()->add_specs() = spec;
    }
    request.mutable_submit()->set_force(true);
    proto::Reply reply;
    if (!client.call(request, reply)) {
      std::cerr << "submit: " << reply.message() << "\n";
      std::exit(1);
    }
    return std::vector<std::int64_t>(reply.ids().begin(), reply.ids().end());
  };
  // nullopt while any job runs; else each job's grain_steps_per_s.
  auto finished_rates = [&](const std::vector<std::int64_t>& ids) -> std::optional<std::vector<double>> {
    std::vector<double> rates;
    for (auto id : ids) {
      auto request = versioned();
      request.mutable_show()->set_id(id);
      proto::Reply reply;
      if (!client.call(request, reply) || reply.jobs_size() != 1) return std::nullopt;
      const auto& job = reply.jobs(0);
      if (!protocol::is_terminal_state(job.state())) return std::nullopt;
      if (job.state() != protocol::kSucceeded) {
        std::cerr << "job " << id << " " << job.state() << ": " << job.error() << "\n";
        std::exit(1);
      }
      rates.push_back(job.result().grain_steps_per_s());
    }
    return rates;
  };
  std::vector<double> idle_rates;
  if (running_jobs > 0) {
    const auto ids = submit_jobs(running_jobs);
    std::optional<std::vector<double>> rates;
    while (!(rates = finished_rates(ids))) std::this_thread::sleep_for(200ms);
    idle_rates = *rates;
  }
  const std::vector<std::int64_t> loaded_ids = running_jobs > 0 ? submit_jobs(running_jobs) : std::vector<std::int64_t>{};
  std::atomic<bool> jobs_running{running_jobs > 0};
  std::optional<std::vector<double>> loaded_rates;
  std::jthread watcher([&] {
    if (loaded_ids.empty()) return;  // the main thread's socket: it waits for the clients meanwhile
    while (!(loaded_rates = finished_rates(loaded_ids))) std::this_thread::sleep_for(200ms);
    jobs_running = false;
  });

  // C clients, R requests each, all at once: a mix of show, ls and ping; with running
  // jobs, on past R until they end.
  std::atomic<int> answered{0}, lost{0}, answered_while_jobs_ran{0};
  std::vector<std::vector<double>> latencies(static_cast<std::size_t>(clients));
  const auto load_start = Clock::now();
  {
    std::vector<std::jthread> threads;
    for (int c = 0; c < clients; ++c) {
      threads.emplace_back([&, c] {
        // A niced client thread stands for a client on another machine: it takes only the
        // CPU the daemon and its jobs leave.
        if (clients_nice > 0) ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), clients_nice);
        Client mine(endpoint);
        std::mt19937 local(static_cast<unsigned>(c));
        std::uniform_int_distribution<std::int64_t> pick(1, jobs);
        for (int i = 0; i < requests || jobs_running; ++i) {
          auto request = versioned();
          if (i % 3 == 0) request.mutable_show()->set_id(pick(local));
          else if (i % 3 == 1) request.mutable_list()->set_limit(20);
          else request.mutable_ping();
          proto::Reply reply;
          const auto start = Clock::now();
          if (mine.call(request, reply)) {
            ++answered;
            if (jobs_running) ++answered_while_jobs_ran;
            latencies[static_cast<std::size_t>(c)].push_back(Milliseconds(Clock::now() - start).count());
          } else {
            ++lost;
            return;  // a REQ socket without its reply cannot go on
          }
        }
      });
    }
  }
  watcher.join();
  const double load_s = std::chrono::duration<double>(Clock::now() - load_start).count();
  std::vector<double> all;
  for (const auto& l : latencies) all.insert(all.end(), l.begin(), l.end());
  std::printf("\n%d clients x %d requests (show/ls/ping): %d answered, %d lost, %.2f s, %.0f requests/s, "
              "latency p50 %.2f ms, p99 %.2f ms, max %.2f ms\n",
              clients, requests, answered.load(), lost.load(), load_s, answered.load() / load_s,
              all.empty() ? 0.0 : percentile(all, 0.5), all.empty() ? 0.0 : percentile(all, 0.99),
              all.empty() ? 0.0 : percentile(all, 1.0));
  if (running_jobs > 0) std::printf("answered while the jobs ran: %d\n", answered_while_jobs_ran.load());
  if (running_jobs > 0 && loaded_rates) {
    std::printf("\nrunning jobs (demo-2d, 1 thread each), grain_steps_per_s:\n");
    for (std::size_t k = 0; k < idle_rates.size(); ++k) {
      std::printf("  job %zu: idle daemon %.4g, under the load %.4g, ratio %.3f\n", k + 1, idle_rates[k],
                  (*loaded_rates)[k], (*loaded_rates)[k] / idle_rates[k]);
    }
  }
  ::kill(pid, SIGTERM);
  ::waitpid(pid, nullptr, 0);
  if (!std::getenv("PILEFLOW_BENCH_KEEP")) std::filesystem::remove_all(dir);
  return lost.load() == 0 ? 0 : 1;
}
