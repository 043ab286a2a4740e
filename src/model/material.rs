//! Energy densities of equations (1) and (2):
//!   E_S = hY/(2(1−ν²)) [(Tr γ)² + 2(ν−1) Det γ],   E_B = ½κ (Tr C)² + κ_G Det C,
//! with κ = Yh³/(12(1−ν²)). Tensors are (xx, yy, xy).

use serde::Serialize;

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Material {
    pub young: f64,
    pub poisson: f64,
    pub thickness: f64,
    /// Bending rigidity κ.
    pub kappa: f64,
    /// Gaussian rigidity κ_G.
    pub kappa_g: f64,
    /// Stretching prefactor hY/(2(1−ν²)).
    pub stretch: f64,
}

impl Material {
    pub fn new(young: f64, poisson: f64, thickness: f64, kappa_g: Option<f64>) -> Material {
        let kappa = crate::config::bending_rigidity(young, poisson, thickness);
        Material {
            young,
            poisson,
            thickness,
            kappa,
            kappa_g: kappa_g.unwrap_or(-(1.0 - poisson) * kappa),
            stretch: thickness * young / (2.0 * (1.0 - poisson * poisson)),
        }
    }

    /// E_S(γ) and ∂E_S/∂γ.
    #[inline]
    pub fn stretching(&self, g: [f64; 3]) -> (f64, [f64; 3]) {
        let nu1 = self.poisson - 1.0;
        let tr = g[0] + g[1];
        let det = g[0] * g[1] - g[2] * g[2];
        let c = self.stretch;
        (
            c * (tr * tr + 2.0 * nu1 * det),
            [c * (2.0 * tr + 2.0 * nu1 * g[1]), c * (2.0 * tr + 2.0 * nu1 * g[0]), -4.0 * c * nu1 * g[2]],
        )
    }

    /// (mean part ½κ(Tr C)², Gaussian part κ_G Det C) and ∂E_B/∂C.
    #[inline]
    pub fn bending(&self, c: [f64; 3]) -> (f64, f64, [f64; 3]) {
        let tr = c[0] + c[1];
        let det = c[0] * c[1] - c[2] * c[2];
        (
            0.5 * self.kappa * tr * tr,
            self.kappa_g * det,
            [self.kappa * tr + self.kappa_g * c[1], self.kappa * tr + self.kappa_g * c[0], -2.0 * self.kappa_g * c[2]],
        )
    }
}
