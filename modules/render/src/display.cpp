// An X display for VTK's off-screen rendering: Debian's VTK 9 renders through
// GLX, which needs one even off screen. The current DISPLAY when it opens,
// else a private Xvfb for the life of the process (render.h).
#include <locus/render/render.h>

#include "display.h"

#include <X11/Xlib.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <dlfcn.h>
#include <fcntl.h>
#include <link.h>
#include <mutex>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

namespace locus {
namespace render {

namespace {

/// True when `name` (NULL = $DISPLAY) opens as an X display.
bool
opens(const char* name)
{
  Display* d = XOpenDisplay(name);
  if (!d)
    return false;
  XCloseDisplay(d);
  return true;
}

/// A private Xvfb, started on a free display number (-displayfd) and stopped
/// when the process exits.
class Xvfb
{
public:
  ~Xvfb()
  {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }

  bool start(std::string& error)
  {
    int fds[2];
    if (::pipe(fds) != 0) {
      error = std::string("cannot start Xvfb: ") + std::strerror(errno);
      return false;
    }
    pid_ = ::fork();
    if (pid_ < 0) {
      error = std::string("cannot start Xvfb: ") + std::strerror(errno);
      return false;
    }
    if (pid_ == 0)
      child(fds);
    ::close(fds[1]);
    const bool ok = readDisplay(fds[0], error);
    ::close(fds[0]);
    return ok;
  }

private:
  [[noreturn]] static void child(const int fds[2])
  {
    ::close(fds[0]);
    // The locus tool blocks SIGINT and SIGTERM in its threads (a watcher
    // thread takes them): Xvfb gets the default mask back.
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM); // never outlive the renderer
    const int null = ::open("/dev/null", O_RDWR);
    if (null >= 0) {
      ::dup2(null, STDIN_FILENO);
      ::dup2(null, STDOUT_FILENO);
      ::dup2(null, STDERR_FILENO);
    }
    const std::string fd = std::to_string(fds[1]);
    ::execlp("Xvfb",
             "Xvfb",
             "-displayfd",
             fd.c_str(),
             "-screen",
             "0",
             "1920x1200x24",
             "-nolisten",
             "tcp",
             "-noreset",
             static_cast<char*>(nullptr));
    ::_exit(127);
  }

  /// Xvfb writes its display number and a newline to the pipe when ready.
  bool readDisplay(int fd, std::string& error)
  {
    std::string number;
    for (int waited = 0; waited < 200; ++waited) { // 20 s at most
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 100) > 0) {
        char buffer[32];
        const ssize_t n = ::read(fd, buffer, sizeof buffer);
        if (n <= 0)
          break; // Xvfb exited (not installed, or failed)
        number.append(buffer, static_cast<std::size_t>(n));
        if (number.find('\n') != std::string::npos)
          break;
      }
    }
    while (!number.empty() && (number.back() == '\n' || number.back() == ' '))
      number.pop_back();
    if (number.empty() || number.find_first_not_of("0123456789") != std::string::npos) {
      error = "no X display, and Xvfb did not start (apt-get install xvfb, or set "
              "DISPLAY)";
      return false;
    }
    display_ = ":" + number;
    ::setenv("DISPLAY", display_.c_str(), 1);
    return true;
  }

  pid_t pid_{-1};
  std::string display_;
};

} // namespace

bool
ensureDisplay(std::string* error, bool* started)
{
  static std::mutex mutex;
  static bool ready = false, ours = false;
  static std::string failure;
  static Xvfb xvfb; // destroyed (Xvfb stopped) at exit
  const std::lock_guard<std::mutex> lock(mutex);
  if (!ready && failure.empty()) {
    const char* current = std::getenv("DISPLAY");
    if (current && *current && opens(nullptr))
      ready = true;
    else if (xvfb.start(failure) && opens(nullptr))
      ready = ours = true;
    else if (failure.empty())
      failure = "Xvfb started but its display does not open";
  }
  if (started)
    *started = ours;
  if (!ready && error)
    *error = failure;
  return ready;
}

namespace detail {

void
keepDriverMapped()
{
  auto visit = [](dl_phdr_info* info, size_t, void*) -> int {
    const char* name = info->dlpi_name;
    if (name && (std::strstr(name, "_dri.so") || std::strstr(name, "libgallium")))
      ::dlopen(name, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE); // no new reference
    return 0;
  };
  ::dl_iterate_phdr(visit, nullptr);
}

} // namespace detail

} // namespace render
} // namespace locus
