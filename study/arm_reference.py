"""An independent implementation of the arm's linearized model, with SciPy's adaptive
quadrature instead of the FMU's Gauss rule: the second method the FMU is checked against."""
import numpy as np
from scipy.integrate import quad
from scipy.linalg import eigh

PAPER = dict(J_h=2.0, m_beam=0.2, m_payload=0.1, J_payload=0.001, L=1.2, EI=60.0, a=(1.42, 4.11))


def phi(a, xi, derivative=0):
    r = (np.sin(a) + np.sinh(a)) / (np.cos(a) + np.cosh(a))
    s = a * xi
    if derivative == 0:
        return (np.sin(s) - np.sinh(s)) - r * (np.cos(s) - np.cosh(s))
    if derivative == 1:
        return a * ((np.cos(s) - np.cosh(s)) + r * (np.sin(s) + np.sinh(s)))
    return a * a * (-(np.sin(s) + np.sinh(s)) + r * (np.cos(s) + np.cosh(s)))


def matrices(J_h, m_beam, m_payload, J_payload, L, EI, a):
    """Mass matrix (theta first) and stiffness at delta = 0, from the kinetic and elastic energy."""
    n = len(a)
    M = np.zeros((n + 1, n + 1))
    K = np.zeros((n, n))
    M[0, 0] = J_h + J_payload + m_beam * L**2 / 3 + m_payload * L**2
    for j in range(n):
        M[0, j + 1] = M[j + 1, 0] = (m_beam * L * quad(lambda x: x * phi(a[j], x), 0, 1)[0]
                                     + m_payload * L * phi(a[j], 1) + J_payload * phi(a[j], 1, 1) / L)
        for k in range(n):
            M[j + 1, k + 1] = (m_beam * quad(lambda x: phi(a[j], x) * phi(a[k], x), 0, 1)[0]
                               + m_payload * phi(a[j], 1) * phi(a[k], 1)
                               + J_payload * phi(a[j], 1, 1) * phi(a[k], 1, 1) / L**2)
            K[j, k] = EI / L**3 * quad(lambda x: phi(a[j], x, 2) * phi(a[k], x, 2), 0, 1)[0]
    return M, K


def free_frequencies(diagonal_stiffness=True, **params):
    """Nonzero frequencies [rad/s] of the arm linearized about rest, theta free."""
    M, K = matrices(**{**PAPER, **params})
    if diagonal_stiffness:
        K = np.diag(np.diag(K))
    n = K.shape[0]
    Kfull = np.zeros((n + 1, n + 1))
    Kfull[1:, 1:] = K
    w2 = eigh(Kfull, M, eigvals_only=True)
    return np.sqrt(np.sort(w2)[1:])


def clamped_frequencies(**params):
    M, K = matrices(**{**PAPER, **params})
    return np.sqrt(eigh(np.diag(np.diag(K)), M[1:, 1:], eigvals_only=True))
