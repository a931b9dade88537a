"""sysidentpy's FROLS polynomial NARX and NARXNN on bench_ident.py's records (run in .venv-peers).

Not a benchmark of its own: ``benchmarks/bench_ident.py`` runs it with the peers' virtualenv
(sysidentpy 0.9.0 needs numpy <= 2.3.5; the workbook pins 2.4.6) as

    .venv-peers/bin/python benchmarks/peers_sysidentpy.py records.npz results.json

``records.npz`` holds, per payload ``g``: ``g{g}_u_est``, ``g{g}_y_est`` and, per validation
record ``v``, ``g{g}_u_{v}``, ``g{g}_y_{v}``, plus ``payloads`` and ``validation`` (names).
The results file maps payload -> method -> {"fit": {record: free-run fit %}, "seconds": fit
time, "settings": str}. Each model is estimated on the signals scaled to unit standard
deviation (fits are scale-free) and simulated freely on each validation record from the
record's first ``max_lag`` samples (sysidentpy's ``predict(..., steps_ahead=None)``).
"""

import json
import sys
import time

import numpy as np

FROLS_LAGS = 8  # ylag = xlag for the polynomial NARX
FROLS_DEGREE = 2
FROLS_MAX_TERMS = 20  # terms FROLS may pick, the number chosen by AIC
NN_LAGS = 4  # ylag = xlag for NARXNN (as flexarm's 6 x 4 network)
NN_NEURONS = 6
NN_EPOCHS = 30


def fit_percent(y, y_hat):
    """MATLAB compare's NRMSE fit, as flexarm.validation.fit_percent."""
    y, y_hat = np.ravel(y), np.ravel(y_hat)
    if not np.all(np.isfinite(y_hat)):
        return float("-inf")
    return float(100.0 * (1.0 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - y.mean())))


def _frols():
    from sysidentpy.basis_function import Polynomial
    from sysidentpy.model_structure_selection import FROLS
    from sysidentpy.parameter_estimation import LeastSquares

    return FROLS(order_selection=True, n_info_values=FROLS_MAX_TERMS, info_criteria="aic",
                 ylag=FROLS_LAGS, xlag=FROLS_LAGS, estimator=LeastSquares(),
                 basis_function=Polynomial(degree=FROLS_DEGREE))


def _narxnn():
    import torch
    from sysidentpy.basis_function import Polynomial
    from sysidentpy.neural_network import NARXNN

    torch.manual_seed(0)
    torch.set_num_threads(1)

    class Net(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.hidden = torch.nn.Linear(2 * NN_LAGS, NN_NEURONS)
            self.out = torch.nn.Linear(NN_NEURONS, 1)

        def forward(self, x):
            return self.out(torch.tanh(self.hidden(x)))

    return NARXNN(net=Net(), ylag=NN_LAGS, xlag=NN_LAGS, basis_function=Polynomial(degree=1),
                  model_type="NARMAX", loss_func="mse_loss", optimizer="Adam", epochs=NN_EPOCHS,
                  verbose=False, learning_rate=1e-3, batch_size=100, device="cpu", random_state=0)


METHODS = {
    "sysidentpy FROLS": (_frols, f"polynomial degree {FROLS_DEGREE}, lags {FROLS_LAGS}, "
                                 f"up to {FROLS_MAX_TERMS} terms by AIC"),
    "sysidentpy NARXNN": (_narxnn, f"{NN_NEURONS} tanh x {NN_LAGS} lags, Adam, {NN_EPOCHS} epochs"),
}


def main(records_path, out_path):
    data = np.load(records_path, allow_pickle=False)
    payloads = [int(g) for g in data["payloads"]]
    names = [str(v) for v in data["validation"]]
    out = {}
    for g in payloads:
        u, y = data[f"g{g}_u_est"], data[f"g{g}_y_est"]
        su, sy = float(np.std(u)), float(np.std(y))
        out[str(g)] = {}
        for method, (make, settings) in METHODS.items():
            model = make()
            start = time.perf_counter()
            model.fit(X=(u / su)[:, None], y=(y / sy)[:, None])
            seconds = time.perf_counter() - start
            fits = {}
            for v in names:
                uv, yv = data[f"g{g}_u_{v}"] / su, data[f"g{g}_y_{v}"] / sy
                try:
                    with np.errstate(all="ignore"):
                        y_hat = model.predict(X=uv[:, None], y=yv[:, None], steps_ahead=None)
                    fits[v] = fit_percent(yv[: len(y_hat)], y_hat[: len(yv)])
                except (OverflowError, ValueError, FloatingPointError):
                    fits[v] = float("-inf")
            out[str(g)][method] = {"fit": fits, "seconds": seconds, "settings": settings}
            print(f"  {g:3d} g {method:18s} fit {fits} in {seconds:.2f} s", file=sys.stderr, flush=True)
    with open(out_path, "w") as fh:
        json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
