//! Dense feed-forward networks (multi-layer perceptrons) with Flux
//! conventions: layer `l` maps `x` to `σ(W x + b)` with `W` of shape out×in.

use super::Activation;
use super::dense::{Units, backward, pre_activation};
use crate::Scalar;
use crate::slots::{Slot, Weights};
use arrayvec::ArrayVec;
use rand::{RngExt, SeedableRng};

/// The widest layer an [`Mlp`] supports; layers live on the stack.
pub const MAX_WIDTH: usize = 64;

/// The most layers an [`Mlp`] has (backpropagation keeps them all on the stack).
pub const MAX_LAYERS: usize = 16;

/// The units of one layer whose width is chosen at run time.
pub(super) type Layer<T> = ArrayVec<T, MAX_WIDTH>;

/// A fixed affine map `y = (x − offset) · scale` applied to inputs (or, as
/// `y = x / scale + offset`, to outputs), so that raw physical quantities
/// reach the network at a sensible size. Not trained.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scaling {
    /// Subtracted from each input (added to each output).
    pub offset: Vec<f64>,
    /// Multiplies each input (divides each output).
    pub scale: Vec<f64>,
}

/// A dense network: layer sizes, activations, optional scalings, and the
/// seed of its Glorot-uniform initial weights.
///
/// The shape is chosen at run time; where it is known when the program is
/// written, [`super::FixedMlp`] evaluates the same network (same weights,
/// bitwise the same outputs) with its widths fixed at compile time, faster.
///
/// The weights are not stored here: they are a slice of the model's flat
/// parameter vector, laid out layer by layer as `W` (row-major, `W[out][in]`)
/// then `b`, so they can be differentiated like any parameter.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Mlp {
    sizes: Vec<usize>,
    activations: Vec<Activation>,
    input_scaling: Option<Scaling>,
    output_scaling: Option<Scaling>,
    seed: u64,
}

/// Why a network specification was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MlpError(pub String);

impl std::fmt::Display for MlpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for MlpError {}

impl Mlp {
    /// A network with layer sizes `sizes` (inputs first, outputs last) and
    /// one activation per layer, e.g. `[9, 10, 10, 2]` with
    /// `[Relu, Relu, Identity]` (the paper's network, 232 weights).
    pub fn new(sizes: &[usize], activations: &[Activation]) -> Result<Mlp, MlpError> {
        if sizes.len() < 2 {
            return Err(MlpError(format!(
                "a network needs at least an input and an output size, got {sizes:?}"
            )));
        }
        if activations.len() != sizes.len() - 1 {
            return Err(MlpError(format!(
                "{} layers need {} activations, got {}",
                sizes.len() - 1,
                sizes.len() - 1,
                activations.len()
            )));
        }
        if sizes.len() > MAX_LAYERS + 1 {
            return Err(MlpError(format!(
                "{} layers are more than the {MAX_LAYERS} supported",
                sizes.len() - 1
            )));
        }
        if let Some(&w) = sizes.iter().find(|&&w| w == 0 || w > MAX_WIDTH) {
            return Err(MlpError(format!(
                "layer width {w} is outside 1..={MAX_WIDTH}"
            )));
        }
        Ok(Mlp {
            sizes: sizes.to_vec(),
            activations: activations.to_vec(),
            input_scaling: None,
            output_scaling: None,
            seed: 0,
        })
    }

    /// The seed of the initial weights.
    pub fn with_seed(mut self, seed: u64) -> Mlp {
        self.seed = seed;
        self
    }

    /// Scales the inputs by `(x − offset) · scale` before the first layer.
    pub fn with_input_scaling(mut self, scaling: Scaling) -> Result<Mlp, MlpError> {
        check_scaling(&scaling, self.sizes[0], "input")?;
        self.input_scaling = Some(scaling);
        Ok(self)
    }

    /// Maps the last layer's values `y` to `y / scale + offset`.
    pub fn with_output_scaling(mut self, scaling: Scaling) -> Result<Mlp, MlpError> {
        check_scaling(
            &scaling,
            *self.sizes.last().expect("two sizes or more"),
            "output",
        )?;
        self.output_scaling = Some(scaling);
        Ok(self)
    }

