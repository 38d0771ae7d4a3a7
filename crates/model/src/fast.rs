//! The fast step: blocks of [`LANES`] vehicles in structure-of-arrays form.
//!
//! Every quantity of a block (an input, a gate, an h or c unit) is a `[f32; LANES]`, one lane per
//! vehicle, so every operation of the cell is a lane-wise operation on fixed-size arrays, which
//! LLVM turns into SIMD instructions with the default target (two SSE2 registers per quantity;
//! one AVX register in the AVX2 clone chosen at run time, see "Run-time dispatch" below), with
//! no remainder loops whatever the hidden sizes.
//!
//! Per block:
//! - the block's state rows are transposed into lanes, in the order `[x, h_1 … h_L, c_1 … c_L]`
//!   so that each layer's input `[x; h]` is one contiguous run of lanes;
//! - each layer computes its 4H gate pre-activations `b + W · [x; h]` four rows at a time (two
//!   groups of four in the AVX2 clone), so that each loaded input feeds four (eight)
//!   accumulators held in registers; each weight is stored
//!   pre-broadcast as `[f32; 4]`, one vector load and no shuffle. The inner loop over the
//!   `D + H` inputs is fully unrolled for the paper's widths (13, 20 and 15) and a plain loop
//!   for any other;
//! - the gates and `c'` go through [`tanh_approx`]; the rows of the σ gates (i, f, o) are
//!   pre-multiplied by 0.5, which is exact, so that `σ(x) = 0.5 + 0.5·tanh(x/2)` costs one tanh;
//! - the state is transposed back.
//!
//! The sums run in the same order as the reference (bias, then x, then h), so the fast and the
//! reference step differ only by the σ/tanh approximation. The remainder of a batch goes in one
//! block of 8, 4 or 1 lanes, so that a single vehicle costs one vehicle's arithmetic.

use crate::activation::tanh_approx;
use crate::model::raw_inputs;
use crate::weights::{INPUTS, LayerWeights, LstmWeights, Normalizer};
use multiversion::multiversion;
use platoon_core::{FollowerInput, MetresPerSecondSquared};

/// Vehicles per block.
pub(crate) const LANES: usize = 8;
/// Rows of the gate matrix computed together.
const ROWS: usize = 4;

#[derive(Clone, Debug)]
struct Layer {
    input: usize,
    hidden: usize,
    /// `[4H / ROWS][D + H][ROWS]` pre-broadcast weights of `[W_x | W_h]`, σ rows halved.
    w: Vec<[f32; 4]>,
    /// `[4H]` bias, σ rows halved.
    b: Vec<f32>,
}

impl Layer {
    fn new(l: &LayerWeights) -> Self {
        let (d, h) = (l.input, l.hidden);
        let k = d + h;
        let scale = |r: usize| {
            if (2 * h..3 * h).contains(&r) {
                1.0
            } else {
                0.5
            }
        };
        let mut w = Vec::with_capacity(4 * h * k);
        for g in 0..4 * h / ROWS {
            for kk in 0..k {
                for q in 0..ROWS {
                    let r = g * ROWS + q;
                    let v = if kk < d {
                        l.w_x[r * d + kk]
                    } else {
                        l.w_h[r * h + (kk - d)]
                    };
                    w.push([v * scale(r); 4]);
                }
            }
        }
        let b = (0..4 * h).map(|r| l.b[r] * scale(r)).collect();
        Self {
            input: d,
            hidden: h,
            w,
            b,
        }
    }
}

/// The packed weights and the block kernel.
#[derive(Clone, Debug)]
pub(crate) struct Fast {
    layers: Vec<Layer>,
    head_w: Vec<f32>,
    head_b: f32,
    norm: Normalizer,
    state_len: usize,
    max_rows: usize,
    /// Where state value j of a vehicle lives in the block's lanes (see [`Fast::block`]).
    perm: Vec<usize>,
}

impl Fast {
    pub(crate) fn new(w: &LstmWeights, norm: Normalizer) -> Self {
        Self {
            layers: w.layers.iter().map(Layer::new).collect(),
            head_w: w.head_w.clone(),
            head_b: w.head_b,
            norm,
            state_len: w.state_len(),
            max_rows: w.layers.iter().map(|l| 4 * l.hidden).max().unwrap_or(0),
            perm: lane_order(&w.hidden()),
        }
    }

