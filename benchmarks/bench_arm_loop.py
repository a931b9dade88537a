"""Arm-loop speed: 3 s of the FD arm at a 40 us step under a 1 ms digital controller.

The loop of `flexarm.arm_loop.simulate` (a filtered hub-angle PD plus tip-deflection
feedback, 1 N m saturation, noisy sensors, a 0.5 rad reference ramp) timed three ways in the
same process: the numba kernel (`method="auto"`), the vectorised numpy reference
(`method="numpy"`), both advancing every mode by its 25-step map per controller sample, and a
plain per-fine-step loop (the damped leapfrog of `fd.simulate_stepwise` on the full matrices,
the controller run every 25th step). Prints the medians, the ratios, the largest difference
of the torques, and PASS/MISS against the 0.5 s target for the kernel.
"""

import numpy as np
from _timing import median_time

from flexarm import arm_loop, fd
from flexarm.params import ArmParameters
from flexarm.pid import DiscretePID

TARGET = 0.5  # s for the 3 s run: six times faster than real time
TS, H, DURATION = 1e-3, 4e-5, 3.0


def controller():
    """A hub-angle PD (rigid mode at 2 Hz) and -5 N m/m of tip deflection, as a state space."""
    import control

    j = ArmParameters().total_inertia
    w = 2 * np.pi * 2.0
    A, B, C, D = DiscretePID(j * w**2, 0.0, 1.4 * j * w, dt=TS, tf=5 * TS).state_space()
    return control.ss(A, np.hstack([B, -B, [[0.0]]]), C, np.hstack([D, -D, [[-5.0]]]), TS)


def per_step_loop(ctrl, gain, reference, noise, params, limit):
    """The plain loop: one full-matrix leapfrog step at a time, the controller every m steps."""
    sys_ = fd.assemble(params, 20)
    m = round(TS / H)
    s = np.sqrt(sys_.mass)
    damping = (sys_.modes * sys_.modal_damping) @ sys_.modes.T * np.outer(s, s)
    lhs_inv = np.linalg.inv(np.diag(sys_.mass) + 0.5 * H * damping)
    a_k, a_c = lhs_inv @ (H * H * sys_.stiffness), lhs_inv @ (H * damping)
    b_tau = H * H * lhs_inv[:, 0]
    A, B, C, D = (np.asarray(x, dtype=float) for x in (ctrl.A, ctrl.B, ctrl.C[0], ctrl.D[0]))
    q, q_prev, x = np.zeros(len(s)), np.zeros(len(s)), np.zeros(len(A))
    u = np.empty(len(reference))
    tau = 0.0
    for i in range(len(reference) * m):
        if i % m == 0:
            k = i // m
            theta, defl = q[0] + noise[k, 0], q[-1] - params.length * q[0] + noise[k, 2]
            v = np.array([reference[k], theta, defl])
            u_c = float(C @ x + D @ v)
            x = A @ x + B @ v + gain * (min(max(u_c, -limit), limit) - u_c)
            tau = u[k] = min(max(u_c, -limit), limit)
        q_next = 2.0 * q - q_prev + b_tau * tau - a_k @ q - a_c @ (q - q_prev)
        q_prev, q = q, q_next
    return u


def main():
    params = ArmParameters(damping_ratio=0.01)
    ctrl = controller()
    inputs = ("reference", "hub_angle", "tip_deflection")
    n = round(DURATION / TS)
    reference = 0.5 * np.clip(np.arange(n) * TS / 0.5, 0.0, 1.0)
    settings = arm_loop.LoopSettings(dt=TS, fd_step=H)
    D = np.asarray(ctrl.D, dtype=float)[0]
    gain = np.asarray(ctrl.B, dtype=float) @ D / (D @ D)  # self-conditioning anti-windup

    def run(method):
        return arm_loop.simulate(ctrl, DURATION, inputs=inputs, reference=reference, params=params,
                                 settings=settings, anti_windup_gain=gain, method=method)  # fmt: skip

    cold = median_time(lambda: run("auto"), 1)[0]  # compiles, or loads numba's on-disk cache
    kernel, res = median_time(lambda: run("auto"), 15)
    numpy_loop, res_np = median_time(lambda: run("numpy"), 5)
    rng = np.random.default_rng(settings.seed)  # the same noise for the plain loop
    noise = rng.standard_normal((n, 5)) * settings.noise.as_array()
    limit = settings.torque_limit
    plain, u_plain = median_time(lambda: per_step_loop(ctrl, gain, reference, noise, params, limit), 3)
    scale = np.max(np.abs(res.torque_applied))
    diff_np = np.max(np.abs(res.torque_applied - res_np.torque_applied)) / scale
    diff_plain = np.max(np.abs(res.torque_applied - u_plain)) / scale
    print(f"3 s at h = {H * 1e6:.0f} us, controller every {TS * 1e3:.0f} ms: {n} x {round(TS / H)} steps")
    print(f"{'arm_loop.simulate, numba (first call)':40s} {cold * 1e3:9.1f} ms")
    print(f"{'arm_loop.simulate, numba kernel':40s} {kernel * 1e3:9.1f} ms   target <= {TARGET * 1e3:.0f} ms")
    print(f"{'arm_loop.simulate, numpy reference':40s} {numpy_loop * 1e3:9.1f} ms")
    print(f"{'plain per-fine-step loop (full matrices)':40s} {plain * 1e3:9.1f} ms")
    print(f"{'speed-up kernel / plain loop':40s} {plain / kernel:9.1f} x")
    print(f"{'speed-up kernel / numpy reference':40s} {numpy_loop / kernel:9.1f} x")
    print(f"{'max torque difference, numpy (rel.)':40s} {diff_np:9.1e}")
    print(f"{'max torque difference, plain (rel.)':40s} {diff_plain:9.1e}")
    print(f"{'saturated samples':40s} {int(res.saturated.sum()):9d}")
    print("PASS" if kernel <= TARGET else "MISS", f"kernel {kernel:.4f} s against {TARGET} s")


if __name__ == "__main__":
    main()