    /// Layer sizes, inputs first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// `(inputs, outputs)` of each layer.
    fn layers(&self) -> impl Iterator<Item = (usize, usize, Activation)> + '_ {
        self.sizes
            .windows(2)
            .zip(&self.activations)
            .map(|(w, &a)| (w[0], w[1], a))
    }

    /// The forward pass, with the inputs in a buffer of type `I` and every
    /// hidden layer in one of type `H` (two of them, refilled in turn, never
    /// moved); the output layer writes into `outputs`.
    ///
    /// [`Mlp`] calls it with run-time-sized buffers, [`super::FixedMlp`]
    /// with arrays, so that the compiler sees the widths there.
    #[inline(always)]
    pub(super) fn forward<T: Scalar, W: Weights<T>, I: Units<T>, H: Units<T>>(
        &self,
        inputs: &[T],
        weights: W,
        outputs: &mut [T],
    ) {
        let mut x = I::empty();
        x.resize(inputs.len());
        match &self.input_scaling {
            Some(s) => {
                for ((x, &u), (&o, &c)) in
                    x.iter_mut().zip(inputs).zip(s.offset.iter().zip(&s.scale))
                {
                    *x = (u - o) * c;
                }
            }
            None => x.copy_from_slice(inputs),
        }
        // Each call below reads a buffer of one type, so with arrays the
        // compiler knows every row's length.
        let last = self.activations.len() - 1;
        if last == 0 {
            self.layer(0, 0, &x, weights, outputs);
        } else {
            // Two buffers in turn; each call site has its own roles for
            // them (none picks one at run time), so the compiler keeps the
            // layer's input in registers.
            let mut even = H::empty();
            let mut odd = H::empty();
            even.resize(self.sizes[1]);
            let mut start = self.layer(0, 0, &x, weights, &mut even);
            let mut l = 1;
            while let Some(s) = self.hidden_or_last(l, start, &even, &mut odd, weights, outputs) {
                let Some(s) = self.hidden_or_last(l + 1, s, &odd, &mut even, weights, outputs)
                else {
                    break;
                };
                (start, l) = (s, l + 2);
            }
        }
        if let Some(s) = &self.output_scaling {
            for (y, (&o, &c)) in outputs.iter_mut().zip(s.offset.iter().zip(&s.scale)) {
                *y = *y / c + o;
            }
        }
    }

    /// Layer `l` on `x`: into `outputs` if it is the last layer (then
    /// `None`), else into `y`, returning where the next layer's weights
    /// start (its own start at `start`).
    #[inline(always)]
    fn hidden_or_last<T: Scalar, W: Weights<T>, H: Units<T>>(
        &self,
        l: usize,
        start: usize,
        x: &[T],
        y: &mut H,
        weights: W,
        outputs: &mut [T],
    ) -> Option<usize> {
        if l == self.activations.len() - 1 {
            self.layer(l, start, x, weights, outputs);
            return None;
        }
        y.resize(self.sizes[l + 1]);
        Some(self.layer(l, start, x, weights, y))
    }

    /// Layer `l` on `x` into `y` (of the layer's width), its weights
    /// starting at `start`; returns where the next layer's weights start.
    #[inline(always)]
    fn layer<T: Scalar, W: Weights<T>>(
        &self,
        l: usize,
        start: usize,
        x: &[T],
        weights: W,
        y: &mut [T],
    ) -> usize {
        let (n_out, act) = (y.len(), self.activations[l]);
        let n = n_out * x.len() + n_out;
        let w = weights.part(start..start + n);
        for (o, y) in y.iter_mut().enumerate() {
            *y = pre_activation(x, w, n_out, o);
        }
        // Apart, so that the activation is chosen once per layer.
        for y in y.iter_mut() {
            *y = act.apply(*y);
        }
        start + n
    }

    /// Backpropagation ([`Slot::vjp`]) with the inputs' units in `I`, each
    /// hidden layer's in `H` and the outputs' in `O`: a forward pass that
    /// keeps every hidden layer's outputs and every layer's activation
    /// slopes, then one backward pass through the layers.
    ///
    /// [`Mlp`] calls it with run-time-sized buffers, [`super::FixedMlp`]
    /// with arrays (the widths then known to the compiler, as in
    /// [`Mlp::forward`]); both run the same kernels in the same order and
    /// give bitwise the same adjoints.
    #[inline(always)]
    pub(super) fn backprop<I: Units<f64>, H: Units<f64>, O: Units<f64>>(
        &self,
        inputs: &[f64],
        weights: &[f64],
        outputs_bar: &[f64],
        inputs_bar: &mut [f64],
        weights_bar: &mut [f64],
    ) {
        let mut x = I::empty();
        x.resize(inputs.len());
        match &self.input_scaling {
            Some(s) => {
                for ((x, &u), (&o, &c)) in
                    x.iter_mut().zip(inputs).zip(s.offset.iter().zip(&s.scale))
                {
                    *x = (u - o) * c;
                }
            }
            None => x.copy_from_slice(inputs),
        }
        let last = self.activations.len() - 1;
        // Forward: the hidden layers' outputs and slopes σ'(z), then the
        // output layer's slopes.
        let mut hidden = ArrayVec::<H, MAX_LAYERS>::new();
        let mut hidden_slopes = ArrayVec::<H, MAX_LAYERS>::new();
        let mut out_slopes = O::empty();
        out_slopes.resize(self.sizes[last + 1]);
        let mut start = 0;
        for l in 0..=last {
            let (n_in, n_out, act) = (self.sizes[l], self.sizes[l + 1], self.activations[l]);
            let input: &[f64] = if l == 0 { &x } else { &hidden[l - 1] };
            let w = &weights[start..start + n_out * n_in + n_out];
            start += n_out * n_in + n_out;
            if l == last {
                for (o, slope) in out_slopes.iter_mut().enumerate() {
                    let z = pre_activation(input, w, n_out, o);
                    *slope = act.slope(z, act.apply(z));
                }
            } else {
                let (mut a, mut slopes) = (H::empty(), H::empty());
                a.resize(n_out);
                slopes.resize(n_out);
                for (o, (a, slope)) in a.iter_mut().zip(slopes.iter_mut()).enumerate() {
                    let z = pre_activation(input, w, n_out, o);
                    *a = act.apply(z);
                    *slope = act.slope(z, *a);
                }
                hidden.push(a);
                hidden_slopes.push(slopes);
            }
        }
        // Backward: the adjoint of the outputs, then of each layer's input
        // in turn, down to the (scaled) inputs.
        let mut g_out = O::empty();
        g_out.resize(outputs_bar.len());
        match &self.output_scaling {
            Some(s) => {
                for ((g, y), c) in g_out.iter_mut().zip(outputs_bar).zip(&s.scale) {
                    *g = y / c;
                }
            }
            None => g_out.copy_from_slice(outputs_bar),
        }
        let mut x_bar = I::empty();
        x_bar.resize(inputs.len());
        let mut w_end = start;
        let mut layer_back = |l: usize, g: &[f64], slopes: &[f64], input_bar: &mut [f64]| {
            let (n_in, n_out) = (self.sizes[l], self.sizes[l + 1]);
            let w0 = w_end - (n_out * n_in + n_out);
            let input: &[f64] = if l == 0 { &x } else { &hidden[l - 1] };
            backward(
                input,
                &weights[w0..w_end],
                g,
                slopes,
                &mut weights_bar[w0..w_end],
                input_bar,
            );
            w_end = w0;
        };
        if last == 0 {
            layer_back(0, &g_out, &out_slopes, &mut x_bar);
        } else {
            let mut g = H::empty();
            g.resize(self.sizes[last]);
            layer_back(last, &g_out, &out_slopes, &mut g);
            for l in (1..last).rev() {
                let mut g_in = H::empty();
                g_in.resize(self.sizes[l]);
                layer_back(l, &g, &hidden_slopes[l], &mut g_in);
                g = g_in;
            }
            layer_back(0, &g, &hidden_slopes[0], &mut x_bar);
        }
        match &self.input_scaling {
            Some(s) => {
                for ((xb, gi), c) in inputs_bar.iter_mut().zip(x_bar.iter()).zip(&s.scale) {
                    *xb += gi * c;
                }
            }
            None => {
                for (xb, gi) in inputs_bar.iter_mut().zip(x_bar.iter()) {
                    *xb += gi;
                }
            }
        }
    }
}

