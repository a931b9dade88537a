"""Explorer update time: targets, per plant, slowest update <= 300 ms and median <= 150 ms.

Prints the median and slowest time of `Explorer.update` (compute, redraw of the persistent
figure, PNG) over a session of control changes (payload, disturbance, phase margin,
reference) with each plant model (for the arm in the lab loop: payload, vibration controller,
load torque, grid), and, as the reference in the same process, the same computation from
scratch (every cache cleared) drawn into a new figure each time with `plot_result` (what a
notebook cell would do). Each plant gets a PASS or MISS against both targets. The arm loop's
controllers are designed once per session (`widgets.vibration_designs`, some 10 s, and
notebook 10's family of designs, `widgets.family_designs`, timed apart), before its session
starts: not part of an update. Then, for the arm in the lab loop, a session per vibration
controller (payload, load torque and grid changes), each with its median and slowest
update: the scheduled designs estimate the payload and design anew at each payload.
Wall-clock times: on a shared machine they vary from run to run, so the script also prints
the load average before and after.
"""

import io
import os
import statistics
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from flexarm import widgets  # noqa: E402

#: Targets for one update (s): the slowest of a session, and its median.
SLOWEST_TARGET = 0.300
MEDIAN_TARGET = 0.150

#: A user's session: a sequence of control changes, each one update.
CHANGES = [
    ("payload_g", 20.0),
    ("payload_g", 40.0),
    ("disturbance", "step"),
    ("disturbance", "repeating"),
    ("phase_margin", 50.0),
    ("payload_g", 60.0),
    ("reference", "bang_bang"),
    ("disturbance", "none"),
    ("phase_margin", 65.0),
    ("payload_g", 80.0),
]
#: The same for the arm in the lab loop (its controls).
LOOP_CHANGES = [
    ("payload_g", 20.0),
    ("controller", "pd_deflection_rate"),
    ("load_torque", 0.4),
    ("controller", "zvd_pd"),
    ("payload_g", 40.0),
    ("load_torque", -0.2),
    ("controller", "pid_optimised"),
    ("n_segments", 16),
    ("controller", "lqg"),
    ("payload_g", 80.0),
    ("controller", "scheduled"),
    ("payload_g", 60.0),
    ("controller", "min_time"),
    ("controller", "hinf"),
    ("controller", "lqg_ltr"),
    ("controller", "robust_pid"),
]
#: The session of one vibration controller (the arm in the lab loop).
CONTROLLER_CHANGES = [
    ("payload_g", 20.0),
    ("payload_g", 40.0),
    ("load_torque", 0.4),
    ("payload_g", 65.0),
    ("n_segments", 16),
    ("payload_g", 100.0),
    ("load_torque", -0.2),
    ("payload_g", 10.0),
]


def median_update(explorer, changes=CHANGES):
    times = []
    for name, value in changes:
        explorer.controls[name].value = value
        times.append(explorer.update_seconds)
    return statistics.median(times), max(times)


def reference_update(settings_list):
    times = []
    for s in settings_list:
        widgets.clear_caches()
        widgets.narx_model()  # loaded once per session: not part of an update
        widgets.vibration_designs()  # likewise, designed once per session
        widgets.family_designs()
        start = time.perf_counter()
        fig = widgets.plot_result(widgets.explore(s))
        fig.savefig(io.BytesIO(), format="png", bbox_inches="tight")
        plt.close(fig)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def verdict(seconds: float, target: float) -> str:
    return "PASS" if seconds <= target else "MISS"


def controller_sessions():
    """Median and slowest update of each vibration controller's session (the arm in the lab loop)."""
    print(f"\n{'vibration controller (arm in the lab loop)':52s} {'median (ms)':>12s} {'slowest (ms)':>13s}"
          f" {'median':>7s} {'slowest':>8s}")
    for controller in widgets.CONTROLLERS:
        ex = widgets.Explorer(widgets.ExplorerSettings(plant="arm_loop", controller=controller))
        ours, worst = median_update(ex, CONTROLLER_CHANGES)
        name = f"{controller}: {widgets.CONTROLLERS[controller]}"
        print(f"{name:52s} {ours * 1e3:12.0f} {worst * 1e3:13.0f}"
              f" {verdict(ours, MEDIAN_TARGET):>7s} {verdict(worst, SLOWEST_TARGET):>8s}")


def main():
    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    widgets.vibration_designs()
    designs = time.perf_counter() - start
    start = time.perf_counter()
    widgets.family_designs()
    family = time.perf_counter() - start
    print(f"once a session: vibration_designs {designs:.1f} s, family_designs {family:.2f} s (the family's "
          "models from the disk cache)")
    print(
        f"{'plant':36s} {'median (ms)':>12s} {'slowest (ms)':>13s} {'new figure (ms)':>16s} {'ratio':>6s}"
        f" {'median':>7s} {'slowest':>8s}"
    )
    for plant in widgets.PLANTS:
        if plant == "arm_loop":
            widgets.vibration_designs()  # designed once per session, before it starts
            widgets.family_designs()
        ex = widgets.Explorer(widgets.ExplorerSettings(plant=plant))
        ours, worst = median_update(ex, LOOP_CHANGES if plant == "arm_loop" else CHANGES)
        ref = reference_update(
            [widgets.ExplorerSettings(plant=plant, payload=p) for p in (0.015, 0.035, 0.055)]
        )
        name = widgets.PLANTS[plant]
        print(
            f"{name:36s} {ours * 1e3:12.0f} {worst * 1e3:13.0f} {ref * 1e3:16.0f} {ref / ours:6.2f}"
            f" {verdict(ours, MEDIAN_TARGET):>7s} {verdict(worst, SLOWEST_TARGET):>8s}"
        )
    print(
        f"targets: median <= {MEDIAN_TARGET * 1e3:.0f} ms, slowest <= {SLOWEST_TARGET * 1e3:.0f} ms of "
        f"{len(CHANGES)} control changes; the reference draws a new figure and recomputes everything"
    )
    controller_sessions()
    print(
        f"load average (1 min) {load_before:.1f} before, {os.getloadavg()[0]:.1f} after, on {os.cpu_count()} "
        "cores: wall-clock times grow with it on a shared machine"
    )


if __name__ == "__main__":
    main()
