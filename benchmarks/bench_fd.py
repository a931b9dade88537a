"""FD solver speed: the paper's full record (68,842 steps at 0.04 ms, 20 segments).

Prints the median time of the modal fast path (`fd.simulate`) and of the plain per-step loop
(`fd.simulate_stepwise`) run in the same process, their ratio, and their largest difference;
and the time `datasets.paper_record()` takes when not cached (the record's simulation).
Target: `simulate` at most 0.1 s on the 2-core reference machine.
"""


import numpy as np
from _timing import median_time

from flexarm import datasets, fd, signals


def main():
    t = signals.time_vector(68_842, 4e-5)
    tau = signals.bang_bang(t, **datasets.PAPER_TORQUE)
    fd.simulate(tau, 4e-5)  # warm the assembly cache: both paths share it
    fast = median_time(lambda: fd.simulate(tau, 4e-5), 15)[0]
    loop = median_time(lambda: fd.simulate_stepwise(tau, 4e-5), 5)[0]
    a, b = fd.simulate(tau, 4e-5), fd.simulate_stepwise(tau, 4e-5)
    diff = np.max(np.abs(a.tip_displacement - b.tip_displacement)) / np.max(np.abs(b.tip_displacement))
    field = median_time(lambda: fd.simulate(tau, 4e-5, return_field=True), 5)[0]

    def record():
        datasets.clear_caches()  # time the simulation and normalisation, not the cache
        return datasets.paper_record()

    rec = median_time(record, 15)[0]
    print(f"{'fd.simulate (modal, lfilter)':34s} {fast * 1e3:8.1f} ms   target <= 100 ms")
    print(f"{'fd.simulate(return_field=True)':34s} {field * 1e3:8.1f} ms")
    print(f"{'datasets.paper_record(), uncached':34s} {rec * 1e3:8.1f} ms")
    print(f"{'fd.simulate_stepwise (numpy loop)':34s} {loop * 1e3:8.1f} ms")
    print(f"{'speed-up':34s} {loop / fast:8.1f} x")
    print(f"{'max relative difference':34s} {diff:8.1e}")


if __name__ == "__main__":
    main()