    /// Steps `n` vehicles: `input(i)` gives vehicle i's raw (v, Δv, Δx), `state` is
    /// `[n · state_len]`, `output(i, a)` receives its acceleration.
    ///
    /// Full blocks of [`LANES`] vehicles; the remainder in one block of 8, 4 or 1 lanes.
    #[inline(always)]
    pub(crate) fn run<const G: usize>(
        &self,
        n: usize,
        input: impl Fn(usize) -> [f32; 3],
        state: &mut [f32],
        mut output: impl FnMut(usize, f32),
    ) {
        debug_assert_eq!(state.len(), n * self.state_len);
        let full = n / LANES * LANES;
        self.blocks::<LANES, G>(0, full, &input, state, &mut output);
        match n - full {
            0 => {}
            1 => self.blocks::<1, G>(full, n, &input, state, &mut output),
            2..=4 => self.blocks::<4, G>(full, n, &input, state, &mut output),
            _ => self.blocks::<LANES, G>(full, n, &input, state, &mut output),
        }
    }

    /// Vehicles `from..to` in blocks of `L` lanes, the last one possibly partial.
    #[inline(always)]
    fn blocks<const L: usize, const G: usize>(
        &self,
        from: usize,
        to: usize,
        input: &impl Fn(usize) -> [f32; 3],
        state: &mut [f32],
        output: &mut impl FnMut(usize, f32),
    ) {
        let s = self.state_len;
        let mut soa: Vec<[f32; L]> = vec![[0.0; L]; INPUTS + s];
        let mut gates: Vec<[f32; L]> = vec![[0.0; L]; self.max_rows + self.max_rows / 4];
        let mut n0 = from;
        while n0 < to {
            let nl = (to - n0).min(L);
            let rows = &mut state[n0 * s..(n0 + nl) * s];
            // Inputs, normalised, and the state, into lanes.
            let mut x0 = [[0.0f32; L]; INPUTS];
            for l in 0..nl {
                let z = self.norm.normalize(input(n0 + l));
                for (x, z) in x0.iter_mut().zip(z) {
                    x[l] = z;
                }
            }
            let perm = &self.perm;
            if nl == L {
                gather(rows, s, perm, &mut soa);
            } else {
                soa.fill([0.0; L]);
                for (l, row) in rows.chunks_exact(s).enumerate() {
                    for (&p, v) in perm.iter().zip(row) {
                        soa[p][l] = *v;
                    }
                }
            }
            soa[..INPUTS].copy_from_slice(&x0);
            let y = self.block::<L, G>(&mut soa, &mut gates);
            if nl == L {
                scatter(&soa, s, perm, rows);
            } else {
                for (l, row) in rows.chunks_exact_mut(s).enumerate() {
                    for (&p, v) in perm.iter().zip(row) {
                        *v = soa[p][l];
                    }
                }
            }
            for (l, &a) in y.iter().enumerate().take(nl) {
                output(n0 + l, a);
            }
            n0 += nl;
        }
    }

