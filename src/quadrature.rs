//! Composite Gauss-Legendre quadrature on [0, 1].
//!
//! The mode-shape integrals mix sin, sinh, cos and cosh of `a x / L`; a composite rule of
//! moderate order integrates them to round-off for the eigenvalues used in practice
//! (a < 20), without needing closed forms for every product of modes.

/// Nodes and weights of the n-point Gauss-Legendre rule on [-1, 1], by Newton's method on P_n.
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut rule = Vec::with_capacity(n);
    for i in 0..n {
        // Chebyshev-like first guess; Newton converges in a handful of steps from it.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (p, d) = legendre(n, x);
            dp = d;
            let dx = p / d;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre(n, x);
        dp = if d != 0.0 { d } else { dp };
        rule.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    rule
}

/// P_n(x) and P_n'(x) by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let k = k as f64;
        let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, dp)
}

/// A fixed composite rule on [0, 1]: `panels` equal panels of `order` Gauss points each.
#[derive(Debug, Clone)]
pub struct UnitRule {
    pub nodes: Vec<f64>,
    pub weights: Vec<f64>,
}

impl UnitRule {
    pub fn new(panels: usize, order: usize) -> Self {
        let base = gauss_legendre(order);
        let width = 1.0 / panels as f64;
        let mut nodes = Vec::with_capacity(panels * order);
        let mut weights = Vec::with_capacity(panels * order);
        for p in 0..panels {
            let left = p as f64 * width;
            for &(x, w) in &base {
                nodes.push(left + 0.5 * width * (x + 1.0));
                weights.push(0.5 * width * w);
            }
        }
        UnitRule { nodes, weights }
    }

    /// The rule used for the beam integrals: 16 panels of 8 points.
    pub fn beam() -> Self {
        UnitRule::new(16, 8)
    }

    pub fn integrate(&self, f: impl Fn(f64) -> f64) -> f64 {
        self.nodes
            .iter()
            .zip(&self.weights)
            .map(|(&x, &w)| w * f(x))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_polynomials_exactly_up_to_its_degree() {
        let rule = UnitRule::new(1, 8);
        // An 8-point Gauss rule is exact for degree 15: the integral of x^k over [0,1] is 1/(k+1).
        for k in 0..=15 {
            let got = rule.integrate(|x| x.powi(k));
            assert!((got - 1.0 / (k as f64 + 1.0)).abs() < 1e-15, "x^{k}: {got}");
        }
    }

    #[test]
    fn integrates_hyperbolic_products_to_round_off() {
        // Closed form: integral over [0,1] of sinh(a x) sin(a x) = (cosh a sin a - sinh a cos a) / (2a).
        let rule = UnitRule::beam();
        for a in [1.42_f64, 4.11, 7.85, 11.0] {
            let got = rule.integrate(|x| (a * x).sinh() * (a * x).sin());
            let want = (a.cosh() * a.sin() - a.sinh() * a.cos()) / (2.0 * a);
            assert!(
                (got - want).abs() <= 1e-13 * want.abs().max(1.0),
                "a={a}: {got} vs {want}"
            );
        }
    }
}
