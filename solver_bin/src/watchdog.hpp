// watchdog.hpp - SIGINT/SIGTERM and max_wall_time in every phase of a run.
//
// A signal or the wall-clock deadline only sets a flag that the Ipopt callbacks and the main
// thread's checkpoints look at (StopState).  A phase that never calls back (reading a huge .nl,
// the evaluator's set-up, a long factorization) cannot look, so the watchdog thread gives the
// main thread a grace period to stop by itself and otherwise writes the .sol from the last
// point (LastPoint) and ends the process.  Exactly one of the two threads writes the .sol:
// whichever claims it first (StopState::claim_sol).
#pragma once
#include <atomic>
#include <functional>
#include <mutex>
#include <thread>

#include "problem.hpp"
#include "sol_writer.hpp"

namespace nlsolve {

enum class StopReason : int { none = 0, wall_time = 1, interrupted = 2 };

// Why the run must stop (the first request wins), and who writes the .sol.
class StopState {
 public:
  void request(StopReason why, int signo);
  bool requested() const { return reason_.load() != static_cast<int>(StopReason::none); }
  StopReason reason() const { return static_cast<StopReason>(reason_.load()); }
  int signal_number() const { return signo_.load(); }
  double seconds_since_request() const;   // 0 before a request
  // True for the first caller only: that thread writes the .sol, the other must not.
  bool claim_sol() { return !sol_claimed_.exchange(true); }

 private:
  std::atomic<int> reason_{static_cast<int>(StopReason::none)};
  std::atomic<int> signo_{0};
  std::atomic<double> requested_at_{0.0};   // steady seconds
  std::atomic<bool> sol_claimed_{false};
};

// The .sol facts of an .nl: its options and counts, x0 as the primals and zero duals;
// objno is 0-based (-1: none).
SolData sol_skeleton(const Problem& p, int objno);

// What the .sol holds if the run is abandoned: the facts of the .nl header, the last x an
// evaluation saw (x0 before, zeros before the x segment is read) and the last multipliers Ipopt
// passed to eval_h, in AMPL's sign (zeros before).  The main thread writes it, the watchdog reads.
class LastPoint {
 public:
  void set_problem(const Problem& header, int objno);
  void set_primal(const double* x);   // n values
  void set_duals(const double* y);    // m values, AMPL sign
  // The .sol contents without message and status (no values and text format before the
  // header was read); binary tells the format of the .nl.
  SolData snapshot(bool& binary) const;

 private:
  mutable std::mutex mu_;
  bool binary_ = false;
  SolData sol_;
};

// The watchdog thread: installs the SIGINT/SIGTERM handlers (a self-pipe wakes the thread) and
// enforces the wall-clock deadline.  On either it requests a stop; if the main thread has not
// called finish() within `grace` seconds, it claims the .sol, calls write_sol and ends the
// process with the exit status write_sol returns.  Only one Watchdog may exist at a time.
class Watchdog {
 public:
  // deadline: a steady-clock time in seconds (see steady_seconds), or 0 for none.
  Watchdog(StopState& stop, double deadline, double grace, std::function<int()> write_sol);
  ~Watchdog();   // finish()
  Watchdog(const Watchdog&) = delete;
  Watchdog& operator=(const Watchdog&) = delete;

  // The main thread is done (or gives up): wakes the thread and waits for it.  If the watchdog
  // has claimed the .sol this never returns, because the watchdog ends the process.
  void finish();

 private:
  enum class Wake { quit, signal, timeout };
  Wake wait(double until, int& signo);   // until: steady seconds, or 0 for no time limit
  void run();
  StopState& stop_;
  double deadline_;
  double grace_;
  std::function<int()> write_sol_;
  int pipe_[2] = {-1, -1};
  std::atomic<bool> finishing_{false};
  std::thread thread_;
};

// Seconds on the steady clock (the clock of Watchdog deadlines).
double steady_seconds();

}  // namespace nlsolve
