//! Exact natural frequencies of the hub-beam-payload system, from the Euler-Bernoulli frequency
//! equation: the truth that the assumed-modes model's frequencies are measured against, and the
//! source of mode eigenvalues a_j matched to a payload.
//!
//! # The boundary-value problem
//!
//! Let y(x, t) = x theta(t) + w(x, t) be the absolute transverse displacement of the beam (the
//! hub's rotation plus the deflection w measured in the frame clamped to the hub, so that
//! theta = y'(0)). With rho = m/L, the energies are
//!
//! ```text
//! T = 1/2 J_h y_t'(0)^2 + 1/2 int rho y_t^2 dx + 1/2 M_p y_t(L)^2 + 1/2 J_p y_t'(L)^2
//! V = 1/2 int EI y''^2 dx
//! ```
//!
//! exactly the energies of `matrices` (which are this T with y = x theta + sum phi_j delta_j).
//! Hamilton's principle gives EI y'''' + rho y_tt = 0 and, from the boundary terms of
//! int EI y'' dy'' = [EI y'' dy']_0^L - [EI y''' dy]_0^L + int EI y'''' dy, with
//! y = Y(x) sin(omega t):
//!
//! ```text
//! x = 0:  Y(0) = 0                                   (the beam is fixed to the hub's axis)
//!         EI Y''(0) = -J_h omega^2 Y'(0)             (the hub, turning with Y'(0), is driven by
//!                                                     the beam's root moment only)
//! x = L:  EI Y''(L) = +J_p omega^2 Y'(L)             (the payload's inertia moment)
//!         EI Y'''(L) = -M_p omega^2 Y(L)             (the payload's inertia force)
//! ```
//!
//! Checks of the signs: J_h -> infinity gives Y'(0) = 0 (clamped); J_h = 0 gives Y''(0) = 0
//! (pinned); M_p -> infinity gives Y(L) = 0; all four terms make the Rayleigh quotient
//! omega^2 = int EI Y''^2 / (int rho Y^2 + J_h Y'(0)^2 + M_p Y(L)^2 + J_p Y'(L)^2) stationary.
//!
//! # Dimensionless form
//!
//! With xi = x/L, omega^2 = a^4 EI / (rho L^4) = a^4 EI / (m L^3) and the ratios
//!
//! ```text
//! eta_h = J_h / (m L^2),   mu = M_p / m,   eta = J_p / (m L^2),
//! ```
//!
//! (primes now d/dxi) Y'''' = a^4 Y on [0, 1], Y(0) = 0, Y''(0) = -a^4 eta_h Y'(0),
//! Y''(1) = a^4 eta Y'(1), Y'''(1) = -a^4 mu Y(1).
//!
//! # The frequency equation, scaled
//!
//! The solution is written with the Krylov functions of z = a xi, S = (cosh z + cos z)/2,
//! T = (sinh z + sin z)/2, U = (cosh z - cos z)/2, V = (sinh z - sin z)/2 (S' = V, T' = S, U' = T,
//! V' = U), from its values at the hub: in D = (1/a) d/dxi, Y(0) = 0, DY(0) = p, D^2Y(0) = q,
//! D^3Y(0) = s, and the hub condition q = -k p with k = a^3 eta_h. Parametrized as
//! p = t/(1+k), q = -t k/(1+k), the hub condition holds for every k in [0, infinity] (k = infinity
//! is the clamped hub, p = 0), and at the tip
//!
//! ```text
//! Y(1)    = t (T - kU)/(1+k) + s V        D^2Y(1) = t (V - kS)/(1+k) + s T
//! DY(1)   = t (S - kT)/(1+k) + s U        D^3Y(1) = t (U - kV)/(1+k) + s S
//! ```
//!
//! The two tip conditions, D^2Y(1) - a^3 eta DY(1) = 0 and D^3Y(1) + a mu Y(1) = 0, each divided
//! by (1 + its coefficient), make a 2 x 2 linear system in (t, s); its determinant F(a) is the
//! frequency equation. Every Krylov function is divided by cosh a (a positive factor: roots and
//! signs unchanged), and below a = 2 they are summed from their power series, so the
//! near-cancellation of cosh z - cos z at small z costs no digits. This form is used for a < 3.
//!
//! For a >= 3 it would lose digits: its terms are O(1) while F is O(1/cosh a) (1e-9 in a root at
//! a ~ 17). There the same four conditions are written as a 4 x 4 determinant in the basis
//! cos z, sin z, e^-z, e^-(a-z), whose entries are all O(1) and whose determinant is O(1): no
//! cancellation, no overflow, no NaN at any a (e^-a underflows harmlessly to 0). That basis is
//! the cosh/sinh one times a matrix of determinant e^a/2 > 0, so it has the same roots.
//!
//! With the hub clamped (eta_h = infinity) F(a) is, times -2 cosh^2 a, the textbook equation of
//! a cantilever carrying a tip mass and a tip inertia:
//!
//! ```text
//! 1 + cos a cosh a + mu a (cos a sinh a - sin a cosh a) - eta a^3 (sin a cosh a + cos a sinh a)
//!   + mu eta a^4 (1 - cos a cosh a) = 0
//! ```
//!
//! (no payload: 1 + cos a cosh a = 0); with the hub free and no payload,
//! eta_h a^3 (1 + cos a cosh a) + sin a cosh a - cos a sinh a = 0 (J_h = 0: tan a = tanh a, the
//! pinned-free beam). The tests check both forms against the determinant.
//!
//! Roots are bracketed by sign changes of F on a fine grid (log-spaced below 0.05, then steps of
//! 0.002, far below the ~pi spacing of the roots of a beam) and refined by bisection to round-off.
//! a = 0 (the rigid-body rotation of the free hub) is never reported.