    /// One block. `soa` holds, in lanes, the normalised inputs and the state in the order
    /// `[x (3), h_1 … h_L, c_1 … c_L]` (not the state's `[h_1, c_1, h_2, …]`), so that each
    /// layer's input `[x; h]` — the previous layer's new h followed by its own old h — is one
    /// contiguous run. Returns the accelerations.
    #[inline(always)]
    fn block<const L: usize, const G: usize>(
        &self,
        soa: &mut [[f32; L]],
        gates: &mut [[f32; L]],
    ) -> [f32; L] {
        let htot = (self.state_len) / 2;
        let (gates, tcs) = gates.split_at_mut(self.max_rows);
        let (xh, c_all) = soa.split_at_mut(INPUTS + htot);
        let mut hoff = 0;
        for layer in &self.layers {
            let (d, h) = (layer.input, layer.hidden);
            let start = INPUTS + hoff - d;
            let g = &mut gates[..4 * h];
            gate_rows::<L, G>(layer, &xh[start..start + d + h], g);
            tanh_all(g);
            let (ti, r) = g.split_at(h);
            let (tf, r) = r.split_at(h);
            let (tg, to) = r.split_at(h);
            let hs = &mut xh[INPUTS + hoff..INPUTS + hoff + h];
            let cs = &mut c_all[hoff..hoff + h];
            // On local copies: with the stores going straight to `cs`, LLVM cannot prove they
            // miss the gates it reads and leaves the loop scalar.
            for j in 0..h {
                let (i, f, g, mut c) = (ti[j], tf[j], tg[j], cs[j]);
                for l in 0..L {
                    c[l] = (0.5 + 0.5 * f[l]) * c[l] + (0.5 + 0.5 * i[l]) * g[l];
                }
                cs[j] = c;
            }
            let tc = &mut tcs[..h];
            for (t, c) in tc.as_flattened_mut().iter_mut().zip(cs.as_flattened()) {
                *t = tanh_approx(*c);
            }
            for j in 0..h {
                let (o, t) = (to[j], tc[j]);
                let mut hv = [0.0f32; L];
                for l in 0..L {
                    hv[l] = (0.5 + 0.5 * o[l]) * t[l];
                }
                hs[j] = hv;
            }
            hoff += h;
        }
        let last = &xh[INPUTS + hoff - self.head_w.len()..INPUTS + hoff];
        let mut y = [self.head_b; L];
        for (w, hv) in self.head_w.iter().zip(last) {
            for l in 0..L {
                y[l] += w * hv[l];
            }
        }
        let mut a = [0.0; L];
        for l in 0..L {
            a[l] = self.norm.accel_mean + self.norm.accel_std * y[l];
        }
        a
    }
}

// ---- Run-time dispatch ----
//
// The kernel is one generic body (`Fast::run` and everything below it is `#[inline(always)]`),
// instantiated twice: as compiled for the crate's target (the baseline: SSE2 on x86-64, the
// default), and, by `multiversion`, once more in functions with AVX2 and FMA enabled, which it
// calls instead when the CPU has both. It detects the features on the first call and caches the
// choice in an atomic function pointer: a call then costs one atomic load and an indirect call.
// The detection and the call of the `#[target_feature]` clone are multiversion's generated code
// (rustc attributes them to the macro, so the workspace's `forbid(unsafe_code)` holds for all
// that is written here).
//
// Same arithmetic on both: Rust never contracts `a * b + c` into an FMA and the kernel asks for
// none, so the AVX2 clone computes every lane with the same IEEE operations in the same order,
// 8 lanes per instruction instead of 4: the answers are bit-identical on every x86-64 CPU
// (tested), which keeps a recorded run reproducible from one server to another. The price,
// measured: `mul_add` in `tanh_approx` made the AVX2 step 5 % faster (149 against 157 µs for
// 1000 vehicles, Zen 3) and would have given other answers than the SSE2 machines. What made
// the AVX2 clone pay (1.56× → 1.6–1.7× the baseline at 1000 vehicles, over several runs) is two row groups in flight
// in `gate_rows` (`G = 2`): with one, its four 8-lane add chains are latency-bound.

/// The fast step through the chosen kernel, raw `f32` inputs and outputs.
pub(crate) fn run_raw(
    fast: &Fast,
    dispatched: bool,
    inputs: &[[f32; 3]],
    state: &mut [f32],
    accel: &mut [f32],
) {
    if dispatched {
        raw_dispatched(fast, inputs, state, accel);
    } else {
        fast.run::<1>(inputs.len(), |i| inputs[i], state, |i, a| accel[i] = a);
    }
}

/// The fast step through the chosen kernel, on [`FollowerInput`]s.
pub(crate) fn run_followers(
    fast: &Fast,
    dispatched: bool,
    inputs: &[FollowerInput],
    state: &mut [f32],
    accel: &mut [MetresPerSecondSquared],
) {
    if dispatched {
        followers_dispatched(fast, inputs, state, accel);
    } else {
        run_followers_inline::<1>(fast, inputs, state, accel);
    }
}

