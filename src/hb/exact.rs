//! Exact Fourier coefficients of a piecewise-linear law of a trigonometric polynomial: the
//! harmonic-balance force of a dead zone without aliasing, and a residual that is
//! continuously differentiable in the coefficients.
//!
//! For p(theta) = sum_{m=-H..H} c_m exp(i m theta) (c_0 = X_0, c_m = X_m / 2,
//! c_-m = conj(X_m) / 2 in the convention of [`super::fourier`]) and a law that is linear on
//! each region between breakpoints, g(p) = a_r + s_r p on region r, the two-sided
//! coefficients are sums over the intervals I between the crossings of the breakpoints:
//!
//! ```text
//!   G_n     = (1/2pi) int g(p(theta)) e^{-i n theta} = sum_I ( a_r E_I(n) + s_r sum_m c_m E_I(n - m) )
//!   Gamma_n = (1/2pi) int g'(p(theta)) e^{-i n theta} = sum_I s_r E_I(n)
//!   E_I(j)  = (1/2pi) int_I e^{-i j theta} = (e^{-i j a} - e^{-i j b}) / (2 pi i j),   (b - a) / 2 pi for j = 0
//! ```
//!
//! Because g is continuous, d G_n / d X is the integral of g'(p) dp/dX (no boundary terms),
//! i.e. the same Toeplitz-plus-Hankel structure in Gamma as the sampled (AFT) evaluation of
//! residual.rs, with exact instead of sampled coefficients. The sampled evaluation makes the
//! residual only piecewise smooth: its Jacobian jumps whenever a time sample crosses a
//! breakpoint, so a solution curve traced in speed has kinks (spurious small folds near a
//! real one); here the Jacobian is continuous, the curves smooth, and the harmonic balance
//! free of aliasing.
//!
//! Crossings: sign changes of p - p_b between the N uniform samples already synthesised (N
//! >= 16 (H+1) by default), each refined by safeguarded Newton on the polynomial to round-off.
//! Two crossings closer than one sample interval (a grazing excursion) are not seen; their
//! contribution is of the order of the cube of the excursion's duration.

use num_complex::Complex64;

use crate::mesh::law::Pieces;

/// Scratch space of [`harmonics`] (reused, allocation-free once sized).
#[derive(Debug, Default, Clone)]
pub struct ExactScratch {
    crossings: Vec<f64>,
    c: Vec<Complex64>,
    ea: Vec<Complex64>,
    eb: Vec<Complex64>,
    table: Vec<Complex64>,
    /// Two-sided dp/dtheta coefficients i m c_m (gap damping).
    dc: Vec<Complex64>,
    /// sum over the intervals of slope x E_I(j), j = -H..2H (index j + H).
    slope_table: Vec<Complex64>,
}

/// p(theta) and dp/dtheta of the two-sided coefficients c (index m + H).
fn evaluate(c: &[Complex64], h: usize, theta: f64) -> (f64, f64) {
    let z = Complex64::from_polar(1.0, theta);
    let mut zk = Complex64::new(1.0, 0.0);
    let mut p = c[h].re;
    let mut dp = 0.0;
    for k in 1..=h {
        zk *= z;
        // c_k z^k + c_-k z^-k = 2 Re(c_k z^k) for a real signal.
        let t = c[h + k] * zk;
        p += 2.0 * t.re;
        dp += -2.0 * k as f64 * t.im;
    }
    (p, dp)
}

/// Root of p(theta) - level in [a, b] (a sign change: `fa`, `fb` the values at the ends), by
/// Newton from the chord's root, safeguarded by bisection. It stops when a Newton step
/// moves by round-off or the bracket has shrunk to round-off. (A zero Newton step at a
/// bracket end used to fall through to bisection, which then halved the sample interval
/// to round-off: about 35 evaluations instead of 3 for such a root.)
fn refine(c: &[Complex64], h: usize, level: f64, a: f64, b: f64, fa: f64, fb: f64) -> f64 {
    refine_counted(c, h, level, a, b, fa, fb).0
}

