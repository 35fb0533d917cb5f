//! Reference problems shared by the hb_* integration tests: a 1-dof gear pair with
//! backlash (Kahraman & Singh 1990 form, thesis eq. 2.54-2.57 without eccentricity),
//!
//!     m_e p'' + c_m p' + k_h f_b(p) = W - m_e e''(t),
//!
//! e(t) a rectangular-wave STE (thesis eq. 2.33-2.34: amplitude a during single-tooth
//! contact, a fraction 2 - eps of the mesh period, eps the contact ratio) truncated to its
//! first `ste_harmonics` harmonics, so that the harmonic balance and the time integration
//! below solve exactly the same smooth-forced model.
//!
//! Linear receptance alpha_k = 1 / (k_h - m_e (k w)^2 + i k w c_m) and linear response
//! p_lin_k = alpha_k (W delta_k0 + m_e (k w)^2 E_k).
#![allow(dead_code)]

use gearsim::hb::{HarmonicProblem, MeshLaw, NonlinearElement};
use num_complex::Complex64;

/// Last period's samples (t, p, v) and the states (p, v) at period ends.
pub type Integration = (Vec<(f64, f64, f64)>, Vec<(f64, f64)>);

#[derive(Debug, Clone, Copy)]
pub struct OneDof {
    pub mass_kg: f64,
    pub stiffness_n_per_m: f64,
    pub damping_ratio: f64,
    pub half_backlash_m: f64,
    pub static_load_n: f64,
    pub ste_amplitude_m: f64,
    pub contact_ratio: f64,
    pub ste_harmonics: usize,
}

impl OneDof {
    /// Light damping, large backlash: the softening jump of the primary resonance with
    /// single-sided impacts (a = 0.3 W/k, b = 10 W/k, zeta = 0.03).
    pub fn light_damped_jump() -> Self {
        Self {
            mass_kg: 1.0,
            stiffness_n_per_m: 1.0e8,
            damping_ratio: 0.03,
            half_backlash_m: 1.0e-4,
            static_load_n: 1000.0,
            ste_amplitude_m: 3.0e-6,
            contact_ratio: 1.6,
            ste_harmonics: 5,
        }
    }

    pub fn natural_frequency_rad_s(&self) -> f64 {
        (self.stiffness_n_per_m / self.mass_kg).sqrt()
    }

    pub fn damping_n_s_per_m(&self) -> f64 {
        2.0 * self.damping_ratio * self.mass_kg * self.natural_frequency_rad_s()
    }

    pub fn law(&self) -> MeshLaw {
        MeshLaw::DeadZone {
            stiffness_n_per_m: self.stiffness_n_per_m,
            half_backlash_m: self.half_backlash_m,
        }
    }

