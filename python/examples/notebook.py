"""A notebook cell: run a scenario from Python, read its numbers, plot a trace (with
matplotlib, if it is installed). Run from the repository's root:

    python python/examples/notebook.py
"""

import numpy as np

import twip

runs = twip.run_scenario("configs/hardware.toml", controllers=["ismc", "state_feedback", "lqr"])
for name, run in runs.items():
    print(f"{name:15} {run.outcome:10} pitch ITSE {run.itse[1]:.4f}  "
          f"peak torque {run.peak_torque:5.2f} N·m  settles in {run.settling_time[1]:.2f} s")
trace = runs["ismc"].trace
k = int(np.argmin(trace["x3"]))  # the undershoot, after the pitch crosses zero
print(f"ismc: {len(trace['t'])} rows; the pitch undershoots to {trace['x3'][k]:+.4f} rad "
      f"at t = {trace['t'][k]:.3f} s")
print("columns:", ", ".join(trace))

try:
    import matplotlib.pyplot as plt
except ImportError:
    print("(matplotlib is not installed: no figure)")
else:
    fig, ax = plt.subplots(figsize=(7, 3))
    for name, run in runs.items():
        ax.plot(run.trace["t"], run.trace["x3"], label=name)
    ax.set(xlabel="t [s]", ylabel="pitch x3 [rad]", title="configs/hardware.toml")
    ax.legend()
    fig.savefig("pitch.png", dpi=120, bbox_inches="tight")
    print("wrote pitch.png")
