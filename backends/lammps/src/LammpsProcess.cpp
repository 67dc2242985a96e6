#include "granular/lammps/LammpsProcess.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace granular::lammps {
namespace {

std::string env(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::string(v) : std::string(fallback);
}

bool isExecutableFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(path.c_str(), X_OK) == 0;
}

}  // namespace

LaunchConfig LaunchConfig::fromEnvironment() {
  LaunchConfig c;
  c.lmp = env("GRANULAR_LMP", "lmp");
  c.mpirun = env("GRANULAR_MPIRUN", "mpirun");
  c.srun = env("GRANULAR_SRUN", "srun");
  std::istringstream args(env("GRANULAR_MPIRUN_ARGS", ""));
  for (std::string a; args >> a;) c.mpirunArgs.push_back(a);
  c.insideSlurm = std::getenv("SLURM_JOB_ID") != nullptr;
  return c;
}

std::vector<std::string> launchCommand(const LaunchConfig& c, int ranks, const std::string& deck,
                                       const std::string& log) {
  std::vector<std::string> cmd;
  if (c.insideSlurm) {
    cmd = {c.srun, "--mpi=pmix", "-n", std::to_string(ranks)};
  } else if (ranks > 1) {
    cmd = {c.mpirun};
    cmd.insert(cmd.end(), c.mpirunArgs.begin(), c.mpirunArgs.end());
    cmd.insert(cmd.end(), {"-np", std::to_string(ranks)});
  }
  cmd.insert(cmd.end(), {c.lmp, "-in", deck, "-log", log, "-screen", "none", "-nocite"});
  return cmd;
}

std::string findExecutable(const std::string& program) {
  if (program.empty()) return "";
  if (program.find('/') != std::string::npos) return isExecutableFile(program) ? program : "";
  std::istringstream path(env("PATH", "/usr/local/bin:/usr/bin:/bin"));
  for (std::string dir; std::getline(path, dir, ':');) {
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + program;
    if (isExecutableFile(candidate)) return candidate;
  }
  return "";
}

ProcessOutcome runProcess(const std::vector<std::string>& argv, const std::string& directory,
                          const std::string& outputFile, const std::function<void()>& poll,
                          const std::function<bool()>& cancelled) {
  if (argv.empty()) throw std::runtime_error("runProcess: empty command");
  // the environment: ours, plus what Open MPI needs to run as root in a container, and one
  // OpenMP thread per rank (LAMMPS warns otherwise)
  std::vector<std::string> envStrings;
  for (char** e = environ; *e != nullptr; ++e) envStrings.emplace_back(*e);
  auto addEnv = [&](const std::string& name, const std::string& value) {
    if (std::getenv(name.c_str()) == nullptr) envStrings.push_back(name + "=" + value);
  };
  if (::geteuid() == 0) {
    addEnv("OMPI_ALLOW_RUN_AS_ROOT", "1");
    addEnv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
  }
  addEnv("OMP_NUM_THREADS", "1");
  std::vector<char*> envp;
  for (std::string& s : envStrings) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::vector<std::string> args(argv);
  std::vector<char*> argp;
  for (std::string& a : args) argp.push_back(a.data());
  argp.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attr;
  posix_spawn_file_actions_init(&actions);
  posix_spawnattr_init(&attr);
  posix_spawn_file_actions_addchdir_np(&actions, directory.c_str());
  posix_spawn_file_actions_addopen(&actions, 1, outputFile.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawnattr_setpgroup(&attr, 0);
  sigset_t defaults;
  sigemptyset(&defaults);
  sigaddset(&defaults, SIGTERM);
  sigaddset(&defaults, SIGINT);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGDEF);

  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argp[0], &actions, &attr, argp.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  }

  ProcessOutcome outcome;
  auto killedAt = std::chrono::steady_clock::time_point{};
  for (;;) {
    int status = 0;
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) {
      if (WIFEXITED(status)) outcome.exitCode = WEXITSTATUS(status);
      if (WIFSIGNALED(status)) outcome.signal = WTERMSIG(status);
      break;
    }
    if (done < 0 && errno != EINTR) throw std::runtime_error("waitpid failed");
    if (poll) poll();
    const auto now = std::chrono::steady_clock::now();
    if (!outcome.cancelled && cancelled && cancelled()) {
      outcome.cancelled = true;
      ::kill(-pid, SIGTERM);
      killedAt = now;
    } else if (outcome.cancelled && now - killedAt > std::chrono::seconds(5)) {
      ::kill(-pid, SIGKILL);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  // ranks left behind by a launcher that died
  if (outcome.cancelled || outcome.exitCode != 0) ::kill(-pid, SIGKILL);
  if (poll) poll();
  outcome.wallSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return outcome;
}

}  // namespace granular::lammps
