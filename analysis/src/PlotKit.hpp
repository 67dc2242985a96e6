#pragma once
// Drawing primitives of the pictures (private to analysis/): the in-memory svg Figure, axes,
// legends, polylines and the pictures of the first set of statistics. Draw only while holding
// plplotMutex().

#include <plstream.h>
#include <sys/types.h>

#include <cstdio>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// PLplot keeps global state: one picture at a time, process-wide.
std::mutex& plplotMutex();

// colour map 0 indices set by Figure
constexpr PLINT kWhite = 0, kBlack = 1, kRed = 2, kBlue = 3, kGreen = 4, kOrange = 5, kPurple = 6,
                kGrey = 7;
constexpr PLINT kSeriesColours[] = {kBlue, kRed, kGreen, kOrange, kPurple, kBlack, kGrey};

/// printf-style formatting of one number.
std::string format(const char* pattern, double value);

/// One SVG picture drawn in memory: a PLplot stream on the svg device whose output file is a
/// cookie stream appending to a string; svg() ends the stream (which writes the closing tags)
/// and returns the text. Construct only under plplotMutex().
class Figure {
 public:
  Figure(PLINT width, PLINT height, PLINT columns = 1) {
    static const cookie_io_functions_t kAppend = {nullptr, &Figure::append, nullptr,
                                                  &Figure::close};
    m_file = fopencookie(this, "w", kAppend);
    if (!m_file) throw std::runtime_error("plots: cannot open an in-memory stream");
    m_stream = std::make_unique<plstream>();
    m_stream->sdev("svg");
    m_stream->sfile(m_file);
    m_stream->spage(0, 0, width, height, 0, 0);
    const PLINT r[] = {255, 0, 214, 31, 44, 255, 148, 127};
    const PLINT g[] = {255, 0, 39, 119, 160, 127, 103, 127};
    const PLINT b[] = {255, 0, 40, 180, 44, 14, 189, 127};
    m_stream->scmap0(r, g, b, 8);
    m_stream->ssub(columns, 1);
    m_stream->init();
    m_stream->schr(0.0, 0.85);
    m_stream->col0(kBlack);
  }
  Figure(const Figure&) = delete;
  Figure& operator=(const Figure&) = delete;
  ~Figure() { finish(); }
  plstream& operator*() { return *m_stream; }
  plstream* operator->() { return m_stream.get(); }

  /// Ends the picture and returns its SVG text.
  std::string svg() {
    finish();
    return std::move(m_text);
  }

 private:
  /// Ends the PLplot stream (the svg driver closes its file itself) and closes the file if
  /// the driver did not.
  void finish() {
    m_stream.reset();
    if (m_file && !m_closed) std::fclose(m_file);
    m_file = nullptr;
  }
  static ssize_t append(void* cookie, const char* data, size_t size) {
    static_cast<Figure*>(cookie)->m_text.append(data, size);
    return static_cast<ssize_t>(size);
  }
  static int close(void* cookie) {
    static_cast<Figure*>(cookie)->m_closed = true;
    return 0;
  }

  std::FILE* m_file = nullptr;
  bool m_closed = false;
  std::string m_text;
  std::unique_ptr<plstream> m_stream;
};

/// Axes with a box, ticks and labels on a fresh (sub)page; logY draws a log10 y axis.
void axes(Figure& fig, double xmin, double xmax, double ymin, double ymax, bool logY,
          const std::string& xlabel, const std::string& ylabel, const std::string& title);

/// A legend of lines and/or symbols in the upper right corner.
struct LegendEntry {
  std::string text;
  PLINT colour = kBlack;
  bool line = true;
  PLINT style = 1;
  double width = 1.5;
  bool symbol = false;
};

/// Draws a legend at position (PL_POSITION_* flags).
void legend(Figure& fig, const std::vector<LegendEntry>& entries, PLINT position);

/// Draws (x, y) as a polyline, broken at non-finite values.
void polyline(Figure& fig, const std::vector<double>& x, const std::vector<double>& y, PLINT colour,
              PLINT style = 1, double width = 1.5);

/// Finite range of a set of series, padded.
std::pair<double, double> range(const std::vector<const std::vector<double>*>& series,
                                double pad = 0.05);

/// P(f) on a log scale with binomial error bars and the fitted seed Eq. 1.
std::string plotDistribution(const schema::ForceDistribution& d, const std::string& xlabel,
                             const std::string& title);
/// F(r) of the normal and tangential forces.
std::string plotForceCorrelation(const schema::ForceCorrelation& fc);
/// g(r) of the contact points.
std::string plotRdf(const schema::ContactRdf& rdf);
/// P(theta) of all and of the strong contacts.
std::string plotAngles(const schema::ContactAngles& a);
/// The strong/weak network statistics against f_cut, three panels.
std::string plotNetworks(const schema::ForceNetworks& n);
/// phi(z) with the bulk bounds.
std::string plotProfile(const schema::PhiProfile& profile, const schema::PackingScalars& scalars);

}  // namespace granular::analysis
