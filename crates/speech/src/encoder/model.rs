//! The GE2E network: 3-layer LSTM (40 -> 256 -> 256 -> 256), last hidden state of the top layer,
//! linear 256 -> 256, ReLU, L2 normalisation (resemblyzer's `VoiceEncoder.forward`).
//!
//! Speed: a batch of `B` equal-length sequences runs together. Each layer first projects the inputs
//! of all `T * B` time steps in one matrix product (`X · W_ihᵀ`), then each step adds
//! `H_prev · W_hhᵀ` for the whole batch as one `B x 256 x 1024` product, so the weights stream once
//! per step for all partials. Activations are laid out `[t][b][features]` so that a step's gate rows
//! are contiguous and the products accumulate in place.

use super::checkpoint::{Checkpoint, CheckpointError};
use super::gemm::{Packed, sgemm};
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
    w_hh: Packed,
    /// `b_ih + b_hh`.
    bias: Vec<f32>,
}

/// The network's weights.
pub(crate) struct Network {
    layers: Vec<Layer>,
    /// `EMBEDDING x HIDDEN`.
    linear_w: Vec<f32>,
    linear_b: Vec<f32>,
}

impl Network {
    /// Takes the 14 LSTM/linear tensors out of a checkpoint's `model_state`.
    pub(crate) fn from_checkpoint(ck: &Checkpoint) -> Result<Self, CheckpointError> {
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
                w_ih: Packed::new(&w_ih, GATES, input),
                w_hh: Packed::new(&w_hh, GATES, HIDDEN),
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
            linear_w,
            linear_b,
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
                for b in 0..batch {
                    let gb = &mut g[b * GATES..(b + 1) * GATES];
                    cell(
                        gb,
                        &mut c[b * HIDDEN..(b + 1) * HIDDEN],
                        &mut h[b * HIDDEN..(b + 1) * HIDDEN],
                    );
                }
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
        sgemm(
            batch,
            HIDDEN,
            EMBEDDING,
            &h,
            (HIDDEN, 1),
            &self.linear_w,
            (1, HIDDEN),
            1.0,
            &mut emb,
            EMBEDDING,
        );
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

/// One LSTM cell update from pre-activations `g` (i, f, g, o blocks of `HIDDEN`).
#[inline(always)]
fn cell(g: &mut [f32], c: &mut [f32], h: &mut [f32]) {
    let (gi, rest) = g.split_at_mut(HIDDEN);
    let (gf, rest) = rest.split_at_mut(HIDDEN);
    let (gg, go) = rest.split_at_mut(HIDDEN);
    // Branch-free activations over whole blocks so the compiler vectorises them.
    gi.iter_mut().for_each(|v| *v = sigmoid(*v));
    gf.iter_mut().for_each(|v| *v = sigmoid(*v));
    gg.iter_mut().for_each(|v| *v = tanh(*v));
    go.iter_mut().for_each(|v| *v = sigmoid(*v));
    for k in 0..HIDDEN {
        c[k] = gf[k] * c[k] + gi[k] * gg[k];
    }
    for k in 0..HIDDEN {
        h[k] = go[k] * tanh(c[k]);
    }
}

/// `e^x` for x in about [-87, 87] to ~2 ulp, without branches: x = n·ln2 + r, e^r by a degree-6
/// polynomial, 2^n by building the float's exponent bits.
#[inline(always)]
fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 87.0);
    // Round to nearest by the 1.5 * 2^23 trick: `f32::round` is a library call on baseline x86-64.
    const MAGIC: f32 = 12_582_912.0;
    let n = (x * std::f32::consts::LOG2_E + MAGIC) - MAGIC;
    let r = x - n * 0.693_145_75 - n * 1.428_606_8e-6;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (0.166_666_67
                    + r * (0.041_666_668 + r * (0.008_333_334 + r * 0.001_388_889)))));
    let scale = f32::from_bits(((n as i32 + 127) as u32) << 23);
    p * scale
}

#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

#[inline(always)]
fn tanh(x: f32) -> f32 {
    // tanh(x) = 1 - 2 / (e^(2x) + 1), exact at both saturations.
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_activations_match_std() {
        let mut worst = 0f32;
        for i in -20_000..=20_000 {
            let x = i as f32 * 0.001;
            worst = worst.max((sigmoid(x) - 1.0 / (1.0 + (-x).exp())).abs());
            worst = worst.max((tanh(x) - x.tanh()).abs());
        }
        assert!(worst < 1e-6, "worst error {worst}");
        assert_eq!(tanh(100.0), 1.0);
        assert_eq!(tanh(-100.0), -1.0);
        assert!(sigmoid(-100.0) < 1e-30);
        assert!((exp(10.0) / 10f32.exp() - 1.0).abs() < 1e-6);
    }
}
