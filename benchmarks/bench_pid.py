"""PID closed-loop speed over the paper's full record (68,842 samples at 0.04 ms).

Prints the median time of `pid.closed_loop` around a NARX network of the paper's size
(8 tanh neurons, 6 delays; random weights: the timing does not depend on them) and around the
ARX model of Eq. (16), and the time of `pid.tune_pid` on Eq. (16). References in the same
process: the NARX loop written the plain way (a regressor vector built every sample, the
controller's own `step`), and python-control's `feedback` + `forced_response` for the ARX loop.
Target: the NARX loop at most 1 s on the 2-core reference machine.
"""


import control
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


def plain_narx_loop(model, c, r):
    """The reference: y_k = W2 tanh(W1 phi_k + b1) + b2 with phi_k = [y(k-1..k-d), u(k-1..k-d)]."""
    w, d = model.numpy_weights(), model.delays
    c = c.copy()
    c.reset()
    ys, us, y = [0.0] * d, [0.0] * d, np.empty(len(r))
    for k in range(len(r)):
        y[k] = float(w["W2"] @ np.tanh(w["W1"] @ np.array(ys + us) + w["b1"]) + w["b2"])
        ys = [y[k], *ys[:-1]]
        us = [c.step(r[k] - y[k]), *us[:-1]]
    return y


def main():
    r = np.ones(N)
    c = pid.DiscretePID(0.5, 20.0, 1e-4, dt=4e-5, tf=4e-4)
    narx = _Narx()
    eq16 = arx.PAPER_EQ16.to_tf()
    t_narx, ours = median_time(lambda: pid.closed_loop(narx, c, r), 5)
    t_plain, plain = median_time(lambda: plain_narx_loop(narx, c, r), 3)
    t_tune, tuned = median_time(lambda: pid.tune_pid(eq16), 5)
    c16 = tuned.controller  # a stable loop, as notebook 05's
    t_lti, lti = median_time(lambda: pid.closed_loop(eq16, c16, r), 5)
    loop = control.feedback(c16.to_tf() * eq16, 1)
    t_fb, fb = median_time(lambda: control.forced_response(loop, np.arange(N) * c.dt, r).outputs, 5)
    print(f"{'loop':40s} {'ours':>10s} {'reference':>10s} {'ratio':>7s} {'rel. diff':>9s}")
    for name, a, b, ya, yb in (
        ("closed_loop, NARX 8 neurons, 6 delays", t_narx, t_plain, ours.y, plain),
        ("closed_loop, ARX Eq. (16)", t_lti, t_fb, lti.y, fb),
    ):
        rel = np.max(np.abs(ya - yb)) / np.max(np.abs(yb))
        print(f"{name:40s} {a * 1e3:7.1f} ms {b * 1e3:7.1f} ms {b / a:7.1f} {rel:9.1e}")
    print(f"{'per sample, NARX':40s} {t_narx / N * 1e6:7.2f} us")
    print(f"{'tune_pid(Eq. 16)':40s} {t_tune * 1e3:7.1f} ms")
    print(f"target: the NARX loop <= 1000 ms: {'met' if t_narx <= 1.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
