"""Sigma-point spread: minor-axis variance ratio (unscented / 2000-trial Monte Carlo) for three κ.

Run: ``python benchmarks/kappa_scan.py``. It is how the default κ = -1.5 of
``propagate_covariance(method="unscented")`` was chosen (see docs/prediction.md).
"""
import numpy as np

import sfcore
from sfcore.prediction import propagate_covariance
from sfcore.runs import section_iii_b, section_v

line, hit = section_iii_b(), section_v()
arm = hit.arm
for name, tr, var in (("line 9", line.plan("straight_line"), 9.0), ("planned 25", hit.plan("planned"), 25.0)):
    mc = sfcore.monte_carlo(arm, tr, var, 2000, seed=0)
    idx = tr.index_at(np.arange(0.05, 0.401, 0.05))
    for kappa in (0.0, -1.5, 3 - 6):
        pr = propagate_covariance(arm, tr, var, method="unscented", kappa=kappa)
        sampled = [np.linalg.eigvalsh(np.cov((mc.p[:, k] - tr.p[k]).T))[0] for k in idx]
        ratio = [np.linalg.eigvalsh(pr.covariance[k])[0] / s for k, s in zip(idx, sampled)]
        print(f"{name:11} kappa {kappa:5.1f}: minor ratio {min(ratio):.2f}-{max(ratio):.2f}")
