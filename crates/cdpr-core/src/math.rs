//! Small numeric helpers shared by the modules: libm wrappers (so `no_std` works), small dense algebra and
//! the facet normals of a set of columns.

#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > y)` is also true for NaN: that is how these checks refuse NaN, and why they are written so"
)]

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::Real;

// With std the platform's libm (vectorised, hardware sqrt) is used; without it the `libm` crate, except
// in f32 on AVR: there libm's Rust `sinf` takes 36 000 cycles (it works in f64) and `sqrtf` 7 000, where
// avr-libc's assembly routines take a few hundred. The Mega board links avr-libc's libm.a with these
// functions renamed `cdpr_avr_*` (firmware/boards/arduino-mega/build.rs), so that no f64 call can bind to
// avr-libc's single-precision `sin`.
#[cfg(all(feature = "f32", target_arch = "avr"))]
mod avr_libm {
    unsafe extern "C" {
        #[link_name = "cdpr_avr_sqrt"]
        pub fn sqrt(x: f32) -> f32;
        #[link_name = "cdpr_avr_sin"]
        pub fn sin(x: f32) -> f32;
        #[link_name = "cdpr_avr_cos"]
        pub fn cos(x: f32) -> f32;
        #[link_name = "cdpr_avr_atan"]
        pub fn atan(x: f32) -> f32;
        #[link_name = "cdpr_avr_atan2"]
        pub fn atan2(y: f32, x: f32) -> f32;
        #[link_name = "cdpr_avr_round"]
        pub fn round(x: f32) -> f32;
        #[link_name = "cdpr_avr_ceil"]
        pub fn ceil(x: f32) -> f32;
        #[link_name = "cdpr_avr_cbrt"]
        pub fn cbrt(x: f32) -> f32;
        #[link_name = "cdpr_avr_acos"]
        pub fn acos(x: f32) -> f32;
    }
}

macro_rules! float_fns {
    ($($name:ident($($arg:ident),*)),* $(,)?) => {$(
        #[inline]
        pub fn $name($($arg: Real),*) -> Real {
            #[cfg(feature = "std")]
            { float_fns!(@std $name $($arg),*) }
            #[cfg(all(not(feature = "std"), not(all(feature = "f32", target_arch = "avr"))))]
            { libm::Libm::<Real>::$name($($arg),*) }
            // SAFETY: avr-libc's functions take and return a float and touch nothing else.
            #[cfg(all(not(feature = "std"), feature = "f32", target_arch = "avr"))]
            { unsafe { avr_libm::$name($($arg),*) } }
        }
    )*};
    (@std sqrt $x:ident) => { $x.sqrt() };
    (@std sin $x:ident) => { $x.sin() };
    (@std cos $x:ident) => { $x.cos() };
    (@std atan $x:ident) => { $x.atan() };
    (@std atan2 $y:ident, $x:ident) => { $y.atan2($x) };
    (@std round $x:ident) => { $x.round() };
    (@std ceil $x:ident) => { $x.ceil() };
    (@std cbrt $x:ident) => { $x.cbrt() };
}

float_fns!(sqrt(x), sin(x), cos(x), atan(x), atan2(y, x), round(x), ceil(x), cbrt(x));

/// `x` clamped to `[lo, hi]` without the float `clamp`'s panic: with crossed bounds (lo > hi) it gives `hi`,
/// and a NaN bound is ignored. For bounds computed from inputs, where a panic would be a crash.
#[inline]
pub fn clamp_to(x: Real, lo: Real, hi: Real) -> Real {
    x.max(lo).min(hi)
}

/// `x^n` by repeated multiplication (n is a matrix size here, so small).
#[inline]
pub fn powi(x: Real, n: usize) -> Real {
    (0..n).fold(1.0, |p, _| p * x)
}

#[inline]
pub fn acos(x: Real) -> Real {
    let x = x.clamp(-1.0, 1.0);
    #[cfg(feature = "std")]
    {
        x.acos()
    }
    #[cfg(all(not(feature = "std"), not(all(feature = "f32", target_arch = "avr"))))]
    {
        libm::Libm::<Real>::acos(x)
    }
    // SAFETY: as in `float_fns`.
    #[cfg(all(not(feature = "std"), feature = "f32", target_arch = "avr"))]
    {
        unsafe { avr_libm::acos(x) }
    }
}

