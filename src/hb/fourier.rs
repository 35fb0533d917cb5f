//! Truncated Fourier series of a real periodic signal and its time samples.
//!
//! Convention (fixed for the whole crate): for a real signal at fundamental w,
//!
//! ```text
//! x(t) = X_0 + sum_{k=1..H} Re( X_k exp(i k w t) ),   X_0 real,
//! ```
//!
//! stored as the real coefficient vector [X_0, Re X_1, Im X_1, ..., Re X_H, Im X_H]
//! (length 2H+1), so x = X_0 + sum (Re X_k cos kwt - Im X_k sin kwt).
//!
//! Time samples are taken at phases theta_n = 2 pi n / N, n = 0..N-1 (t_n = n T / N).
//! With S_k = sum_n x_n exp(-i 2 pi k n / N) (rustfft's forward transform),
//! X_0 = S_0 / N and X_k = 2 S_k / N (k >= 1); synthesis is x_n = Re( sum_{k=0..H} X_k
//! exp(+i 2 pi k n / N) ), one inverse complex FFT with the bins above H left at zero.
//! The derivative is d/dt: X_k -> i k w X_k (exact for the truncated series).
//!
//! Numerical choices: rustfft has no real-input transform in the allowed crate set, so a
//! complex FFT of length N is used. Two real signals are transformed with ONE complex FFT
//! (z = a + i b, then A_k = (Z_k + conj Z_{N-k}) / 2, B_k = (Z_k - conj Z_{N-k}) / (2 i)),
//! which the harmonic-balance residual uses for g(p(t)) and dg/dp(t) together. Plans are
//! made once per workspace; every transform afterwards is allocation-free.

use std::sync::Arc;

use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

/// Number of real coefficients 2H+1 for harmonics 0..H.
pub fn coefficient_count(harmonics: usize) -> usize {
    2 * harmonics + 1
}

/// Default number of time samples per period for the alternating frequency-time scheme:
/// the smallest power of two >= 16 (H+1). Sixteen samples per highest harmonic keep the
/// aliasing of the non-smooth dead-zone force (whose spectrum decays like 1/k^2 once
/// contact is lost) well below the truncation error of the series itself.
pub fn default_sample_count(harmonics: usize) -> usize {
    (16 * (harmonics + 1)).next_power_of_two()
}

/// Real coefficient vector -> complex harmonics X_0..X_H (X_0 has zero imaginary part).
/// `coeffs.len()` must be 2H+1 and `out.len()` H+1 (checked with debug assertions only:
/// callers in this module own both buffers).
pub fn to_complex(coeffs: &[f64], out: &mut [Complex64]) {
    debug_assert_eq!(coeffs.len(), 2 * out.len() - 1);
    out[0] = Complex64::new(coeffs[0], 0.0);
    for k in 1..out.len() {
        out[k] = Complex64::new(coeffs[2 * k - 1], coeffs[2 * k]);
    }
}

/// Complex harmonics X_0..X_H -> real coefficient vector (Im X_0 is dropped).
pub fn from_complex(harmonics: &[Complex64], out: &mut [f64]) {
    debug_assert_eq!(out.len(), 2 * harmonics.len() - 1);
    out[0] = harmonics[0].re;
    for k in 1..harmonics.len() {
        out[2 * k - 1] = harmonics[k].re;
        out[2 * k] = harmonics[k].im;
    }
}

/// Coefficients of dx/dt from those of x at fundamental `fundamental_rad_s`:
/// X_k -> i k w X_k, so (Re, Im) -> (-k w Im, k w Re). Units: input unit times rad/s.
pub fn derivative(coeffs: &[f64], fundamental_rad_s: f64, out: &mut [f64]) {
    debug_assert_eq!(coeffs.len(), out.len());
    out[0] = 0.0;
    let h = (coeffs.len() - 1) / 2;
    for k in 1..=h {
        let kw = k as f64 * fundamental_rad_s;
        let (re, im) = (coeffs[2 * k - 1], coeffs[2 * k]);
        out[2 * k - 1] = -kw * im;
        out[2 * k] = kw * re;
    }
}

