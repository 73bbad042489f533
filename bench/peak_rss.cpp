/// \file peak_rss.cpp
/// \brief peak_rss: runs a command and reports its wall-clock seconds and its
/// peak resident memory, for bench/scale.sh.
///
/// Usage: peak_rss [-o FILE] [--interval-ms N] -- COMMAND [ARGS...]
/// Writes "SECONDS PEAK_KB MAXRSS_KB" (one line) to FILE, or to stderr:
/// PEAK_KB is the larger of the kernel's ru_maxrss and the largest VmRSS of
/// /proc/PID/status sampled every N ms (default 10); MAXRSS_KB is ru_maxrss
/// alone. The exit status is the command's.
///
/// Why not `/usr/bin/time %M` alone: ru_maxrss is the kernel's high-water
/// mark of the process's RSS, and `locus run` resets that mark before each
/// stage (`clear_refs`, for the per-stage peaks of its report.json), so at
/// exit it holds the last stages' peak only: `locus run --until field` on a
/// 210k-point torus, 2 threads, gave ru_maxrss 505-588 MiB where VmRSS,
/// sampled, reached 957-1026 MiB (the memory cgroup's peak: 941 MiB;
/// report.json's own peak: 954 MiB). The single-stage commands do not reset
/// it, and there both agree (denoise: 936 MiB either way).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

namespace {

/// VmRSS of `pid` in kB (0 when it cannot be read).
long
residentKb(pid_t pid)
{
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      long kb = 0;
      in >> kb;
      return kb;
    }
    in.ignore(1 << 20, '\n');
  }
  return 0;
}

int
usage()
{
  std::fprintf(stderr,
               "usage: peak_rss [-o FILE] [--interval-ms N] -- COMMAND [ARGS...]\n");
  return 2;
}

} // namespace

int
main(int argc, char** argv)
{
  std::string out;
  long interval_ms = 10;
  int first = -1;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--") {
      first = a + 1;
      break;
    }
    if (arg == "-o" && a + 1 < argc)
      out = argv[++a];
    else if (arg == "--interval-ms" && a + 1 < argc)
      interval_ms = std::max(1L, std::strtol(argv[++a], nullptr, 10));
    else
      return usage();
  }
  if (first < 0 || first >= argc)
    return usage();
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) {
    std::perror("peak_rss: fork");
    return 1;
  }
  if (pid == 0) {
    execvp(argv[first], argv + first);
    std::fprintf(
        stderr, "peak_rss: cannot run %s: %s\n", argv[first], std::strerror(errno));
    _exit(127);
  }
  long peak = 0;
  int status = 0;
  struct rusage usage_info
  {
  };
  for (;;) {
    const pid_t done = wait4(pid, &status, WNOHANG, &usage_info);
    if (done == pid)
      break;
    if (done < 0) {
      std::perror("peak_rss: wait4");
      return 1;
    }
    peak = std::max(peak, residentKb(pid));
    std::this_thread::sleep_for(std::chrono::milliseconds(interval_ms));
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const long maxrss = usage_info.ru_maxrss;
  peak = std::max(peak, maxrss);
  char line[128];
  std::snprintf(line, sizeof(line), "%.2f %ld %ld\n", seconds, peak, maxrss);
  if (out.empty())
    std::fputs(line, stderr);
  else {
    std::FILE* f = std::fopen(out.c_str(), "w");
    if (!f) {
      std::perror("peak_rss: output");
      return 1;
    }
    std::fputs(line, f);
    std::fclose(f);
  }
  if (WIFEXITED(status))
    return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}