use super::params::ArmParams;

/// Uniform grid step of the bracketing search: far finer than the separation of two roots.
const GRID_STEP: f64 = 0.002;
/// Below this the grid is geometric, so that tiny roots (a very heavy payload) are found too.
const GRID_LOG_END: f64 = 0.05;
/// First grid point: a root below it would need a payload some 1e12 times the beam's mass.
const GRID_START: f64 = 1e-4;

/// The first `count` roots a_j of the frequency equation of a uniform clamped-free
/// Euler-Bernoulli beam carrying a tip mass M_p and a tip rotary inertia J_p, ascending:
///
/// ```text
/// 1 + cos a cosh a + mu a (cos a sinh a - sin a cosh a) - eta a^3 (sin a cosh a + cos a sinh a)
///   + mu eta a^4 (1 - cos a cosh a) = 0,      mu = M_p / m_beam,  eta = J_p / (m_beam L^2),
/// ```
///
/// with omega_j = a_j^2 sqrt(EI / (rho L^4)), rho = m_beam / L (the hub held, see the module
/// documentation for the derivation). These are the eigenvalues of (A.1) matched to the payload:
/// mu = 0.5, eta = 0 gives the paper's 1.42 and 4.11.
///
/// # Panics
/// If `mass_ratio` or `inertia_ratio` is negative or NaN (+infinity is allowed: a fixed tip).
pub fn clamped_free_roots(mass_ratio: f64, inertia_ratio: f64, count: usize) -> Vec<f64> {
    hub_beam_roots(f64::INFINITY, mass_ratio, inertia_ratio, count)
}

/// The first `count` positive roots a_j of the frequency equation of the hub-beam-payload system
/// (module documentation): a beam clamped to a hub of inertia ratio eta_h = J_h / (m L^2) that
/// turns freely, with mu = M_p / m and eta = J_p / (m L^2) at the tip. omega_j = a_j^2
/// sqrt(EI / (m L^3)). `hub_ratio` = infinity is the clamped beam, 0 the pinned one.
///
/// # Panics
/// If a ratio is negative or NaN (+infinity is allowed).
pub fn hub_beam_roots(
    hub_ratio: f64,
    mass_ratio: f64,
    inertia_ratio: f64,
    count: usize,
) -> Vec<f64> {
    for (name, v) in [
        ("hub_ratio", hub_ratio),
        ("mass_ratio", mass_ratio),
        ("inertia_ratio", inertia_ratio),
    ] {
        assert!(v >= 0.0, "{name} = {v} must be >= 0 (and not NaN)");
    }
    let krylov = |a: f64| krylov_determinant(a, hub_ratio, mass_ratio, inertia_ratio);
    let exponential = |a: f64| exponential_determinant(a, hub_ratio, mass_ratio, inertia_ratio);
    let mut roots = Vec::with_capacity(count);
    let mut lo = GRID_START;
    let mut step = 0usize;
    while roots.len() < count {
        // Integer-indexed uniform part, so no drift accumulates over thousands of steps.
        let hi = if lo < GRID_LOG_END {
            (lo * 1.1).min(GRID_LOG_END)
        } else {
            step += 1;
            GRID_LOG_END + step as f64 * GRID_STEP
        };
        // One form of F for both ends of an interval and its bisection: the two forms differ
        // by a positive factor, but their signs are only comparable within one form.
        let found = if lo < BASIS_SWITCH {
            bracket(&krylov, lo, hi)
        } else {
            bracket(&exponential, lo, hi)
        };
        // A root exactly on the grid is reported by the interval that ends there only.
        if let Some(root) = found {
            if roots.last() != Some(&root) {
                roots.push(root);
            }
        }
        lo = hi;
    }
    roots
}

/// The first `count` nonzero natural frequencies [rad/s] of the arm with the hub free to turn
/// with inertia J_h (the rigid-body mode, zero, is left out), ascending, from the exact frequency
/// equation: what `ArmMatrices::free_frequencies(false)[1..]` approximates from above.
///
/// # Panics
/// If the parameters fail `ArmParams::validate`'s ranges for J_h, m_beam, m_payload, J_payload,
/// L, EI (the a_j are not used).
pub fn exact_free_frequencies(params: &ArmParams, count: usize) -> Vec<f64> {
    let (eta_h, mu, eta) = ratios(params);
    to_frequencies(params, hub_beam_roots(eta_h, mu, eta, count))
}

/// The first `count` natural frequencies [rad/s] of the arm with the hub held (theta fixed), from
/// the exact frequency equation: what `ArmMatrices::clamped_frequencies(false)` approximates.
///
/// # Panics
/// As `exact_free_frequencies`.
pub fn exact_clamped_frequencies(params: &ArmParams, count: usize) -> Vec<f64> {
    let (_, mu, eta) = ratios(params);
    to_frequencies(params, clamped_free_roots(mu, eta, count))
}

/// The mode eigenvalues a_1..a_count of (A.1) matched to this arm's payload (tip mass and tip
/// inertia), i.e. `clamped_free_roots` of its ratios.
pub fn payload_eigenvalues(params: &ArmParams, count: usize) -> Vec<f64> {
    let (_, mu, eta) = ratios(params);
    clamped_free_roots(mu, eta, count)
}

/// (eta_h, mu, eta) of a parameter set.
fn ratios(p: &ArmParams) -> (f64, f64, f64) {
    assert!(
        [p.m_beam, p.l, p.ei]
            .iter()
            .all(|v| v.is_finite() && *v > 0.0),
        "m_beam, L and EI must be finite and > 0"
    );
    let ml2 = p.m_beam * p.l * p.l;
    (p.j_h / ml2, p.m_payload / p.m_beam, p.j_payload / ml2)
}