/// RMS of the alternating part (harmonics 1..H) of a signal from its coefficients:
/// sqrt( sum_k |X_k|^2 / 2 ) (Parseval for the convention above).
pub fn alternating_rms(coeffs: &[f64]) -> f64 {
    let h = (coeffs.len().saturating_sub(1)) / 2;
    let mut s = 0.0;
    for k in 1..=h {
        s += coeffs[2 * k - 1].powi(2) + coeffs[2 * k].powi(2);
    }
    (0.5 * s).sqrt()
}

/// FFT plans and buffers for one (H, N) pair. Create once, reuse for every evaluation.
pub struct FourierWorkspace {
    harmonics: usize,
    samples: usize,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    buffer: Vec<Complex64>,
    /// The spectrum [`Self::synthesize`] transforms: bins 0..=H written per call, the rest
    /// zero from the start (the transform leaves its input untouched, so the padding is
    /// never cleared again).
    spectrum: Vec<Complex64>,
    scratch: Vec<Complex64>,
}

impl std::fmt::Debug for FourierWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FourierWorkspace")
            .field("harmonics", &self.harmonics)
            .field("samples", &self.samples)
            .finish()
    }
}

impl FourierWorkspace {
    /// Plans forward and inverse complex FFTs of length `samples` for harmonics 0..`harmonics`.
    /// The caller guarantees `samples > 2 * harmonics` (checked where the problem is validated).
    pub fn new(harmonics: usize, samples: usize) -> Self {
        // Planning (twiddle tables, butterflies) costs more than many transforms of the
        // sizes used here, and a sweep makes thousands of workspaces: each thread keeps one
        // planner, which hands out the plans it made before (the same plan, so the same
        // numbers).
        thread_local! {
            static PLANNER: std::cell::RefCell<FftPlanner<f64>> =
                std::cell::RefCell::new(FftPlanner::new());
        }
        let (forward, inverse) = PLANNER.with(|planner| {
            let mut planner = planner.borrow_mut();
            (
                planner.plan_fft_forward(samples),
                planner.plan_fft_inverse(samples),
            )
        });
        let scratch_len = forward
            .get_inplace_scratch_len()
            .max(inverse.get_immutable_scratch_len());
        Self {
            harmonics,
            samples,
            forward,
            inverse,
            buffer: vec![Complex64::new(0.0, 0.0); samples],
            spectrum: vec![Complex64::new(0.0, 0.0); samples],
            scratch: vec![Complex64::new(0.0, 0.0); scratch_len],
        }
    }

    /// Runs `f` with a workspace for (`harmonics`, `samples`) kept by the calling thread
    /// between calls (a few sizes at a time), for callers that transform once per speed
    /// point and would otherwise allocate and zero a workspace each time. The numbers are
    /// those of a fresh workspace: the plans are the planner's same plans, and every
    /// transform writes the whole buffer before it runs (scratch is only scratch). A nested
    /// call gets a workspace of its own.
    pub fn with_cached<R>(
        harmonics: usize,
        samples: usize,
        f: impl FnOnce(&mut FourierWorkspace) -> R,
    ) -> R {
        /// Sizes kept per thread: a sweep uses one or two (the AFT's N and the output's).
        const KEPT: usize = 4;
        thread_local! {
            static CACHE: std::cell::RefCell<Vec<FourierWorkspace>> =
                const { std::cell::RefCell::new(Vec::new()) };
        }
        let cached = CACHE.with(|cache| {
            let mut cache = cache.borrow_mut();
            let at = cache
                .iter()
                .position(|w| w.harmonics == harmonics && w.samples == samples);
            at.map(|i| cache.swap_remove(i))
        });
        let mut ws = cached.unwrap_or_else(|| Self::new(harmonics, samples));
        let out = f(&mut ws);
        CACHE.with(|cache| {
            let mut cache = cache.borrow_mut();
            if cache.len() >= KEPT {
                cache.remove(0);
            }
            cache.push(ws);
        });
        out
    }

