//! Where one backbone inference spends its time: wall time per tract operator kind, measured
//! by running the plan node by node through the reused state.
//!
//! This is what `cotrate bench backbone --profile` prints, and what BENCHMARKS.md quotes to
//! show where tract's floor against onnxruntime is.

use std::collections::HashMap;
use std::time::Instant;

use tract_onnx::prelude::*;

use crate::{Backbone, BackboneError};

/// Time spent in one operator kind over the profiled runs.
#[derive(Debug, Clone, PartialEq)]
pub struct OpProfile {
    /// tract's operator name (for example `OptMatMul`, `Softmax`, `LayerNorm`).
    pub op: String,
    /// Node evaluations of this kind per inference.
    pub calls_per_run: usize,
    /// Mean wall time per inference in this kind, milliseconds.
    pub ms_per_run: f64,
}

impl Backbone {
    /// Runs `runs` inferences on `pixel_values` (`input_len()` values) node by node and
    /// returns the time per operator kind, largest first.
    pub fn profile_ops(
        &mut self,
        pixel_values: &[f32],
        runs: usize,
    ) -> Result<Vec<OpProfile>, BackboneError> {
        if pixel_values.len() != self.input_len() {
            return Err(BackboneError::ShapeMismatch {
                what: "pixel_values",
                expected: vec![self.input_len()],
                found: vec![pixel_values.len()],
            });
        }
        let runs = runs.max(1);
        let mut acc: HashMap<String, (usize, f64)> = HashMap::new();
        for _ in 0..runs {
            let mut input = Tensor::from_shape(&[1, 3, self.height, self.width], pixel_values)
                .map_err(|e| BackboneError::tract("building the input", e))?;
            if self.input_dt != f32::datum_type() {
                input = input
                    .cast_to_dt(self.input_dt)
                    .map_err(|e| BackboneError::tract("casting the input", e))?
                    .into_owned();
            }
            self.state
                .run_plan_with_eval(tvec!(input.into_tvalue()), |ctx, op_state, node, inputs| {
                    let start = Instant::now();
                    let out = tract_onnx::tract_core::plan::eval(ctx, op_state, node, inputs);
                    let entry = acc.entry(node.op().name().to_string()).or_default();
                    entry.0 += 1;
                    entry.1 += start.elapsed().as_secs_f64() * 1e3;
                    out
                })
                .map_err(|e| BackboneError::tract("profiling the model", e))?;
        }
        let mut ops: Vec<OpProfile> = acc
            .into_iter()
            .map(|(op, (calls, ms))| OpProfile {
                op,
                calls_per_run: calls / runs,
                ms_per_run: ms / runs as f64,
            })
            .collect();
        ops.sort_by(|a, b| b.ms_per_run.total_cmp(&a.ms_per_run));
        Ok(ops)
    }
}
