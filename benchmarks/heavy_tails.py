"""Why the signal-dependent prediction fails under stiff feedback (docs/results.md): for the 8 Hz
PD and computed-torque cases of ``sfcore feedback agreement --noise signal_dependent``, the
coefficient of variation ``c`` that the calibration to a 90 % predicted batting average reaches;
then, on the SR-402DD's line under computed torque at 8 Hz, the Monte Carlo's variance of the
feedback torque along the motion against the prediction's. Run: ``python benchmarks/heavy_tails.py``.
"""

import numpy as np

import sfcore
from sfcore.noise import SignalDependentNoise
from sfcore.prediction import propagate_covariance
from sfcore.runs import Scenario
from sfcore.runs.feedback_study import STUDY_ARMS, _scale_for, study_controllers

for arm, config, planned in STUDY_ARMS:
    scenario = Scenario.load(config)
    for motion in ("straight_line", planned):
        trajectory = scenario.plan(motion)
        for label, controller in study_controllers(scenario, (8.0,))[1:3]:  # PD and computed torque
            scale, _ = _scale_for(scenario, trajectory, controller, "signal_dependent")
            c = SignalDependentNoise.matching(scale, trajectory.tau).torque_fraction[0]
            print(f"{arm:8} {motion:14} {label:22} scale {scale:9.3g}  c = {c:.2f}")

scenario = Scenario.load("paper_hitting")
line = scenario.plan("straight_line")
controller = sfcore.ComputedTorque(frequency_hz=8.0)
scale, _ = _scale_for(scenario, line, controller, "signal_dependent")
noise = SignalDependentNoise.matching(scale, line.tau)
runs = sfcore.monte_carlo(scenario.arm, line, noise=noise, trials=2000, controller=controller, record_q=True,
                          record_v=True)
predicted = propagate_covariance(scenario.arm, line, 0.0, noise=noise, controller=controller).state_covariance
gains = controller.law(scenario.arm, line).gains
print("\nSR-402DD line, computed torque 8 Hz: variance of the feedback torque per joint [N^2 m^2]")
for k in (50, 100, 200, 300, 398):
    x = np.hstack([runs.q[:, k] - line.q[k], runs.v[:, k] - line.v[k]])
    sampled = np.var(x @ gains[k].T, axis=0)
    expected = np.diag(gains[k] @ predicted[k] @ gains[k].T)
    print(f"  sample {k:3d}: Monte Carlo {np.round(sampled, 1)}, predicted {np.round(expected, 1)}")
