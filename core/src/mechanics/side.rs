//! The scalar side condition that closes the bordered Newton system of
//! [`crate::mechanics::solver::Solver::solve_bordered`]: the load factor (the cavity pressure)
//! prescribed, the cavity volume prescribed, or the two tied by an afterload's step relation
//! (5.35–5.45) — affine in V, or with the quadratic pressure loss of the outflow
//! ([`crate::model::windkessel`]), which Newton linearises at every iterate so nothing is lagged.

/// The scalar side condition κ_V V(u) + κ_λ λ = c + k q|q| of [`Solver::solve_bordered`],
/// q = q₀ + q₁ V(u): affine in V, or with the quadratic term of a flow's pressure loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SideCondition {
    /// κ_V (per mm³).
    pub volume: f64,
    /// κ_λ (per unit load factor, i.e. per kPa for a unit pressure load).
    pub lambda: f64,
    /// c.
    pub value: f64,
    /// The term k q|q|, if any.
    pub loss: Option<FlowLoss>,
}

/// A pressure loss k q|q| (kPa) of a flow q = q₀ + q₁ V (mm³/s) that is affine in the volume.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowLoss {
    /// k (kPa·s²/mm⁶).
    pub coefficient: f64,
    /// (q₀ mm³/s, q₁ 1/s).
    pub flow: (f64, f64),
}

impl SideCondition {
    /// λ = `value`.
    pub fn load(value: f64) -> Self {
        Self { volume: 0.0, lambda: 1.0, value, loss: None }
    }

    /// V(u) = `value`.
    pub fn volume(value: f64) -> Self {
        Self { volume: 1.0, lambda: 0.0, value, loss: None }
    }

    /// λ = a + b V(u), from `(a, b)`.
    pub fn affine(a: f64, b: f64) -> Self {
        Self { volume: -b, lambda: 1.0, value: a, loss: None }
    }

    /// The condition with the loss `loss` added to its value (none for a zero coefficient).
    pub fn with_loss(self, loss: FlowLoss) -> Self {
        Self { loss: (loss.coefficient != 0.0).then_some(loss), ..self }
    }

    /// The affine condition that linearises this one at volume `v`: the same residual there
    /// and the same slope in V (the loss's d(k q|q|)/dV = 2k|q| q₁). An affine condition is
    /// its own linearisation.
    pub fn at(&self, v: f64) -> Self {
        let Some(FlowLoss { coefficient: k, flow: (q0, q1) }) = self.loss else { return *self };
        let q = q0 + q1 * v;
        let slope = 2.0 * k * q.abs() * q1;
        Self {
            volume: self.volume - slope,
            lambda: self.lambda,
            value: self.value + k * q * q.abs() - slope * v,
            loss: None,
        }
    }

    /// The size its residual is measured against at (`v`, `lambda`): the sum of its terms'
    /// magnitudes, |κ_V V| + |κ_λ λ| + |c| + |k q|q||.
    pub fn scale(&self, v: f64, lambda: f64) -> f64 {
        let loss = self.loss.map_or(0.0, |l| {
            let q = l.flow.0 + l.flow.1 * v;
            (l.coefficient * q * q).abs()
        });
        ((self.volume * v).abs() + (self.lambda * lambda).abs() + self.value.abs() + loss).max(f64::MIN_POSITIVE)
    }

    /// κ_V V + κ_λ λ − c − k q|q|: zero where the condition holds.
    pub fn residual(&self, v: f64, lambda: f64) -> f64 {
        let here = self.at(v);
        here.volume * v + here.lambda * lambda - here.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The linearisation of a condition with a loss holds its residual at the point and its
    /// slope in V against central differences of the residual, on both signs of the flow; an
    /// affine condition is its own linearisation; a zero coefficient adds nothing.
    #[test]
    fn the_loss_is_linearised_with_its_exact_slope() {
        let loss = FlowLoss { coefficient: 3e-11, flow: (4.5e6, -50.0) };
        let side = SideCondition::affine(10.0, 2e-5).with_loss(loss);
        for v in [80_000.0, 95_000.0] {
            let lin = side.at(v);
            assert_eq!(lin.loss, None);
            let lambda = 11.0;
            assert!((lin.volume * v + lin.lambda * lambda - lin.value - side.residual(v, lambda)).abs() < 1e-12);
            let q = 4.5e6 - 50.0 * v;
            let exact = lambda - 10.0 - 2e-5 * v - 3e-11 * q * q.abs();
            assert!((side.residual(v, lambda) - exact).abs() < 1e-12 * exact.abs().max(1.0), "{v}");
            let h = 1e-2;
            let fd = (side.residual(v + h, lambda) - side.residual(v - h, lambda)) / (2.0 * h);
            assert!((fd - lin.volume).abs() < 1e-7 * lin.volume.abs(), "at {v}: {fd} vs {}", lin.volume);
        }
        let affine = SideCondition::affine(10.0, 2e-5);
        assert_eq!(affine.at(9e4), affine);
        assert_eq!(affine.with_loss(FlowLoss { coefficient: 0.0, ..loss }), affine);
    }
}
