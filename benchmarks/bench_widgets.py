"""Explorer update time: the target is at most 300 ms for one change of a control.

Prints the median time of `Explorer.update` (compute, redraw of the persistent figure, PNG)
for a payload change with each plant model, and, as the reference in the same process, the
same update drawing a new figure each time with `plot_result` (what a notebook cell would do).
"""

import io
import statistics
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from flexarm import widgets  # noqa: E402


def median_update(explorer, values):
    times = []
    for v in values:
        explorer.controls["payload_g"].value = v
        times.append(explorer.update_seconds)
    return statistics.median(times)


def reference_update(settings_list):
    times = []
    for s in settings_list:
        start = time.perf_counter()
        fig = widgets.plot_result(widgets.explore(s))
        fig.savefig(io.BytesIO(), format="png", bbox_inches="tight")
        plt.close(fig)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    payloads = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0]
    print(f"{'plant':36s} {'update (ms)':>12s} {'new figure (ms)':>16s} {'ratio':>6s}")
    for plant in widgets.PLANTS:
        ex = widgets.Explorer(widgets.ExplorerSettings(plant=plant))
        ours = median_update(ex, payloads)
        ref = reference_update([widgets.ExplorerSettings(plant=plant, payload_g=p) for p in payloads[:3]])
        print(f"{widgets.PLANTS[plant]:36s} {ours * 1e3:12.0f} {ref * 1e3:16.0f} {ref / ours:6.2f}")
    print("target: update <= 300 ms")


if __name__ == "__main__":
    main()
