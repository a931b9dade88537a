"""Cost of the drive's nonlinearities in the arm loop: friction (and backlash) on vs the linear loop.

The loop of ``bench_arm_loop.py`` (3 s, 1 ms controller, 40 us FD step, a hub-angle PD with
tip-deflection feedback) on the linear arm and on the arm with the laboratory drive of
``flexarm.params.LAB_DRIVE``, timed in the same process. With a nonlinear drive the loop
steps the drive ``drive_substeps`` times a sample (None: at every fine step, 25 here); the
script prints the medians, the ratios to the linear loop, the hub-angle difference to the
fine-step drive, and PASS/MISS against the target ratio 2 for each setting.
"""

import numpy as np
from _timing import median_time
from bench_arm_loop import DURATION, TS, controller

from flexarm import arm_loop
from flexarm.params import LAB_DRIVE, ArmParameters

TARGET = 2.0  # friction on costs at most 2x the linear loop
FRICTION = {k: v for k, v in LAB_DRIVE.items() if k.endswith(("_friction", "_velocity"))}  # the hub


def main():
    ctrl = controller()
    inputs = ("reference", "hub_angle", "tip_deflection")
    n = round(DURATION / TS)
    reference = 0.5 * np.clip(np.arange(n) * TS / 0.5, 0.0, 1.0)
    D = np.asarray(ctrl.D, dtype=float)[0]
    gain = np.asarray(ctrl.B, dtype=float) @ D / (D @ D)

    def run(params, substeps=None):
        settings = arm_loop.LoopSettings(dt=TS, fd_step=4e-5, drive_substeps=substeps)
        return arm_loop.simulate(ctrl, DURATION, inputs=inputs, reference=reference, params=params,
                                 settings=settings, anti_windup_gain=gain)  # fmt: skip

    linear = ArmParameters(damping_ratio=0.01)
    arms = {
        "hub friction": ArmParameters(**FRICTION, damping_ratio=0.01),
        "friction + backlash + dead zone": ArmParameters(**LAB_DRIVE, damping_ratio=0.01),
    }
    run(linear)
    for p in arms.values():  # compile (or load numba's on-disk cache)
        run(p, 1)
    t_lin, _ = median_time(lambda: run(linear), 15)
    print(f"3 s, controller every {TS * 1e3:.0f} ms, FD step 40 us (25 a sample)")
    print(f"{'linear loop':52s} {t_lin * 1e3:8.1f} ms")
    for name, p in arms.items():
        ref = run(p).clean.hub_angle
        for substeps in (1, 5, None):
            t_nl, res = median_time(lambda p=p, s=substeps: run(p, s), 7)
            diff = np.max(np.abs(res.clean.hub_angle - ref)) / np.max(np.abs(ref))
            label = f"{name}, drive_substeps={substeps}"
            verdict = "PASS" if t_nl / t_lin <= TARGET else "MISS"
            print(f"{label:52s} {t_nl * 1e3:8.1f} ms  {t_nl / t_lin:5.2f} x  hub vs fine-step drive "
                  f"{diff:7.1e}  {verdict}")  # fmt: skip


if __name__ == "__main__":
    main()
