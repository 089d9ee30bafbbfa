// watchdog.cpp - see watchdog.hpp.
#include "watchdog.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <system_error>

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

namespace nlsolve {

double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void StopState::request(StopReason why, int signo) {
  int none = static_cast<int>(StopReason::none);
  double t = steady_seconds();
  if (reason_.compare_exchange_strong(none, static_cast<int>(why))) {
    signo_.store(signo);
    requested_at_.store(t);
  }
}

double StopState::seconds_since_request() const {
  if (!requested()) return 0.0;
  double t = requested_at_.load();
  return t > 0 ? steady_seconds() - t : 0.0;
}

SolData sol_skeleton(const Problem& p, int objno) {
  SolData s;
  s.options = p.ampl_options;
  s.has_vbtol = p.has_vbtol;
  s.vbtol = p.vbtol;
  s.ncon = p.m;
  s.nvar = p.n;
  s.duals.assign(p.m, 0.0);
  s.primals = p.x0;
  s.objno = objno >= 0 ? objno : 0;   // 0-based objective index, as ASL writes it
  return s;
}

void LastPoint::set_problem(const Problem& header, int objno) {
  SolData s = sol_skeleton(header, objno);
  std::lock_guard<std::mutex> lock(mu_);
  binary_ = header.binary;
  sol_ = std::move(s);
}

void LastPoint::set_primal(const double* x) {
  std::lock_guard<std::mutex> lock(mu_);
  std::copy(x, x + sol_.primals.size(), sol_.primals.begin());
}

void LastPoint::set_duals(const double* y) {
  std::lock_guard<std::mutex> lock(mu_);
  std::copy(y, y + sol_.duals.size(), sol_.duals.begin());
}

SolData LastPoint::snapshot(bool& binary) const {
  std::lock_guard<std::mutex> lock(mu_);
  binary = binary_;
  return sol_;
}

namespace {

// The write end of the running Watchdog's self-pipe, for the signal handler.
volatile sig_atomic_t g_wake_fd = -1;
struct sigaction g_old_int, g_old_term;

// Only async-signal-safe work here: one byte (the signal number) into the self-pipe.
extern "C" void on_stop_signal(int signo) {
  int saved = errno;
  unsigned char b = static_cast<unsigned char>(signo);
  if (g_wake_fd >= 0) {
    ssize_t r = write(g_wake_fd, &b, 1);
    (void)r;   // a full pipe already holds a wake-up
  }
  errno = saved;
}

}  // namespace

Watchdog::Watchdog(StopState& stop, double deadline, double grace, std::function<int()> write_sol)
    : stop_(stop), deadline_(deadline), grace_(grace), write_sol_(std::move(write_sol)) {
  if (pipe2(pipe_, O_CLOEXEC | O_NONBLOCK) != 0)
    throw std::system_error(errno, std::generic_category(), "watchdog pipe");
  g_wake_fd = pipe_[1];
  struct sigaction sa = {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;   // the main thread's reads and writes go on undisturbed
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
  thread_ = std::thread(&Watchdog::run, this);
}

Watchdog::~Watchdog() { finish(); }

void Watchdog::finish() {
  if (!thread_.joinable()) return;
  finishing_.store(true);
  unsigned char b = 0;
  ssize_t r = write(pipe_[1], &b, 1);
  (void)r;   // a full pipe wakes the thread as well, and it sees finishing_
  thread_.join();
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
  g_wake_fd = -1;
  close(pipe_[0]);
  close(pipe_[1]);
}

Watchdog::Wake Watchdog::wait(double until, int& signo) {
  for (;;) {
    int timeout_ms = -1;
    if (until > 0) {
      double left = until - steady_seconds();
      if (left <= 0) return Wake::timeout;
      timeout_ms = static_cast<int>(std::min(std::ceil(left * 1000.0), 1e9));
    }
    pollfd p = {pipe_[0], POLLIN, 0};
    int r = poll(&p, 1, timeout_ms);
    if (r < 0 && errno != EINTR) return Wake::quit;   // cannot wait any more: give up watching
    if (r <= 0) continue;                              // the time is checked again
    unsigned char buf[64];
    ssize_t k = read(pipe_[0], buf, sizeof buf);
    if (finishing_.load()) return Wake::quit;
    int got = 0;
    for (ssize_t i = 0; i < k; ++i)
      if (buf[i] != 0) got = buf[i];
    if (got != 0) {
      signo = got;
      return Wake::signal;
    }
  }
}

void Watchdog::run() {
  int signo = 0;
  if (wait(deadline_, signo) == Wake::quit) return;
  bool late = deadline_ > 0 && steady_seconds() >= deadline_;
  stop_.request(late ? StopReason::wall_time : StopReason::interrupted, late ? 0 : signo);

  // Give the callbacks and checkpoints of the main thread the chance to stop by themselves.
  double until = steady_seconds() + grace_;
  Wake w;
  while ((w = wait(until, signo)) == Wake::signal) {
  }
  if (w == Wake::quit) return;

  if (stop_.claim_sol()) _exit(write_sol_());
  while (wait(0, signo) != Wake::quit) {   // the main thread is writing the .sol
  }
}

}  // namespace nlsolve
