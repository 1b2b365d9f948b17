#include "client/plotting.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <iterator>

extern char** environ;

namespace pileflow::client {

std::string number(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

proto::Reply fetch_export(const CommonOptions& common, std::int64_t id, bool snapshots, bool lammps) {
  Connection connection(common.resolved());
  proto::Request request;
  request.mutable_export_()->set_id(id);
  request.mutable_export_()->set_snapshots(snapshots);
  request.mutable_export_()->set_lammps(lammps);
  auto reply = connection.call(request);
  if (reply.jobs_size() != 1) throw std::runtime_error("pileflowd sent no job with the export");
  return reply;
}

// gnuplot's own messages go to LOG beside the script, not to the terminal; a failure
// quotes the end of it.
void run_gnuplot(const fs::path& script) {
  const std::string program = "gnuplot";
  const std::string path = script.string();
  const fs::path log = fs::path(script).replace_extension(".log");
  std::vector<char*> argv = {const_cast<char*>(program.c_str()), const_cast<char*>(path.c_str()), nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) throw std::runtime_error("cannot start gnuplot; install it (scripts/setup installs gnuplot-nox)");
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::ifstream in(log);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.size() > 800) text = "..." + text.substr(text.size() - 800);
    throw std::runtime_error(
        "gnuplot failed on " + path +
        (WIFEXITED(status) && WEXITSTATUS(status) == 127 ? " (gnuplot not found; scripts/setup installs gnuplot-nox)"
                                                         : ": " + text));
  }
}

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::string label(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.4g", v);
  return buffer;
}

std::string header(const fs::path& png, const std::string& title, const std::string& x, const std::string& y) {
  return "set output " + quoted(png.string()) + "\nset title " + quoted(title) + "\nset xlabel " + quoted(x) +
         "\nset ylabel " + quoted(y) + "\nset key below\n";
}

}  // namespace pileflow::client