fn to_frequencies(p: &ArmParams, roots: Vec<f64>) -> Vec<f64> {
    let scale = (p.ei / (p.m_beam * p.l.powi(3))).sqrt();
    roots.into_iter().map(|a| a * a * scale).collect()
}

/// Below this eigenvalue the determinant is taken in the Krylov basis, above it in the
/// exponential basis (module documentation).
const BASIS_SWITCH: f64 = 3.0;

/// The scaled frequency determinant F(a) of the module documentation; its positive roots are the
/// roots a_j. Bounded for every a > 0 and every ratio in [0, infinity]. The Krylov form serves
/// a < 3 and the exponential form a >= 3: they have the same roots but not necessarily the same
/// sign, so `hub_beam_roots` compares signs within one form only (one form per interval).
pub fn frequency_determinant(a: f64, hub_ratio: f64, mass_ratio: f64, inertia_ratio: f64) -> f64 {
    if a < BASIS_SWITCH {
        krylov_determinant(a, hub_ratio, mass_ratio, inertia_ratio)
    } else {
        exponential_determinant(a, hub_ratio, mass_ratio, inertia_ratio)
    }
}

/// F(a) from the Krylov functions of the hub's values, each divided by cosh a. Exact to round-off
/// as a -> 0, where the exponential form's columns merge; but its terms are O(1) while F is
/// O(1/cosh a), so beyond a ~ 3 it loses digits as cosh a grows (1e-9 in a at a ~ 17).
fn krylov_determinant(a: f64, hub_ratio: f64, mass_ratio: f64, inertia_ratio: f64) -> f64 {
    let [s, t, u, v] = krylov_scaled(a);
    let a3 = a * a * a;
    // The hub: p = t wp, q = -t wq.
    let (wp, wq) = blend(a3 * hub_ratio);
    // The t column (Y, DY, D2Y, D3Y at the tip) and the s column.
    let (y_t, dy_t, d2y_t, d3y_t) = (
        wp * t - wq * u,
        wp * s - wq * t,
        wp * v - wq * s,
        wp * u - wq * v,
    );
    let (y_s, dy_s, d2y_s, d3y_s) = (v, u, t, s);
    // Tip moment: D2Y - a^3 eta DY = 0; tip force: D3Y + a mu Y = 0, each normalized.
    let (m1, m2) = blend(a3 * inertia_ratio);
    let (f1, f2) = blend(a * mass_ratio);
    let e1_t = m1 * d2y_t - m2 * dy_t;
    let e1_s = m1 * d2y_s - m2 * dy_s;
    let e2_t = f1 * d3y_t + f2 * y_t;
    let e2_s = f1 * d3y_s + f2 * y_s;
    e1_t * e2_s - e1_s * e2_t
}

/// F(a) in the basis cos z, sin z, e^-z, e^-(a-z) (z = a xi): every entry of the 4 x 4 boundary
/// matrix is O(1) and so is its determinant, with no cancellation however large a is (e^-a
/// underflows harmlessly to 0). This basis is the cosh/sinh one times a matrix of determinant
/// e^a / 2 > 0, so its roots are the frequency equation's.
fn exponential_determinant(a: f64, hub_ratio: f64, mass_ratio: f64, inertia_ratio: f64) -> f64 {
    let (c, s, e) = (a.cos(), a.sin(), (-a).exp());
    // Rows: Y, DY, D2Y, D3Y of the four basis functions, at xi = 0 and at xi = 1.
    let at0 = [
        [1.0, 0.0, 1.0, e],
        [0.0, 1.0, -1.0, e],
        [-1.0, 0.0, 1.0, e],
        [0.0, -1.0, -1.0, e],
    ];
    let at1 = [
        [c, s, e, 1.0],
        [-s, c, -e, 1.0],
        [-c, -s, e, 1.0],
        [s, -c, -e, 1.0],
    ];
    let a3 = a * a * a;
    let (wp, wq) = blend(a3 * hub_ratio);
    let (m1, m2) = blend(a3 * inertia_ratio);
    let (f1, f2) = blend(a * mass_ratio);
    let row = |w: [f64; 2], x: &[f64; 4], y: &[f64; 4]| -> [f64; 4] {
        std::array::from_fn(|i| w[0] * x[i] + w[1] * y[i])
    };
    let m = [
        at0[0],
        // Hub: D2Y(0) + a^3 eta_h DY(0) = 0.
        row([wp, wq], &at0[2], &at0[1]),
        // Tip moment: D2Y(1) - a^3 eta DY(1) = 0.
        row([m1, -m2], &at1[2], &at1[1]),
        // Tip force: D3Y(1) + a mu Y(1) = 0.
        row([f1, f2], &at1[3], &at1[0]),
    ];
    det4(m)
}

/// Determinant of a 4 x 4 matrix by Gaussian elimination with partial pivoting.
fn det4(mut m: [[f64; 4]; 4]) -> f64 {
    let mut det = 1.0;
    for col in 0..4 {
        let pivot = (col..4)
            .max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))
            .unwrap_or(col);
        if m[pivot][col] == 0.0 {
            return 0.0;
        }
        if pivot != col {
            m.swap(pivot, col);
            det = -det;
        }
        det *= m[col][col];
        for r in col + 1..4 {
            let factor = m[r][col] / m[col][col];
            for k in col..4 {
                m[r][k] -= factor * m[col][k];
            }
        }
    }
    det
}

/// (1/(1+k), k/(1+k)) for k in [0, infinity]: a condition A + k B = 0 written so that neither
/// weight exceeds 1 and k = infinity leaves B = 0.
fn blend(k: f64) -> (f64, f64) {
    if k.is_infinite() {
        (0.0, 1.0)
    } else {
        (1.0 / (1.0 + k), k / (1.0 + k))
    }
}

