#pragma once
// Reporting shared by the full-stack examples (examples/cartpole, examples/quadrotor): the
// command line, CSV files, progress lines and the summary table whose p50/p99/max columns
// come from each stage's rtoc::LatencyHistogram.
//
//   example_<name> [--out DIR] [--short] [--mjcf FILE] [--budget-ms MS]
#include <sys/stat.h>

#include <chrono>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <rtoc/rt/latency_histogram.hpp>

namespace rtoc_examples {

using Clock = std::chrono::steady_clock;

/// Command line of a full-stack example.
struct DemoOptions {
  std::string out;                      ///< directory of the CSV files (created)
  bool short_mode = false;              ///< fewer runs: the ctest mode
  std::string mjcf;                     ///< MuJoCo model file (default: the shipped one)
  std::int64_t budget_ns = 20'000'000;  ///< fallback chain time budget; 0 = none (tests)
};

inline DemoOptions parse_demo_options(int argc, char** argv, const char* default_out) {
  DemoOptions o;
  o.out = default_out;
  for (int i = 1; i < argc; ++i) {
    const bool more = i + 1 < argc;
    if (!std::strcmp(argv[i], "--out") && more) o.out = argv[++i];
    else if (!std::strcmp(argv[i], "--short")) o.short_mode = true;
    else if (!std::strcmp(argv[i], "--mjcf") && more) o.mjcf = argv[++i];
    else if (!std::strcmp(argv[i], "--budget-ms") && more) o.budget_ns = std::int64_t(std::atof(argv[++i]) * 1e6);
    else {
      std::printf("usage: %s [--out DIR] [--short] [--mjcf FILE] [--budget-ms MS]\n", argv[0]);
      std::exit(2);
    }
  }
  ::mkdir(o.out.c_str(), 0755);
  return o;
}

/// A CSV file in the output directory, header written on opening (f is null on failure).
struct Csv {
  std::FILE* f = nullptr;
  Csv(const std::string& dir, const char* name, const char* header) {
    f = std::fopen((dir + "/" + name).c_str(), "w");
    if (f) std::fprintf(f, "%s\n", header);
  }
  ~Csv() {
    if (f) std::fclose(f);
  }
  Csv(const Csv&) = delete;
  Csv& operator=(const Csv&) = delete;
};

/// One line of the summary table.
struct Row {
  std::string stage, result, iterations;
  bool ran = true, pass = false;
  rtoc::LatencyHistogram latency;
};

inline void progress(const char* what) {
  std::printf("-- %s\n", what);
  std::fflush(stdout);
}

#if defined(__GNUC__) || defined(__clang__)
__attribute__((format(printf, 1, 2)))
#endif
inline std::string strf(const char* f, ...) {
  char buf[512];
  va_list args;
  va_start(args, f);
  std::vsnprintf(buf, sizeof buf, f, args);
  va_end(args);
  return buf;
}

inline std::string fmt_ns(std::uint64_t ns) {
  if (ns < 10'000) return strf("%.2f us", double(ns) * 1e-3);
  if (ns < 10'000'000) return strf("%.1f us", double(ns) * 1e-3);
  return strf("%.1f ms", double(ns) * 1e-6);
}

inline std::int64_t elapsed_ns(Clock::time_point t0) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
}

/// The summary table; `stage_width` columns for the stage names, `note` printed below.
inline void print_table(const std::vector<Row>& rows, int stage_width, const char* note = nullptr) {
  std::printf("\n%-*s %-4s %-12s %10s %10s %10s  %s\n", stage_width, "stage", "ok", "iterations", "p50", "p99", "max",
              "result");
  std::printf("%s\n", std::string(std::size_t(stage_width) + 120, '-').c_str());
  for (const Row& r : rows) {
    const bool timed = r.ran && r.latency.count() > 0;
    std::printf("%-*s %-4s %-12s %10s %10s %10s  %s\n", stage_width, r.stage.c_str(), !r.ran ? "-" : r.pass ? "yes" : "NO",
                r.iterations.c_str(), timed ? fmt_ns(r.latency.percentile(50)).c_str() : "",
                timed ? fmt_ns(r.latency.percentile(99)).c_str() : "", timed ? fmt_ns(r.latency.max()).c_str() : "",
                r.result.c_str());
  }
  if (note) std::printf("%s\n", note);
}

/// True when every stage that ran passed.
inline bool all_passed(const std::vector<Row>& rows) {
  for (const Row& r : rows)
    if (r.ran && !r.pass) return false;
  return true;
}

}  // namespace rtoc_examples
