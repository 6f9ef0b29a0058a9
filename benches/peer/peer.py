"""The continuous-disturbance scenario through python-control, beside twip.

Run by run.sh (which makes the virtual environment and builds twip). The closed loop is the one
twip simulates (docs/reproduction.md §6): the nonlinear TWIP, the reduced-order observer fed the
applied torque, and the ISMC, as one 11-state system, here an `nlsys` integrated by
`input_output_response` (SciPy's solve_ivp). The design matrices come from
`twip design --json`, so both tools run the same K, L1 and G.

Accuracy: both are compared with twip at dt = 0.1 ms, on ITSE/ITAE of x1, x3, x5 and on the
largest deviation of x1, x3, x5 over the run.
"""
import json
import math
import subprocess
import sys
import time

import numpy as np
import control as ct

TWIP = sys.argv[1]
CONFIG = sys.argv[2]
WORK = sys.argv[3]

# Table 1 and Eqs. (15)-(32), with the fixes of docs/reproduction.md section 1.
d, mB, mW, l, r, I1, I2, I3, J, Jv, g = 0.6, 45.0, 2.0, 0.135, 0.2032, 1.9, 2.1, 1.6, 0.02, 0.04, 9.81
jr = J / r**2
ip = I2 + mB * l**2
M = mB + 2 * mW + 2 * jr
yd = I3 - I1 - mB * l**2
p = [0.0] * 19
p[1] = mB * I2 + 2 * (mW + jr) * ip
p[2] = (mB * l) ** 2
p[3] = I3 + 2 * Jv + 2 * (mW + jr) * d**2
p[4] = I1 + mB * l**2 - I3
p[5] = -((mB * l) ** 2) * g
p[6] = ip * mB * l
p[7] = mB * l * I2 + mB**2 * l**3
p[8] = mB * l * yd
p[9] = M * mB * l * g
p[10] = -p[2]
p[11] = -((mB * l) ** 2 + yd * M)
p[12] = 2 * yd
p[13] = -mB * l
p[14] = -p[13]
p[15] = ip / r
p[16] = -p[13] / r
p[17] = M
p[18] = -d / r

design = json.loads(subprocess.run([TWIP, "design", CONFIG, "--json"], check=True, capture_output=True, text=True).stdout)
A = np.array(design["a"])
B = np.array(design["b"])
K = np.array(design["k"])
L1 = np.array(design["l1"])
G = np.array(design["g"])
C = np.zeros((3, 6)); C[0, 0] = C[1, 2] = C[2, 4] = 1
C1 = np.zeros((3, 6)); C1[0, 1] = C1[1, 3] = C1[2, 5] = 1
FF = np.linalg.inv(np.vstack([C, C1]))
F, F1 = FF[:, :3], FF[:, 3:]
P = C1 - L1 @ C
Aq, Bq, Lq = P @ A @ F1, P @ B, P @ A @ (F + F1 @ L1)
Fy = F + F1 @ L1
GA, GB = G @ A, G @ B
GBi = np.linalg.inv(GB)
mu, k, delta = 2.0, 3.0, 0.1


def plant(x, TL, TR):
    s, c = math.sin(x[2]), math.cos(x[2])
    v, w, rr = x[1], x[3], x[5]
    eta1 = p[1] + p[2] * s * s
    eta2 = p[3] + p[4] * s * s
    a2 = s * (p[5] * c + p[6] * w * w + p[7] * rr * rr + p[8] * c * c * rr * rr)
    a4 = s * (p[9] + p[10] * w * w * c + p[11] * c * rr * rr)
    a6 = s * (p[12] * w * rr * c + p[13] * v * rr)
    return [v, (a2 + (p[14] * c + p[15]) * (TL + TR)) / eta1, w,
            (a4 - (p[16] * c + p[17]) * (TL + TR)) / eta1, rr, (a6 + p[18] * (TL - TR)) / eta2]


def update(t, X, u, params):
    x, q, z = X[:6], X[6:9], X[9:11]
    y = np.array([x[0], x[2], x[4]])
    xhat = Fy @ y + F1 @ q
    uc = -K @ xhat
    s = G @ xhat + z
    ctrl = uc - GBi @ (mu * s / (np.abs(s) + delta) + k * s)
    T = ctrl + u  # u = the disturbance (d_L, d_R), added to the wheel torques
    return np.concatenate([plant(x, T[0], T[1]), Aq @ q + Bq @ T + Lq @ y, -(GA @ xhat + GB @ uc)])


