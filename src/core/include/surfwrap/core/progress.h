#pragma once
// Progress and cancellation for long operations (OpenVDB NullInterrupter style).
// Functions take `Progress* progress = nullptr`; a null pointer means "no reporting".
#include <atomic>
#include <string_view>

#include "surfwrap/core/error.h"

namespace surfwrap {

class Progress {
public:
  virtual ~Progress() = default;
  /// fraction in [0,1] of the current stage. Called from the worker thread.
  virtual void report(double fraction, std::string_view stage) { (void)fraction, (void)stage; }
  /// Polled by the worker; returning true makes the operation throw CancelledError.
  virtual bool isCancelled() const { return false; }
};

/// A Progress that can be cancelled from another thread (GUI Cancel button, tests).
class CancellableProgress : public Progress {
public:
  void cancel() { cancelled_.store(true); }
  bool isCancelled() const override { return cancelled_.load(); }

private:
  std::atomic<bool> cancelled_{false};
};

/// Reports progress and throws CancelledError if the user asked to stop.
inline void reportProgress(Progress* progress, double fraction, std::string_view stage) {
  if (!progress) return;
  if (progress->isCancelled()) throw CancelledError();
  progress->report(fraction, stage);
}

}  // namespace surfwrap
