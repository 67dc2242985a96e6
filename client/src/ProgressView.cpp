#include "granular/client/ProgressView.hpp"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "granular/client/TextTable.hpp"

namespace granular::client {

namespace {

std::string fixed(double value, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  return buf;
}

/// Cuts text to `width` display columns (UTF-8 aware), marking the cut with "~".
std::string clip(const std::string& text, std::size_t width) {
  if (displayWidth(text) <= width) return text;
  std::string out;
  std::size_t columns = 0;
  for (const char ch : text) {
    const bool start = (static_cast<unsigned char>(ch) & 0xC0) != 0x80;
    if (start && columns + 1 >= width) break;
    if (start) ++columns;
    out += ch;
  }
  return out + "~";
}

std::string padRight(const std::string& text, std::size_t width) {
  const std::size_t w = displayWidth(text);
  return w >= width ? text : text + std::string(width - w, ' ');
}

std::string shortId(const std::string& id) { return id.substr(0, 12); }

}  // namespace

std::string formatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto s = static_cast<long long>(std::llround(seconds));
  char buf[32];
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%llds", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%lldm%02llds", s / 60, s % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lldh%02lldm", s / 3600, (s % 3600) / 60);
  }
  return buf;
}

std::string formatRate(double perSecond) {
  if (!std::isfinite(perSecond) || perSecond < 0) return "?";
  if (perSecond >= 1e9) return fixed(perSecond / 1e9, 1) + "G";
  if (perSecond >= 1e6) return fixed(perSecond / 1e6, 1) + "M";
  if (perSecond >= 1e3) return fixed(perSecond / 1e3, 1) + "k";
  return fixed(perSecond, 0);
}

bool isTerminal(std::FILE* stream) { return ::isatty(::fileno(stream)) == 1; }

std::size_t terminalWidth(std::FILE* stream) {
  winsize size{};
  if (::ioctl(::fileno(stream), TIOCGWINSZ, &size) == 0 && size.ws_col > 10) return size.ws_col;
  return 100;
}

ProgressView::ProgressView(std::FILE* out, bool terminal)
    : m_out(out), m_terminal(terminal), m_start(Clock::now()) {}

std::optional<double> ProgressView::etaSeconds(const JobProgress& job) {
  if (job.state != "running" || job.stepsMax <= 0) return std::nullopt;
  const double remaining = static_cast<double>(std::max<std::int64_t>(job.stepsMax - job.step, 0));
  // the step rate seen since this view first saw the job running: what the user waits for
  if (const auto it = m_seen.find(job.id); it != m_seen.end()) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - it->second.firstAt).count();
    const auto done = static_cast<double>(job.step - it->second.firstStep);
    if (elapsed >= kMinRateWindow.count() && done > 0) return remaining * elapsed / done;
  }
  // too early for that: the engine's own rate
  if (job.particleStepsPerSecond && *job.particleStepsPerSecond > 0 && job.particles > 0) {
    return remaining * static_cast<double>(job.particles) / *job.particleStepsPerSecond;
  }
  return std::nullopt;
}

std::string ProgressView::progressText(const JobProgress& job, bool compact) {
  std::string text;
  if (job.state == "running") {
    text = fixed(100.0 * job.fraction, 1) + "%";
    if (job.stepsMax > 0) {
      text += "  step " + std::to_string(job.step) + "/" + std::to_string(job.stepsMax);
    }
    if (job.particleStepsPerSecond) {
      text += "  " + formatRate(*job.particleStepsPerSecond) +
              (compact ? " p-steps/s" : " particle-steps/s");
    }
    // the step limit is the settle time limit; most runs settle before it
    if (const auto eta = etaSeconds(job)) text += "  ETA<=" + formatDuration(*eta);
  } else if (job.state == "succeeded") {
    text = "done";
    if (job.wallSeconds) text += " in " + formatDuration(*job.wallSeconds);
    if (job.stepsMax > 0 || job.step > 0) text += "  " + std::to_string(job.step) + " steps";
  } else if (job.state == "failed") {
    text = job.error.empty() ? std::string("no diagnostic") : job.error;
  } else if (job.state == "cancelled") {
    text = "cancelled";
  } else if (job.state == "queued") {
    text = "waiting for a worker";
  } else {
    text = job.state;
  }
  return text;
}

