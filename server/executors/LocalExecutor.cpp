#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <mutex>

#include "Executor.hpp"

extern char** environ;

namespace granular::server {

std::string ExitStatus::describe() const {
  std::string text;
  if (detached) {
    text = "left running without the daemon";
  } else if (exited) {
    text = "exit code " + std::to_string(code);
  } else if (signal != 0) {
    const char* name = sigabbrev_np(signal);
    text = "killed by signal " + std::to_string(signal) +
           (name != nullptr ? std::string(" (SIG") + name + ")" : std::string());
  }
  if (reason.empty()) return text.empty() ? "ended for an unknown reason" : text;
  return text.empty() ? reason : text + "; " + reason;
}

namespace {

constexpr std::size_t kReadChunk = 4096;

/// True when `pid` has ended and waits to be reaped (state Z in /proc/PID/stat).
bool isZombie(pid_t pid) {
  char path[64];
  std::snprintf(path, sizeof path, "/proc/%d/stat", static_cast<int>(pid));
  std::FILE* file = std::fopen(path, "re");
  if (file == nullptr) return false;
  char text[512] = {};
  const std::size_t n = std::fread(text, 1, sizeof text - 1, file);
  std::fclose(file);
  const char* close = std::strrchr(text, ')');  // the command name may hold spaces and ')'
  return n > 0 && close != nullptr && close[1] == ' ' && close[2] == 'Z';
}

/// A child process with its stdout pipe.
class LocalExecution : public Execution {
 public:
  LocalExecution(pid_t pid, int stdoutFd) : m_pid(pid), m_fd(stdoutFd) {}
  ~LocalExecution() override {
    if (!m_reaped) {
      ::kill(m_pid, SIGKILL);
      wait();
    }
    if (m_fd >= 0) ::close(m_fd);
  }

  std::int64_t pid() const override { return m_pid; }

  bool readLine(std::string& line) override {
    for (;;) {
      const auto newline = m_buffer.find('\n');
      if (newline != std::string::npos) {
        line.assign(m_buffer, 0, newline);
        m_buffer.erase(0, newline + 1);
        return true;
      }
      if (m_fd < 0) {
        if (m_buffer.empty()) return false;
        line = std::move(m_buffer);
        m_buffer.clear();
        return true;
      }
      char chunk[kReadChunk];
      const ssize_t n = ::read(m_fd, chunk, sizeof chunk);
      if (n > 0) {
        m_buffer.append(chunk, static_cast<std::size_t>(n));
      } else if (n == 0 || errno != EINTR) {
        ::close(m_fd);
        m_fd = -1;
      }
    }
  }

  ExitStatus wait() override {
    std::lock_guard lock(m_mutex);
    if (!m_reaped) {
      int status = 0;
      pid_t r = 0;
      do {
        r = ::waitpid(m_pid, &status, 0);
      } while (r < 0 && errno == EINTR);
      m_reaped = true;
      if (r == m_pid) {
        if (WIFEXITED(status)) {
          m_status.exited = true;
          m_status.code = WEXITSTATUS(status);
        } else if (WIFSIGNALED(status)) {
          m_status.signal = WTERMSIG(status);
        }
      }
    }
    return m_status;
  }

  void cancel() override { signal(SIGKILL); }
  void release() override { signal(SIGTERM); }
  void abandon() override { signal(SIGKILL); }

  bool killOrphans() override {
    // a zombie is dead but not reaped: its pid, and so its process group's id, is not reused
    if (m_reaped || !isZombie(m_pid)) return false;
    return ::kill(-m_pid, SIGKILL) == 0;
  }

 private:
  void signal(int signalNumber) {
    // m_reaped is read without the lock on purpose: wait() may be blocked holding it; a pid is
    // not reused before it is reaped, so signalling an unreaped child is always safe.
    if (!m_reaped) ::kill(m_pid, signalNumber);
  }

  pid_t m_pid;
  int m_fd;
  std::string m_buffer;
  std::mutex m_mutex;
  std::atomic<bool> m_reaped{false};
  ExitStatus m_status;
};

/// Writes a decimal number with write(2) only (async-signal-safe, for the child).
void writeNumber(int fd, long value) {
  char digits[24];
  int n = 0;
  do {
    digits[n++] = static_cast<char>('0' + value % 10);
    value /= 10;
  } while (value > 0 && n < 23);
  char out[24];
  for (int k = 0; k < n; ++k) out[k] = digits[n - 1 - k];
  out[n] = '\n';
  [[maybe_unused]] const ssize_t written = ::write(fd, out, static_cast<std::size_t>(n + 1));
}

}  // namespace

std::unique_ptr<Execution> LocalExecutor::start(const LaunchSpec& spec, std::error_code& error,
                                                std::string& /*message*/) {
  // everything the child needs is prepared before fork: after it only syscalls run
  std::vector<std::string> argvStorage;
  argvStorage.push_back(spec.program.string());
  argvStorage.insert(argvStorage.end(), spec.arguments.begin(), spec.arguments.end());
  std::vector<char*> argv;
  for (auto& a : argvStorage) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> envStorage;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) envStorage.emplace_back(*e);
  envStorage.insert(envStorage.end(), spec.environment.begin(), spec.environment.end());
  std::vector<char*> envp;
  for (auto& e : envStorage) envp.push_back(e.data());
  envp.push_back(nullptr);

  int pipeFds[2];
  if (::pipe2(pipeFds, O_CLOEXEC) != 0) {
    error = std::error_code(errno, std::generic_category());
    return nullptr;
  }
  const int logFd =
      ::open(spec.logFile.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644);
  const int lockFd = ::open(spec.lockFile.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  const int nullFd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  auto closeAll = [&] {
    for (int fd : {pipeFds[0], pipeFds[1], logFd, lockFd, nullFd}) {
      if (fd >= 0) ::close(fd);
    }
  };
  if (logFd < 0 || lockFd < 0 || nullFd < 0) {
    error = std::error_code(errno, std::generic_category());
    closeAll();
    return nullptr;
  }
  // the daemon's niceness plus the offset, read before the fork (getpriority returns -1
  // both as a value and as an error; errno tells them apart)
  errno = 0;
  const int ownNice = ::getpriority(PRIO_PROCESS, 0);
  const int workerNice = (errno == 0 ? ownNice : 0) + m_niceOffset;
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    error = std::error_code(errno, std::generic_category());
    closeAll();
    return nullptr;
  }
  if (pid == 0) {
    // child: own process group, SIGTERM when the daemon dies, default signal mask
    ::setpgid(0, 0);
    ::setpriority(PRIO_PROCESS, 0, std::min(workerNice, 19));
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(kExitLockHeld);
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    ::dup2(nullFd, 0);
    ::dup2(pipeFds[1], 1);
    ::dup2(logFd, 2);
    ::dup2(lockFd, 3);  // dup2 clears close-on-exec: the lock lives as long as the worker
    ::close_range(4, ~0U, 0);
    if (::flock(3, LOCK_EX | LOCK_NB) != 0) ::_exit(kExitLockHeld);
    if (::ftruncate(3, 0) == 0) writeNumber(3, static_cast<long>(::getpid()));
    ::execve(argv[0], argv.data(), envp.data());
    ::_exit(kExitExecFailed);
  }
  ::close(pipeFds[1]);
  ::close(logFd);
  ::close(lockFd);
  ::close(nullFd);
  return std::make_unique<LocalExecution>(pid, pipeFds[0]);
}

}  // namespace granular::server