/// [`refine`] and the number of evaluations of the series it made.
fn refine_counted(
    c: &[Complex64],
    h: usize,
    level: f64,
    a: f64,
    b: f64,
    fa: f64,
    fb: f64,
) -> (f64, usize) {
    let (mut lo, mut hi, mut flo) = (a, b, fa);
    let mut evaluations = 0;
    // The samples are 1 / (16 H) of a period apart, so p is nearly linear between them.
    let chord = a + (b - a) * (fa / (fa - fb));
    let mut x = if chord > a && chord < b {
        chord
    } else {
        0.5 * (a + b)
    };
    for _ in 0..60 {
        let (f, df) = evaluate(c, h, x);
        evaluations += 1;
        let f = f - level;
        if f == 0.0 {
            return (x, evaluations);
        }
        if (f < 0.0) == (flo < 0.0) {
            lo = x;
            flo = f;
        } else {
            hi = x;
        }
        let round_off = 4.0 * f64::EPSILON * (1.0 + x.abs());
        if df != 0.0 {
            let newton = x - f / df;
            // Converged: a step of round-off (which may fall on a bracket end: x itself
            // just became one) is taken and the root is found.
            if (newton - x).abs() <= round_off {
                x = newton;
                break;
            }
            if newton > lo && newton < hi {
                x = newton;
                continue;
            }
        }
        x = 0.5 * (lo + hi);
        if hi - lo <= round_off {
            break;
        }
    }
    (x.clamp(a, b), evaluations)
}

/// Phases (rad, ascending within [0, 2 pi)) where the series with two-sided coefficients `c`
/// (index m + H) crosses `level`, from the sign changes of its N uniform `samples`, each
/// refined to round-off; appended to `out`.
pub fn crossings(c: &[Complex64], samples: &[f64], level: f64, out: &mut Vec<f64>) {
    /// Samples per block of the pre-test.
    const BLOCK: usize = 16;
    let h = (c.len() - 1) / 2;
    let n = samples.len();
    let step = 2.0 * std::f64::consts::PI / n as f64;
    let mut start = 0;
    while start < n {
        let end = (start + BLOCK).min(n);
        // A block whose pairs (s, s + 1) have neither a zero nor a sign change is passed over
        // after one branch-free test of the same conditions on the same differences (it
        // vectorises); the rest, and the last block with its cyclic pair, are scanned as
        // before, in order. The scan was two thirds of the crossings' time (issue 14).
        let flagged = end == n
            || samples[start..end]
                .iter()
                .zip(&samples[start + 1..=end])
                .fold(0u32, |count, (&a, &b)| {
                    let (fa, fb) = (a - level, b - level);
                    count + u32::from((fa == 0.0) | (fa * fb < 0.0))
                })
                > 0;
        if flagged {
            for s in start..end {
                let fa = samples[s] - level;
                // The next sample, cyclically (no integer division in this hot loop).
                let fb = samples[if s + 1 == n { 0 } else { s + 1 }] - level;
                if fa == 0.0 {
                    out.push(s as f64 * step);
                } else if fa * fb < 0.0 {
                    out.push(refine(
                        c,
                        h,
                        level,
                        s as f64 * step,
                        (s + 1) as f64 * step,
                        fa,
                        fb,
                    ));
                }
            }
        }
        start = end;
    }
}

/// Two-sided coefficients c_m (index m + H) of the real series `coeffs` (fourier layout).
pub fn two_sided(coeffs: &[f64], out: &mut Vec<Complex64>) {
    let h = (coeffs.len() - 1) / 2;
    out.clear();
    out.resize(2 * h + 1, Complex64::new(0.0, 0.0));
    out[h] = Complex64::new(coeffs[0], 0.0);
    for k in 1..=h {
        let x = Complex64::new(coeffs[2 * k - 1], coeffs[2 * k]) * 0.5;
        out[h + k] = x;
        out[h - k] = x.conj();
    }
}

/// p(theta) of the series with two-sided coefficients `c`.
pub fn value(c: &[Complex64], theta: f64) -> f64 {
    evaluate(c, (c.len() - 1) / 2, theta).0
}