/// The cross-product matrix: `skew(a) * b == a x b`.
#[inline]
pub fn skew(a: &Vector3<Real>) -> Matrix3<Real> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// True when every entry is finite.
#[inline]
pub fn all_finite<const R: usize, const C: usize>(m: &SMatrix<Real, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// A symmetric matrix from its entries `entry(r, c)`, evaluated on the upper triangle only and
/// mirrored: for products such as `A A^T`, where the plain product computes every entry below the
/// diagonal a second time.
#[inline]
pub fn symmetric<const R: usize>(entry: impl Fn(usize, usize) -> Real) -> SMatrix<Real, R, R> {
    let mut s = SMatrix::<Real, R, R>::zeros();
    for r in 0..R {
        for c in r..R {
            let v = entry(r, c);
            s[(r, c)] = v;
            s[(c, r)] = v;
        }
    }
    s
}

/// `A A^T`, as the symmetric matrix it is ([`symmetric`]: a third fewer flops than the plain product;
/// the tension distribution and forward kinematics form one each cycle).
#[inline]
pub fn gram<const R: usize, const C: usize>(a: &SMatrix<Real, R, C>) -> SMatrix<Real, R, R> {
    symmetric(|r, c| a.row(r).dot(&a.row(c)))
}

/// Euclidean norm, through [`sqrt`]: nalgebra's `norm` calls the `libm` crate's `sqrtf` without std,
/// which on the AVR takes 7 000 cycles and 64-bit multiplies where avr-libc's takes ~500.
#[inline]
pub fn norm<const R: usize, const C: usize>(m: &SMatrix<Real, R, C>) -> Real {
    sqrt(m.norm_squared())
}

/// Infinity norm of a vector.
#[inline]
pub fn norm_inf<const R: usize>(v: &SVector<Real, R>) -> Real {
    v.iter().fold(0.0, |acc, x| acc.max(x.abs()))
}

/// The factorisation S = L D L^T (L unit lower triangular) of a small symmetric positive definite
/// matrix, written out for fixed sizes: without square roots, and several times cheaper than nalgebra's
/// generic Cholesky at n = 3; it runs in every tension distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpdFactor<const N: usize> {
    l: SMatrix<Real, N, N>,
    inv_d: SVector<Real, N>,
}

impl<const N: usize> SpdFactor<N> {
    /// Solves `S x = b` by forward substitution, scaling and back substitution.
    #[inline]
    pub fn solve(&self, b: &SVector<Real, N>) -> SVector<Real, N> {
        let mut y = *b;
        for i in 0..N {
            let mut v = y[i];
            for k in 0..i {
                v -= self.l[(i, k)] * y[k];
            }
            y[i] = v;
        }
        for i in 0..N {
            y[i] *= self.inv_d[i];
        }
        for i in (0..N).rev() {
            let mut v = y[i];
            for k in i + 1..N {
                v -= self.l[(k, i)] * y[k];
            }
            y[i] = v;
        }
        y
    }
}

/// L D L^T factor of a symmetric positive definite matrix, `None` if it is not (numerically) positive
/// definite. Used for `A A^T`, whose failure means the structure matrix lost rank.
#[inline]
pub fn spd_factor<const N: usize>(s: &SMatrix<Real, N, N>) -> Option<SpdFactor<N>> {
    // A relative pivot floor keeps near-singular matrices from passing as positive definite.
    let scale = s.diagonal().iter().fold(0.0 as Real, |a, d| a.max(d.abs()));
    if !(scale > 0.0) || !scale.is_finite() {
        return None;
    }
    let mut l = SMatrix::<Real, N, N>::identity();
    let mut d = SVector::<Real, N>::zeros();
    let mut inv_d = SVector::<Real, N>::zeros();
    for j in 0..N {
        let mut dj = s[(j, j)];
        for k in 0..j {
            dj -= l[(j, k)] * l[(j, k)] * d[k];
        }
        if !(dj > 1e-12 * scale) {
            return None;
        }
        d[j] = dj;
        inv_d[j] = 1.0 / dj;
        for i in j + 1..N {
            let mut v = s[(i, j)];
            for k in 0..j {
                v -= l[(i, k)] * l[(j, k)] * d[k];
            }
            l[(i, j)] = v * inv_d[j];
        }
    }
    Some(SpdFactor { l, inv_d })
}

/// Solves `S x = b` for symmetric positive definite `S`; `None` if `S` is not positive definite.
#[inline]
pub fn spd_solve<const N: usize>(s: &SMatrix<Real, N, N>, b: &SVector<Real, N>) -> Option<SVector<Real, N>> {
    Some(spd_factor(s)?.solve(b))
}

