//! Eigenvalues of a real square matrix: balancing, Householder reduction to Hessenberg form and
//! the Francis double-shift QR iteration with exceptional shifts (EISPACK `balanc`/`hqr`, as in
//! Numerical Recipes 11.5-11.6).
//!
//! Written out here because nalgebra 0.33's own Schur iteration can fail to converge on ordinary
//! non-symmetric matrices (its `complex_eigenvalues` then never returns), and the Hurwitz checks
//! of the designs must terminate: this one gives up after a bounded number of sweeps.

use nalgebra::{Complex, DMatrix};

/// Sweeps allowed per eigenvalue before giving up; hqr's own limit is 30, exceptional shifts
/// at 10 and 20 break the cycles that defeat the standard shift.
const MAX_SWEEPS_PER_EIGENVALUE: usize = 60;

/// All eigenvalues, complex ones as conjugate pairs; None for a non-square or non-finite matrix
/// or when the iteration does not converge.
pub fn eigenvalues(x: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if !x.is_square() || x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let n = x.nrows();
    if n == 0 {
        return Some(Vec::new());
    }
    let mut a = x.clone();
    balance(&mut a);
    let mut h = nalgebra::linalg::Hessenberg::new(a).unpack_h();
    hqr(&mut h)
}

/// Similarity scaling by powers of 2 (exact in floating point) so row and column norms are
/// comparable, which the QR iteration's accuracy is proportional to.
fn balance(a: &mut DMatrix<f64>) {
    const RADIX: f64 = 2.0;
    let n = a.nrows();
    let mut done = false;
    while !done {
        done = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..n).filter(|&j| j != i) {
                c += a[(j, i)].abs();
                r += a[(i, j)].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                a.row_mut(i).scale_mut(1.0 / f);
                a.column_mut(i).scale_mut(f);
            }
        }
    }
}

