"""How much of each arm's time-matched line torque is gravity (docs/results.md, speed against
accuracy): the mean of ``g(q)²`` over the line against the mean of ``τ²``. Where gravity holds
most of the torque, a faster pass adds little to ``|τ|``, and signal-dependent noise hardly grows
with the speed. Run: ``python benchmarks/gravity_share.py``.
"""

import numpy as np

from sfcore.runs import Scenario

for config in ("paper_hitting", "ur5_hitting", "panda_hitting"):
    scenario = Scenario.load(config)
    line = scenario.time_matched_line(scenario.aligned_hit_time(scenario.config.motion("aligned")))
    gravity = np.array([scenario.arm.gravity(q) for q in line.q])
    print(f"{scenario.arm.name:8} mean tau^2 {np.mean(line.tau**2):9.3f} N^2 m^2, mean g^2 {np.mean(gravity**2):9.3f}: "
          f"gravity's share {np.mean(gravity**2) / np.mean(line.tau**2):.2f}")
