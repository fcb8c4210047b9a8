//! The GE2E network: 3-layer LSTM (40 -> 256 -> 256 -> 256), last hidden state of the top layer,
//! linear 256 -> 256, ReLU, L2 normalisation (resemblyzer's `VoiceEncoder.forward`).
//!
//! Speed: a batch of `B` equal-length sequences runs together. Each layer first projects the inputs
//! of all `T * B` time steps in one matrix product (`X · W_ihᵀ`), then each step adds
//! `H_prev · W_hhᵀ` for the whole batch as one `B x 256 x 1024` product, so the weights stream once
//! per step for all partials. Activations are laid out `[t][b][features]` so that a step's gate rows
//! are contiguous and the products accumulate in place. The recurrent weights are rounded to half
//! precision on every CPU (arithmetic stays f32): each step streams all of `W_hh` for only a few
//! rows, so halving its bytes matters; the embeddings still match resemblyzer's to a cosine of
//! 0.999999 (reference test). Every product has one summation order on every CPU (`gemm`).

use super::checkpoint::{Checkpoint, CheckpointError};
use super::gemm::{Isa, Packed, PackedHalf, lstm_cells};
use super::mel::N_MELS;

/// LSTM hidden size.
pub(crate) const HIDDEN: usize = 256;
/// Embedding size.
pub const EMBEDDING: usize = 256;
/// LSTM layers.
const LAYERS: usize = 3;
const GATES: usize = 4 * HIDDEN;

struct Layer {
    /// `4H x input` (gates i, f, g, o), packed for the input projection.
    w_ih: Packed,
    /// `4H x H`, packed for the recurrent product.
    w_hh: PackedHalf,
    /// `b_ih + b_hh`.
    bias: Vec<f32>,
}

/// The network's weights.
pub(crate) struct Network {
    layers: Vec<Layer>,
    /// `EMBEDDING x HIDDEN`, packed.
    linear_w: Packed,
    linear_b: Vec<f32>,
    /// Instruction set the element-wise loops run with, detected at load.
    isa: Isa,
}

impl Network {
    /// Takes the 14 LSTM/linear tensors out of a checkpoint's `model_state`.
    pub(crate) fn from_checkpoint(ck: &Checkpoint, isa: Isa) -> Result<Self, CheckpointError> {
        let state = ck
            .object
            .get("model_state")
            .ok_or_else(|| CheckpointError::Content("no model_state in the checkpoint".into()))?;
        let mut layers = Vec::with_capacity(LAYERS);
        for l in 0..LAYERS {
            let input = if l == 0 { N_MELS } else { HIDDEN };
            let w_ih = ck.tensor(state, &format!("lstm.weight_ih_l{l}"), &[GATES, input])?;
            let w_hh = ck.tensor(state, &format!("lstm.weight_hh_l{l}"), &[GATES, HIDDEN])?;
            let b_ih = ck.tensor(state, &format!("lstm.bias_ih_l{l}"), &[GATES])?;
            let b_hh = ck.tensor(state, &format!("lstm.bias_hh_l{l}"), &[GATES])?;
            let bias: Vec<f32> = b_ih.iter().zip(&b_hh).map(|(a, b)| a + b).collect();
            if w_ih
                .iter()
                .chain(&w_hh)
                .chain(&bias)
                .any(|v| !v.is_finite())
            {
                return Err(CheckpointError::Content(format!(
                    "non-finite weights in LSTM layer {l}"
                )));
            }
            layers.push(Layer {
                w_ih: Packed::new(&w_ih, GATES, input, isa),
                w_hh: PackedHalf::new(&w_hh, GATES, HIDDEN, isa),
                bias,
            });
        }
        let linear_w = ck.tensor(state, "linear.weight", &[EMBEDDING, HIDDEN])?;
        let linear_b = ck.tensor(state, "linear.bias", &[EMBEDDING])?;
        // Present in resemblyzer's checkpoint but used only by the training loss: check they are there
        // so a wrong file is caught, then drop them.
        ck.tensor(state, "similarity_weight", &[1])?;
        ck.tensor(state, "similarity_bias", &[1])?;
        if linear_w.iter().chain(&linear_b).any(|v| !v.is_finite()) {
            return Err(CheckpointError::Content("non-finite weights".into()));
        }
        Ok(Self {
            layers,
            linear_w: Packed::new(&linear_w, EMBEDDING, HIDDEN, isa),
            linear_b,
            isa,
        })
    }

    /// Embeds `batch` sequences of `frames` mel frames each. `input` is `[t][b][N_MELS]`. Returns
    /// `batch` L2-normalised embeddings of `EMBEDDING` values, one after the other.
    pub(crate) fn embed_batch(&self, input: &[f32], batch: usize, frames: usize) -> Vec<f32> {
        debug_assert_eq!(input.len(), batch * frames * N_MELS);
        if batch == 0 || frames == 0 {
            return vec![0.0; batch * EMBEDDING];
        }
        let steps = batch * frames;
        let mut x = input.to_vec();
        let mut gates = vec![0f32; steps * GATES];
        let mut h = vec![0f32; batch * HIDDEN];
        let mut c = vec![0f32; batch * HIDDEN];
        for (li, layer) in self.layers.iter().enumerate() {
            let last_layer = li + 1 == self.layers.len();
            for row in gates.chunks_exact_mut(GATES) {
                row.copy_from_slice(&layer.bias);
            }
            // All input projections at once: gates += X · W_ihᵀ.
            layer.w_ih.accumulate(&x, &mut gates, steps);
            h.fill(0.0);
            c.fill(0.0);
            let mut out = if last_layer {
                Vec::new()
            } else {
                vec![0f32; steps * HIDDEN]
            };
            for t in 0..frames {
                let g = &mut gates[t * batch * GATES..(t + 1) * batch * GATES];
                if t > 0 {
                    layer.w_hh.accumulate(&h, g, batch);
                }
                lstm_cells(self.isa, g, &mut c, &mut h, HIDDEN);
                if !last_layer {
                    out[t * batch * HIDDEN..(t + 1) * batch * HIDDEN].copy_from_slice(&h);
                }
            }
            if !last_layer {
                x = out;
            }
        }
        // h is the top layer's last hidden state for each sequence.
        let mut emb = vec![0f32; batch * EMBEDDING];
        for row in emb.chunks_exact_mut(EMBEDDING) {
            row.copy_from_slice(&self.linear_b);
        }
        self.linear_w.accumulate(&h, &mut emb, batch);
        for row in emb.chunks_exact_mut(EMBEDDING) {
            row.iter_mut().for_each(|v| *v = v.max(0.0));
            normalise(row);
        }
        emb
    }
}

/// Scales to unit L2 norm (a zero vector stays zero).
pub(crate) fn normalise(v: &mut [f32]) {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n > 0.0 {
        v.iter_mut().for_each(|x| *x /= n);
    }
}
