"""The largest stable communication step of the sampled loop.

The master holds the controller's torque over each communication step (zero-order hold). The
loop linearized about rest is then the discrete system x+ = (Phi(h) - Gamma(h) F) x, and it is
stable while that matrix's spectral radius is below one. F is the feedback of either law, written
out from eqs. (2), (17)-(20) with the controller FMU's own gains; Phi and Gamma come from an
independent SciPy model of the arm (arm_reference)."""
import numpy as np
from scipy.linalg import expm

import arm_reference


def feedback(law, J_h, gains, k_p=16.0, k_v=8.0):
    """F of T = -F x + (reference terms), x = (theta, delta, theta_dot, delta_dot)."""
    M, K = arm_reference.matrices(**{**arm_reference.PAPER, "J_h": J_h})
    n = K.shape[0]
    slow = np.zeros(2 * (n + 1))
    slow[0], slow[n + 1] = M[0, 0] * k_p, M[0, 0] * k_v
    if law == "computed_torque":
        return slow
    H = np.linalg.inv(M)
    zeta_bar_gain = np.linalg.solve(H[1:, 1:], H[1:, 0])
    k = np.diag(K)
    k_pf, k_vf, eps = np.asarray(gains["k_pf"]), np.asarray(gains["k_vf"]), gains["epsilon"]
    # T = T_bar - k_pf.(k delta - g T_bar) - k_vf.(eps k delta_dot)
    F = (1.0 + k_pf @ zeta_bar_gain) * slow
    F[1:n + 1] += k_pf * k
    F[n + 2:] += k_vf * eps * k
    return F


def plant_matrices(J_h):
    M, K = arm_reference.matrices(**{**arm_reference.PAPER, "J_h": J_h})
    n = K.shape[0]
    Kfull = np.zeros((n + 1, n + 1))
    Kfull[1:, 1:] = np.diag(np.diag(K))
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n + 1, n + 1)), np.eye(n + 1)], [-Minv @ Kfull, np.zeros((n + 1, n + 1))]])
    B = np.concatenate([np.zeros(n + 1), Minv[:, 0]])
    return A, B


def spectral_radius(A, B, F, h):
    m = A.shape[0]
    aug = np.zeros((m + 1, m + 1))
    aug[:m, :m], aug[:m, m] = A * h, B * h
    E = expm(aug)
    Phi, Gamma = E[:m, :m], E[:m, m]
    return max(abs(np.linalg.eigvals(Phi - np.outer(Gamma, F))))


def largest_stable_step(law, J_h, gains, h_min=1e-8, h_max=0.2):
    """Scans a log grid for the first unstable step, then bisects to 0.1 %."""
    A, B = plant_matrices(J_h)
    F = feedback(law, J_h, gains)
    return largest_stable_step_of(A, B, F, h_min, h_max), F


H_MIN = 1e-8  # the scan's shortest step [s]; 0 is returned when the loop is unstable even there


def largest_stable_step_of(A, B, F, h_min=H_MIN, h_max=0.2):
    """The same for any loop dx/dt = A x + B T, T = -F x held over each step (h_max if stable
    over the whole grid, 0 if unstable at h_min)."""
    grid = np.geomspace(h_min, h_max, 400)
    radii = [spectral_radius(A, B, F, h) for h in grid]
    unstable = [i for i, r in enumerate(radii) if r >= 1.0]
    if not unstable:
        return h_max
    i = unstable[0]
    if i == 0:
        return 0.0
    lo, hi = grid[i - 1], grid[i]
    while hi / lo > 1.001:
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if spectral_radius(A, B, F, mid) < 1.0 else (lo, mid)
    return lo


def continuous_poles(law, J_h, gains):
    A, B = plant_matrices(J_h)
    return np.linalg.eigvals(A - np.outer(B, feedback(law, J_h, gains)))