#[inline(always)]
fn run_followers_inline<const G: usize>(
    fast: &Fast,
    inputs: &[FollowerInput],
    state: &mut [f32],
    accel: &mut [MetresPerSecondSquared],
) {
    fast.run::<G>(
        inputs.len(),
        |i| raw_inputs(&inputs[i]),
        state,
        |i, a| accel[i] = MetresPerSecondSquared(f64::from(a)),
    );
}

// The functions below must list the same targets. `G`: the row groups of the gate products in
// flight (see `gate_rows`): 2 with AVX2, whose 8-lane accumulators halve the registers a group
// needs; 1 on the baseline, where 2 would need all 16 SSE registers for accumulators alone
// (measured: 3 groups with AVX2 are no faster than 2).

#[multiversion(targets("x86_64+avx2+fma"))]
fn raw_dispatched(fast: &Fast, inputs: &[[f32; 3]], state: &mut [f32], accel: &mut [f32]) {
    const G: usize = groups(multiversion::target::selected_target!());
    fast.run::<G>(inputs.len(), |i| inputs[i], state, |i, a| accel[i] = a);
}

#[multiversion(targets("x86_64+avx2+fma"))]
fn followers_dispatched(
    fast: &Fast,
    inputs: &[FollowerInput],
    state: &mut [f32],
    accel: &mut [MetresPerSecondSquared],
) {
    const G: usize = groups(multiversion::target::selected_target!());
    run_followers_inline::<G>(fast, inputs, state, accel);
}

/// Row groups in flight for a target: 2 where it has AVX2.
const fn groups(t: multiversion::target::Target) -> usize {
    if t.supports_feature_str("avx2") { 2 } else { 1 }
}

/// The target the dispatched kernel runs on this CPU: `x86_64+avx2+fma`, or `baseline` (the
/// crate's compile target) where the CPU lacks them or is not x86-64.
pub(crate) fn dispatched_target() -> &'static str {
    if dispatches_to_avx2() {
        "x86_64+avx2+fma"
    } else {
        "baseline"
    }
}

// (A `bool`: multiversion 0.8.1 cannot return `&'static` references.)
#[multiversion(targets("x86_64+avx2+fma"))]
fn dispatches_to_avx2() -> bool {
    multiversion::target::selected_target!().supports_feature_str("avx2")
}

/// `tanh_approx` of every value.
#[inline(always)]
fn tanh_all<const L: usize>(v: &mut [[f32; L]]) {
    for e in v.as_flattened_mut() {
        *e = tanh_approx(*e);
    }
}

/// For each position j of a vehicle's state row `[h_1, c_1, h_2, c_2, …]`, its lane index in
/// the block order `[x (3), h_1 … h_L, c_1 … c_L]`.
fn lane_order(hidden: &[usize]) -> Vec<usize> {
    let htot: usize = hidden.iter().sum();
    let mut perm = Vec::with_capacity(2 * htot);
    let mut hoff = 0;
    for &h in hidden {
        perm.extend((0..h).map(|j| INPUTS + hoff + j));
        perm.extend((0..h).map(|j| INPUTS + htot + hoff + j));
        hoff += h;
    }
    perm
}

/// `g[r] = b[r] + Σ_k W[r][k] · xh[k]` over the layer input `xh = [x; h]`, lane-wise, `G`
/// groups of four rows at a time (the last ones one group at a time). Every row's sum runs in
/// the same order whatever `G`: it only changes how many independent accumulators are in flight.
#[inline(always)]
fn gate_rows<const L: usize, const G: usize>(layer: &Layer, xh: &[[f32; L]], g: &mut [[f32; L]]) {
    let k = layer.input + layer.hidden;
    let mut w = layer.w.chunks_exact(k * ROWS * G);
    let mut b = layer.b.chunks_exact(ROWS * G);
    let mut out = g.chunks_exact_mut(ROWS * G);
    for ((wg, bg), og) in (&mut w).zip(&mut b).zip(&mut out) {
        group_rows::<L, G>(k, wg, bg, xh, og);
    }
    if G > 1 {
        let rest = w
            .remainder()
            .chunks_exact(k * ROWS)
            .zip(b.remainder().chunks_exact(ROWS))
            .zip(out.into_remainder().chunks_exact_mut(ROWS));
        for ((wg, bg), og) in rest {
            group_rows::<L, 1>(k, wg, bg, xh, og);
        }
    }
}

