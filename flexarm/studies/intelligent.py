"""Notebook 11's identification records on an arm with or without its nonlinear drive.

Beyond the paper. :func:`flexarm.ident.identification_record` makes the lab records of the
linear FD arm; :func:`drive_record` makes the same experiment on any
:class:`~flexarm.params.ArmParameters`, its drive (friction, backlash, dead zone) included,
through :func:`flexarm.arm_loop.simulate`: the excitation of :func:`flexarm.ident.excitation`
(its band 1.5 times the arm's third resonance) injected into the weak hub-angle PD (tuned to
the hub, beam and motor inertia, as :func:`flexarm.studies.bla.arm_bla`), an exact encoder, and
white noise on the tip-deflection sensor. ``u`` is the applied torque (the PD's share
included), ``y`` the measured and ``y_clean`` the noise-free tip deflection.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import arm_loop, ident, modes
from .._checks import check_choice, check_finite_positive, check_int, check_int_list, read_only
from ..params import DRIVE_FIELDS, ArmParameters

__all__ = ["MODELS", "ComparisonSettings", "DriveRecord", "ModelComparison", "drive_record",
           "model_comparison"]


@dataclass(frozen=True)
class DriveRecord:
    """What :func:`drive_record` returns; arrays read-only, SI units.

    Attributes
    ----------
    u : numpy.ndarray
        Applied hub torque (N m).
    y : numpy.ndarray
        Measured tip deflection (m), noise included.
    y_clean : numpy.ndarray
        The same before the noise.
    dt : float
        Sampling period (s).
    excitation : str or tuple of str
        One of :data:`flexarm.ident.EXCITATIONS`, or the kinds of the record's parts.
    seed : int
    """

    u: np.ndarray
    y: np.ndarray
    y_clean: np.ndarray
    dt: float
    excitation: str | tuple
    seed: int


def drive_record(params: ArmParameters, excitation: str, duration: float, *, seed: int = 0,
                 dt: float = 1e-3, amplitude: float = 0.3, noise_std: float = 1e-4) -> DriveRecord:
    """The identification experiment of the module docstring on the arm ``params``.

    Parameters
    ----------
    params : ArmParameters
        The arm, linear or with a drive (:data:`flexarm.params.LAB_DRIVE`).
    excitation : str or tuple of str
        One of ``"prbs"``, ``"multisine"``, ``"chirp"``, ``"bang_bang"``, or several: the record
        is then cut into equal parts, one per kind in turn, in one experiment (a PRBS at full
        torque and a multisine of lower RMS visit both the large and the small motions).
    duration : float
        Record length (s), > 0, at least 2 samples.
    seed : int
        Seed (>= 0) of the excitation and the noise.
    dt : float
        Sampling period (s), > 0.
    amplitude : float
        Peak excitation torque (N m), > 0.
    noise_std : float
        Standard deviation of the tip sensor's white noise (m), >= 0.

    Returns
    -------
    DriveRecord

    Raises
    ------
    ValueError
        Naming the argument, the value and the valid range.
    """
    if not isinstance(params, ArmParameters):
        raise ValueError(f"params must be an ArmParameters, got {type(params).__name__}")
    kinds = (excitation,) if isinstance(excitation, str) else tuple(excitation)
    if not kinds:
        raise ValueError("excitation must name at least one kind, got an empty sequence")
    for kind in kinds:
        check_choice("excitation", kind, ident.EXCITATIONS)
    duration = check_finite_positive("duration", duration)
    seed = check_int("seed", seed, low=0)
    dt = check_finite_positive("dt", dt)
    amplitude = check_finite_positive("amplitude", amplitude)
    noise_std = check_finite_positive("noise_std", noise_std, allow_zero=True)
    n = round(duration / dt)
    if n < 2:
        raise ValueError(f"duration must hold at least 2 samples of {dt!r} s, got {duration!r} s")
    linear = dataclasses.replace(params, **dict.fromkeys(DRIVE_FIELDS, 0.0))  # the arm, its drive off
    band = 1.5 * float(modes.natural_frequencies(linear, 3)[-1])
    rng = np.random.default_rng(seed)
    edges = np.linspace(0, n, len(kinds) + 1).round().astype(int)
    r = np.concatenate([ident.excitation(kind, max(int(b - a), 2), dt, amplitude=amplitude, band_hz=band,
                                         seed=int(rng.integers(2**31)))[: b - a]
                        for kind, a, b in zip(kinds, edges[:-1], edges[1:], strict=True)])
    pd = ident.weak_pd(params, dt)
    noise = arm_loop.SensorNoise(**{**dict.fromkeys(arm_loop.SENSORS, 0.0), "tip_deflection": noise_std})
    settings = arm_loop.LoopSettings(dt=dt, torque_limit=math.inf, noise=noise,
                                     seed=int(rng.integers(2**31)), anti_windup=False)
    res = arm_loop.simulate(pd, n * dt, inputs=("reference", "hub_angle"), reference=r, params=params,
                            settings=settings)
    u, y, y_clean = (np.array(x, dtype=float) for x in
                     (res.torque_applied, res.measured.tip_deflection, res.clean.tip_deflection))
    read_only(u, y, y_clean)
    kind = excitation if isinstance(excitation, str) else kinds
    return DriveRecord(u=u, y=y, y_clean=y_clean, dt=dt, excitation=kind, seed=seed)


# --- notebook 11's model comparison -----------------------------------------------------------

#: The models of :func:`model_comparison`, in the order they are shown.
MODELS = ("arx", "n4sid", "oe", "hybrid")


def _check_record(name: str, spec, *, several: bool = False) -> None:
    """A record of :class:`ComparisonSettings`: ``(kind, duration s > 0, seed >= 0)``; with
    ``several``, the kind may be a sequence of kinds (one experiment, in equal parts)."""
    if not isinstance(spec, tuple | list) or len(spec) != 3:
        raise ValueError(f"{name} must be a (kind, duration, seed) triple, got {spec!r}")
    kind, duration, seed = spec
    kinds = (kind,) if isinstance(kind, str) or not several else tuple(kind)
    if not kinds:
        raise ValueError(f"{name} must name at least one excitation kind, got {kind!r}")
    for k in kinds:
        check_choice(f"{name} kind", k, ident.EXCITATIONS)
    check_finite_positive(f"{name} duration", duration)
    check_int(f"{name} seed", seed, low=0)


@dataclass(frozen=True)
class ComparisonSettings:
    """What :func:`model_comparison` does; every field enters the cache key."""

    estimation: tuple = (("prbs", "multisine"), 30.0, 0)  # (kinds, duration s, seed) to estimate on
    selection: tuple = ("chirp", 5.0, 1)  # the record that picks every order
    held_out: tuple = (("bang_bang", 5.0, 2), ("multisine", 5.0, 4))  # used to choose nothing
    noise_std: float = 1e-4  # m, the tip sensor's white noise (SensorNoise's level)
    orders: tuple = (6, 8, 10, 12)  # N4SID and OE state dimensions tried
    arx_orders: tuple = (4, 8, 12, 16)  # ARX na = nb tried
    oe_max_nfev: int = 30  # residual evaluations of each OE fit
    hidden: int = 16  # the hybrid's hidden tanh neurons
    rounds: int = 4  # its training rounds
    max_iter: int = 40  # its L-BFGS iterations a round
    seed: int = 0  # its initial weights

    def __post_init__(self) -> None:
        for name in ("oe_max_nfev", "rounds", "max_iter"):
            check_int(name, getattr(self, name), low=1)
        check_int("hidden", self.hidden, low=1, high=256)
        check_int("seed", self.seed, low=0)
        check_finite_positive("noise_std", self.noise_std, allow_zero=True)
        check_int_list("orders", self.orders, low=1)
        check_int_list("arx_orders", self.arx_orders, low=1)
        _check_record("estimation", self.estimation, several=True)
        _check_record("selection", self.selection)
        if not isinstance(self.held_out, tuple | list) or not self.held_out:
            raise ValueError(
                f"held_out must hold at least one (kind, duration, seed) record, got {self.held_out!r}"
            )
        for i, spec in enumerate(self.held_out):
            _check_record(f"held_out[{i}]", spec)
        kinds = [spec[0] for spec in self.held_out]
        if len(set(kinds)) != len(kinds):  # the records are keyed by their kind
            raise ValueError(f"held_out must hold each kind once (records are named by it), got {kinds}")

    def key(self, params: ArmParameters) -> dict:
        """The inputs of a comparison: every field and the arm; the cache's key."""
        arm = {f: getattr(params, f) for f in params.__dataclass_fields__}
        fields = {k: getattr(self, k) for k in self.__dataclass_fields__}
        return {"arm": arm, **fields}


