//! The LSTM car-following network as a burn module.
//!
//! The same definition as `platoon_model` (which is what inference and checkpoints use): a stack
//! of fused LSTM cells and a linear head.
//!
//! ```text
//! per layer l (input x [N, D_l], state h, c [N, H_l]):
//!   gates = x · Wx + h · Wh + b          Wx [D_l, 4H_l], Wh [H_l, 4H_l], b [4H_l]; blocks i, f, g, o
//!   c' = σ(f) ⊙ c + σ(i) ⊙ tanh(g);  h' = σ(o) ⊙ tanh(c')
//! head: a_norm = h'_L · w [H_L, 1] + b [1]   (the acceleration, normalised)
//! ```
//!
//! burn stores linear maps as `[in, out]` (x · W); `platoon_model::LayerWeights` stores the
//! transposes, `[4H, D]` row-major, so the conversions below transpose.

use burn::module::{Initializer, Module, Param};
use burn::tensor::activation::{sigmoid, tanh};
use burn::tensor::{Device, Tensor, TensorData};
use platoon_model::{LayerWeights, LstmWeights};

/// One fused LSTM cell.
#[derive(Module, Debug)]
pub struct Cell {
    /// Input weights `[D, 4H]`.
    pub w_x: Param<Tensor<2>>,
    /// Recurrent weights `[H, 4H]`.
    pub w_h: Param<Tensor<2>>,
    /// Gate biases `[4H]`.
    pub b: Param<Tensor<1>>,
    /// H.
    pub hidden: usize,
}

/// The whole network.
#[derive(Module, Debug)]
pub struct LstmNet {
    /// The stacked cells, input side first.
    pub cells: Vec<Cell>,
    /// Head weights `[H_L, 1]`.
    pub head_w: Param<Tensor<2>>,
    /// Head bias `[1]`.
    pub head_b: Param<Tensor<1>>,
}

/// Carried state: `(h, c)` per layer, each `[N, H_l]`.
pub type NetState = Vec<(Tensor<2>, Tensor<2>)>;

impl LstmNet {
    /// A freshly initialised network for 3 inputs and the given hidden sizes.
    ///
    /// Weights: Xavier-uniform; biases zero except the forget gate's, at 1 (the usual LSTM
    /// initialisation, so that early training carries memory instead of forgetting it).
    pub fn new(hidden: &[usize], device: &Device) -> Self {
        let mut cells = Vec::with_capacity(hidden.len());
        let mut d = crate::INPUTS;
        for &h in hidden {
            let init = Initializer::XavierUniform { gain: 1.0 };
            let w_x = init.init_with([d, 4 * h], Some(d), Some(4 * h), device);
            let w_h = init.init_with([h, 4 * h], Some(h), Some(4 * h), device);
            let mut bias = vec![0.0f32; 4 * h];
            bias[h..2 * h].fill(1.0);
            let b = Param::from_tensor(Tensor::from_data(TensorData::new(bias, [4 * h]), device));
            cells.push(Cell {
                w_x,
                w_h,
                b,
                hidden: h,
            });
            d = h;
        }
        let head_w =
            Initializer::XavierUniform { gain: 1.0 }.init_with([d, 1], Some(d), Some(1), device);
        let head_b = Param::from_tensor(Tensor::zeros([1], device));
        Self {
            cells,
            head_w,
            head_b,
        }
    }

    /// The same network with its head's weights and bias set to zero: it answers the
    /// normaliser's mean acceleration whatever it sees (a residual model starts as its base).
    /// The cells keep their initialisation, so the head's gradient is not zero.
    pub fn with_zero_head(mut self) -> Self {
        let device = self.head_w.val().device();
        self.head_w = Param::from_tensor(Tensor::zeros(self.head_w.val().dims(), &device));
        self.head_b = Param::from_tensor(Tensor::zeros([1], &device));
        self
    }