    /// Highest harmonic H this workspace was planned for.
    pub fn harmonics(&self) -> usize {
        self.harmonics
    }

    /// Number of time samples N per period.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Time samples x_n, n = 0..N-1, of the series with real coefficients `coeffs` (2H+1).
    pub fn synthesize(&mut self, coeffs: &[f64], out: &mut [f64]) {
        debug_assert_eq!(coeffs.len(), 2 * self.harmonics + 1);
        debug_assert_eq!(out.len(), self.samples);
        // Bins 0..=H are written here; the padding above H stays zero (see `spectrum`).
        self.spectrum[0] = Complex64::new(coeffs[0], 0.0);
        for k in 1..=self.harmonics {
            self.spectrum[k] = Complex64::new(coeffs[2 * k - 1], coeffs[2 * k]);
        }
        self.inverse.process_immutable_with_scratch(
            &self.spectrum,
            &mut self.buffer,
            &mut self.scratch,
        );
        for (x, z) in out.iter_mut().zip(self.buffer.iter()) {
            *x = z.re;
        }
    }

    /// Real coefficients (2H+1) of the samples `x` (N of them), truncated at harmonic H.
    pub fn analyze(&mut self, x: &[f64], out: &mut [f64]) {
        debug_assert_eq!(x.len(), self.samples);
        for (z, &v) in self.buffer.iter_mut().zip(x.iter()) {
            *z = Complex64::new(v, 0.0);
        }
        self.forward
            .process_with_scratch(&mut self.buffer, &mut self.scratch);
        let inv_n = 1.0 / self.samples as f64;
        out[0] = self.buffer[0].re * inv_n;
        for k in 1..=self.harmonics {
            let c = self.buffer[k] * (2.0 * inv_n);
            out[2 * k - 1] = c.re;
            out[2 * k] = c.im;
        }
    }

