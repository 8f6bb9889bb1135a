"""What a Python call adds to one iteration: `runner.step()` from Python against the same
iterations stepped in Rust (`runner.run(steps=N)`, no Python call per iteration), in one
process, on the gantry's servo scene; and the measured-state step (`step(q=…, dots=…)`,
NumPy in and out). Build the extension with `maturin develop --release` first.

    python python/bench/step_overhead.py
"""

import pathlib
import time

import numpy as np

import taskseq

ROOT = pathlib.Path(__file__).resolve().parents[2]
N, REPEAT = 250, 20


def best(f):
    times = []
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times) / N * 1e6


def main():
    plan = taskseq.load(ROOT / "scripts" / "servo.task", steps=N)

    def in_rust():
        plan.runner(trace=False).run(steps=N)

    def from_python():
        r = plan.runner(trace=False)
        for _ in range(N):
            r.step()

    q0, dots = plan.start, None

    def measured():
        r = plan.runner(trace=False)
        q = q0.copy()
        for _ in range(N):
            r.step(q=q, dots=dots)
            q = q + r.qd * plan.dt

    rust, py, meas = best(in_rust), best(from_python), best(measured)
    print(f"one iteration, stepped in Rust:        {rust:7.2f} µs")
    print(f"runner.step() from Python:            {py:7.2f} µs  (+{py - rust:.2f} µs)")
    print(f"runner.step(q=…) and runner.qd, NumPy: {meas:7.2f} µs  (+{meas - rust:.2f} µs)")


if __name__ == "__main__":
    np.seterr(all="raise")
    main()