/// e^{-i j theta} for j = -H..2H into `out` (index j + H).
fn exponentials(theta: f64, h: usize, out: &mut Vec<Complex64>) {
    out.clear();
    out.resize(3 * h + 1, Complex64::new(0.0, 0.0));
    let z = Complex64::from_polar(1.0, -theta);
    out[h] = Complex64::new(1.0, 0.0);
    for j in 1..=2 * h {
        out[h + j] = out[h + j - 1] * z;
    }
    for j in 1..=h {
        out[h - j] = out[h + j].conj();
    }
}

/// Exact two-sided coefficients G_n (n = 0..H, into `g_two`) and, if `gamma` is given,
/// Gamma_n (n = 0..2H) of the law `pieces` of the series with real coefficients `coeffs`
/// (2H+1, fourier layout), whose N uniform samples are `samples`.
pub fn harmonics(
    coeffs: &[f64],
    samples: &[f64],
    pieces: &Pieces,
    g_two: &mut [Complex64],
    mut gamma: Option<&mut [Complex64]>,
    scratch: &mut ExactScratch,
) {
    let h = (coeffs.len() - 1) / 2;
    let zero = Complex64::new(0.0, 0.0);
    g_two.iter_mut().for_each(|z| *z = zero);
    if let Some(g) = gamma.as_deref_mut() {
        g.iter_mut().for_each(|z| *z = zero);
    }
    two_sided(coeffs, &mut scratch.c);
    let c = &scratch.c;
    // Crossings of every breakpoint, from the sign changes of the samples (cyclic).
    let two_pi = 2.0 * std::f64::consts::PI;
    let cr = &mut scratch.crossings;
    cr.clear();
    cr.push(0.0);
    for &level in pieces.breaks() {
        crossings(c, samples, level, cr);
    }
    cr.push(two_pi);
    cr.sort_by(f64::total_cmp);
    scratch.slope_table.clear();
    scratch.slope_table.resize(3 * h + 1, zero);
    let mut start_at = f64::NAN;
    for w in 1..cr.len() {
        let (a, b) = (cr[w - 1], cr[w]);
        if b <= a {
            continue;
        }
        let r = pieces.region(evaluate(c, h, 0.5 * (a + b)).0);
        let (offset, slope) = pieces.line(r);
        if offset == 0.0 && slope == 0.0 {
            continue;
        }
        // e^{-ij theta} at a is the previous interval's end, when that was computed.
        if start_at == a {
            std::mem::swap(&mut scratch.ea, &mut scratch.eb);
        } else {
            exponentials(a, h, &mut scratch.ea);
        }
        exponentials(b, h, &mut scratch.eb);
        start_at = b;
        // E_I(j) for j = -H..2H (index j + H), once per interval.
        interval_table(a, b, h, &scratch.ea, &scratch.eb, &mut scratch.table);
        let table = &scratch.table;
        for (g, e) in g_two.iter_mut().zip(&table[h..]) {
            *g += e * offset;
        }
        // The slopes' part is one convolution with the slope-weighted sum of the tables
        // (below), instead of one per interval.
        if slope != 0.0 {
            for (w, e) in scratch.slope_table.iter_mut().zip(table) {
                *w += e * slope;
            }
        }
    }
    // S(j) = sum_I s_r E_I(j): G_n += sum_m c_m S(n - m), with S(n - m) for m = -H..H at
    // index n + H - m = n + 2H - (m + H); Gamma_n = S(n).
    let weighted = &scratch.slope_table;
    for (nn, g) in g_two.iter_mut().enumerate() {
        let mut v = zero;
        for (m, cm) in c.iter().enumerate() {
            v += cm * weighted[nn + 2 * h - m];
        }
        *g += v;
    }
    if let Some(gam) = gamma {
        for (g, w) in gam.iter_mut().zip(&weighted[h..]) {
            *g = *w;
        }
    }
}