std::string ProgressView::barLine(const JobProgress& job, std::size_t labelWidth,
                                  std::size_t width) {
  double fill = job.state == "succeeded" ? 1.0 : std::clamp(job.fraction, 0.0, 1.0);
  const int filled = static_cast<int>(std::floor(fill * kBarWidth));
  std::string bar(1, '[');
  bar.append(static_cast<std::size_t>(filled), '#');
  bar.append(static_cast<std::size_t>(kBarWidth - filled), '.');
  bar += ']';
  std::string line = shortId(job.id) + "  ";
  if (labelWidth > 0) line += padRight(job.label, labelWidth) + "  ";
  line += padRight(job.state, 9) + " " + bar + " " + progressText(job, true);
  return clip(line, width - 1);
}

std::string ProgressView::plainLine(const JobProgress& job) {
  const double elapsed = std::chrono::duration<double>(Clock::now() - m_start).count();
  std::string line(1, '[');
  line += padRight(formatDuration(elapsed), 6);
  line += "] job ";
  line += job.id;
  if (!job.label.empty()) line += " (" + job.label + ")";
  line += " " + job.state;
  const std::string detail = progressText(job, false);
  if (!detail.empty() && detail != job.state) line += ": " + detail;
  return line;
}

void ProgressView::update(const std::string& headline, const std::vector<JobProgress>& jobs) {
  const auto now = Clock::now();
  for (const auto& job : jobs) {
    auto [it, inserted] = m_seen.try_emplace(job.id);
    if (inserted || (it->second.state != "running" && job.state == "running")) {
      it->second.firstAt = now;
      it->second.firstStep = job.step;
    }
  }
  if (m_terminal) {
    drawTerminal(headline, jobs);
  } else {
    drawPlain(headline, jobs);
  }
  for (const auto& job : jobs) m_seen[job.id].state = job.state;
  std::fflush(m_out);
}

void ProgressView::drawTerminal(const std::string& headline, const std::vector<JobProgress>& jobs) {
  const std::size_t width = terminalWidth(m_out);
  std::vector<const JobProgress*> shown;
  // running jobs first when they do not all fit, then the others in their order
  if (jobs.size() <= kMaxBars) {
    for (const auto& j : jobs) shown.push_back(&j);
  } else {
    for (const auto& j : jobs)
      if (j.state == "running" && shown.size() < kMaxBars) shown.push_back(&j);
    for (const auto& j : jobs)
      if (j.state != "running" && shown.size() < kMaxBars) shown.push_back(&j);
  }
  std::size_t labelWidth = 0;
  for (const auto* j : shown) labelWidth = std::max(labelWidth, displayWidth(j->label));
  labelWidth = std::min<std::size_t>(labelWidth, 32);

  std::vector<std::string> lines;
  const double elapsed = std::chrono::duration<double>(Clock::now() - m_start).count();
  lines.push_back(clip(headline + "  (" + formatDuration(elapsed) + ")", width - 1));
  for (const auto* j : shown) lines.push_back(barLine(*j, labelWidth, width));
  if (shown.size() < jobs.size()) {
    lines.push_back("... and " + std::to_string(jobs.size() - shown.size()) + " more jobs");
  }
  std::string frame;
  if (m_linesDrawn > 0) frame += "\x1b[" + std::to_string(m_linesDrawn) + "A";  // back to the top
  for (const auto& l : lines) frame += "\r\x1b[2K" + l + "\n";
  // a shorter frame than the last one: clear what is left below
  for (int k = static_cast<int>(lines.size()); k < m_linesDrawn; ++k) frame += "\r\x1b[2K\n";
  const int drawn = std::max<int>(static_cast<int>(lines.size()), m_linesDrawn);
  std::fputs(frame.c_str(), m_out);
  m_linesDrawn = drawn;
}

void ProgressView::drawPlain(const std::string& headline, const std::vector<JobProgress>& jobs) {
  const auto now = Clock::now();
  if (headline != m_lastHeadline) {
    std::fprintf(m_out, "%s\n", headline.c_str());
    m_lastHeadline = headline;
  }
  for (const auto& job : jobs) {
    Seen& seen = m_seen[job.id];
    const bool changed = seen.state != job.state;
    const bool due = job.state == "running" && now - seen.lastLineAt >= kPlainInterval;
    if (changed || due) {
      std::fprintf(m_out, "%s\n", plainLine(job).c_str());
      seen.lastLineAt = now;
    }
  }
}

}  // namespace granular::client