    /// Zero state for `n` vehicles.
    pub fn zero_state(&self, n: usize, device: &Device) -> NetState {
        self.cells
            .iter()
            .map(|c| {
                (
                    Tensor::zeros([n, c.hidden], device),
                    Tensor::zeros([n, c.hidden], device),
                )
            })
            .collect()
    }

    /// One step for a batch: `x` `[N, 3]` normalised inputs → (`[N, 1]` normalised acceleration,
    /// new state).
    pub fn step(&self, x: Tensor<2>, state: NetState) -> (Tensor<2>, NetState) {
        let mut inp = x;
        let mut next = Vec::with_capacity(self.cells.len());
        for (cell, (h, c)) in self.cells.iter().zip(state) {
            let hh = cell.hidden;
            // [N, 4H]
            let gates = inp.matmul(cell.w_x.val())
                + h.matmul(cell.w_h.val())
                + cell.b.val().unsqueeze_dim(0);
            let i = sigmoid(gates.clone().narrow(1, 0, hh));
            let f = sigmoid(gates.clone().narrow(1, hh, hh));
            let g = tanh(gates.clone().narrow(1, 2 * hh, hh));
            let o = sigmoid(gates.narrow(1, 3 * hh, hh));
            let c2 = f * c + i * g;
            let h2 = o * tanh(c2.clone());
            inp = h2.clone();
            next.push((h2, c2));
        }
        let out = inp.matmul(self.head_w.val()) + self.head_b.val().unsqueeze_dim(0);
        (out, next)
    }

    /// The hidden sizes.
    pub fn hidden(&self) -> Vec<usize> {
        self.cells.iter().map(|c| c.hidden).collect()
    }

    /// Exports the weights in the framework-free layout of `platoon_model`.
    pub fn to_weights(&self) -> LstmWeights {
        let mut d = crate::INPUTS;
        let layers = self
            .cells
            .iter()
            .map(|c| {
                let h = c.hidden;
                let l = LayerWeights {
                    input: d,
                    hidden: h,
                    w_x: transpose(&values(c.w_x.val()), d, 4 * h),
                    w_h: transpose(&values(c.w_h.val()), h, 4 * h),
                    b: values(c.b.val()),
                };
                d = h;
                l
            })
            .collect();
        LstmWeights {
            layers,
            head_w: values(self.head_w.val()),
            head_b: values(self.head_b.val())[0],
        }
    }

    /// A network holding exactly `w` (e.g. loaded from a checkpoint).
    pub fn from_weights(w: &LstmWeights, device: &Device) -> Self {
        let param2 = |v: Vec<f32>, r: usize, c: usize| {
            Param::from_tensor(Tensor::from_data(TensorData::new(v, [r, c]), device))
        };
        let cells = w
            .layers
            .iter()
            .map(|l| Cell {
                w_x: param2(
                    transpose(&l.w_x, 4 * l.hidden, l.input),
                    l.input,
                    4 * l.hidden,
                ),
                w_h: param2(
                    transpose(&l.w_h, 4 * l.hidden, l.hidden),
                    l.hidden,
                    4 * l.hidden,
                ),
                b: Param::from_tensor(Tensor::from_data(
                    TensorData::new(l.b.clone(), [4 * l.hidden]),
                    device,
                )),
                hidden: l.hidden,
            })
            .collect();
        let last = w.head_w.len();
        Self {
            cells,
            head_w: param2(w.head_w.clone(), last, 1),
            head_b: Param::from_tensor(Tensor::from_data(
                TensorData::new(vec![w.head_b], [1]),
                device,
            )),
        }
    }
}

/// The values of a tensor, row-major, as f32.
pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    let data = t.into_data().convert::<f32>();
    data.as_slice::<f32>()
        .map(<[f32]>::to_vec)
        .unwrap_or_default()
}

/// Transposes a row-major `[rows, cols]` matrix.
fn transpose(m: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0; m.len()];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = m[r * cols + c];
        }
    }
    t
}