/// Adds the exact harmonics of the damper force switched off inside the backlash,
/// D(theta) = -c_w chi(theta) dp/dtheta with chi = 1 where |p| < `half_backlash` and
/// c_w = c w (N s/m times the fundamental, rad/s), to `g_two` (two-sided, n = 0..H), and, if
/// `block` is given, writes its real Jacobian d(G one-sided)/d(coeffs) (nh x nh, row-major,
/// rows and columns in the fourier layout) into it. Call right after [`harmonics`] for the
/// same coefficients and a dead zone of this half backlash: its crossings (of +-b) are reused.
///
/// ```text
///   D_n = -c_w sum_I sum_m (i m c_m) E_I(n - m)
///   dD_n/dx = -c_w sum_I sum_m (i m dc_m/dx) E_I(n - m)                      (interior)
///           + (c_w / 2pi) sum_I ( e^{-i n b_I} phi_x(b_I) - e^{-i n a_I} phi_x(a_I) )   (ends)
/// ```
///
/// phi_x = dp/dx (1, cos l theta, -sin l theta). The end terms come from the crossings moving
/// with x: the integrand jumps there by c_w dp/dtheta, and d theta_c / dx = -phi_x / p_theta,
/// so p_theta cancels. (The artificial ends at 0 and 2 pi cancel in pairs.)
pub fn add_gap_damping(
    coeffs: &[f64],
    half_backlash: f64,
    c_w: f64,
    g_two: &mut [Complex64],
    mut block: Option<&mut [f64]>,
    scratch: &mut ExactScratch,
) {
    let nh = coeffs.len();
    let h = (nh - 1) / 2;
    if let Some(b) = block.as_deref_mut() {
        b.iter_mut().for_each(|v| *v = 0.0);
    }
    let inv_two_pi = 0.5 / std::f64::consts::PI;
    let i = Complex64::new(0.0, 1.0);
    // Two-sided dp/dtheta coefficients i m c_m.
    scratch.dc.clear();
    for idx in 0..=2 * h {
        let m = idx as f64 - h as f64;
        scratch.dc.push(scratch.c[idx] * i * m);
    }
    let ExactScratch {
        crossings,
        c,
        ea,
        eb,
        table,
        dc,
        ..
    } = scratch;
    let ends = c_w * inv_two_pi;
    for w in 1..crossings.len() {
        let (a, b) = (crossings[w - 1], crossings[w]);
        if b <= a || evaluate(c, h, 0.5 * (a + b)).0.abs() >= half_backlash {
            continue;
        }
        exponentials(a, h, ea);
        exponentials(b, h, eb);
        interval_table(a, b, h, ea, eb, table);
        // E(j) at index j + H.
        let e = |j: isize| table[(j + h as isize) as usize];
        for (nn, g) in g_two.iter_mut().enumerate() {
            let mut sum = Complex64::new(0.0, 0.0);
            for (m, dcm) in dc.iter().enumerate() {
                sum += dcm * e(nn as isize - (m as isize - h as isize));
            }
            *g -= sum * c_w;
        }
        let Some(blk) = block.as_deref_mut() else {
            continue;
        };
        // Adds d(two-sided D_n)/d(coefficient col) into the one-sided rows of harmonic n.
        let mut add = |nn: usize, col: usize, d: Complex64| {
            if nn == 0 {
                blk[col] += d.re;
            } else {
                blk[(2 * nn - 1) * nh + col] += 2.0 * d.re;
                blk[2 * nn * nh + col] += 2.0 * d.im;
            }
        };
        for nn in 0..=h {
            // e^{-i n theta} at the ends: ea/eb hold e^{-i j theta} at index j + H.
            let (ean, ebn) = (ea[nn + h], eb[nn + h]);
            // Column 0 (a0): only the ends.
            add(nn, 0, (ebn - ean) * ends);
            for l in 1..=h {
                let lf = l as f64;
                let (el_minus, el_plus) =
                    (e(nn as isize - l as isize), e(nn as isize + l as isize));
                let (ca, sa) = ((lf * a).cos(), (lf * a).sin());
                let (cb, sb) = ((lf * b).cos(), (lf * b).sin());
                let interior_a = -(i * (0.5 * lf) * (el_minus - el_plus)) * c_w;
                let interior_b = (el_minus + el_plus) * (0.5 * lf * c_w);
                add(nn, 2 * l - 1, interior_a + (ebn * cb - ean * ca) * ends);
                add(nn, 2 * l, interior_b + (ean * sa - ebn * sb) * ends);
            }
        }
    }
}

