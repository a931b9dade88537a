"""The studies beyond the paper: each composes the packages below it into one notebook's results.

* :mod:`flexarm.studies.identification`: notebook 09's study, the linear and NARX models of
  one payload from the lab records, judged by their free run on held-out data;
* :mod:`flexarm.studies.error_bars`: whether the OE model's 95 % intervals on the modes hold
  the FD arm's values in about 95 % of noise seeds (notebook 12's check);
* :mod:`flexarm.studies.bla`: notebook 11's multisine experiment, the arm's best linear
  approximation with its noise and nonlinear-distortion levels;
* :mod:`flexarm.studies.intelligent`: notebook 11's identification records on the arm with or
  without its nonlinear drive;
* :mod:`flexarm.studies.fair_narx`: notebook 11's NARX given a fair chance (series-parallel,
  then parallel training of a scaled record) and the paper's Table 1 scored by the free run;
* :mod:`flexarm.studies.friction_compensation`: notebook 11's Coulomb and viscous friction
  identified on the nonlinear arm and fed forward on a slew design's reference.
"""

from __future__ import annotations

from . import bla, error_bars, fair_narx, friction_compensation, identification, intelligent

__all__ = ["bla", "error_bars", "fair_narx", "friction_compensation", "identification", "intelligent"]