/// The Krylov functions S, T, U, V of z >= 0, each divided by cosh z.
fn krylov_scaled(z: f64) -> [f64; 4] {
    if z < 2.0 {
        // Power series: S = sum z^4k/(4k)!, T = z^(4k+1)/(4k+1)!, ...; all terms positive, so
        // no cancellation (cosh z - cos z computed directly loses digits as z -> 0).
        let mut sums = [0.0; 4];
        let mut term = 1.0;
        for n in 0..60 {
            sums[n % 4] += term;
            term *= z / (n + 1) as f64;
            if term < 1e-18 * sums[0] {
                break;
            }
        }
        let c = z.cosh();
        sums.map(|x| x / c)
    } else {
        // cosh z = inf beyond z ~ 710: cos/cosh -> 0 and tanh -> 1, the right limits.
        let ch = z.cosh();
        let (c, s, th) = (z.cos() / ch, z.sin() / ch, z.tanh());
        [
            0.5 * (1.0 + c),
            0.5 * (th + s),
            0.5 * (1.0 - c),
            0.5 * (th - s),
        ]
    }
}

/// The root of f in (lo, hi] if f changes sign there (or vanishes at hi), to round-off.
fn bracket(f: &impl Fn(f64) -> f64, lo: f64, hi: f64) -> Option<f64> {
    let (f_lo, f_hi) = (f(lo), f(hi));
    if f_hi == 0.0 {
        Some(hi)
    } else if f_lo != 0.0 && (f_lo < 0.0) != (f_hi < 0.0) {
        Some(bisect(f, lo, hi, f_lo))
    } else {
        None
    }
}

