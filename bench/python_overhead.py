#!/usr/bin/env python3
"""Per-call overhead of recap.simulate from Python against the C++ run it wraps.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_overhead.py [--repeat 20]

For each call it takes the wall time of recap.simulate(...) in Python (time.perf_counter)
and the C++ run's own wall time, summary["wall_time_s"], which planner::Simulate measures
around the integration (the same number `recap simulate` writes into summary.json). Their
difference is what the module adds: parsing the arguments, building and checking the
scenario, the worker thread, summary.json's content as a dict and, for output="full", the
time series and events as numpy arrays. Reported: medians over --repeat calls after one
warm-up call, and the overhead as a percentage of the C++ run (docs/python.md; target
<= 5 %). A timing script, not a test: run it on a quiet machine.

It also runs 2 x --threads simulations serially and on a pool of --threads Python threads
(concurrent.futures), which shows the GIL released while C++ runs: the speedup approaches
the thread count on as many idle cores.
"""

import argparse
import concurrent.futures
import os
import statistics
import sys
import time

import recap


def measure(call, repeat):
    call()  # warm-up: page cache, first allocations
    walls, runs = [], []
    for _ in range(repeat):
        start = time.perf_counter()
        result = call()
        walls.append(time.perf_counter() - start)
        runs.append(result.summary["wall_time_s"])
    return statistics.median(walls), statistics.median(runs), statistics.median(
        w - r for w, r in zip(walls, runs))


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--scenario", default=os.path.join(here, "..", "scenarios",
                                                           "paper-simulation.toml"))
    args = parser.parse_args()
    base = recap.Scenario.load(args.scenario)

    def with_set():
        s = base.copy()
        s.set("control.theta_h_deg", 40.0)
        return recap.simulate(s)

    cases = [
        ("simulate(s)                 metrics", lambda: recap.simulate(base)),
        ("simulate(s, output='full')  full", lambda: recap.simulate(base, output="full")),
        ("copy, set, simulate(s)      metrics", with_set),
    ]
    print(f"recap {recap.__version__}, {os.path.basename(args.scenario)}, median of "
          f"{args.repeat} calls, python {sys.version.split()[0]}")
    print(f"{'call':38} {'python ms':>10} {'C++ run ms':>11} {'overhead ms':>12} {'overhead':>9}")
    for name, call in cases:
        wall, run, overhead = measure(call, args.repeat)
        print(f"{name:38} {wall * 1e3:10.2f} {run * 1e3:11.2f} {overhead * 1e3:12.3f} "
              f"{100 * overhead / run:8.2f}%")

    runs = 2 * args.threads
    start = time.perf_counter()
    serial = [recap.simulate(base).summary["capture_time_s"] for _ in range(runs)]
    serial_time = time.perf_counter() - start
    start = time.perf_counter()
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.threads) as pool:
        threaded = list(pool.map(lambda _: recap.simulate(base).summary["capture_time_s"],
                                 range(runs)))
    threaded_time = time.perf_counter() - start
    assert threaded == serial
    print(f"{runs} simulations: serial {serial_time:.2f} s, on {args.threads} Python threads "
          f"{threaded_time:.2f} s: {serial_time / threaded_time:.2f}x")


if __name__ == "__main__":
    main()