fn check_scaling(s: &Scaling, n: usize, what: &str) -> Result<(), MlpError> {
    if s.offset.len() != n || s.scale.len() != n {
        return Err(MlpError(format!(
            "the {what} scaling has {} offsets and {} scales for {n} {what}s",
            s.offset.len(),
            s.scale.len()
        )));
    }
    if let Some(k) = s.offset.iter().position(|o| !o.is_finite()) {
        return Err(MlpError(format!(
            "the {what} scaling's offset {k} is {}; offsets must be finite",
            s.offset[k]
        )));
    }
    if let Some(k) = s.scale.iter().position(|&c| c == 0.0 || !c.is_finite()) {
        return Err(MlpError(format!(
            "the {what} scaling's scale {k} is {}; scales must be finite and non-zero",
            s.scale[k]
        )));
    }
    Ok(())
}

impl Slot for Mlp {
    fn n_inputs(&self) -> usize {
        self.sizes[0]
    }

    fn n_outputs(&self) -> usize {
        *self.sizes.last().expect("two sizes or more")
    }

    fn n_weights(&self) -> usize {
        self.layers().map(|(i, o, _)| o * i + o).sum()
    }

    fn needs_physics(&self) -> bool {
        false
    }

    #[inline]
    fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]) {
        self.forward::<T, W, Layer<T>, Layer<T>>(inputs, weights, outputs);
    }

    /// The first layer absorbs the change: with `c = s_from/s_to` per
    /// input, `W' = W·diag(c)` and `b' = b + W·(the shift that keeps every
    /// pre-activation)`, through the network's own input scaling if it has one.
    fn absorb_input_map(
        &self,
        weights: &mut [f64],
        from: (&[f64], &[f64]),
        to: (&[f64], &[f64]),
    ) -> bool {
        let n = self.sizes[0];
        let h = self.sizes[1];
        if [from.0, from.1, to.0, to.1].iter().any(|v| v.len() != n)
            || to.1.iter().any(|&s| s == 0.0 || !s.is_finite())
            || weights.len() != self.n_weights()
        {
            return false;
        }
        let (own_offset, own_scale) = match &self.input_scaling {
            Some(s) => (s.offset.clone(), s.scale.clone()),
            None => (vec![0.0; n], vec![1.0; n]),
        };
        // The network's pre-activation is Σ_j W_rj·m_j·(z_j − q_j) + b_r with
        // its own scaling (q, m); z = (x − o)·s before, (x − o')·s' after.
        let (w, b) = weights[..h * n + h].split_at_mut(h * n);
        for (r, b_r) in b.iter_mut().enumerate() {
            for j in 0..n {
                let c = from.1[j] / to.1[j];
                let w_rj = w[r * n + j];
                let m = own_scale[j];
                *b_r += w_rj * m * ((to.0[j] - from.0[j]) * from.1[j] - own_offset[j] * (1.0 - c));
                w[r * n + j] = w_rj * c;
            }
        }
        true
    }

    fn weight_names(&self, slot: &str) -> Vec<String> {
        let mut names = Vec::with_capacity(self.n_weights());
        for (l, (n_in, n_out, _)) in self.layers().enumerate() {
            for o in 1..=n_out {
                for i in 1..=n_in {
                    names.push(format!("{slot}.layer{}.weight[{o},{i}]", l + 1));
                }
            }
            for o in 1..=n_out {
                names.push(format!("{slot}.layer{}.bias[{o}]", l + 1));
            }
        }
        names
    }

    /// Backpropagation: a forward pass that keeps every layer's input and
    /// activation slope, then one backward pass that skips units with a
    /// zero slope (dead ReLUs); the cost of about two evaluations, whatever
    /// the number of weights.
    fn vjp(
        &self,
        inputs: &[f64],
        weights: &[f64],
        outputs_bar: &[f64],
        inputs_bar: &mut [f64],
        weights_bar: &mut [f64],
    ) {
        self.backprop::<Layer<f64>, Layer<f64>, Layer<f64>>(
            inputs,
            weights,
            outputs_bar,
            inputs_bar,
            weights_bar,
        );
    }

    /// Glorot-uniform weights `U(−a, a)`, `a = √(6/(fan_in + fan_out))`, and
    /// zero biases (Flux's defaults), from the network's seed.
    fn initial_weights(&self) -> Vec<f64> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(self.seed);
        let mut w = Vec::with_capacity(self.n_weights());
        for (n_in, n_out, _) in self.layers() {
            let a = (6.0 / (n_in + n_out) as f64).sqrt();
            w.extend((0..n_in * n_out).map(|_| rng.random_range(-a..a)));
            w.extend(std::iter::repeat_n(0.0, n_out));
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Activation::{Identity, Relu, Tanh};
    use num_dual::DualSVec64;

    fn paper_net() -> Mlp {
        Mlp::new(&[9, 10, 10, 2], &[Relu, Relu, Identity]).unwrap()
    }

    #[test]
    fn the_papers_network_has_232_weights_with_flux_names() {
        let net = paper_net();
        assert_eq!(net.n_weights(), 232);
        let names = net.weight_names("fxz");
        assert_eq!(names.len(), 232);
        assert_eq!(names[0], "fxz.layer1.weight[1,1]");
        assert_eq!(names[9 + 1], "fxz.layer1.weight[2,2]");
        assert_eq!(names[90], "fxz.layer1.bias[1]");
        assert_eq!(names[231], "fxz.layer3.bias[2]");
    }

    #[test]
    fn evaluates_w_x_plus_b_layer_by_layer() {
        // 2 → 2 (tanh) → 1 (identity), by hand.
        let net = Mlp::new(&[2, 2, 1], &[Tanh, Identity]).unwrap();
        let w = [0.5, -1.0, 2.0, 0.25, 0.1, -0.2, 3.0, -4.0, 0.7];
        let x = [0.3, -0.6];
        let h = [
            (0.5 * 0.3 - 1.0 * -0.6 + 0.1f64).tanh(),
            (2.0 * 0.3 + 0.25 * -0.6 - 0.2f64).tanh(),
        ];
        let mut y = [0.0];
        net.eval(&x, &w, &mut y);
        assert!((y[0] - (3.0 * h[0] - 4.0 * h[1] + 0.7)).abs() < 1e-15);
    }

    #[test]
    fn glorot_weights_are_seeded_bounded_and_biases_zero() {
        let net = paper_net().with_seed(7);
        let w = net.initial_weights();
        assert_eq!(w, paper_net().with_seed(7).initial_weights());
        assert_ne!(w, paper_net().with_seed(8).initial_weights());
        let a1 = (6.0f64 / 19.0).sqrt();
        assert!(w[..90].iter().all(|x| x.abs() < a1) && w[..90].iter().any(|x| x.abs() > 0.5 * a1));
        assert!(w[90..100].iter().all(|&b| b == 0.0));
    }

    #[test]
    fn weight_gradients_match_central_differences() {
        let net = Mlp::new(&[3, 4, 2], &[Tanh, Identity])
            .unwrap()
            .with_seed(3);
        let w = net.initial_weights();
        let x = [0.2, -0.5, 1.1];
        let n = w.len();
        assert_eq!(n, 3 * 4 + 4 + 4 * 2 + 2);
        for j in 0..n {
            let wd: Vec<DualSVec64<1>> = w
                .iter()
                .enumerate()
                .map(|(k, &v)| Scalar::with_partials(v, &[if k == j { 1.0 } else { 0.0 }]))
                .collect();
            let xd = x.map(DualSVec64::<1>::constant);
            let mut y = [DualSVec64::<1>::constant(0.0); 2];
            net.eval(&xd, &wd, &mut y);
            let f = |d: f64| {
                let mut wp = w.clone();
                wp[j] += d;
                let mut y = [0.0; 2];
                net.eval(&x, &wp, &mut y);
                y
            };
            let (p, m) = (f(1e-6), f(-1e-6));
            for o in 0..2 {
                let fd = (p[o] - m[o]) / 2e-6;
                assert!((y[o].partial(0) - fd).abs() < 1e-8, "w{j} out{o}");
            }
        }
    }

    #[test]
    fn backpropagation_is_the_forward_mode_vjp() {
        use Activation::{Sigmoid, Softplus};
        let net = Mlp::new(&[3, 5, 4, 2], &[Tanh, Sigmoid, Identity])
            .unwrap()
            .with_seed(5)
            .with_input_scaling(Scaling {
                offset: vec![1.0, -2.0, 0.5],
                scale: vec![0.5, 2.0, 1.5],
            })
            .unwrap()
            .with_output_scaling(Scaling {
                offset: vec![10.0, -3.0],
                scale: vec![0.1, 4.0],
            })
            .unwrap();
        let relu = Mlp::new(&[3, 6, 2], &[Relu, Softplus])
            .unwrap()
            .with_seed(9);
        let (x, y_bar) = ([0.7, -1.3, 2.2], [0.8, -1.9]);
        for net in [net, relu] {
            let w = net.initial_weights();
            // Both add to what is there.
            let (mut backprop, mut forward) = (vec![0.5; w.len()], vec![0.5; w.len()]);
            let (mut x_backprop, mut x_forward) = ([0.25; 3], [0.25; 3]);
            net.vjp(&x, &w, &y_bar, &mut x_backprop, &mut backprop);
            let eval = |x: &[_], w: &[_], y: &mut [_]| {
                net.eval(x, w, y);
                Ok::<(), std::convert::Infallible>(())
            };
            let Ok(()) = crate::autodiff::forward_vjp(
                (&x, &w),
                &y_bar,
                (&mut x_forward, &mut forward),
                eval,
            );
            assert!(backprop.iter().any(|&b| (b - 0.5).abs() > 1e-3));
            assert!(x_backprop.iter().all(|&b| (b - 0.25).abs() > 1e-6));
            let pairs = backprop
                .iter()
                .zip(&forward)
                .chain(x_backprop.iter().zip(&x_forward));
            for (j, (b, f)) in pairs.enumerate() {
                assert!(
                    (b - f).abs() < 1e-13 * (1.0 + f.abs()),
                    "entry {j}: {b} vs {f}"
                );
            }
        }
    }

    #[test]
    fn scalings_are_applied_and_checked() {
        let net = Mlp::new(&[1, 1], &[Identity]).unwrap();
        let scaled = net
            .clone()
            .with_input_scaling(Scaling {
                offset: vec![10.0],
                scale: vec![0.5],
            })
            .unwrap()
            .with_output_scaling(Scaling {
                offset: vec![100.0],
                scale: vec![0.01],
            })
            .unwrap();
        let mut y = [0.0];
        scaled.eval(&[14.0], &[3.0, 1.0], &mut y);
        // ((14 − 10)·0.5·3 + 1) / 0.01 + 100
        assert!((y[0] - 800.0).abs() < 1e-9);
        assert!(
            net.clone()
                .with_input_scaling(Scaling {
                    offset: vec![0.0; 2],
                    scale: vec![1.0; 2]
                })
                .is_err()
        );
        assert!(Mlp::new(&[9, 100, 2], &[Relu, Identity]).is_err());
        assert!(Mlp::new(&[2; 18], &[Tanh; 17]).is_err());
        assert!(Mlp::new(&[2; 17], &[Tanh; 16]).is_ok());
        assert!(Mlp::new(&[9, 10, 2], &[Relu]).is_err());
    }

    /// The straightforward arithmetic the kernels replace: each layer's
    /// `σ(b + Σ W x)` into a fresh vector, indexing the flat weights.
    fn reference<T: Scalar>(net: &Mlp, inputs: &[T], w: &[T]) -> Vec<T> {
        let mut a: Vec<T> = match &net.input_scaling {
            Some(s) => (0..inputs.len())
                .map(|i| (inputs[i] - s.offset[i]) * s.scale[i])
                .collect(),
            None => inputs.to_vec(),
        };
        let mut start = 0;
        for (n_in, n_out, act) in net.layers() {
            a = (0..n_out)
                .map(|o| {
                    let mut z = w[start + n_out * n_in + o];
                    for (i, &x) in a.iter().enumerate() {
                        z += w[start + o * n_in + i] * x;
                    }
                    act.apply(z)
                })
                .collect();
            start += n_out * n_in + n_out;
        }
        if let Some(s) = &net.output_scaling {
            for (o, y) in a.iter_mut().enumerate() {
                *y = *y / s.scale[o] + s.offset[o];
            }
        }
        a
    }

    const ACTIVATIONS: [Activation; 5] = [
        Relu,
        Tanh,
        Activation::Sigmoid,
        Activation::Softplus,
        Identity,
    ];

    /// A network of layer sizes `sizes`, activations drawn from `rng`, and
    /// input and output scalings when `scaled`.
    fn random_net(sizes: &[usize], scaled: bool, rng: &mut rand::rngs::StdRng) -> Mlp {
        let acts: Vec<Activation> = (1..sizes.len())
            .map(|_| ACTIVATIONS[rng.random_range(0..ACTIVATIONS.len())])
            .collect();
        let net = Mlp::new(sizes, &acts)
            .unwrap()
            .with_seed(rng.random_range(0..1000));
        if !scaled {
            return net;
        }
        let mut scaling = |n: usize| Scaling {
            offset: (0..n).map(|_| rng.random_range(-2.0..2.0)).collect(),
            scale: (0..n).map(|_| rng.random_range(0.3..3.0)).collect(),
        };
        let (input, output) = (scaling(sizes[0]), scaling(sizes[sizes.len() - 1]));
        net.with_input_scaling(input)
            .unwrap()
            .with_output_scaling(output)
            .unwrap()
    }

    fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
        assert!(
            (got - want).abs() <= tol * want.abs().max(1e-300) || got == want,
            "{what}: {got:e}, expected {want:e}"
        );
    }

    /// `eval` of `slot` (an [`Mlp`] or a [`FixedMlp`] of `net`) against
    /// [`reference`] at random inputs, biases and weights: in `f64`, in
    /// `DualSVec64<3>` with partials on inputs and weights, and with
    /// [`Constant`](crate::slots::Constant) weights.
    fn check_against_reference(net: &Mlp, slot: &impl Slot, rng: &mut rand::rngs::StdRng) {
        type D = DualSVec64<3>;
        let (n_in, n_out) = (net.n_inputs(), net.n_outputs());
        let w: Vec<f64> = (0..net.n_weights())
            .map(|_| rng.random_range(-1.5..1.5))
            .collect();
        let x: Vec<f64> = (0..n_in).map(|_| rng.random_range(-3.0..3.0)).collect();
        let mut y = vec![0.0; n_out];
        slot.eval(&x, &w, &mut y);
        for (o, (&got, want)) in y.iter().zip(reference(net, &x, &w)).enumerate() {
            assert_close(&format!("{:?} f64 output {o}", net.sizes), got, want, 1e-14);
        }
        let seed = |rng: &mut rand::rngs::StdRng, v: f64| {
            let p: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            D::with_partials(v, &p)
        };
        let xd: Vec<D> = x.iter().map(|&v| seed(rng, v)).collect();
        let wd: Vec<D> = w.iter().map(|&v| seed(rng, v)).collect();
        let mut yd = vec![D::constant(0.0); n_out];
        slot.eval(&xd, &wd, &mut yd);
        for (o, (got, want)) in yd.iter().zip(reference(net, &xd, &wd)).enumerate() {
            let what = format!("{:?} DualSVec64 output {o}", net.sizes);
            assert_close(&what, got.value(), want.value(), 1e-14);
            for k in 0..3 {
                // Partials are sums of products; relative to their size.
                let scale = want.partial(k).abs().max(1e-12);
                assert!(
                    (got.partial(k) - want.partial(k)).abs() <= 1e-14 * scale,
                    "{what} ∂{k}: {:e} against {:e}",
                    got.partial(k),
                    want.partial(k)
                );
            }
        }
        let wc: Vec<D> = w.iter().map(|&v| D::constant(v)).collect();
        let (mut y_const, mut y_view) =
            (vec![D::constant(0.0); n_out], vec![D::constant(0.0); n_out]);
        slot.eval(&xd, crate::slots::Constant(&wd), &mut y_const);
        slot.eval(&xd, &wc, &mut y_view);
        assert_eq!(y_const, y_view, "Constant weights are the weights' values");
    }

    #[test]
    fn kernels_equal_the_straightforward_arithmetic_on_random_shapes() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let shapes: [&[usize]; 8] = [
            &[9, 10, 10, 2],
            &[1, 1],
            &[3, 7],
            &[5, 1, 4],
            &[2, 13, 6, 11, 3],
            &[7, 64, 1],
            &[4, 3, 5, 2, 6, 1],
            &[17, 9, 9, 9, 9, 5],
        ];
        for (k, sizes) in shapes.into_iter().enumerate() {
            for scaled in [false, true] {
                let net = random_net(sizes, scaled, &mut rng);
                check_against_reference(&net, &net, &mut rng);
                if k == 0 {
                    let fixed = super::super::FixedMlp::<9, 10, 2>::new(net.clone()).unwrap();
                    check_against_reference(&net, &fixed, &mut rng);
                }
            }
        }
        // Fixed widths with one, two and four hidden layers (both parities
        // of the buffers' turns).
        for scaled in [false, true] {
            let net = random_net(&[1, 1, 1], scaled, &mut rng);
            let fixed = super::super::FixedMlp::<1, 1, 1>::new(net.clone()).unwrap();
            check_against_reference(&net, &fixed, &mut rng);
            for sizes in [&[5, 7, 7, 3][..], &[5, 7, 7, 7, 7, 3]] {
                let net = random_net(sizes, scaled, &mut rng);
                let fixed = super::super::FixedMlp::<5, 7, 3>::new(net.clone()).unwrap();
                check_against_reference(&net, &fixed, &mut rng);
            }
        }
    }

    #[test]
    fn the_papers_network_gives_bitwise_the_old_outputs() {
        // The sums run in the old order, so trained weights give the same
        // numbers as before, in both network types.
        let net = paper_net().with_seed(4);
        let fixed = super::super::FixedMlp::<9, 10, 2>::new(net.clone()).unwrap();
        let w = net.initial_weights();
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        for _ in 0..50 {
            let x: [f64; 9] = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
            let (mut y, mut y_fixed) = ([0.0; 2], [0.0; 2]);
            net.eval(&x, &w, &mut y);
            fixed.eval(&x, &w, &mut y_fixed);
            assert_eq!(y.to_vec(), reference(&net, &x, &w));
            assert_eq!(y, y_fixed);
        }
    }

    /// Backpropagation against forward mode for `net` at inputs `x` (kept
    /// off ReLU kinks: every pre-activation at least 1e-6 from zero).
    fn check_vjp(net: &Mlp, w: &[f64], x: &[f64], y_bar: &[f64]) {
        let (mut backprop, mut forward) = (vec![0.5; w.len()], vec![0.5; w.len()]);
        let (mut x_backprop, mut x_forward) = (vec![0.25; x.len()], vec![0.25; x.len()]);
        net.vjp(x, w, y_bar, &mut x_backprop, &mut backprop);
        let eval = |x: &[_], w: &[_], y: &mut [_]| {
            net.eval(x, w, y);
            Ok::<(), std::convert::Infallible>(())
        };
        let Ok(()) =
            crate::autodiff::forward_vjp((x, w), y_bar, (&mut x_forward, &mut forward), eval);
        let pairs = backprop
            .iter()
            .zip(&forward)
            .chain(x_backprop.iter().zip(&x_forward));
        for (j, (b, f)) in pairs.enumerate() {
            assert!(
                (b - f).abs() <= 1e-12 * (1.0 + f.abs()),
                "{:?} {:?} entry {j}: {b} against {f}",
                net.sizes,
                net.activations
            );
        }
    }

    /// The smallest |pre-activation| of any unit of `net` at `x`.
    fn closest_kink(net: &Mlp, w: &[f64], x: &[f64]) -> f64 {
        let mut a: Vec<f64> = match &net.input_scaling {
            Some(s) => (0..x.len())
                .map(|i| (x[i] - s.offset[i]) * s.scale[i])
                .collect(),
            None => x.to_vec(),
        };
        let (mut start, mut closest) = (0, f64::INFINITY);
        for (n_in, n_out, act) in net.layers() {
            let layer = &w[start..start + n_out * n_in + n_out];
            let z: Vec<f64> = (0..n_out)
                .map(|o| pre_activation(&a, layer, n_out, o))
                .collect();
            closest = z.iter().fold(closest, |m, z| m.min(z.abs()));
            a = z.into_iter().map(|z| act.apply(z)).collect();
            start += n_out * n_in + n_out;
        }
        closest
    }

    #[test]
    fn backpropagation_equals_forward_mode_for_every_activation() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(23);
        let shapes: [&[usize]; 6] = [
            &[9, 10, 10, 2],
            &[1, 1],
            &[3, 7],
            &[2, 13, 6, 11, 3],
            &[4, 3, 5, 2, 6, 1],
            &[6, 64, 5],
        ];
        for act in ACTIVATIONS {
            for sizes in shapes {
                for scaled in [false, true] {
                    let mut net = random_net(sizes, scaled, &mut rng);
                    net.activations.iter_mut().for_each(|a| *a = act);
                    let w = net.initial_weights();
                    // Biases away from zero so that ReLUs die and live.
                    let w: Vec<f64> = w.iter().map(|&v| v + rng.random_range(-0.3..0.3)).collect();
                    let y_bar: Vec<f64> = (0..net.n_outputs())
                        .map(|_| rng.random_range(-2.0..2.0))
                        .collect();
                    let x = loop {
                        let x: Vec<f64> = (0..net.n_inputs())
                            .map(|_| rng.random_range(-3.0..3.0))
                            .collect();
                        if closest_kink(&net, &w, &x) > 1e-6 {
                            break x;
                        }
                    };
                    check_vjp(&net, &w, &x, &y_bar);
                }
            }
        }
    }

    #[test]
    fn dead_relu_units_get_no_gradient() {
        // 2 → 3 (relu) → 1: unit 2's bias -5 keeps it dead at these inputs,
        // so its row and bias get exactly nothing and it passes nothing on.
        let net = Mlp::new(&[2, 3, 1], &[Relu, Identity]).unwrap();
        #[rustfmt::skip]
        let w = [
            1.0, 0.5,   -0.5, 0.25,   2.0, -1.0,   // W1
            0.1, -5.0, 0.3,                       // b1
            1.5, 7.0, -2.0,                       // W2
            0.4,                                  // b2
        ];
        let x = [0.8, -0.3];
        let (mut w_bar, mut x_bar) = ([0.0; 13], [0.0; 2]);
        net.vjp(&x, &w, &[1.0], &mut x_bar, &mut w_bar);
        assert_eq!(&w_bar[2..4], &[0.0, 0.0], "the dead unit's row");
        assert_eq!(w_bar[7], 0.0, "the dead unit's bias");
        assert_eq!(w_bar[10], 0.0, "the dead unit's outgoing weight");
        // z = (0.75, −5.475, 2.2): units 1 and 3 live, ∂y/∂b1 = W2 there.
        assert_eq!((w_bar[6], w_bar[8]), (1.5, -2.0));
        // x̄ = Σ over live units of W2[o] · W1[o]: 1.5 · (1, 0.5) − 2 · (2, −1).
        assert_eq!(x_bar, [-2.5, 2.75]);
        check_vjp(&net, &w, &x, &[1.0]);
    }
}
