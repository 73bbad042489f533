// Cancellation by signal (app.h): SIGINT, SIGTERM and SIGHUP are blocked in
// every thread and taken by one watcher thread with sigwait(), so no code runs
// in a signal handler and the stages see the request through their progress
// callbacks.
#include "app.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace locus {
namespace app {

namespace {

std::atomic<int> g_signal{0};
/// The one "cancelled" line has been claimed (by main's error path or by the
/// watcher's forced stop, whichever comes first).
std::atomic<bool> g_cancel_reported{false};
std::mutex g_mutex;
std::vector<std::string> g_cleanup; // guarded by g_mutex

/// SIGINT, SIGTERM and SIGHUP, but not one that the tool was started with
/// ignored (nohup, a shell's background job): it stays ignored.
sigset_t
cancellingSignals()
{
  sigset_t set;
  sigemptyset(&set);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction now;
    if (sigaction(sig, nullptr, &now) == 0 && now.sa_handler != SIG_IGN)
      sigaddset(&set, sig);
  }
  return set;
}

/// Removes the registered paths and ends the process (the run did not stop
/// in time, or a second signal asked to stop at once).
[[noreturn]] void
stopNow(int sig)
{
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    for (const auto& path : g_cleanup) {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  }
  if (claimCancelMessage()) {
    std::fprintf(stderr, "locus: error: cancelled (signal %d)\n", sig);
    std::fflush(stderr);
  }
  ::_exit(128 + sig);
}

void
watch(sigset_t set)
{
  int sig = 0;
  if (sigwait(&set, &sig) != 0)
    return;
  g_signal = sig;
  // A second signal, or 10 s without the run stopping: stop it here.
  struct timespec wait = {10, 0};
  const int again = sigtimedwait(&set, nullptr, &wait);
  stopNow(again > 0 ? again : sig);
}

} // namespace

void
installSignalHandling()
{
  const sigset_t set = cancellingSignals();
  if (pthread_sigmask(SIG_BLOCK, &set, nullptr) != 0)
    return; // the defaults stay: killed, as before
  std::thread(watch, set).detach();
}

bool
cancelRequested()
{
  return g_signal.load() != 0;
}

int
cancelSignal()
{
  return g_signal.load();
}

void
throwIfCancelled()
{
  if (cancelRequested())
    throw Error("cancelled (signal " + std::to_string(cancelSignal()) + ")");
}

void
registerCleanup(const std::string& path)
{
  std::lock_guard<std::mutex> lock(g_mutex);
  g_cleanup.push_back(path);
}

void
unregisterCleanup(const std::string& path)
{
  std::lock_guard<std::mutex> lock(g_mutex);
  g_cleanup.erase(std::remove(g_cleanup.begin(), g_cleanup.end(), path),
                  g_cleanup.end());
}

OutputGuard::OutputGuard(const std::string& output)
{
  namespace fs = std::filesystem;
  const fs::path p(output);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  temporaries_ = {(dir / ("." + p.stem().string() + ".locus-tmp-" +
                          std::to_string(::getpid()) + p.extension().string()))
                      .string(),
                  output + ".partial.png"};
  for (const auto& t : temporaries_)
    registerCleanup(t);
}

OutputGuard::~OutputGuard()
{
  for (const auto& t : temporaries_)
    unregisterCleanup(t);
}

bool
claimCancelMessage()
{
  return !g_cancel_reported.exchange(true);
}

} // namespace app
} // namespace locus
