"""Training time of the hybrid model (OE plus a network, flexarm.ident.hybrid) per payload.

Notebook 11's estimation record (``flexarm.studies.intelligent.ComparisonSettings``: 30 s of
the lab experiment on the arm with the drive of ``flexarm.params.LAB_DRIVE``, half a
full-torque PRBS and half a multisine), OE of order 12 started from N4SID, then the hybrid
with the notebook's settings (16 tanh neurons, up to 4 rounds of 40 L-BFGS iterations), at
payloads 0, 50 and 100 g, on the linear arm and on the nonlinear one. One run each (the
training is seconds long; the machine is shared: read the ratio to the target, not the
digits). Run it with OMP_NUM_THREADS=1, as the training uses one torch thread. Prints the
training's wall time, the rounds kept and PASS/MISS against the target of 60 s a payload.
"""

import time

from flexarm import ident
from flexarm.params import LAB_DRIVE, ArmParameters
from flexarm.studies import intelligent

TARGET_S = 60.0  # the hybrid trains in at most 60 s a payload
PAYLOADS_G = (0, 50, 100)
ORDER = 12


def main():
    s = intelligent.ComparisonSettings()
    kinds, duration, seed = s.estimation
    for arm_name, drive in (("linear", {}), ("nonlinear", LAB_DRIVE)):
        for grams in PAYLOADS_G:
            params = ArmParameters(**drive, payload=grams / 1000.0, damping_ratio=0.01)
            rec = intelligent.drive_record(params, tuple(kinds), duration, seed=seed, noise_std=s.noise_std)
            oe = ident.oe(rec.u, rec.y, rec.dt, ORDER, max_nfev=s.oe_max_nfev)
            start = time.perf_counter()
            hyb = ident.hybrid(rec.u, rec.y, rec.dt, init=oe, hidden=s.hidden, rounds=s.rounds,
                               max_iter=s.max_iter, seed=s.seed)
            seconds = time.perf_counter() - start
            fit_oe, fit_hyb = hyb.validation_fit
            verdict = "PASS" if seconds <= TARGET_S else "MISS"
            print(f"{arm_name:9s} {grams:3d} g: training {seconds:5.1f} s ({verdict}, target "
                  f"{TARGET_S:.0f} s), rounds kept {hyb.rounds_kept}, held-out tail fit "
                  f"OE {fit_oe:.2f} % -> hybrid {fit_hyb:.2f} %")


if __name__ == "__main__":
    main()