/// E_I(j) = (1/2pi) int_a^b e^{-i j theta} for j = -H..2H (index j + H) from the end
/// exponentials `ea`, `eb` (see [`exponentials`]) into `out`.
fn interval_table(
    a: f64,
    b: f64,
    h: usize,
    ea: &[Complex64],
    eb: &[Complex64],
    out: &mut Vec<Complex64>,
) {
    let two_pi = 2.0 * std::f64::consts::PI;
    out.clear();
    for idx in 0..=3 * h {
        let j = idx as f64 - h as f64;
        out.push(if idx == h {
            Complex64::new((b - a) / two_pi, 0.0)
        } else {
            // (e^{-ija} - e^{-ijb}) / (2 pi i j) = -i (e^{-ija} - e^{-ijb}) / (2 pi j)
            let d = ea[idx] - eb[idx];
            Complex64::new(d.im, -d.re) / (two_pi * j)
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hb::fourier::FourierWorkspace;

    /// Every crossing of a 20-harmonic series, at many levels, is found to round-off in a
    /// few evaluations: Newton from the chord converges quadratically and stops at its
    /// round-off step. (A zero Newton step that fell on a bracket end used to fall through to
    /// bisection of the whole sample interval: 30-40 evaluations for such a root.)
    #[test]
    fn crossings_are_refined_to_round_off_in_a_few_evaluations() {
        let h = 20;
        let mut c = vec![Complex64::new(0.0, 0.0); 2 * h + 1];
        c[h] = Complex64::new(1e-6, 0.0);
        for k in 1..=h {
            let kf = k as f64;
            let x = Complex64::new((1.3 * kf).sin(), (0.7 * kf).cos()) * (1e-5 / (kf * kf));
            c[h + k] = x;
            c[h - k] = x.conj();
        }
        let n = 16 * (h + 1);
        let step = 2.0 * std::f64::consts::PI / n as f64;
        let samples: Vec<f64> = (0..n).map(|s| value(&c, s as f64 * step)).collect();
        let (lowest, highest) = samples
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, u), &v| {
                (l.min(v), u.max(v))
            });
        let (mut roots, mut most) = (0, 0);
        for i in 1..40 {
            let level = lowest + (highest - lowest) * i as f64 / 40.0;
            for s in 0..n {
                let (fa, fb) = (samples[s] - level, samples[(s + 1) % n] - level);
                if fa * fb >= 0.0 {
                    continue;
                }
                let (a, b) = (s as f64 * step, (s + 1) as f64 * step);
                let (x, evaluations) = refine_counted(&c, h, level, a, b, fa, fb);
                // The root to round-off: |p(x) - level| within a few ulps of the series'
                // terms times the slope's share of an ulp of x.
                let (p, dp) = evaluate(&c, h, x);
                assert!(
                    (p - level).abs() <= 1e-19 + 8.0 * f64::EPSILON * x.abs() * dp.abs(),
                    "level {level}: p(x) - level = {}",
                    p - level
                );
                assert!(x >= a && x <= b);
                roots += 1;
                most = most.max(evaluations);
            }
        }
        assert!(roots > 60, "{roots} crossings");
        assert!(most <= 6, "{most} evaluations for one crossing");
    }

    fn dead_zone(k: f64, b: f64) -> Pieces {
        Pieces::new(&[-b, b], &[k * b, 0.0, -k * b], &[0.0, -k, 0.0])
    }

    /// The damper switched off in the gap: exact harmonics of -c_w chi(|p| < b) dp/dtheta
    /// against a brute-force sampled transform.
    #[test]
    fn gap_damping_matches_a_fine_sampled_transform() {
        let h = 5;
        let coeffs = [
            0.3, 0.5, -0.2, 0.1, 0.15, -0.05, 0.02, 0.03, 0.01, -0.02, 0.005,
        ];
        let (b, c_w) = (0.4, 2.5);
        let pieces = dead_zone(3.0, b);
        let coarse = 64;
        let mut ws = FourierWorkspace::new(h, coarse);
        let mut p = vec![0.0; coarse];
        ws.synthesize(&coeffs, &mut p);
        let zero = Complex64::new(0.0, 0.0);
        let mut g = vec![zero; h + 1];
        let mut scratch = ExactScratch::default();
        harmonics(&coeffs, &p, &pieces, &mut g, None, &mut scratch);
        let mut d = vec![zero; h + 1];
        add_gap_damping(&coeffs, b, c_w, &mut d, None, &mut scratch);
        let fine = 1 << 20;
        let mut wf = FourierWorkspace::new(h, fine);
        let (mut pf, mut vf) = (vec![0.0; fine], vec![0.0; fine]);
        wf.synthesize(&coeffs, &mut pf);
        let mut dcoeffs = vec![0.0; coeffs.len()];
        crate::hb::fourier::derivative(&coeffs, 1.0, &mut dcoeffs);
        wf.synthesize(&dcoeffs, &mut vf);
        for nn in 0..=h {
            let mut ds = zero;
            for s in 0..fine {
                if pf[s].abs() < b {
                    let e = Complex64::from_polar(
                        1.0,
                        -(nn as f64) * 2.0 * std::f64::consts::PI * s as f64 / fine as f64,
                    );
                    ds -= e * (c_w * vf[s]);
                }
            }
            ds /= fine as f64;
            assert!((ds - d[nn]).norm() < 1e-5, "D_{nn}: {} vs {}", d[nn], ds);
        }
        assert!(
            d.iter().any(|z| z.norm() > 1e-2),
            "the gap is crossed: {d:?}"
        );
    }

    /// The exact coefficients against a brute-force sampled transform with very many samples.
    #[test]
    fn exact_coefficients_match_a_fine_sampled_transform() {
        let h = 5;
        let coeffs = [
            0.3, 0.5, -0.2, 0.1, 0.15, -0.05, 0.02, 0.03, 0.01, -0.02, 0.005,
        ];
        let pieces = dead_zone(3.0, 0.4);
        let coarse = 64;
        let mut ws = FourierWorkspace::new(h, coarse);
        let mut p = vec![0.0; coarse];
        ws.synthesize(&coeffs, &mut p);
        let mut g = vec![Complex64::new(0.0, 0.0); h + 1];
        let mut gam = vec![Complex64::new(0.0, 0.0); 2 * h + 1];
        harmonics(
            &coeffs,
            &p,
            &pieces,
            &mut g,
            Some(&mut gam),
            &mut ExactScratch::default(),
        );
        let fine = 1 << 20;
        let mut wf = FourierWorkspace::new(h, fine);
        let mut pf = vec![0.0; fine];
        wf.synthesize(&coeffs, &mut pf);
        let law = |x: f64| {
            let (a, s) = pieces.line(pieces.region(x));
            (a + s * x, s)
        };
        for nn in 0..=2 * h {
            let (mut gs, mut ds) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
            for (s, &x) in pf.iter().enumerate() {
                let e = Complex64::from_polar(
                    1.0,
                    -(nn as f64) * 2.0 * std::f64::consts::PI * s as f64 / fine as f64,
                );
                let (v, d) = law(x);
                gs += e * v;
                ds += e * d;
            }
            gs /= fine as f64;
            ds /= fine as f64;
            // The sampled sum converges like 1/N (jumps of g'): 2^20 samples give ~1e-6.
            if nn <= h {
                assert!((gs - g[nn]).norm() < 1e-6, "G_{nn}: {} vs {}", g[nn], gs);
            }
            assert!(
                (ds - gam[nn]).norm() < 3e-5,
                "Gamma_{nn}: {} vs {}",
                gam[nn],
                ds
            );
        }
    }
}
