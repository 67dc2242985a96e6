#include "Command.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

extern char** environ;

namespace granular::server {

namespace {

constexpr std::size_t kReadChunk = 65536;
constexpr std::size_t kMaxDescribedBytes = 500;

std::string firstLines(const std::string& text) {
  std::string out = text.substr(0, kMaxDescribedBytes);
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  for (char& c : out) {
    if (c == '\n') c = ' ';
  }
  return out;
}

}  // namespace

std::string CommandResult::describe() const {
  if (startError) return "could not start: " + startError.message();
  std::string text = timedOut ? "timed out"
                     : exited ? "exit code " + std::to_string(code)
                              : "killed by a signal";
  const std::string detail = firstLines(err.empty() ? out : err);
  return detail.empty() ? text : text + ": " + detail;
}

CommandResult runCommand(const std::vector<std::string>& argvIn,
                         const std::vector<std::string>& environment, double timeoutSeconds) {
  CommandResult result;
  if (argvIn.empty()) {
    result.startError = std::make_error_code(std::errc::invalid_argument);
    return result;
  }
  // everything the child needs is prepared before fork: after it only syscalls run
  std::vector<std::string> argvStorage = argvIn;
  std::vector<char*> argv;
  for (auto& a : argvStorage) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> envStorage;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    const std::string entry(*e);
    const std::string name = entry.substr(0, entry.find('='));
    bool overridden = false;
    for (const auto& extra : environment) {
      overridden = overridden || extra.substr(0, extra.find('=')) == name;
    }
    if (!overridden) envStorage.push_back(entry);
  }
  envStorage.insert(envStorage.end(), environment.begin(), environment.end());
  std::vector<char*> envp;
  for (auto& e : envStorage) envp.push_back(e.data());
  envp.push_back(nullptr);

  int outPipe[2] = {-1, -1};
  int errPipe[2] = {-1, -1};
  if (::pipe2(outPipe, O_CLOEXEC) != 0 || ::pipe2(errPipe, O_CLOEXEC) != 0) {
    result.startError = std::error_code(errno, std::generic_category());
    for (int fd : {outPipe[0], outPipe[1], errPipe[0], errPipe[1]}) {
      if (fd >= 0) ::close(fd);
    }
    return result;
  }
  const int nullFd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const pid_t pid = ::fork();
  if (pid < 0) {
    result.startError = std::error_code(errno, std::generic_category());
    for (int fd : {outPipe[0], outPipe[1], errPipe[0], errPipe[1], nullFd}) {
      if (fd >= 0) ::close(fd);
    }
    return result;
  }
  if (pid == 0) {
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::signal(SIGPIPE, SIG_DFL);
    if (nullFd >= 0) ::dup2(nullFd, 0);
    ::dup2(outPipe[1], 1);
    ::dup2(errPipe[1], 2);
    ::close_range(3, ~0U, 0);
    ::execvpe(argv[0], argv.data(), envp.data());
    const char message[] = "exec failed\n";
    [[maybe_unused]] const ssize_t w = ::write(2, message, sizeof message - 1);
    ::_exit(127);
  }
  ::close(outPipe[1]);
  ::close(errPipe[1]);
  if (nullFd >= 0) ::close(nullFd);

  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(timeoutSeconds);
  pollfd fds[2] = {{outPipe[0], POLLIN, 0}, {errPipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&result.out, &result.err};
  int open = 2;
  while (open > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      result.timedOut = true;
      ::kill(pid, SIGKILL);
      break;
    }
    const int n = ::poll(fds, 2, static_cast<int>(left.count()));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    for (int k = 0; k < 2; ++k) {
      if (fds[k].fd < 0 || fds[k].revents == 0) continue;
      char chunk[kReadChunk];
      const ssize_t got = ::read(fds[k].fd, chunk, sizeof chunk);
      if (got > 0) {
        sinks[k]->append(chunk, static_cast<std::size_t>(got));
      } else if (got == 0 || errno != EINTR) {
        ::close(fds[k].fd);
        fds[k].fd = -1;
        --open;
      }
    }
  }
  for (auto& f : fds) {
    if (f.fd >= 0) ::close(f.fd);
  }
  int status = 0;
  pid_t r = 0;
  do {
    r = ::waitpid(pid, &status, 0);
  } while (r < 0 && errno == EINTR);
  if (r == pid && WIFEXITED(status)) {
    result.exited = true;
    result.code = WEXITSTATUS(status);
  }
  return result;
}

}  // namespace granular::server
