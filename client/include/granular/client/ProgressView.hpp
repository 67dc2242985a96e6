#pragma once
/// Progress of running jobs for `submit --wait` and `status --watch`: on a terminal one bar per
/// job redrawn in place (steps done, particle-steps per second, ETA); elsewhere plain lines,
/// one per state change and one per running job every few seconds.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace granular::client {

/// What the view shows of one job (from GET /v1/jobs or /v1/jobs/{id}).
struct JobProgress {
  std::string id;
  std::string label;  ///< what tells it apart in its study, e.g. "mu=0.1 seed=2"; may be empty
  std::string state;  ///< queued | running | succeeded | failed | cancelled
  double fraction = 0.0;
  std::int64_t step = 0;
  std::int64_t stepsMax = 0;
  std::optional<double> particleStepsPerSecond;
  std::int64_t particles = 0;  ///< mobile particles (params.n), for the ETA
  std::optional<double> wallSeconds;
  std::string error;  ///< one line, for failed jobs

  /// queued or running.
  bool pending() const { return state == "queued" || state == "running"; }
};

/// Draws the progress of a set of jobs, either as bars (terminal) or as plain lines.
class ProgressView {
 public:
  /// Most job bars drawn at once; the rest are summarised in one line.
  static constexpr std::size_t kMaxBars = 40;
  /// Width of a bar's fill, in characters.
  static constexpr int kBarWidth = 24;
  /// On a non-terminal, a running job's progress line is repeated at most this often.
  static constexpr std::chrono::seconds kPlainInterval{10};
  /// The ETA uses the step rate observed over at least this long, else the engine's rate.
  /// It is the time to the settle time limit (steps_max), an upper bound: most runs settle
  /// earlier, and analysis and ingest follow.
  static constexpr std::chrono::seconds kMinRateWindow{3};

  /// `terminal`: draw bars with ANSI cursor movement; otherwise plain lines.
  ProgressView(std::FILE* out, bool terminal);

  /// Shows the current state. `headline` summarises the whole set (e.g. the study).
  void update(const std::string& headline, const std::vector<JobProgress>& jobs);

 private:
  using Clock = std::chrono::steady_clock;
  struct Seen {
    std::string state;
    Clock::time_point firstAt;
    std::int64_t firstStep = 0;
    Clock::time_point lastLineAt;
  };

  std::string barLine(const JobProgress& job, std::size_t labelWidth, std::size_t width);
  std::string plainLine(const JobProgress& job);
  std::string progressText(const JobProgress& job, bool compact);
  std::optional<double> etaSeconds(const JobProgress& job);
  void drawTerminal(const std::string& headline, const std::vector<JobProgress>& jobs);
  void drawPlain(const std::string& headline, const std::vector<JobProgress>& jobs);

  std::FILE* m_out;
  bool m_terminal;
  Clock::time_point m_start;
  int m_linesDrawn = 0;
  std::string m_lastHeadline;
  std::map<std::string, Seen> m_seen;
};

/// "42s", "3m12s", "1h02m".
std::string formatDuration(double seconds);
/// 2.1e6 → "2.1M", 950 → "950".
std::string formatRate(double perSecond);
/// Whether the stream is a terminal.
bool isTerminal(std::FILE* stream);
/// Terminal width of the stream, or 100 when unknown.
std::size_t terminalWidth(std::FILE* stream);

}  // namespace granular::client
