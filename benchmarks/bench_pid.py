"""PID closed-loop speed over the paper's full record (68,842 samples at 0.04 ms).

Prints the median time of `pid.closed_loop` around a NARX network of the paper's size
(8 tanh neurons, 6 delays; random weights: the timing does not depend on them) and around the
ARX model of Eq. (16), and the time of `pid.tune_pid` on Eq. (16).
Target: the NARX loop at most 1 s on the 2-core reference machine.
"""


import numpy as np
from _timing import median_time

from flexarm import arx, pid

N = 68_842


class _Narx:
    """The NARXModel contract (delays, numpy_weights) with fixed random weights."""

    def __init__(self, neurons=8, delays=6, seed=0):
        rng = np.random.default_rng(seed)
        self.delays = delays
        self._w = dict(W1=0.3 * rng.standard_normal((neurons, 2 * delays)),
                       b1=0.1 * rng.standard_normal(neurons), W2=0.2 * rng.standard_normal(neurons), b2=0.0)

    def numpy_weights(self):
        return self._w



def main():
    r = np.ones(N)
    c = pid.DiscretePID(0.5, 20.0, 1e-4, dt=4e-5, tf=4e-4)
    narx = _Narx()
    eq16 = arx.PAPER_EQ16.to_tf()
    t_narx = median_time(lambda: pid.closed_loop(narx, c, r), 5)[0]
    t_lti = median_time(lambda: pid.closed_loop(eq16, c, r), 5)[0]
    t_tune = median_time(lambda: pid.tune_pid(eq16), 5)[0]
    print(f"{'closed_loop, NARX 8 neurons, 6 delays':40s} {t_narx * 1e3:8.1f} ms   target <= 1000 ms")
    print(f"{'closed_loop, ARX Eq. (16)':40s} {t_lti * 1e3:8.1f} ms")
    print(f"{'per sample, NARX':40s} {t_narx / N * 1e6:8.2f} us")
    print(f"{'tune_pid(Eq. 16)':40s} {t_tune * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
