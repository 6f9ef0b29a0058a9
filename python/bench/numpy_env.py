"""The same physics written in numpy, as a user would write it instead of twip: the nonlinear
TWIP of Eqs. (1)-(14) with the constants of Eqs. (15)-(32), RK4 at dt = 1 ms, the torques held
over a 5 ms action (five steps), N robots as arrays. It is the baseline of `bench_env.py`."""

import numpy as np

TABLE1 = dict(d=0.6, m_b=45.0, m_w=2.0, l=0.135, r=0.2032, i1=1.9, i2=2.1, i3=1.6,
              j=0.02, j_v=0.04, g=9.81)


def constants(q=TABLE1):
    """p1..p18 (index 0 unused), Eqs. (15)-(32)."""
    jr = q["j"] / q["r"] ** 2
    mbl = q["m_b"] * q["l"]
    ip = q["i2"] + q["m_b"] * q["l"] ** 2
    mass = q["m_b"] + 2 * q["m_w"] + 2 * jr
    yaw = q["i3"] - q["i1"] - q["m_b"] * q["l"] ** 2
    p = np.zeros(19)
    p[1] = q["m_b"] * q["i2"] + 2 * (q["m_w"] + jr) * ip
    p[2] = mbl**2
    p[3] = q["i3"] + 2 * q["j_v"] + 2 * (q["m_w"] + jr) * q["d"] ** 2
    p[4] = q["i1"] + q["m_b"] * q["l"] ** 2 - q["i3"]
    p[5] = -mbl**2 * q["g"]
    p[6] = ip * mbl
    p[7] = mbl * q["i2"] + q["m_b"] ** 2 * q["l"] ** 3
    p[8] = mbl * yaw
    p[9] = mass * mbl * q["g"]
    p[10] = -p[2]
    p[11] = -(mbl**2 + yaw * mass)
    p[12] = 2 * yaw
    p[13] = -mbl
    p[14] = mbl
    p[15] = ip / q["r"]
    p[16] = mbl / q["r"]
    p[17] = mass
    p[18] = -q["d"] / q["r"]
    return p


def deriv(p, x, u):
    """dx/dt of every robot: x (N, 6), u (N, 2), b4 with the physical sign."""
    s, c = np.sin(x[:, 2]), np.cos(x[:, 2])
    v, w, r = x[:, 1], x[:, 3], x[:, 5]
    eta1 = p[1] + p[2] * s * s
    eta2 = p[3] + p[4] * s * s
    total, diff = u[:, 0] + u[:, 1], u[:, 0] - u[:, 1]
    a2 = s * (p[5] * c + p[6] * w * w + p[7] * r * r + p[8] * c * c * r * r)
    a4 = s * (p[9] + p[10] * w * w * c + p[11] * c * r * r)
    a6 = s * (p[12] * w * r * c + p[13] * v * r)
    dx = np.empty_like(x)
    dx[:, 0], dx[:, 2], dx[:, 4] = v, w, r
    dx[:, 1] = (a2 + (p[14] * c + p[15]) * total) / eta1
    dx[:, 3] = (a4 - (p[16] * c + p[17]) * total) / eta1
    dx[:, 5] = (a6 + p[18] * diff) / eta2
    return dx


class NumpyRobots:
    """N robots, the torque held over `substeps` RK4 steps of `dt`."""

    def __init__(self, num_envs, dt=1e-3, substeps=5, limit=10.0):
        self.p, self.dt, self.substeps, self.limit = constants(), dt, substeps, limit
        self.x = np.zeros((num_envs, 6))

    def step(self, actions):
        u = np.clip(actions, -1.0, 1.0) * self.limit
        x, h, dt, p = self.x, 0.5 * self.dt, self.dt, self.p
        for _ in range(self.substeps):
            k1 = deriv(p, x, u)
            k2 = deriv(p, x + h * k1, u)
            k3 = deriv(p, x + h * k2, u)
            k4 = deriv(p, x + dt * k3, u)
            x = x + dt / 6 * (k1 + 2 * (k2 + k3) + k4)
        self.x = x
        fallen = np.abs(x[:, 2]) >= np.pi / 2
        return x, fallen
