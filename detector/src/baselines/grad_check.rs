//! What the fused baselines' tests share: every parameter's gradient, and the relative
//! distance they are held to.

use burn::module::{Module, ModuleVisitor, Param};
use burn::prelude::*;
use burn::tensor::Gradients;

use crate::backend;

struct ParamGrads<'a> {
    grads: &'a Gradients,
    out: Vec<Vec<f32>>,
}

impl ModuleVisitor for ParamGrads<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let grad = param.val().grad(self.grads).expect("every parameter has a gradient");
        self.out.push(backend::to_vec(grad).expect("read"));
    }
}

/// Every float parameter's gradient, in the module's order.
pub(crate) fn param_grads<M: Module>(module: &M, grads: &Gradients) -> Vec<Vec<f32>> {
    let mut visitor = ParamGrads { grads, out: Vec::new() };
    module.visit(&mut visitor);
    visitor.out
}

/// Largest |a − b| / max(1, |b|).
pub(crate) fn worst_relative(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(a, b)| (a - b).abs() / b.abs().max(1.0)).fold(0.0, f32::max)
}
