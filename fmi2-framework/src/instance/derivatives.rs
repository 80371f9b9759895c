//! Derivatives across the interface: the Jacobian (fmi2GetDirectionalDerivative), the slopes of inputs
//! over a co-simulation step (fmi2SetRealInputDerivatives) and the time derivatives of outputs at a
//! communication point (fmi2GetRealOutputDerivatives).

use super::Instance;
use crate::model::{Failure, Model};
use crate::types::number;
use model_description::{BaseType, Causality};

impl<M: Model> Instance<M> {
    /// dv_unknown = J dv_known, J the model's exact partial derivatives of the unknowns (outputs and
    /// state derivatives) with respect to the knowns (inputs and continuous states).
    pub fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Result<(), Failure> {
        self.check_jacobian_entries(unknowns, knowns)?;
        Self::check_seeds(knowns, dv_known)?;
        self.refresh()?;
        // Computed apart and copied at the end, so that a discarded call changes nothing.
        let mut answers = Vec::with_capacity(unknowns.len());
        for &unknown in unknowns {
            let mut sum = 0.0;
            for (&known, &dv) in knowns.iter().zip(dv_known) {
                sum += self.model.partial_derivative(&self.values, unknown, known)? * dv;
            }
            answers.push(self.finite_derivative(unknown, sum)?);
        }
        dv_unknown.copy_from_slice(&answers);
        Ok(())
    }

    /// The adjoint (FMI 3's fmi3GetAdjointDerivative): sensitivity = J^T seed, one entry per known, with
    /// the seed given per unknown.
    pub fn adjoint_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> Result<(), Failure> {
        self.check_jacobian_entries(unknowns, knowns)?;
        Self::check_seeds(unknowns, seed)?;
        self.refresh()?;
        let mut answers = Vec::with_capacity(knowns.len());
        for &known in knowns {
            let mut sum = 0.0;
            for (&unknown, &weight) in unknowns.iter().zip(seed) {
                sum += weight * self.model.partial_derivative(&self.values, unknown, known)?;
            }
            answers.push(self.finite_derivative(known, sum)?);
        }
        sensitivity.copy_from_slice(&answers);
        Ok(())
    }

    /// The unknowns are outputs or state derivatives, the knowns inputs or continuous states.
    fn check_jacobian_entries(&self, unknowns: &[u32], knowns: &[u32]) -> Result<(), Failure> {
        let description = M::description();
        if !description.info.capabilities.provides_directional_derivative {
            return Err(Failure::error("not provided (providesDirectionalDerivative=\"false\")"));
        }
        let states = description.continuous_states();
        for &vr in unknowns {
            let v = self.variable(vr, BaseType::Real)?;
            if v.causality != Causality::Output && v.derivative_of.is_none() {
                return Err(Failure::error(format!(
                    "'{}' is neither an output nor a state derivative: it is no unknown of the Jacobian",
                    v.name
                )));
            }
        }
        for &vr in knowns {
            let v = self.variable(vr, BaseType::Real)?;
            if v.causality != Causality::Input && !states.contains(&vr) {
                return Err(Failure::error(format!(
                    "'{}' is neither an input nor a continuous state: it is no known of the Jacobian",
                    v.name
                )));
            }
        }
        Ok(())
    }

    fn check_seeds(seeded: &[u32], seeds: &[f64]) -> Result<(), Failure> {
        for (&vr, &dv) in seeded.iter().zip(seeds) {
            if !dv.is_finite() {
                let name = M::description().variables[vr as usize].name;
                return Err(Failure::error(format!("the seed of '{name}' is {}, not finite", number(dv))));
            }
        }
        Ok(())
    }

    /// Finite seeds can still overflow: the answer is discarded, as fmi2GetDerivatives discards one.
    fn finite_derivative(&self, vr: u32, sum: f64) -> Result<f64, Failure> {
        if !sum.is_finite() {
            let name = self.variable(vr, BaseType::Real)?.name;
            return Err(Failure::discard(format!(
                "the directional derivative of '{name}' is {} for these seeds: not finite",
                number(sum)
            )));
        }
        Ok(sum)
    }

    /// Checks every entry before any is taken, so that a refused call changes nothing.
    pub fn set_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], slopes: &[f64]) -> Result<(), Failure> {
        if !M::description().info.capabilities.can_interpolate_inputs {
            return Err(Failure::error("inputs are held constant over a step (canInterpolateInputs=\"false\")"));
        }
        for ((&vr, &order), &slope) in vrs.iter().zip(orders).zip(slopes) {
            let v = self.variable(vr, BaseType::Real)?;
            if v.causality != Causality::Input {
                return Err(Failure::error(format!("'{}' is no input", v.name)));
            }
            if order != 1 {
                return Err(Failure::error(format!(
                    "order {order} for '{}': inputs are interpolated linearly, so only order 1 is taken",
                    v.name
                )));
            }
            // A master extrapolating every input sends zero for a constant one: that agrees with the hold.
            if !Self::may_follow(vr, slope) {
                return Err(Failure::error(format!(
                    "'{}' is held constant over a step: the model does not interpolate it, so only a zero derivative is taken (not {})",
                    v.name,
                    number(slope)
                )));
            }
            if !slope.is_finite() {
                return Err(Failure::error(format!("the derivative of '{}' is {}, not finite", v.name, number(slope))));
            }
        }
        for (&vr, &slope) in vrs.iter().zip(slopes) {
            self.values.input_slopes[vr as usize] = slope;
        }
        self.slopes_pending = self.values.input_slopes.iter().any(|&slope| slope != 0.0);
        Ok(())
    }

    /// The first derivative of an output that is a continuous state is its state derivative at the
    /// current communication point, with the inputs as they are there.
    pub fn output_derivatives(&mut self, vrs: &[u32], orders: &[i32], out: &mut [f64]) -> Result<(), Failure> {
        let description = M::description();
        let max = description.info.capabilities.max_output_derivative_order;
        if max == 0 {
            return Err(Failure::error("no output derivatives (maxOutputDerivativeOrder=\"0\")"));
        }
        let mut sources = Vec::with_capacity(vrs.len());
        for (&vr, &order) in vrs.iter().zip(orders) {
            let v = self.variable(vr, BaseType::Real)?;
            if v.causality != Causality::Output {
                return Err(Failure::error(format!("'{}' is no output", v.name)));
            }
            // The framework answers order 1, from the state derivatives (max is at least 1 here).
            if order != 1 {
                return Err(Failure::error(format!(
                    "order {order} for '{}': this FMU gives orders 1 to {max} (maxOutputDerivativeOrder)",
                    v.name
                )));
            }
            let derivative = description.derivative_of_state(vr).ok_or_else(|| {
                Failure::error(format!("'{}' is no continuous state: it has no derivative to give", v.name))
            })?;
            sources.push(derivative.value_reference);
        }
        self.refresh()?;
        for (slot, vr) in out.iter_mut().zip(sources) {
            *slot = self.values.reals[vr as usize];
        }
        Ok(())
    }
}
