"""A straightforward SciPy implementation of the arm and both laws: what a user would write instead
of the FMUs. The paper's equations (1) (diagonal K, no Coriolis term g1), the matrices from
study/arm_reference.py (SciPy quadrature), the law evaluated inside the right-hand side (the
continuous closed loop; the FMUs hold the torque over each communication step), solve_ivp."""

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.linalg import solve_continuous_are

from study import arm_reference

THETA_REF = np.pi / 2
GAINS = dict(k_p=16.0, k_v=8.0, q=30.0, r=5.0)


class Arm:
    def __init__(self, J_h=2.0, law="composite", **params):
        p = {**arm_reference.PAPER, "J_h": J_h, **params}
        M, K = arm_reference.matrices(**p)
        n = K.shape[0]
        a, m, mp = p["a"], p["m_beam"], p["m_payload"]
        # Mw: the beam's and payload's modal mass (the centrifugal stiffening theta'^2 Mw delta).
        self.Mw = np.array([[m * quad(lambda x: arm_reference.phi(a[j], x) * arm_reference.phi(a[k], x), 0, 1)[0]
                             + mp * arm_reference.phi(a[j], 1) * arm_reference.phi(a[k], 1) for k in range(n)]
                            for j in range(n)])
        self.k = np.diag(K).copy()
        self.Minv = np.linalg.inv(M)
        self.n, self.law, self.m11 = n, law, M[0, 0]
        # Composite design (3)-(20): H = M^-1, zeta_bar = H22^-1 H21 T_bar, LQR on (19).
        H = self.Minv
        h21, h22 = H[1:, 0], H[1:, 1:]
        self.g = np.linalg.solve(h22, h21)
        kmin = self.k.min()
        self.eps = np.sqrt(1.0 / kmin)
        kt = self.k / kmin
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-kt[:, None] * h22, np.zeros((n, n))]])
        B = np.concatenate([np.zeros(n), kt * h21])[:, None]
        P = solve_continuous_are(A, B, GAINS["q"] * np.eye(2 * n), GAINS["r"] * np.eye(1))
        F = (B.T @ P / GAINS["r"]).ravel()
        self.k_pf, self.k_vf = F[:n], F[n:]
        self.torque = 0.0  # for the open-loop runs

    def control(self, y):
        n = self.n
        theta, delta, theta_dot, delta_dot = y[0], y[1:n + 1], y[n + 1], y[n + 2:]
        t_bar = self.m11 * (GAINS["k_v"] * (0.0 - theta_dot) + GAINS["k_p"] * (THETA_REF - theta))
        if self.law == "computed_torque":
            return t_bar
        eta1 = self.k * delta - self.g * t_bar
        eta2 = self.eps * self.k * delta_dot
        return t_bar - (self.k_pf @ eta1 + self.k_vf @ eta2)

    def rhs(self, t, y, closed=True):
        n = self.n
        delta, theta_dot = y[1:n + 1], y[n + 1]
        T = self.control(y) if closed else self.torque
        r = np.concatenate(([T], theta_dot**2 * (self.Mw @ delta) - self.k * delta))
        return np.concatenate((y[n + 1:], self.Minv @ r))

    def closed_loop(self, t_end=5.0, method="RK45", rtol=1e-6, atol=1e-10):
        y0 = np.zeros(2 * (self.n + 1))
        return solve_ivp(self.rhs, (0.0, t_end), y0, method=method, rtol=rtol, atol=atol)

    def open_loop(self, torque=1.0, t_end=5.0, method="RK45", rtol=1e-6, atol=1e-10):
        self.torque = torque
        y0 = np.zeros(2 * (self.n + 1))
        return solve_ivp(lambda t, y: self.rhs(t, y, closed=False), (0.0, t_end), y0, method=method,
                         rtol=rtol, atol=atol)