/// Determinant of a small square matrix: closed forms for n <= 3, else LU with partial pivoting.
/// (nalgebra's own needs trait bounds that generic const sizes cannot state.)
pub fn det<const N: usize>(m: &SMatrix<Real, N, N>) -> Real {
    match N {
        0 => 1.0,
        1 => m[(0, 0)],
        2 => m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)],
        3 => {
            m[(0, 0)] * (m[(1, 1)] * m[(2, 2)] - m[(1, 2)] * m[(2, 1)])
                - m[(0, 1)] * (m[(1, 0)] * m[(2, 2)] - m[(1, 2)] * m[(2, 0)])
                + m[(0, 2)] * (m[(1, 0)] * m[(2, 1)] - m[(1, 1)] * m[(2, 0)])
        }
        _ => {
            let mut a = *m;
            let mut d = 1.0;
            for c in 0..N {
                let p = (c..N).max_by(|&i, &j| a[(i, c)].abs().total_cmp(&a[(j, c)].abs())).unwrap_or(c);
                if a[(p, c)] == 0.0 {
                    return 0.0;
                }
                if p != c {
                    a.swap_rows(p, c);
                    d = -d;
                }
                d *= a[(c, c)];
                for r in c + 1..N {
                    let factor = a[(r, c)] / a[(c, c)];
                    for k in c..N {
                        a[(r, k)] -= factor * a[(c, k)];
                    }
                }
            }
            d
        }
    }
}

/// Solves `m x = b` by Gaussian elimination with partial pivoting. `None` when a pivot falls below
/// `1e-13` times the largest entry of `m`, i.e. the matrix is singular to working precision.
pub fn solve<const N: usize>(m: &SMatrix<Real, N, N>, b: &SVector<Real, N>) -> Option<SVector<Real, N>> {
    let mut a = *m;
    let mut x = *b;
    let scale = m.iter().fold(0.0 as Real, |s, v| s.max(v.abs()));
    if !(scale > 0.0) || !scale.is_finite() || !x.iter().all(|v| v.is_finite()) {
        return None;
    }
    for c in 0..N {
        let p = (c..N).max_by(|&i, &j| a[(i, c)].abs().total_cmp(&a[(j, c)].abs())).unwrap_or(c);
        if !(a[(p, c)].abs() > 1e-13 * scale) {
            return None;
        }
        if p != c {
            a.swap_rows(p, c);
            x.swap_rows(p, c);
        }
        for r in c + 1..N {
            let factor = a[(r, c)] / a[(c, c)];
            for k in c..N {
                a[(r, k)] -= factor * a[(c, k)];
            }
            x[r] -= factor * x[c];
        }
    }
    for c in (0..N).rev() {
        let mut s = x[c];
        for k in c + 1..N {
            s -= a[(c, k)] * x[k];
        }
        x[c] = s / a[(c, c)];
    }
    Some(x)
}

/// Calls `f` with the unit normal of every hyperplane spanned by n - 1 linearly independent columns.
pub fn for_each_facet_normal<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    mut f: impl FnMut(&SVector<Real, N>),
) {
    // n - 1 columns span a hyperplane only if there are that many (and n >= 1); otherwise there is none.
    if N == 0 || M < N - 1 {
        return;
    }
    let k = N - 1;
    let scale = a.iter().fold(0.0 as Real, |m, x| m.max(x.abs()));
    let mut idx = [0usize; N];
    for (i, v) in idx.iter_mut().enumerate().take(k) {
        *v = i;
    }
    loop {
        let n = generalised_cross(a, &idx[..k]);
        let len = norm(&n);
        // Columns that are (nearly) dependent span no hyperplane; their "normal" is noise.
        if len > 1e-10 * powi(scale, k).max(1e-300) {
            f(&(n / len));
        }
        // Next combination of k indices out of M, in lexicographic order.
        let mut i = k;
        loop {
            if i == 0 {
                return;
            }
            i -= 1;
            if idx[i] < M - k + i {
                idx[i] += 1;
                for j in i + 1..k {
                    idx[j] = idx[j - 1] + 1;
                }
                break;
            }
            if i == 0 {
                return;
            }
        }
    }
}

/// The vector orthogonal to the given n - 1 columns: entry i is det([columns, e_i]).
fn generalised_cross<const N: usize, const M: usize>(a: &SMatrix<Real, N, M>, cols: &[usize]) -> SVector<Real, N> {
    if N == 2 {
        let v = a.column(cols[0]);
        return SVector::from_fn(|i, _| if i == 0 { -v[1] } else { v[0] });
    }
    if N == 3 {
        let (u, v) = (a.column(cols[0]), a.column(cols[1]));
        let c = Vector3::new(u[0], u[1], u[2]).cross(&Vector3::new(v[0], v[1], v[2]));
        return SVector::from_fn(|i, _| c[i]);
    }
    let mut m = SMatrix::<Real, N, N>::zeros();
    for (j, &c) in cols.iter().enumerate() {
        m.set_column(j, &a.column(c));
    }
    SVector::from_fn(|i, _| {
        let mut mi = m;
        mi[(i, N - 1)] = 1.0;
        det(&mi)
    })
}