@dataclass(frozen=True)
class ModelComparison:
    """What :func:`model_comparison` returns for one arm.

    Attributes
    ----------
    records : dict
        ``"estimation"``, ``"selection"`` and each held-out kind -> :class:`DriveRecord`.
    models : dict
        :data:`MODELS` -> the model (ARXModel, control.StateSpace, HybridModel).
    orders : dict
        Model name -> its order (ARX ``na = nb``; the hybrid's is the OE model's).
    fit_percent : dict
        Model name -> record name -> ``{"measured", "noise_free"}`` free-run fits (%) from
        rest; ``-inf`` for a free run that diverged.
    hybrid_seconds : float
        Wall time of the hybrid's training (s), as measured when it was computed (cached).
    cached : bool
        Whether the models came from the disk cache.
    """

    records: dict
    models: dict
    orders: dict
    fit_percent: dict
    hybrid_seconds: float
    cached: bool


def _comparison_records(params, s: ComparisonSettings) -> dict:
    kw = dict(noise_std=s.noise_std)
    kinds, duration, seed = s.estimation
    out = {"estimation": drive_record(params, tuple(kinds), duration, seed=seed, **kw)}
    kind, duration, seed = s.selection
    out["selection"] = drive_record(params, kind, duration, seed=seed, **kw)
    for kind, duration, seed in s.held_out:
        out[kind] = drive_record(params, kind, duration, seed=seed, **kw)
    return out