/// The double-shift QR iteration on an upper Hessenberg matrix (destroyed).
fn hqr(a: &mut DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let n = a.nrows();
    let mut out = Vec::with_capacity(n);
    let mut anorm = 0.0;
    for i in 0..n {
        for j in i.saturating_sub(1)..n {
            anorm += a[(i, j)].abs();
        }
    }
    // Active block rows l..=nn; eigenvalues are split off at its bottom.
    let mut nn = n as isize - 1;
    let mut t = 0.0;
    let mut its = 0;
    while nn >= 0 {
        let nu = nn as usize;
        // Look for a negligible subdiagonal element.
        let mut l = nu;
        while l >= 1 {
            let mut s = a[(l - 1, l - 1)].abs() + a[(l, l)].abs();
            if s == 0.0 {
                s = anorm;
            }
            if a[(l, l - 1)].abs() + s == s {
                a[(l, l - 1)] = 0.0;
                break;
            }
            l -= 1;
        }
        let mut x = a[(nu, nu)];
        if l == nu {
            out.push(Complex::new(x + t, 0.0));
            nn -= 1;
            its = 0;
            continue;
        }
        let mut y = a[(nu - 1, nu - 1)];
        let mut w = a[(nu, nu - 1)] * a[(nu - 1, nu)];
        if l == nu - 1 {
            let p = 0.5 * (y - x);
            let q = p * p + w;
            let mut z = q.abs().sqrt();
            x += t;
            if q >= 0.0 {
                z = p + z.copysign(p);
                let first = x + z;
                let second = if z != 0.0 { x - w / z } else { first };
                out.push(Complex::new(first, 0.0));
                out.push(Complex::new(second, 0.0));
            } else {
                out.push(Complex::new(x + p, z));
                out.push(Complex::new(x + p, -z));
            }
            nn -= 2;
            its = 0;
            continue;
        }
        if its == MAX_SWEEPS_PER_EIGENVALUE {
            return None;
        }
        if its == 10 || its == 20 || its == 40 {
            // Exceptional shift.
            t += x;
            for i in 0..=nu {
                a[(i, i)] -= x;
            }
            let s = a[(nu, nu - 1)].abs() + a[(nu - 1, nu - 2)].abs();
            x = 0.75 * s;
            y = x;
            w = -0.4375 * s * s;
        }
        its += 1;
        // Look for two consecutive small subdiagonal elements.
        let mut m = nu - 2;
        let (mut p, mut q, mut r);
        loop {
            let z = a[(m, m)];
            let rr = x - z;
            let ss = y - z;
            p = (rr * ss - w) / a[(m + 1, m)] + a[(m, m + 1)];
            q = a[(m + 1, m + 1)] - z - rr - ss;
            r = a[(m + 2, m + 1)];
            let s = p.abs() + q.abs() + r.abs();
            p /= s;
            q /= s;
            r /= s;
            if m == l {
                break;
            }
            let u = a[(m, m - 1)].abs() * (q.abs() + r.abs());
            let v = p.abs() * (a[(m - 1, m - 1)].abs() + z.abs() + a[(m + 1, m + 1)].abs());
            if u + v == v {
                break;
            }
            m -= 1;
        }
        for i in m + 2..=nu {
            a[(i, i - 2)] = 0.0;
            if i != m + 2 {
                a[(i, i - 3)] = 0.0;
            }
        }
        // Double QR step on rows l..=nu and columns m..=nu.
        for k in m..nu {
            if k != m {
                p = a[(k, k - 1)];
                q = a[(k + 1, k - 1)];
                r = if k != nu - 1 { a[(k + 2, k - 1)] } else { 0.0 };
                x = p.abs() + q.abs() + r.abs();
                if x != 0.0 {
                    p /= x;
                    q /= x;
                    r /= x;
                }
            }
            let s = (p * p + q * q + r * r).sqrt().copysign(p);
            if s == 0.0 {
                continue;
            }
            if k == m {
                if l != m {
                    a[(k, k - 1)] = -a[(k, k - 1)];
                }
            } else {
                a[(k, k - 1)] = -s * x;
            }
            p += s;
            x = p / s;
            y = q / s;
            let z = r / s;
            q /= p;
            r /= p;
            for j in k..=nu {
                let mut pp = a[(k, j)] + q * a[(k + 1, j)];
                if k != nu - 1 {
                    pp += r * a[(k + 2, j)];
                    a[(k + 2, j)] -= pp * z;
                }
                a[(k + 1, j)] -= pp * y;
                a[(k, j)] -= pp * x;
            }
            let mmin = nu.min(k + 3);
            for i in l..=mmin {
                let mut pp = x * a[(i, k)] + y * a[(i, k + 1)];
                if k != nu - 1 {
                    pp += z * a[(i, k + 2)];
                    a[(i, k + 2)] -= pp * r;
                }
                a[(i, k + 1)] -= pp * q;
                a[(i, k)] -= pp;
            }
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    #[test]
    fn companion_matrix_has_the_polynomials_roots() {
        // (s + 1)(s + 2)(s^2 + 2 s + 5): roots -1, -2, -1 +- 2i.
        // s^4 + 5 s^3 + 13 s^2 + 19 s + 10.
        let c = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -10.0, -19.0, -13.0,
                -5.0,
            ],
        );
        let got = eigenvalues(&c).unwrap();
        let want = [
            Complex::new(-2.0, 0.0),
            Complex::new(-1.0, -2.0),
            Complex::new(-1.0, 0.0),
            Complex::new(-1.0, 2.0),
        ];
        assert_eq!(got.len(), 4);
        for w in &want {
            assert!(
                got.iter().any(|g| (g - w).norm() < 1e-12),
                "{w} not in {got:?}"
            );
        }
    }

    /// Trace and determinant are eigenvalue sums and products: a check that needs no reference
    /// eigensolver, on a matrix nalgebra's own Schur iteration never finishes.
    #[test]
    fn general_matrix_satisfies_trace_and_determinant() {
        let n = 6;
        let a = DMatrix::from_fn(n, n, |i, j| {
            ((i * 7 + j * 3) as f64).sin() + if i == j { 0.3 } else { 0.0 }
        });
        let eig = eigenvalues(&a).unwrap();
        assert_eq!(eig.len(), n);
        let sum: Complex<f64> = eig.iter().sum();
        let prod: Complex<f64> = eig.iter().product();
        assert!(
            (sum.re - a.trace()).abs() < 1e-12 && sum.im.abs() < 1e-12,
            "{sum}"
        );
        assert!(
            (prod.re - a.determinant()).abs() < 1e-11 && prod.im.abs() < 1e-11,
            "{prod}"
        );
        for l in &eig {
            let shifted = &a - DMatrix::identity(n, n) * l.re;
            if l.im == 0.0 {
                assert!(shifted.determinant().abs() < 1e-10, "{l}");
            }
        }
    }

    #[test]
    fn rotation_and_degenerate_inputs() {
        let rot = DMatrix::from_row_slice(2, 2, &[0.0, 3.0, -3.0, 0.0]);
        let got = sorted(eigenvalues(&rot).unwrap());
        assert!(
            (got[0] - Complex::new(0.0, -3.0)).norm() < 1e-15
                && (got[1] - Complex::new(0.0, 3.0)).norm() < 1e-15
        );
        assert_eq!(
            eigenvalues(&DMatrix::from_element(1, 1, 4.0)).unwrap(),
            vec![Complex::new(4.0, 0.0)]
        );
        assert!(eigenvalues(&DMatrix::from_element(1, 1, f64::NAN)).is_none());
        assert!(eigenvalues(&DMatrix::zeros(2, 3)).is_none());
        assert_eq!(
            eigenvalues(&DMatrix::zeros(3, 3)).unwrap(),
            vec![Complex::new(0.0, 0.0); 3]
        );
    }
}