/// A root of f in [lo, hi] where f changes sign, to round-off.
fn bisect(f: &impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, mut f_lo: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let f_mid = f(mid);
        if f_mid == 0.0 {
            return mid;
        }
        if (f_mid < 0.0) == (f_lo < 0.0) {
            lo = mid;
            f_lo = f_mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::matrices::{ArmMatrices, ModeIntegrals};
    use crate::quadrature::UnitRule;

    /// The cantilever's textbook equation with tip mass and tip inertia (module documentation),
    /// evaluated in its own closed form (divided by cosh^2 a to stay finite), independent of the
    /// Krylov-function determinant.
    fn textbook_clamped(a: f64, mu: f64, eta: f64) -> f64 {
        let (c, s, ch, sh) = (a.cos(), a.sin(), a.cosh(), a.sinh());
        (1.0 + c * ch + mu * a * (c * sh - s * ch) - eta * a.powi(3) * (s * ch + c * sh)
            + mu * eta * a.powi(4) * (1.0 - c * ch))
            / (ch * ch)
    }

    fn assert_roots(got: &[f64], want: &[f64], tol: f64, what: &str) {
        assert_eq!(got.len(), want.len(), "{what}: {got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < tol, "{what}: got {got:?}, want {want:?}");
        }
    }

    fn params(j_h: f64, m_payload: f64, j_payload: f64) -> ArmParams {
        ArmParams {
            j_h,
            m_payload,
            j_payload,
            ..ArmParams::paper()
        }
    }

    #[test]
    fn krylov_series_and_closed_form_agree() {
        // Both branches against the unscaled definitions, on each side of the switch at z = 2.
        for z in [0.3_f64, 1.0, 1.999_999, 2.0, 2.5, 6.0] {
            let (c, s, ch, sh) = (z.cos(), z.sin(), z.cosh(), z.sinh());
            let want = [
                (ch + c) / 2.0,
                (sh + s) / 2.0,
                (ch - c) / 2.0,
                (sh - s) / 2.0,
            ];
            let got = krylov_scaled(z);
            for i in 0..4 {
                let w = want[i] / ch;
                assert!(
                    (got[i] - w).abs() < 4e-16,
                    "z = {z}, {i}: {} vs {w}",
                    got[i]
                );
            }
        }
        // Small z: U ~ z^2/2, V ~ z^3/6 to full relative precision, where cosh - cos cannot.
        let [_, _, u, v] = krylov_scaled(1e-4);
        assert!((u / 5e-9 - 1.0).abs() < 1e-8 && (v / (1e-12 / 6.0) - 1.0).abs() < 1e-8);
        // No overflow, no NaN.
        for z in [700.0, 720.0, 1e6] {
            let k = krylov_scaled(z);
            assert!(k.iter().all(|x| x.is_finite()), "{z}: {k:?}");
            assert!(frequency_determinant(z, 1.0, 1.0, 1.0).is_finite());
        }
    }

    #[test]
    fn cantilever_without_payload_has_the_textbook_roots() {
        let roots = clamped_free_roots(0.0, 0.0, 3);
        assert_roots(
            &roots,
            &[1.875_104_068_7, 4.694_091_133_0, 7.854_757_438_2],
            1e-9,
            "clamped-free",
        );
        // High roots: cos a cosh a = -1 puts them at (2j - 1) pi / 2 to within ~2 e^-a.
        let roots = clamped_free_roots(0.0, 0.0, 20);
        for (j, a) in roots.iter().enumerate().skip(8) {
            let asymptote = (2 * j + 1) as f64 * std::f64::consts::FRAC_PI_2;
            assert!((a - asymptote).abs() < 1e-10, "{j}: {a} vs {asymptote}");
        }
    }

    #[test]
    fn the_papers_payload_ratio_gives_the_papers_eigenvalues() {
        // M_p = 0.1 kg on a 0.2 kg beam, no tip inertia: the appendix's a_1 = 1.42, a_2 = 4.11.
        let roots = clamped_free_roots(0.1 / 0.2, 0.0, 2);
        assert!((roots[0] - 1.42).abs() < 0.005, "{roots:?}");
        assert!((roots[1] - 4.11).abs() < 0.005, "{roots:?}");
        // Pinned to the digits found (1.419964, 4.111133), so a change in the solver shows.
        assert!((roots[0] - 1.419_964_43).abs() < 1e-8, "{roots:?}");
        assert!((roots[1] - 4.111_133_39).abs() < 1e-8, "{roots:?}");
        // The paper's own arm has J_p = 0.001 kg m^2 (eta = 0.00347): it lowers both a little.
        // The paper's own arm also has J_p = 0.001 kg m^2 (eta = 0.00347): the tip inertia's
        // moment lowers a_2 by 4 % (1.41642, 3.94359), which the paper's 4.11 leaves out.
        let with_inertia = payload_eigenvalues(&ArmParams::paper(), 2);
        assert!(
            (with_inertia[0] - 1.416_419).abs() < 1e-5,
            "{with_inertia:?}"
        );
        assert!(
            (with_inertia[1] - 3.943_589).abs() < 1e-5,
            "{with_inertia:?}"
        );
    }

    #[test]
    fn roots_satisfy_the_textbook_cantilever_equation() {
        // Each root is a sign change of the independently written closed form, within 1e-9.
        for (mu, eta) in [
            (0.0, 0.0),
            (0.5, 0.0),
            (0.5, 0.0035),
            (2.0, 0.3),
            (0.0, 1.0),
        ] {
            let roots = clamped_free_roots(mu, eta, 6);
            for &a in &roots {
                let (l, r) = (
                    textbook_clamped(a - 1e-9, mu, eta),
                    textbook_clamped(a + 1e-9, mu, eta),
                );
                assert!(l * r < 0.0, "mu {mu} eta {eta}: a = {a}: {l} {r}");
            }
            // And none was missed: the closed form changes sign exactly 6 times below the last.
            let n = 200_000;
            let top = roots[5] + 0.5 * (roots[5] - roots[4]).min(1.0);
            let changes = (1..n)
                .filter(|&i| {
                    let (x0, x1) = (top * i as f64 / n as f64, top * (i + 1) as f64 / n as f64);
                    textbook_clamped(x0, mu, eta) * textbook_clamped(x1, mu, eta) < 0.0
                })
                .count();
            assert_eq!(changes, 6, "mu {mu} eta {eta}: {roots:?}");
        }
    }

    #[test]
    fn cantilever_limits_of_a_fixed_tip() {
        // A tip mass too heavy to move pins the tip: clamped-pinned, tan a = tanh a.
        // Finite but huge, it first bounces on the beam as on a spring: the static cantilever's
        // 3 EI/L^3 against M_p + 33/140 m (Rayleigh), a^4 = 3 / (mu + 33/140); then the beam
        // vibrates under a tip that barely moves.
        let mu = 1e12;
        let heavy = clamped_free_roots(mu, 0.0, 3);
        let spring = (3.0 / (mu + 33.0 / 140.0)).powf(0.25);
        assert!(
            (heavy[0] / spring - 1.0).abs() < 1e-9,
            "{heavy:?} vs {spring}"
        );
        assert_roots(
            &heavy[1..],
            &[3.926_602_312_0, 7.068_582_745_6],
            1e-6,
            "clamped-pinned",
        );
        assert_roots(
            &clamped_free_roots(f64::INFINITY, 0.0, 2),
            &[3.926_602_312_0, 7.068_582_745_6],
            1e-9,
            "clamped-pinned (infinite)",
        );
        // A tip inertia too large to turn guides the tip: clamped-sliding, tan a = -tanh a.
        assert_roots(
            &clamped_free_roots(0.0, f64::INFINITY, 2),
            &[2.365_020_372_4, 5.497_803_919_0],
            1e-9,
            "clamped-sliding",
        );
        // Finite but huge, it first turns against the cantilever's end rotation stiffness EI/L:
        // omega^2 = EI/(L J_p), a^4 = 1/eta (the beam's own inertia adds ~1e-12 here).
        let eta = 1e12;
        let heavy = clamped_free_roots(0.0, eta, 3);
        assert!((heavy[0] * eta.powf(0.25) - 1.0).abs() < 1e-9, "{heavy:?}");
        assert_roots(
            &heavy[1..],
            &[2.365_020_372_4, 5.497_803_919_0],
            1e-6,
            "clamped-sliding (1e12)",
        );
    }

    #[test]
    fn a_free_hub_without_payload_is_the_pinned_free_beam() {
        // J_h = 0: tan a = tanh a, textbook 3.9266023120, 7.0685827506, 10.2101761228.
        let p = params(0.0, 0.0, 0.0);
        let (eta_h, mu, eta) = ratios(&p);
        let roots = hub_beam_roots(eta_h, mu, eta, 3);
        assert_roots(
            &roots,
            &[3.926_602_312_0, 7.068_582_745_6, 10.210_176_122_8],
            1e-9,
            "pinned-free",
        );
        let scale = (p.ei / (p.m_beam * p.l.powi(3))).sqrt();
        let w = exact_free_frequencies(&p, 3);
        for (w, a) in w.iter().zip(&roots) {
            assert!((w - a * a * scale).abs() < 1e-12 * w);
        }
    }

    #[test]
    fn a_free_hub_without_payload_follows_its_closed_form() {
        // eta_h a^3 (1 + cos a cosh a) + sin a cosh a - cos a sinh a = 0 (module documentation).
        for eta_h in [1e-3, 0.1, 6.944, 100.0] {
            for a in hub_beam_roots(eta_h, 0.0, 0.0, 5) {
                let g = |a: f64| {
                    (eta_h * a.powi(3) * (1.0 + a.cos() * a.cosh()) + a.sin() * a.cosh()
                        - a.cos() * a.sinh())
                        / a.cosh().powi(2)
                };
                assert!(g(a - 1e-9) * g(a + 1e-9) < 0.0, "eta_h {eta_h}: {a}");
            }
        }
    }

    #[test]
    fn a_heavy_hub_clamps_the_beam() {
        for (mp, jp) in [(0.0, 0.0), (0.1, 0.0), (0.1, 0.001)] {
            let clamped = exact_clamped_frequencies(&params(2.0, mp, jp), 4);
            let held = exact_free_frequencies(&params(f64::INFINITY, mp, jp), 4);
            let heavy = exact_free_frequencies(&params(1e9, mp, jp), 4);
            for j in 0..4 {
                assert!((held[j] - clamped[j]).abs() < 1e-12 * clamped[j]);
                assert!(
                    (heavy[j] - clamped[j]).abs() < 1e-6 * clamped[j],
                    "{heavy:?}"
                );
            }
            // Releasing the hub removes one constraint, so the free spectrum (with its zero
            // rigid-body mode first) interlaces the clamped one: the j-th nonzero free frequency
            // lies between the j-th and the (j+1)-th clamped ones, for any J_h. A root missed or
            // found twice by the bracketing would break this.
            for j_h in [2.0, 0.05, 0.0] {
                let free = exact_free_frequencies(&params(j_h, mp, jp), 4);
                let clamped = exact_clamped_frequencies(&params(j_h, mp, jp), 5);
                for j in 0..4 {
                    assert!(
                        free[j] > clamped[j] && free[j] < clamped[j + 1],
                        "J_h {j_h}: {free:?} vs {clamped:?}"
                    );
                }
            }
        }
        // Without payload the clamped frequencies are a_j^2 sqrt(EI/(m L^3)) at 1.8751, 4.6941.
        let p = params(2.0, 0.0, 0.0);
        let w = exact_clamped_frequencies(&p, 2);
        let scale = (p.ei / (p.m_beam * p.l.powi(3))).sqrt();
        assert!((w[0] - 1.875_104_068_711_961_f64.powi(2) * scale).abs() < 1e-9 * w[0]);
    }

    #[test]
    fn a_free_hub_with_an_immovable_tip_is_the_pinned_pinned_beam() {
        // J_h = 0 and M_p -> infinity: Y(0) = Y''(0) = Y(1) = Y''(1) = 0, a_j = j pi.
        let roots = hub_beam_roots(0.0, f64::INFINITY, 0.0, 3);
        let pi = std::f64::consts::PI;
        assert_roots(&roots, &[pi, 2.0 * pi, 3.0 * pi], 1e-9, "pinned-pinned");
        let roots = hub_beam_roots(0.0, 1e10, 0.0, 3);
        assert_roots(
            &roots,
            &[pi, 2.0 * pi, 3.0 * pi],
            1e-6,
            "pinned-pinned (1e10)",
        );
    }

    #[test]
    fn frequencies_scale_as_the_beam_theory_says() {
        let base = exact_free_frequencies(&ArmParams::paper(), 3);
        // omega ~ sqrt(EI).
        let stiff = exact_free_frequencies(
            &ArmParams {
                ei: 4.0 * 60.0,
                ..ArmParams::paper()
            },
            3,
        );
        // omega ~ 1/sqrt(mass) when every mass and inertia scales together.
        let p = ArmParams::paper();
        let heavy = exact_free_frequencies(
            &ArmParams {
                j_h: 9.0 * p.j_h,
                m_beam: 9.0 * p.m_beam,
                m_payload: 9.0 * p.m_payload,
                j_payload: 9.0 * p.j_payload,
                ..p.clone()
            },
            3,
        );
        // omega ~ 1/L^2 with J ~ L^2 (the same shape, twice as long, same rho and EI).
        let long = exact_free_frequencies(
            &ArmParams {
                l: 2.0 * p.l,
                m_beam: 2.0 * p.m_beam,
                m_payload: 2.0 * p.m_payload,
                j_h: 8.0 * p.j_h,
                j_payload: 8.0 * p.j_payload,
                ..p.clone()
            },
            3,
        );
        for j in 0..3 {
            assert!((stiff[j] / base[j] - 2.0).abs() < 1e-12, "{stiff:?}");
            assert!((heavy[j] * 3.0 / base[j] - 1.0).abs() < 1e-12, "{heavy:?}");
            assert!((long[j] * 4.0 / base[j] - 1.0).abs() < 1e-12, "{long:?}");
        }
    }

    /// The hub-beam-payload system by finite elements: `elements` Hermite-cubic beam elements
    /// (consistent mass), DOFs (y, y') per node in the absolute displacement, y(0) = 0 removed,
    /// J_h on y'(0), M_p and J_p on the tip node. A truth independent of the frequency equation
    /// (no boundary condition is imposed but y(0) = 0: the others are natural), converging from
    /// above like h^4.
    fn finite_element_free_frequencies(p: &ArmParams, elements: usize) -> Vec<f64> {
        use nalgebra::DMatrix;
        let h = p.l / elements as f64;
        let rho = p.m_beam / p.l;
        let ke = [
            [12.0, 6.0 * h, -12.0, 6.0 * h],
            [6.0 * h, 4.0 * h * h, -6.0 * h, 2.0 * h * h],
            [-12.0, -6.0 * h, 12.0, -6.0 * h],
            [6.0 * h, 2.0 * h * h, -6.0 * h, 4.0 * h * h],
        ];
        let me = [
            [156.0, 22.0 * h, 54.0, -13.0 * h],
            [22.0 * h, 4.0 * h * h, 13.0 * h, -3.0 * h * h],
            [54.0, 13.0 * h, 156.0, -22.0 * h],
            [-13.0 * h, -3.0 * h * h, -22.0 * h, 4.0 * h * h],
        ];
        let dofs = 2 * (elements + 1);
        let (mut k, mut m) = (DMatrix::zeros(dofs, dofs), DMatrix::zeros(dofs, dofs));
        for e in 0..elements {
            for i in 0..4 {
                for j in 0..4 {
                    k[(2 * e + i, 2 * e + j)] += p.ei / h.powi(3) * ke[i][j];
                    m[(2 * e + i, 2 * e + j)] += rho * h / 420.0 * me[i][j];
                }
            }
        }
        m[(1, 1)] += p.j_h;
        m[(dofs - 2, dofs - 2)] += p.m_payload;
        m[(dofs - 1, dofs - 1)] += p.j_payload;
        // y(0) = 0: drop DOF 0.
        let keep = |x: &DMatrix<f64>| x.view((1, 1), (dofs - 1, dofs - 1)).into_owned();
        crate::arm::matrices::generalized_frequencies(&keep(&k), &keep(&m))
    }

    #[test]
    fn finite_elements_agree_with_the_frequency_equation() {
        // The paper's arm (tip mass and tip inertia) with its hub, with a free hub (J_h = 0) and
        // with a light one: 120 elements put the first three within 1e-7.
        for j_h in [2.0, 0.05, 0.0] {
            let p = params(j_h, 0.1, 0.001);
            let exact = exact_free_frequencies(&p, 3);
            let fe = finite_element_free_frequencies(&p, 120);
            // The rigid-body mode: zero up to the round-off of a 241-DOF eigenproblem.
            assert!(fe[0] < 1e-3 * fe[1], "rigid-body mode: {:?}", &fe[..4]);
            for i in 0..3 {
                let rel = fe[i + 1] / exact[i] - 1.0;
                // FE converges from above, but its 241-DOF eigenproblem (condition ~1e14) leaves
                // ~1e-9 of round-off in the low frequencies.
                assert!(
                    rel.abs() < 1e-7,
                    "J_h {j_h} mode {i}: FE {} exact {}",
                    fe[i + 1],
                    exact[i]
                );
            }
        }
    }

    /// The assumed-modes arm of `matrices` with the first n payload-matched eigenvalues, the tip
    /// inertia included in them or not.
    fn ritz(p: &ArmParams, n: usize, with_inertia: bool) -> ArmMatrices {
        let (_, mu, eta) = ratios(p);
        let a = clamped_free_roots(mu, if with_inertia { eta } else { 0.0 }, n);
        let q = ArmParams { a, ..p.clone() };
        q.validate().unwrap();
        ArmMatrices::new(&q)
    }

    #[test]
    fn with_payload_matched_shapes_the_clamped_model_is_exact() {
        // (A.1) has phi''(1) = 0 built into r_j: it is the family of a tip mass WITHOUT tip
        // inertia. At the exact roots for mu (eta = 0) its members ARE the eigenfunctions of the
        // held-hub beam, so eig(K, Mee) reproduces the exact clamped frequencies for every n: an
        // independent check of the root solver, of (A.1) and of the quadrature up to a_8 ~ 23.
        // The last modes carry the cancellation of (A.1) at large a (see the quadrature test).
        for mp in [0.0, 0.1, 1.0] {
            let p = params(2.0, mp, 0.0);
            let exact = exact_clamped_frequencies(&p, 8);
            let model = ritz(&p, 8, false).clamped_frequencies(false);
            for j in 0..8 {
                let rel = (model[j] / exact[j] - 1.0).abs();
                let tol = if j < 5 { 1e-10 } else { 1e-7 };
                assert!(
                    rel < tol,
                    "Mp {mp} mode {j}: {} vs {} ({rel:e})",
                    model[j],
                    exact[j]
                );
            }
        }
        // With a tip inertia no member of (A.1) is an eigenfunction (the tip carries the moment
        // J_p omega^2 Y'(1)), not even at the roots that include eta: a bound, not the truth.
        let p = params(2.0, 0.1, 0.001);
        let exact = exact_clamped_frequencies(&p, 2);
        for with_inertia in [false, true] {
            let model = ritz(&p, 8, with_inertia).clamped_frequencies(false);
            assert!(model[0] / exact[0] - 1.0 > 1e-7, "{model:?} vs {exact:?}");
            assert!(model[1] / exact[1] - 1.0 > 1e-4, "{model:?} vs {exact:?}");
        }
    }

    /// The first three free frequencies of the assumed-modes arm for n = 1..=8, checked to fall
    /// monotonically with n and to stay above the exact ones; returns all of them, by n.
    fn check_rayleigh_ritz(p: &ArmParams, with_inertia: bool, exact: &[f64]) -> Vec<Vec<f64>> {
        let mut by_n: Vec<Vec<f64>> = Vec::new();
        let mut last = [f64::INFINITY; 3];
        for n in 1..=8 {
            let w = ritz(p, n, with_inertia).free_frequencies(false);
            assert!(w[0].abs() < 1e-6 * w[1], "rigid-body mode: {w:?}");
            for i in 0..3.min(n) {
                let wi = w[i + 1];
                // 1e-10: round-off of the eigen-solver, far below every real decrement.
                let what = format!("J_h {} J_p {} n {n} mode {i}", p.j_h, p.j_payload);
                assert!(
                    wi >= exact[i] * (1.0 - 1e-10),
                    "{what}: {wi} < {}",
                    exact[i]
                );
                assert!(wi <= last[i] * (1.0 + 1e-10), "{what}: {wi} > {}", last[i]);
                last[i] = wi;
            }
            by_n.push(w[1..].iter().take(3).copied().collect());
        }
        by_n
    }

    #[test]
    fn assumed_modes_free_frequencies_converge_from_above() {
        // Rayleigh-Ritz: the shape spaces for n and n+1 modes are nested (the first n roots of
        // the same equation), and the model's energies are exactly those of the continuous arm, so
        // each free frequency falls monotonically with n and stays above the exact one, with or
        // without tip inertia, whichever roots the shapes use.
        for j_h in [2.0, 0.2, 0.0] {
            let p = params(j_h, 0.1, 0.001);
            let exact = exact_free_frequencies(&p, 3);
            check_rayleigh_ritz(&p, true, &exact);
            // With J_p every shape has phi''(1) = 0 while the exact modes carry the moment
            // J_p omega^2 Y'(1) at the tip: the error falls only like 1/n (a boundary layer of
            // width 1/a_n), and eight modes leave the third frequency more than 1 % high.
            let by_n = check_rayleigh_ritz(&p, false, &exact);
            let third = by_n[7][2] / exact[2] - 1.0;
            assert!(third > 0.01, "J_h {j_h}: {third}");
        }
        // Without tip inertia the shapes satisfy every tip condition, and convergence is fast:
        // eight modes within 1e-4 of the first three, at J_h = 2 and at J_h = 0.
        for j_h in [2.0, 0.0] {
            let p = params(j_h, 0.1, 0.0);
            let exact = exact_free_frequencies(&p, 3);
            let by_n = check_rayleigh_ritz(&p, false, &exact);
            for i in 0..3 {
                assert!(
                    by_n[7][i] / exact[i] - 1.0 < 1e-4,
                    "{:?} vs {exact:?}",
                    by_n[7]
                );
            }
            // What two modes give: at J_h = 2 both frequencies to 1e-7; at J_h = 0 the first to
            // 0.1 % but the second more than 40 % high (the hub's freedom needs more shapes).
            let (e1, e2) = (by_n[1][0] / exact[0] - 1.0, by_n[1][1] / exact[1] - 1.0);
            if j_h > 0.0 {
                assert!(e1 < 1e-7 && e2 < 1e-7, "J_h {j_h}: {e1:e} {e2:e}");
            } else {
                assert!(e1 < 1e-3 && e2 > 0.4, "J_h {j_h}: {e1:e} {e2:e}");
            }
        }
    }

    /// (A.1) evaluated without cancellation: sinh s - r cosh s = ((1-r) e^s - (1+r) e^-s)/2 with
    /// 1 - r = (cos a - sin a + e^-a)/(cos a + cosh a), every exponential scaled by e^-a.
    fn stable_phi(a: f64, xi: f64) -> (f64, f64) {
        let s = a * xi;
        let denom = a.cos() * (-a).exp() + 0.5 * (1.0 + (-2.0 * a).exp()); // (cos a + cosh a) e^-a
        let one_minus_r = (a.cos() - a.sin() + (-a).exp()) * (-a).exp() / denom;
        let one_plus_r = 2.0 - one_minus_r;
        let r = 1.0 - one_minus_r;
        // (1-r) e^s = (cos a - sin a + e^-a) e^(s-a) / denom
        let grow = (a.cos() - a.sin() + (-a).exp()) * (s - a).exp() / denom;
        let hyp_phi = 0.5 * (grow - one_plus_r * (-s).exp()); // sinh s - r cosh s
        let phi = s.sin() - r * s.cos() - hyp_phi;
        // phi'' / a^2 = -(sin s) + r cos s - (sinh s - r cosh s)
        let d2 = a * a * (-s.sin() + r * s.cos() - hyp_phi);
        (phi, d2)
    }

    #[test]
    fn the_beam_quadrature_holds_at_the_eighth_mode() {
        // The 16 x 8 Gauss rule of `matrices` at the eighth payload-matched eigenvalue (a_8 ~ 22.8
        // for the paper's payload ratio) and at the eighth clamped-free one (a_8 = 23.56): against
        // a 64 x 12 rule, both on the cancellation-free (A.1) above (the quadrature error alone),
        // and (A.1) as `Mode` evaluates it against the cancellation-free form (the round-off of
        // sinh s - r cosh s ~ e^25 / 2 = 4e10 times 1e-16).
        for (mu, lo, hi) in [(0.5, 22.7, 22.9), (0.0, 23.5, 23.6)] {
            let a8 = clamped_free_roots(mu, 0.0, 8)[7];
            assert!(a8 > lo && a8 < hi, "{a8}");
            let (coarse, fine) = (UnitRule::beam(), UnitRule::new(64, 12));
            let k = |r: &UnitRule| r.integrate(|x| stable_phi(a8, x).1.powi(2));
            let m = |r: &UnitRule| r.integrate(|x| stable_phi(a8, x).0.powi(2));
            let quad_k = (k(&coarse) / k(&fine) - 1.0).abs();
            let quad_m = (m(&coarse) / m(&fine) - 1.0).abs();
            let c = ModeIntegrals::new(&[a8]);
            let round_k = (c.d2phi_d2phi[(0, 0)] / k(&fine) - 1.0).abs();
            let round_m = (c.phi_phi[(0, 0)] / m(&fine) - 1.0).abs();
            eprintln!("a8 = {a8}: quadrature {quad_k:e} {quad_m:e}, (A.1) round-off {round_k:e} {round_m:e}");
            assert!(quad_k < 1e-13 && quad_m < 1e-13, "{quad_k:e} {quad_m:e}");
            assert!(round_k < 1e-7 && round_m < 1e-7, "{round_k:e} {round_m:e}");
            // The eigen-identity of a payload-matched shape: int phi''^2 = a^4 (int phi^2 + mu phi(1)^2).
            let (lhs, tip) = (k(&fine), stable_phi(a8, 1.0).0);
            let rhs = a8.powi(4) * (m(&fine) + mu * tip * tip);
            assert!((lhs / rhs - 1.0).abs() < 1e-12, "{lhs} vs {rhs}");
        }
    }
}