def _fit_models(records, s: ComparisonSettings) -> dict:
    """Every model, as the arrays the cache stores."""
    est, sel = records["estimation"], records["selection"]
    common = (est.u, est.y, sel.u, sel.y)
    arx = ident.select_order(*common, dt=est.dt, orders=s.arx_orders, method="arx", initial_state="zero")
    n4 = ident.select_order(*common, dt=est.dt, orders=s.orders, method="n4sid", initial_state="zero")
    oe = ident.select_order(*common, dt=est.dt, orders=s.orders, method="oe", initial_state="zero",
                            max_nfev=s.oe_max_nfev)
    oe_model = oe.best
    hyb = ident.hybrid(est.u, est.y, est.dt, init=oe_model, hidden=s.hidden, rounds=s.rounds,
                       max_iter=s.max_iter, seed=s.seed)
    a = arx.best
    out = {"arx_a": a.a, "arx_b": a.b,
           "orders": np.array([arx.best_order, n4.best_order, oe.best_order]),
           "hybrid_seconds": np.array(hyb.seconds), "hybrid_rounds": np.array(hyb.rounds_kept),
           "hybrid_validation_fit": np.array(hyb.validation_fit)}
    for name, sys in (("n4sid", n4.best), ("oe", oe_model)):
        for m in "ABCD":
            out[f"{name}_{m}"] = np.asarray(getattr(sys, m), dtype=float)
    for f in ("w1", "b1", "w2", "b2", "state_scale"):
        out[f"hybrid_{f}"] = getattr(hyb, f)
    out["hybrid_scales"] = np.array([hyb.input_scale, hyb.output_scale])
    return out


def model_comparison(params: ArmParameters, settings: ComparisonSettings | None = None, *,
                     cache: bool = True, cache_folder=None) -> ModelComparison:
    """ARX, N4SID and OE chosen by :func:`flexarm.ident.select_order`, and the hybrid on the OE model.

    Each order is picked by the free-run fit on the selection record; the hybrid
    (:func:`flexarm.ident.hybrid`) starts from the chosen OE model and is trained on the
    estimation record alone. Every model is scored by its free run from rest on every record,
    against the measured and the noise-free output. The models are cached on disk
    (:func:`flexarm.cache.load_or_compute`, keyed by the settings, the arm and the source of
    this module and the modules it imports); the records and the fits are recomputed.

    Raises
    ------
    ValueError
        For a bad ``params`` or ``settings``.
    """
    import control

    from .. import cache as disk_cache
    from ..arx import ARXModel
    from ..errors import DivergenceError

    if not isinstance(params, ArmParameters):
        raise ValueError(f"params must be an ArmParameters, got {type(params).__name__}")
    s = ComparisonSettings() if settings is None else settings
    if not isinstance(s, ComparisonSettings):
        raise ValueError(f"settings must be a ComparisonSettings or None, got {type(s).__name__}")
    records = _comparison_records(params, s)
    data, cached = disk_cache.load_or_compute(
        "intelligent_models", s.key(params), lambda: _fit_models(records, s), depends_on=(__name__,),
        libraries=("numpy", "scipy", "control", "torch"), folder=cache_folder, enabled=cache)
    dt = records["estimation"].dt
    oe = control.ss(*(data[f"oe_{m}"] for m in "ABCD"), dt)
    su, sy = (float(v) for v in data["hybrid_scales"])
    weights = (data[f"hybrid_{f}"] for f in ("w1", "b1", "w2", "b2", "state_scale"))
    hyb = ident.HybridModel(oe, *weights, su, sy, s.seed, int(data["hybrid_rounds"]),
                            tuple(data["hybrid_validation_fit"].tolist()), float(data["hybrid_seconds"]))
    models = {"arx": ARXModel(data["arx_a"], data["arx_b"], dt),
              "n4sid": control.ss(*(data[f"n4sid_{m}"] for m in "ABCD"), dt), "oe": oe, "hybrid": hyb}
    fits = {}
    for name, model in models.items():
        fits[name] = {}
        for rname, rec in records.items():
            try:
                fits[name][rname] = ident.free_run_fits(model, rec.u, rec.y, rec.y_clean)
            except (DivergenceError, OverflowError):
                fits[name][rname] = {"measured": -math.inf, "noise_free": -math.inf}
    orders = dict(zip(("arx", "n4sid", "oe"), (int(o) for o in data["orders"]), strict=True))
    orders["hybrid"] = orders["oe"]
    return ModelComparison(records=records, models=models, orders=orders, fit_percent=fits,
                           hybrid_seconds=float(data["hybrid_seconds"]), cached=bool(cached))