def output(t, X, u, params):
    return np.array([X[0], X[2], X[4]])


sys_cl = ct.nlsys(update, output, inputs=2, outputs=3, states=11, name="twip_ismc")
x0 = np.array([0.1, 0, 0.2, 0, 0.3, 0])
y0 = C @ x0
q0 = -L1 @ y0
z0 = -G @ (Fy @ y0 + F1 @ q0)
X0 = np.concatenate([x0, q0, z0])
T = np.linspace(0, 50, 50001)
U = np.vstack([0.3 * np.sin(T), 0.3 * np.cos(T)])


def indices(t, ys):
    itse = [float(np.trapezoid(t * e**2, t)) for e in ys]
    itae = [float(np.trapezoid(t * np.abs(e), t)) for e in ys]
    return itse, itae


def read_trace(path):
    data = np.genfromtxt(path, delimiter=",", names=True)
    return data["t"], np.vstack([data["x1"], data["x3"], data["x5"]])


# twip: the same scenario at dt = 1 ms, and the reference at dt = 0.1 ms (trace every 1 ms).
def twip_run(cfg, out, every):
    start = time.perf_counter()
    subprocess.run([TWIP, "run", cfg, "--out", out, "--every", str(every)], check=True, capture_output=True)
    return time.perf_counter() - start


with open(CONFIG) as f:
    text = f.read()
ref_cfg = f"{WORK}/reference.toml"
with open(ref_cfg, "w") as f:
    f.write(text.replace("dt = 0.001", "dt = 0.0001").replace('controllers = ["ismc", "state_feedback"]', 'controllers = ["ismc"]'))
ours_cfg = f"{WORK}/ours.toml"
with open(ours_cfg, "w") as f:
    f.write(text.replace('controllers = ["ismc", "state_feedback"]', 'controllers = ["ismc"]'))
twip_run(ref_cfg, f"{WORK}/ref", 10)
t_ref, y_ref = read_trace(f"{WORK}/ref/continuous/trace_ismc.csv")
ours_wall = min(twip_run(ours_cfg, f"{WORK}/ours", 1) for _ in range(5))
t_ours, y_ours = read_trace(f"{WORK}/ours/continuous/trace_ismc.csv")
# The same run keeping one trace row in 50,000: process start, design and simulation, no I/O to
# speak of (the indices are computed from every step either way).
lean_wall = min(twip_run(ours_cfg, f"{WORK}/lean", 50000) for _ in range(5))

rows = []
for method, opts in [("RK45", {}), ("RK45 rtol=1e-8", {"rtol": 1e-8, "atol": 1e-10}), ("LSODA", {})]:
    start = time.perf_counter()
    res = ct.input_output_response(sys_cl, T, U, X0, solve_ivp_method=method.split()[0], solve_ivp_kwargs=opts)
    wall = time.perf_counter() - start
    rows.append((f"python-control {ct.__version__} ({method})", wall, res.outputs))
rows.append(("twip (RK4, dt = 1 ms; process, full trace CSV)", ours_wall, y_ours))
rows.append(("twip (RK4, dt = 1 ms; process, no trace)", lean_wall, y_ours))

itse_ref, itae_ref = indices(t_ref, y_ref)
print(f"continuous-disturbance scenario, ISMC, 50 s; reference: twip at dt = 0.1 ms")
print(f"reference ITSE {['%.6f' % v for v in itse_ref]}  ITAE {['%.5f' % v for v in itae_ref]}")
print(f"{'run':<48} {'wall [s]':>9} {'ITSE x1':>9} {'ITAE x1':>9} {'max |Δy| vs ref':>16} {'÷ twip':>8}")
for name, wall, ys in rows:
    itse, itae = indices(T, ys)
    dev = float(np.max(np.abs(ys - y_ref)))
    print(f"{name:<48} {wall:9.3f} {itse[0]:9.5f} {itae[0]:9.4f} {dev:16.2e} {wall / lean_wall:7.0f}×")
