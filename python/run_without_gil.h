// Running recap's C++ work from Python: off the GIL, and stoppable with Ctrl-C.
//
//   std::atomic<bool> cancel{false};
//   options.cancel = &cancel;
//   Result r = RunWithoutGil([&] { return Work(options); }, &cancel);
//
// `work` runs on a new thread while the calling thread releases the GIL, so other Python
// threads (and their own recap calls) run meanwhile. Python runs signal handlers only on
// its main thread and only when that thread executes Python code, so the calling thread
// wakes every 50 ms, takes the GIL and calls PyErr_CheckSignals(). When a handler raises
// (Ctrl-C: KeyboardInterrupt), `cancel` is set, the worker is waited for (recap's loops poll
// the flag, so it stops within one step or one sample), and the handler's exception is
// raised in Python. Without a `cancel` flag the work runs to its end first.
//
// Pitfalls: `work` must not touch Python objects (it runs without the GIL); an exception it
// throws is rethrown here, after the worker has finished.
#pragma once

#include <pybind11/pybind11.h>

#include <atomic>
#include <chrono>
#include <future>
#include <thread>
#include <utility>

namespace recap::python {

template <typename Work>
auto RunWithoutGil(Work&& work, std::atomic<bool>* cancel) -> decltype(work()) {
  using Result = decltype(work());
  std::packaged_task<Result()> task(std::forward<Work>(work));
  std::future<Result> future = task.get_future();
  bool interrupted = false;
  {
    pybind11::gil_scoped_release release;
    std::thread worker(std::move(task));
    while (future.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
      pybind11::gil_scoped_acquire acquire;
      if (PyErr_CheckSignals() != 0) {  // the handler's exception is now set
        interrupted = true;
        if (cancel != nullptr) cancel->store(true);
        break;
      }
    }
    worker.join();
  }
  if (interrupted) {
    try {
      future.get();  // the cancelled work's result or error is dropped
    } catch (...) {
    }
    throw pybind11::error_already_set();
  }
  return future.get();
}

}  // namespace recap::python