    /// STE harmonics E_0..E_n (m) of the rectangular wave: e = a on [0, 2 pi d), d = 2 - eps.
    pub fn ste_harmonics_m(&self) -> Vec<Complex64> {
        let a = self.ste_amplitude_m;
        let d = 2.0 - self.contact_ratio;
        let mut e = vec![Complex64::new(a * d, 0.0)];
        for k in 1..=self.ste_harmonics {
            let kf = k as f64;
            // (1/pi) int_0^{2 pi d} a exp(-i k th) dth = a (1 - exp(-i 2 pi k d)) / (i pi k)
            let num = Complex64::new(1.0, 0.0)
                - Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * kf * d);
            e.push(num * a / Complex64::new(0.0, std::f64::consts::PI * kf));
        }
        e
    }

    pub fn receptance(&self, k: usize, w: f64) -> Complex64 {
        let kw = k as f64 * w;
        Complex64::new(1.0, 0.0)
            / Complex64::new(
                self.stiffness_n_per_m - self.mass_kg * kw * kw,
                kw * self.damping_n_s_per_m(),
            )
    }

    /// Harmonic problem at mesh frequency `w` (rad/s) with `h` harmonics.
    pub fn problem(&self, w: f64, h: usize) -> HarmonicProblem {
        let e = self.ste_harmonics_m();
        let mut receptance = Vec::new();
        let mut linear = Vec::new();
        for k in 0..=h {
            let a = self.receptance(k, w);
            let kw = k as f64 * w;
            let force = if k == 0 {
                Complex64::new(self.static_load_n, 0.0)
            } else if k < e.len() {
                e[k] * (self.mass_kg * kw * kw)
            } else {
                Complex64::new(0.0, 0.0)
            };
            receptance.push(vec![a]);
            linear.push(vec![a * force]);
        }
        HarmonicProblem::new(
            h,
            NonlinearElement::meshes(&[self.law()], &[self.damping_n_s_per_m()]),
            w,
            receptance,
            linear,
        )
        .expect("valid reference problem")
    }

    /// e''(t) of the truncated STE at mesh frequency w.
    pub fn ste_acceleration(&self, e: &[Complex64], w: f64, t: f64) -> f64 {
        let mut s = 0.0;
        for (k, ek) in e.iter().enumerate().skip(1) {
            let kw = k as f64 * w;
            s += (-(kw * kw) * ek * Complex64::from_polar(1.0, kw * t)).re;
        }
        s
    }

    /// Mesh force k f_b(p) + c p'.
    pub fn force(&self, p: f64, v: f64) -> f64 {
        self.law().elastic_force_n(p) + self.damping_n_s_per_m() * v
    }

    /// Fixed-step RK4 from state (p0, v0) at t = 0 over `periods` periods of 2 pi / w with
    /// `steps` steps per period. Returns the last period's samples (t, p, v) and the states
    /// at the ends of the last `record` + 1 periods (for a periodicity check). e''(t) is
    /// tabulated at the 2 `steps` half-step phases once, since the step divides the period.
    pub fn integrate(
        &self,
        w: f64,
        p0: f64,
        v0: f64,
        periods: usize,
        steps: usize,
        record: usize,
    ) -> Integration {
        let e = self.ste_harmonics_m();
        let period = 2.0 * std::f64::consts::PI / w;
        let dt = period / steps as f64;
        let m = self.mass_kg;
        // Constant part of the force per unit mass and the tabulated STE inertia term.
        let forcing: Vec<f64> = (0..2 * steps)
            .map(|i| {
                (self.static_load_n - m * self.ste_acceleration(&e, w, 0.5 * dt * i as f64)) / m
            })
            .collect();
        let accel = |f: f64, p: f64, v: f64| f - self.force(p, v) / m;
        let (mut p, mut v) = (p0, v0);
        let mut last = Vec::with_capacity(steps);
        let mut ends = Vec::new();
        for n in 0..periods {
            if n + record + 1 >= periods {
                ends.push((p, v));
            }
            for s in 0..steps {
                if n + 1 == periods {
                    last.push((s as f64 * dt, p, v));
                }
                let f0 = forcing[2 * s];
                let fh = forcing[2 * s + 1];
                let f1 = forcing[(2 * s + 2) % (2 * steps)];
                let k1p = v;
                let k1v = accel(f0, p, v);
                let k2p = v + 0.5 * dt * k1v;
                let k2v = accel(fh, p + 0.5 * dt * k1p, k2p);
                let k3p = v + 0.5 * dt * k2v;
                let k3v = accel(fh, p + 0.5 * dt * k2p, k3p);
                let k4p = v + dt * k3v;
                let k4v = accel(f1, p + dt * k3p, k4p);
                p += dt / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
                v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            }
        }
        ends.push((p, v));
        (last, ends)
    }
}

/// p(0) and p'(0) of a single-mesh HB solution (coefficients [P0, Re P1, Im P1, ...]).
pub fn initial_state(coeffs: &[f64], w: f64) -> (f64, f64) {
    let h = (coeffs.len() - 1) / 2;
    let mut p = coeffs[0];
    let mut v = 0.0;
    for k in 1..=h {
        p += coeffs[2 * k - 1];
        v += -(k as f64) * w * coeffs[2 * k];
    }
    (p, v)
}
