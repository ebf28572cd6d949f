// Figures: python/numfrac_plot (matplotlib) in a child process.
#include "io/figure.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

namespace numfrac {
namespace {

bool is_file(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

// The folder that holds numfrac_plot/, or "" with *why saying where it was looked for.
std::string plot_module_folder(std::string* why) {
  namespace fs = std::filesystem;
  const auto holds_module = [](const fs::path& folder) { return is_file(folder / "numfrac_plot" / "__main__.py"); };
  if (const char* env = std::getenv("NUMFRAC_PLOT"); env && *env) {
    if (holds_module(env)) return env;
    *why = std::string("NUMFRAC_PLOT=") + env + " holds no numfrac_plot/__main__.py";
    return "";
  }
  std::vector<fs::path> folders;
  std::error_code ec;
  const fs::path executable = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) folders.push_back((executable.parent_path() / NUMFRAC_PLOT_INSTALLED_RELATIVE).lexically_normal());
  folders.emplace_back(NUMFRAC_PLOT_SOURCE_DIR);
  for (const fs::path& folder : folders)
    if (holds_module(folder)) return folder.string();
  *why = "the numfrac_plot module is in none of";
  for (const fs::path& folder : folders) *why += ' ' + folder.string();
  *why += " (set NUMFRAC_PLOT to the folder that holds numfrac_plot/)";
  return "";
}

// The child's environment: ours, with the module's folder first on PYTHONPATH, the file-only backend, and no
// bytecode written next to the module (an installed copy may be read-only).
std::vector<std::string> child_environment(const std::string& module_folder) {
  std::vector<std::string> env;
  std::string python_path = "PYTHONPATH=" + module_folder;
  for (char** e = environ; *e; ++e) {
    const std::string entry = *e;
    if (entry.rfind("PYTHONPATH=", 0) == 0) {
      if (entry.size() > 11) python_path += ':' + entry.substr(11);
    } else if (entry.rfind("MPLBACKEND=", 0) != 0 && entry.rfind("PYTHONDONTWRITEBYTECODE=", 0) != 0) {
      env.push_back(entry);
    }
  }
  env.push_back(python_path);
  env.push_back("MPLBACKEND=Agg");
  env.push_back("PYTHONDONTWRITEBYTECODE=1");
  return env;
}

std::string last_line(const std::string& text) {
  const std::size_t end = text.find_last_not_of(" \t\r\n");
  if (end == std::string::npos) return "";
  const std::size_t newline = text.find_last_of('\n', end);
  const std::size_t begin = newline == std::string::npos ? 0 : newline + 1;
  return text.substr(begin, end + 1 - begin);
}

}  // namespace

bool draw_figure(const std::string& figure, const std::string& directory, const std::string& png,
                 const std::vector<std::string>& options, std::string* message) {
  // A figure that was not drawn is absent: neither a partial one nor one left from an earlier call.
  const auto fail = [&](const std::string& reason) {
    std::error_code ec;
    std::filesystem::remove(png + ".tmp", ec);
    std::filesystem::remove(png, ec);
    *message = reason;
    return false;
  };
  std::string reason;
  const std::string module_folder = plot_module_folder(&reason);
  if (module_folder.empty()) return fail(reason);

  const char* python_env = std::getenv("NUMFRAC_PYTHON");
  const bool from_env = python_env && *python_env;
  const std::string configured = NUMFRAC_PYTHON_CONFIGURED;
  const std::string python = from_env                                                       ? python_env
                             : !configured.empty() && access(configured.c_str(), X_OK) == 0 ? configured
                                                                                            : "python3";
  // "--out=" and "--" keep a path that starts with '-' from reading as an option.
  std::vector<std::string> args = {python, "-m", "numfrac_plot", figure, "--out=" + png};
  args.insert(args.end(), options.begin(), options.end());
  args.insert(args.end(), {"--", directory});
  const std::vector<std::string> env = child_environment(module_folder);
  std::vector<char*> argv, envp;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  for (const std::string& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  argv.push_back(nullptr);
  envp.push_back(nullptr);

  // stdin from /dev/null; stdout and stderr into one pipe, kept for the reason of a failure.
  int out[2];
  if (pipe2(out, O_CLOEXEC) != 0) return fail(std::string("cannot make a pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out[1], 1);
  posix_spawn_file_actions_adddup2(&actions, out[1], 2);
  pid_t child = 0;
  const int spawned = posix_spawnp(&child, python.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  close(out[1]);
  if (spawned != 0) {
    close(out[0]);
    if (from_env) return fail("cannot run NUMFRAC_PYTHON=" + python + ": " + std::strerror(spawned));
    if (spawned == ENOENT)
      return fail(python + " is not installed (not found" + (python == "python3" ? " on PATH)" : ")"));
    return fail("cannot run " + python + ": " + std::strerror(spawned));
  }
  std::string output;
  char buffer[4096];
  for (;;) {
    const ssize_t got = read(out[0], buffer, sizeof buffer);
    if (got > 0) {
      output.append(buffer, static_cast<std::size_t>(got));
      if (output.size() > 65536) output.erase(0, output.size() - 16384);  // only the tail says why
    } else if (got == 0 || errno != EINTR) {
      break;
    }
  }
  close(out[0]);
  int status = 0;
  while (waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  const std::string said = last_line(output);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0 && is_file(png)) {
    *message = said;
    return true;
  }
  if (!said.empty()) return fail(said);
  if (WIFSIGNALED(status))
    return fail(python + " -m numfrac_plot was killed by signal " + std::to_string(WTERMSIG(status)));
  return fail(python + " -m numfrac_plot exited with status " + std::to_string(WEXITSTATUS(status)) + " and no PNG");
}

}  // namespace numfrac
