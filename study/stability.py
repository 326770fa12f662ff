"""The largest stable communication step of the sampled loop.

The master holds the controller's torque over each communication step (zero-order hold). The
loop linearized about rest is then the discrete system x+ = (Phi(h) - Gamma(h) F) x, and it is
stable while that matrix's spectral radius is below one. F is the feedback of either law, written
out from eqs. (2), (17)-(20) with the controller FMU's own gains; Phi and Gamma come from an
independent SciPy model of the arm (arm_reference); the radius and the scan for the largest
stable step are flexarm's (flexarm.stability), applied here to that independent model."""
import numpy as np

from study import arm_reference

from flexarm.stability import H_MIN, largest_stable_step_of, spectral_radius  # noqa: F401 (used by the study)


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


def largest_stable_step(law, J_h, gains, h_min=1e-8, h_max=0.2):
    """Scans a log grid for the first unstable step, then bisects to 0.1 %."""
    A, B = plant_matrices(J_h)
    F = feedback(law, J_h, gains)
    return largest_stable_step_of(A, B, F, h_min, h_max), F


def continuous_poles(law, J_h, gains):
    A, B = plant_matrices(J_h)
    return np.linalg.eigvals(A - np.outer(B, feedback(law, J_h, gains)))