/// `G` consecutive groups of [`ROWS`] rows: weights `wg` (`[G][k][ROWS]`), bias `bg`, output `og`.
#[inline(always)]
fn group_rows<const L: usize, const G: usize>(
    k: usize,
    wg: &[[f32; 4]],
    bg: &[f32],
    xh: &[[f32; L]],
    og: &mut [[f32; L]],
) {
    let mut acc = [[[0.0f32; L]; ROWS]; G];
    for (a, b) in acc.as_flattened_mut().iter_mut().zip(bg) {
        *a = [*b; L];
    }
    let w: [&[[[f32; 4]; ROWS]]; G] =
        std::array::from_fn(|i| wg[i * k * ROWS..(i + 1) * k * ROWS].as_chunks::<ROWS>().0);
    match k {
        13 => madd_fixed::<L, G, 13>(&mut acc, w, xh),
        15 => madd_fixed::<L, G, 15>(&mut acc, w, xh),
        20 => madd_fixed::<L, G, 20>(&mut acc, w, xh),
        _ => madd(&mut acc, w, xh),
    }
    og.copy_from_slice(acc.as_flattened());
}

#[inline(always)]
fn madd<const L: usize, const G: usize>(
    acc: &mut [[[f32; L]; ROWS]; G],
    w: [&[[[f32; 4]; ROWS]]; G],
    xh: &[[f32; L]],
) {
    for (kk, xk) in xh.iter().enumerate().take(w[0].len()) {
        for i in 0..G {
            for q in 0..ROWS {
                for l in 0..L {
                    acc[i][q][l] += w[i][kk][q][l % 4] * xk[l];
                }
            }
        }
    }
}

#[inline(always)]
fn madd_fixed<const L: usize, const G: usize, const K: usize>(
    acc: &mut [[[f32; L]; ROWS]; G],
    w: [&[[[f32; 4]; ROWS]]; G],
    xh: &[[f32; L]],
) {
    let w: [&[[[f32; 4]; ROWS]; K]; G] = w.map(|w| w[..K].try_into().expect("K columns"));
    let xh: &[[f32; L]; K] = xh[..K].try_into().expect("K inputs");
    for k in 0..K {
        for i in 0..G {
            for q in 0..ROWS {
                for l in 0..L {
                    acc[i][q][l] += w[i][k][q][l % 4] * xh[k][l];
                }
            }
        }
    }
}

/// Transposes `L` state rows of `s` values into lanes at `perm`, four columns at a time.
#[inline(always)]
fn gather<const L: usize>(rows: &[f32], s: usize, perm: &[usize], soa: &mut [[f32; L]]) {
    let mut j0 = 0;
    while j0 + 4 <= s {
        let mut t = [[0.0f32; L]; 4];
        for l in 0..L {
            let r: &[f32; 4] = rows[l * s + j0..l * s + j0 + 4]
                .try_into()
                .expect("4 values");
            for q in 0..4 {
                t[q][l] = r[q];
            }
        }
        for q in 0..4 {
            soa[perm[j0 + q]] = t[q];
        }
        j0 += 4;
    }
    for j in j0..s {
        for l in 0..L {
            soa[perm[j]][l] = rows[l * s + j];
        }
    }
}

/// The inverse of [`gather`].
#[inline(always)]
fn scatter<const L: usize>(soa: &[[f32; L]], s: usize, perm: &[usize], rows: &mut [f32]) {
    let mut j0 = 0;
    while j0 + 4 <= s {
        let t: [[f32; L]; 4] = std::array::from_fn(|q| soa[perm[j0 + q]]);
        for l in 0..L {
            let r: &mut [f32; 4] = (&mut rows[l * s + j0..l * s + j0 + 4])
                .try_into()
                .expect("4 values");
            for q in 0..4 {
                r[q] = t[q][l];
            }
        }
        j0 += 4;
    }
    for j in j0..s {
        for l in 0..L {
            rows[l * s + j] = soa[perm[j]][l];
        }
    }
}