    /// Two-sided normalised DFT coefficients of two real sample sets with one complex FFT:
    /// `a_two_sided[n] = (1/N) sum_j a_j exp(-i 2 pi n j / N)` for n = 0..a_two_sided.len()-1,
    /// likewise for `b`. The one-sided series coefficients are A_0 = `a_two_sided[0]`, A_k = 2 `a_two_sided[k]`.
    /// Both output lengths must be <= N/2 + 1.
    pub fn analyze_pair(
        &mut self,
        a: &[f64],
        b: &[f64],
        a_two_sided: &mut [Complex64],
        b_two_sided: &mut [Complex64],
    ) {
        debug_assert_eq!(a.len(), self.samples);
        debug_assert_eq!(b.len(), self.samples);
        for ((z, &va), &vb) in self.buffer.iter_mut().zip(a.iter()).zip(b.iter()) {
            *z = Complex64::new(va, vb);
        }
        self.forward
            .process_with_scratch(&mut self.buffer, &mut self.scratch);
        let n = self.samples;
        let inv_n = 1.0 / n as f64;
        let half = Complex64::new(0.5 * inv_n, 0.0);
        let minus_half_i = Complex64::new(0.0, -0.5 * inv_n);
        let count = a_two_sided.len().max(b_two_sided.len());
        for k in 0..count {
            let zk = self.buffer[k];
            let zc = self.buffer[(n - k) % n].conj();
            if k < a_two_sided.len() {
                a_two_sided[k] = (zk + zc) * half;
            }
            if k < b_two_sided.len() {
                b_two_sided[k] = (zk - zc) * minus_half_i;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct_sample(coeffs: &[f64], theta: f64) -> f64 {
        let h = (coeffs.len() - 1) / 2;
        let mut x = coeffs[0];
        for k in 1..=h {
            let kt = k as f64 * theta;
            x += coeffs[2 * k - 1] * kt.cos() - coeffs[2 * k] * kt.sin();
        }
        x
    }

    #[test]
    fn synthesis_matches_direct_sum_and_analysis_inverts_it() {
        let h = 5;
        let n = default_sample_count(h);
        let coeffs: Vec<f64> = (0..2 * h + 1)
            .map(|i| ((i as f64) * 1.7).sin() + 0.1 * i as f64)
            .collect();
        let mut ws = FourierWorkspace::new(h, n);
        let mut x = vec![0.0; n];
        ws.synthesize(&coeffs, &mut x);
        for (j, &xj) in x.iter().enumerate() {
            let theta = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            // Round-off of an N-point FFT on O(1) data: a few 1e-15.
            assert!((xj - direct_sample(&coeffs, theta)).abs() < 1e-12);
        }
        let mut back = vec![0.0; 2 * h + 1];
        ws.analyze(&x, &mut back);
        for (a, b) in back.iter().zip(coeffs.iter()) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    /// The kept workspace gives the samples of a fresh one bit for bit, also after it was
    /// used for other coefficients and from inside a nested call (which gets its own).
    #[test]
    fn kept_workspace_synthesizes_as_a_fresh_one() {
        let h = 4;
        let n = default_sample_count(h);
        let a: Vec<f64> = (0..2 * h + 1).map(|i| (i as f64 * 0.7).cos()).collect();
        let b: Vec<f64> = (0..2 * h + 1).map(|i| 1.0 / (1.0 + i as f64)).collect();
        let mut want = vec![0.0; n];
        FourierWorkspace::new(h, n).synthesize(&a, &mut want);
        let (mut first, mut nested, mut again) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        FourierWorkspace::with_cached(h, n, |ws| {
            ws.synthesize(&b, &mut first);
            FourierWorkspace::with_cached(h, n, |inner| inner.synthesize(&a, &mut nested));
            // An analysis in between (it transforms in the sample buffer, not in the
            // synthesis's zero-padded spectrum).
            let mut coeffs = vec![0.0; 2 * h + 1];
            ws.analyze(&first, &mut coeffs);
            ws.synthesize(&a, &mut again);
        });
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&nested), bits(&want));
        assert_eq!(bits(&again), bits(&want));
        // And the cached one is not stuck on one size.
        let mut small = vec![0.0; 16];
        FourierWorkspace::with_cached(2, 16, |ws| ws.synthesize(&a[..5], &mut small));
        assert!((small[0] - direct_sample(&a[..5], 0.0)).abs() < 1e-12);
    }

    #[test]
    fn pair_analysis_separates_two_real_signals() {
        let h = 3;
        let n = 64;
        let ca = [1.0, 0.5, -0.25, 0.1, 0.2, -0.3, 0.05];
        let cb = [-2.0, 0.0, 1.0, 0.7, 0.0, 0.0, -0.4];
        let mut ws = FourierWorkspace::new(h, n);
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        ws.synthesize(&ca, &mut a);
        ws.synthesize(&cb, &mut b);
        let mut at = vec![Complex64::new(0.0, 0.0); h + 1];
        let mut bt = vec![Complex64::new(0.0, 0.0); h + 1];
        ws.analyze_pair(&a, &b, &mut at, &mut bt);
        let mut ha = vec![Complex64::new(0.0, 0.0); h + 1];
        let mut hb = vec![Complex64::new(0.0, 0.0); h + 1];
        to_complex(&ca, &mut ha);
        to_complex(&cb, &mut hb);
        for k in 0..=h {
            let f = if k == 0 { 1.0 } else { 2.0 };
            assert!((at[k] * f - ha[k]).norm() < 1e-12);
            assert!((bt[k] * f - hb[k]).norm() < 1e-12);
        }
    }

    #[test]
    fn derivative_of_cosine_is_minus_sine() {
        // x = cos(2 w t) -> x' = -2 w sin(2 w t): X_2 = 1 -> i 2 w, i.e. Im = 2 w.
        let w = 3.0;
        let c = [0.0, 0.0, 0.0, 1.0, 0.0];
        let mut d = [0.0; 5];
        derivative(&c, w, &mut d);
        assert_eq!(d, [0.0, 0.0, 0.0, 0.0, 6.0]);
        // RMS of cos is 1/sqrt(2).
        assert!((alternating_rms(&c) - 0.5f64.sqrt()).abs() < 1e-15);
    }
}
